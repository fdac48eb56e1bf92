//! `crowdnav table` from Python: the records instead of the files.

use crate::options::parse;
use crate::py_error;
use crowdnav::cli::{Cli, CliError, Command};
use crowdnav::commands::table_results;
use crowdnav::report;
use pyo3::prelude::*;

/// Runs the table of `crowdnav table`'s options `args` (checked as `table` checks them) and
/// returns the texts of `settings.json`, `cases.jsonl` and `summary.csv` that it would write.
#[pyfunction]
pub fn run_table(py: Python<'_>, args: Vec<String>) -> PyResult<(String, String, String)> {
    let argv: Vec<String> = std::iter::once("table".to_string()).chain(args).collect();
    let cli: Cli = parse(&argv).map_err(py_error)?;
    let Command::Table(table) = cli.command else {
        return Err(py_error(CliError::failure("not a table command")));
    };
    let (settings, results) = py.detach(|| table_results(&table)).map_err(py_error)?;
    Ok((
        settings.to_json(),
        report::cases_jsonl(&results, settings.time_limit),
        report::summary_csv(&results),
    ))
}
