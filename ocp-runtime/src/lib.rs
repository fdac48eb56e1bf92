//! Sparse NLP layer and a specialised SQP over Clarabel for models emitted by `ocp-macros`.
//!
//! Layers, bottom up:
//! - [`model`]: the contract a compiled optimal-control model implements ([`OcpModel`]).
//! - A general sparse NLP ([`Nlp`], [`NlpShape`], [`SparsityPattern`]) with fixed patterns
//!   and a block partition.
//! - Multiple shooting of an [`OcpModel`] into an [`Nlp`] ([`OcpNlp`]), in the canonical
//!   ordering of `docs/controllers.md`.
//! - QP subproblems behind [`QpBackend`]: for the stage structure of multiple shooting a
//!   Riccati interior point ([`StructuredQp`], [`OcpSolver`]'s default), which hands what it
//!   does not finish to Clarabel; Clarabel alone ([`ClarabelQp`]) for any other QP.
//! - The SQP method ([`SqpSolver`]), usable with any [`Nlp`], its [`SqpSettings`] and the
//!   outcome of a solve ([`SolveResult`], [`SolveStatus`]).
//! - The user-facing [`OcpSolver`].
#![warn(missing_docs)]

mod active_set;
mod clarabel_qp;
mod convexify;
mod diagnostics;
pub mod model;
mod nlp;
mod qp;
mod settings;
mod solver;
mod sqp;
mod status;
mod structured;
mod timers;
mod transcription;

#[cfg(test)]
extern crate self as ocp_runtime;
#[cfg(test)]
mod alloc_tests;
/// The models of the integration tests, for the unit tests of whole solves.
#[cfg(test)]
#[path = "../tests/common/mod.rs"]
mod test_common;
#[cfg(test)]
mod timer_tests;

pub use clarabel_qp::{ClarabelQp, ClarabelSettings};
pub use diagnostics::{Constraint, ConstraintSide, SoftPenalty, Violation};
pub use model::{
    Bound, FnInfo, ModelLayout, OcpModel, Pattern, Safety, SafetyKind, Scalar, SlackNorm,
    StageArgs, StageFn,
};
pub use nlp::{Nlp, NlpShape, SparsityPattern, StageLayout};
pub use qp::{QpBackend, QpRequest, QpStatus, QpStructure};
pub use settings::{
    HessianMode, Multistart, SettingsError, SqpMode, SqpSettings, SqpSettingsBuilder,
};
pub use solver::{OcpSolver, SetupError};
pub use sqp::{Iterate, ShapeError, SqpSolver};
pub use status::{InputError, KktResiduals, SolveResult, SolveStatus};
pub use structured::{StructuredCounts, StructuredQp, StructuredSettings};
pub use timers::{Phase, PhaseTimes};
pub use transcription::{ModelError, OcpNlp};
