//! Optimal control with safety constraints, compiled: the [`ocp!`] macro and the SQP runtime
//! that solves what it emits, behind one dependency.
//!
//! ```toml
//! [dependencies]
//! ocp = { path = "../ocp" }
//! ```
//!
//! A spec declares the problem once; the macro emits a model type implementing [`OcpModel`]
//! with exact sparse derivatives, and, next to it, one struct per group of values the solver
//! reads: `<Name>Params` (one field per global parameter, `[f64; K]` for a vector),
//! `<Name>StageParams` (per-stage parameters, when the spec declares some) and
//! `<Name>Obstacle` (one obstacle's values at one stage, when the spec declares obstacles).
//! Each has an `apply` method that writes it into an [`OcpSolver`] of that model, so no
//! value is ever placed by position.
//!
//! ```
//! use ocp::{OcpSolver, SqpSettings};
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
//! let mut solver = OcpSolver::new(Line, SqpSettings::closed_loop()).unwrap();
//! let params = LineParams { goal: 0.3, dt: 0.1, w_u: 0.01 };
//! params.apply(&mut solver).unwrap();
//! solver.set_initial_state(&[0.0]).unwrap();
//! assert!(solver.solve().status.is_ok());
//! // The goal is 0.3 away and the input at most 1: the first step goes at full speed.
//! assert!((solver.input(0)[0] - 1.0).abs() < 1e-6);
//! ```
//!
//! The grammar of a spec and everything it emits are documented in the crate docs of
//! `ocp-macros`. Every item of
//! `ocp-runtime` is re-exported here; a user of its general sparse NLP layer alone can depend
//! on `ocp-runtime` instead.
#![warn(missing_docs)]

pub use ocp_macros::ocp;
pub use ocp_runtime::*;

/// The paths the code emitted by [`ocp!`] names. Not part of the API: it may change with
/// any release of the macro.
#[doc(hidden)]
pub mod __private {
    pub use ocp_runtime::model::*;
    pub use ocp_runtime::{InputError, OcpSolver};
}

/// The README's Rust examples, compiled and run as doctests of this crate.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeDoctests;
