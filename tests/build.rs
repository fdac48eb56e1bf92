//! Compiles the committed CasADi C code (`codegen/generated/*.c`) into one static library.
//!
//! The files are large and compiled without optimisation: they serve as a reference, and `-O0`
//! keeps both the build short and the floating-point evaluation order as written.
//! `CASADI_TWINS_OPT=2` (or 1, 3) compiles them at that optimisation level instead, for the
//! timing comparison of `benches/derivatives.rs`; the level is passed on to the crate as the
//! compile-time variable `CASADI_TWINS_OPT`.

use std::path::PathBuf;
use std::thread;

fn main() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../codegen/generated");
    println!("cargo:rerun-if-changed={}", dir.display());
    println!("cargo:rerun-if-env-changed=CASADI_TWINS_OPT");
    println!("cargo:rustc-env=CASADI_TWINS_OPT={}", opt_level());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("codegen/generated is readable")
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "c"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no C files in {}", dir.display());
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
    }
    let jobs = thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(files.len());
    let chunks: Vec<Vec<PathBuf>> = (0..jobs)
        .map(|j| files.iter().skip(j).step_by(jobs).cloned().collect())
        .collect();
    let objects: Vec<PathBuf> = thread::scope(|s| {
        let handles: Vec<_> = chunks
            .iter()
            .map(|chunk| s.spawn(move || base().files(chunk).compile_intermediates()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("C compilation"))
            .collect()
    });
    base().objects(objects).compile("casadi_twins");
}

/// Optimisation level of the C twins: 0 unless `CASADI_TWINS_OPT` is 1, 2 or 3.
fn opt_level() -> u32 {
    match std::env::var("CASADI_TWINS_OPT").as_deref() {
        Ok("1") => 1,
        Ok("2") => 2,
        Ok("3") => 3,
        Ok("0") | Err(_) => 0,
        Ok(other) => panic!("CASADI_TWINS_OPT must be 0, 1, 2 or 3, got {other:?}"),
    }
}

fn base() -> cc::Build {
    let mut b = cc::Build::new();
    b.opt_level(opt_level())
        .debug(false)
        .warnings(false)
        .cargo_metadata(true);
    b
}
