//! The command line's options, parsed from the arguments the Python layer writes.

use clap::Parser;
use crowdnav::cli::{CliError, EnvArgs};

/// The options of an environment: those every `crowdnav` subcommand shares.
#[derive(Debug, Parser)]
#[command(name = "crowdnav")]
pub struct EnvOptions {
    /// Environment options.
    #[command(flatten)]
    pub env: EnvArgs,
}

/// The options of one controller, as `crowdnav run` takes them.
#[derive(Debug, Parser)]
#[command(name = "crowdnav")]
pub struct ControllerOptions {
    /// Environment options (robot, tuning overrides, solver).
    #[command(flatten)]
    pub env: EnvArgs,
    /// Controller name.
    #[arg(long)]
    pub controller: String,
    /// CBF decay rate (default 0.10 for the CBF controllers).
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<f64>,
}

/// Parses `args` (without a program name) as `P`; a refused argument is bad input with the
/// message the command line prints after `error: `, without its usage and help hints.
pub fn parse<P: Parser>(args: &[String]) -> Result<P, CliError> {
    let argv = std::iter::once("crowdnav".to_string()).chain(args.iter().cloned());
    P::try_parse_from(argv).map_err(|e| CliError::input(clap_message(&e)))
}

/// The message of a clap error: its first paragraphs, before `Usage:` and `For more
/// information`.
fn clap_message(e: &clap::Error) -> String {
    let text = e.to_string();
    let text = text.strip_prefix("error: ").unwrap_or(&text);
    let end = ["\n\nUsage:", "\n\nFor more information"]
        .iter()
        .filter_map(|marker| text.find(marker))
        .min()
        .unwrap_or(text.len());
    text[..end].trim_end().to_string()
}
