//! Writes the spec export of every model in the workspace (`problems::exports::MODELS`) to
//! `DIR/<name>.json` (schema v1 of `codegen/README.md`).
//!
//! Run from the workspace root: `cargo run -p problems --bin export-specs -- codegen/exports`

use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [dir] = args.as_slice() else {
        eprintln!("usage: export-specs DIR");
        return ExitCode::from(2);
    };
    match problems::exports::write_all(Path::new(dir)) {
        Ok(files) => {
            for f in files {
                println!("{}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("export-specs: {e}");
            ExitCode::FAILURE
        }
    }
}
