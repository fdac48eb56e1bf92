//! The native part of the Python package `crowdnav_mpc` (built by maturin as
//! `crowdnav_mpc._native`): the paper's controllers, CrowdNav's environment and the table
//! runner of the `crowdnav` crate, reached through the command line's own options.
//!
//! Every constructor takes the options as the command line spells them (`--robot unicycle`,
//! `--set a_max=2`), which the Python layer writes from keyword arguments, and parses and
//! checks them with the command line's own definitions and checks: a bad name or value raises
//! the message `crowdnav` prints. Bad input raises [`InvalidInput`] (a `ValueError`), a
//! failure while running (exit code 1 on the command line) [`RunFailure`] (a `RuntimeError`).
#![warn(missing_docs)]

mod controller;
mod env;
mod obs;
mod options;
mod table;

use crowdnav::cli::CliError;
use pyo3::prelude::*;

pyo3::create_exception!(
    crowdnav_mpc,
    InvalidInput,
    pyo3::exceptions::PyValueError,
    "Bad input: an unknown name, a value out of its range, an observation of the wrong shape. \
     The message is the one the `crowdnav` command line prints (exit code 2)."
);

pyo3::create_exception!(
    crowdnav_mpc,
    RunFailure,
    pyo3::exceptions::PyRuntimeError,
    "A failure while running, such as a controller that cannot be set up (exit code 1 on the \
     command line)."
);

/// The Python exception of a command-line error: [`InvalidInput`] for bad input (code 2),
/// [`RunFailure`] otherwise.
pub(crate) fn py_error(e: CliError) -> PyErr {
    if e.code == 2 {
        InvalidInput::new_err(e.message)
    } else {
        RunFailure::new_err(e.message)
    }
}

/// Bad input in the words of `message`.
pub(crate) fn invalid(message: impl Into<String>) -> PyErr {
    InvalidInput::new_err(message.into())
}

/// The module `crowdnav_mpc._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InvalidInput", py.get_type::<InvalidInput>())?;
    m.add("RunFailure", py.get_type::<RunFailure>())?;
    m.add_class::<controller::NativeController>()?;
    m.add_class::<env::NativeEnv>()?;
    m.add_function(wrap_pyfunction!(table::run_table, m)?)?;
    m.add("VERSION", crowdnav::settings::VERSION)?;
    Ok(())
}
