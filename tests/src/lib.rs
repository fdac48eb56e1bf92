//! Cross-validation of an `ocp!` model against its CasADi twin.
//!
//! A twin is a directory built by `codegen/generate.py` from the model's spec export
//! (`M::SPEC_JSON`) and a small model file: the export it was built from (`export.json`), the
//! CasADi C code of every stage function and of the whole NLP (`<name>.c`), a description of
//! it (`manifest.json`) and IPOPT's solutions of sampled instances (`fixtures.json`). The
//! checks hold any model to its twin:
//!
//! - [`check_export`]: the twin was built from the model's current export (else it is stale,
//!   and the error names the command that regenerates it), with the same sizes and names;
//! - [`check_derivatives`]: the model's values, Jacobians, weighted Hessians and sparsity
//!   patterns, and the whole NLP of the runtime's transcription, against the twin's C code at
//!   random points;
//! - [`check_fixtures`]: the SQP on every IPOPT fixture, from IPOPT's initial guess: the same
//!   solution (inputs to `1e-4`), another certified KKT point, or the same infeasibility
//!   verdict.
//!
//! A failure says which function, at which point, which entry and by how much (or which
//! instance and what differs).
//!
//! ```no_run
//! use cross_validation::{check_derivatives, check_fixtures, DerivativeCheck, FixtureCheck, Twin};
//!
//! ocp::ocp! {
//!     /// A point on a line driven to `goal`.
//!     pub struct Line;
//!     horizon = 5;
//!     states { x }
//!     inputs { u }
//!     params { dt = 0.1, goal, w_u = 0.01 }
//!     dynamics { x = x + dt * u; }
//!     stage_cost { (x - goal).powi(2) + w_u * u * u }
//!     bounds { u: -1.0..=1.0 }
//! }
//!
//! # fn main() -> Result<(), cross_validation::CheckError> {
//! // Built by `python codegen/generate.py --export line.json --model-file line_model.json
//! // --out twin/line` from `Line::SPEC_JSON` written to line.json.
//! let twin = Twin::open("twin/line")?;
//! let derivatives = check_derivatives(&Line, &twin, &DerivativeCheck::default())?;
//! println!("{derivatives}");
//! let fixtures = check_fixtures(&Line, &twin, &FixtureCheck::default())?;
//! println!("{fixtures}");
//! # Ok(())
//! # }
//! ```
//!
//! Opening a twin compiles its C code into a shared object with the C compiler that the `cc`
//! crate finds (`CC`, else the platform's `cc`), once per content (see [`TwinOptions`]), and
//! loads it. Every error prints its full message for `{:?}` too, so `.unwrap()` in a test
//! shows the report.

mod derivatives;
mod error;
mod fixtures;
mod manifest;
mod twin;
mod util;

pub use derivatives::{
    check_derivatives, Comparison, DerivativeCheck, DerivativeFailure, DerivativeReport,
};
pub use error::{CheckError, TwinError};
pub use fixtures::{check_fixtures, FixtureCheck, FixtureReport, InstanceFailure, SolverBackend};
pub use manifest::CheckRanges;
pub use twin::{Function, Twin, TwinOptions, CACHE_ENV};

use ocp_runtime::OcpModel;

/// Checks that `twin` was built from `model`'s current spec export, byte for byte, and that
/// both have the same sizes and names.
///
/// A twin built from an older export is refused with [`CheckError::Stale`], whose message
/// names the line where the exports differ and the command that regenerates the twin.
/// [`check_derivatives`] and [`check_fixtures`] call this first.
pub fn check_export<M: OcpModel + ?Sized>(model: &M, twin: &Twin) -> Result<(), CheckError> {
    let name = model.layout().name.to_string();
    let Some(ours) = model.spec_json() else {
        return Err(CheckError::NoExport { model: name });
    };
    let theirs = twin.export_json();
    if ours != theirs {
        let mut a = theirs.lines();
        let mut b = ours.lines();
        let mut line = 1;
        let (twin_line, model_line) = loop {
            match (a.next(), b.next()) {
                (Some(x), Some(y)) if x == y => line += 1,
                (x, y) => break (x.unwrap_or("<end>"), y.unwrap_or("<end>")),
            }
        };
        let short = |s: &str| match s.char_indices().nth(120) {
            Some((i, _)) => format!("{}...", &s[..i]),
            None => s.to_string(),
        };
        return Err(CheckError::Stale {
            dir: twin.dir().to_path_buf(),
            model: name,
            line,
            twin_line: short(twin_line),
            model_line: short(model_line),
        });
    }
    util::check_layout(model, twin)
}
