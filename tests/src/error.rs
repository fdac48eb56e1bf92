//! The errors of this crate: [`TwinError`] (reading, compiling and calling a twin) and
//! [`CheckError`] (a check that found a difference, or could not run).
//!
//! Both print their message for `{:?}` too, so that `check(..).unwrap()` in a test and a test
//! returning `Result<(), CheckError>` show the readable report rather than a struct dump.

use crate::derivatives::DerivativeFailure;
use crate::fixtures::FixtureReport;
use std::fmt;
use std::path::PathBuf;
use thiserror::Error;

/// Why a twin directory could not be opened, compiled or called.
#[derive(Error)]
#[non_exhaustive]
pub enum TwinError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// A JSON file is not valid JSON or lacks a field.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The error.
        #[source]
        source: serde_json::Error,
    },
    /// A file of the twin directory is readable but inconsistent (schema, sizes, ranges).
    #[error("{}: {reason}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// No C compiler was found.
    #[error("no C compiler for the twin's C code: {0}")]
    NoCompiler(String),
    /// The C compiler failed on the twin's C code.
    #[error("compiling {} failed ({command}):\n{stderr}", source_file.display())]
    Compile {
        /// The C file.
        source_file: PathBuf,
        /// The command that was run.
        command: String,
        /// What the compiler printed.
        stderr: String,
    },
    /// The compiled shared object could not be loaded.
    #[error("loading {}: {source}", path.display())]
    Load {
        /// The shared object.
        path: PathBuf,
        /// The error.
        #[source]
        source: libloading::Error,
    },
    /// The shared object has no such function.
    #[error("the twin has no C function {name}: {source}")]
    NoFunction {
        /// The C name.
        name: String,
        /// The loader's error.
        #[source]
        source: libloading::Error,
    },
    /// A C function does not look like CasADi's (an input stored sparse, a malformed
    /// sparsity, work sizes out of range) or disagrees with the manifest.
    #[error("C function {name}: {reason}")]
    Function {
        /// The C name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A C function was called with the wrong number or lengths of arguments, or returned an
    /// error code.
    #[error("call of {name}: {reason}")]
    Call {
        /// The C name.
        name: String,
        /// What is wrong.
        reason: String,
    },
}

impl fmt::Debug for TwinError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// Why a check failed: the model and its twin differ, or the check could not run.
#[derive(Error)]
#[non_exhaustive]
pub enum CheckError {
    /// The twin could not be read, compiled or called.
    #[error(transparent)]
    Twin(#[from] TwinError),
    /// The model has no spec export (a hand-written [`OcpModel`](ocp_runtime::OcpModel)),
    /// so there is nothing its twin could have been built from.
    #[error("model {model} has no spec export (OcpModel::spec_json is None): only a model of `ocp!` has a twin")]
    NoExport {
        /// The model's type name.
        model: String,
    },
    /// The twin was built from another export than the model's: it is stale.
    #[error(
        "the twin in {} was built from another export than model {model}'s \
         (first difference at line {line}: twin {twin_line:?}, model {model_line:?}); \
         regenerate it from the current export: write `{model}::SPEC_JSON` (or \
         `model.spec_json()`) to a file, e.g. my_model.json, and run \
         `python codegen/generate.py --export my_model.json --model-file <its model file> --out {}`",
        dir.display(), dir.display()
    )]
    Stale {
        /// The twin directory.
        dir: PathBuf,
        /// The model's type name.
        model: String,
        /// First line (1-based) where the two exports differ.
        line: usize,
        /// That line of the twin's `export.json` (shortened).
        twin_line: String,
        /// That line of the model's export (shortened).
        model_line: String,
    },
    /// The model and its twin disagree on their structure (sizes, names, bounds, row kinds).
    #[error("model {model} and its twin {twin} differ: {reason}")]
    Structure {
        /// The model's type name.
        model: String,
        /// The twin's name.
        twin: String,
        /// What differs.
        reason: String,
    },
    /// The model could not be transcribed or its solver set up.
    #[error("model {model}: {reason}")]
    Setup {
        /// The model's type name.
        model: String,
        /// The runtime's error.
        reason: String,
    },
    /// Derivatives of the model differ from the twin's.
    #[error("{0}")]
    Derivatives(Box<DerivativeFailure>),
    /// The SQP did not reach IPOPT's outcome on some fixtures (or a known gap closed).
    #[error("{0}")]
    Fixtures(Box<FixtureReport>),
}

impl fmt::Debug for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}
