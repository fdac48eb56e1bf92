//! The `crowdnav` command line; the logic lives in the library.

use clap::Parser;
use crowdnav::cli::Cli;

fn main() {
    let cli = Cli::parse();
    if let Err(e) = crowdnav::commands::dispatch(cli.command) {
        eprintln!("error: {e}");
        std::process::exit(e.code);
    }
}
