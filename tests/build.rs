//! Passes the target and host triples on to the crate: the C twins are compiled at run time
//! with the compiler that the `cc` crate finds for them, as a build script would.

fn main() {
    for (from, to) in [
        ("TARGET", "CROSS_VALIDATION_TARGET"),
        ("HOST", "CROSS_VALIDATION_HOST"),
    ] {
        let value = std::env::var(from).unwrap_or_default();
        println!("cargo:rustc-env={to}={value}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
