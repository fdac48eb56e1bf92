//! Sparse NLP layer and a specialised SQP over Clarabel for models emitted by `ocp-macros`.
//!
//! Layers, bottom up:
//! - [`model`]: the contract a compiled optimal-control model implements.
//! - [`nlp`]: a general sparse NLP ([`Nlp`]) with fixed patterns and a block partition.
//! - [`transcription`]: multiple shooting of an [`OcpModel`] into an [`Nlp`], in the canonical
//!   ordering of `docs/controllers.md`.
//! - [`qp`], [`clarabel_qp`]: QP subproblems behind [`QpBackend`], solved by Clarabel.
//! - [`sqp`]: the SQP method ([`SqpSolver`]), usable with any [`Nlp`].
//! - [`solver`]: the user-facing [`OcpSolver`].
#![warn(missing_docs)]

pub mod active_set;
pub mod clarabel_qp;
pub mod convexify;
pub mod model;
pub mod nlp;
pub mod qp;
pub mod settings;
pub mod solver;
pub mod sqp;
pub mod status;
pub mod transcription;

pub use clarabel_qp::ClarabelQp;
pub use model::{
    Bound, FnInfo, ModelLayout, OcpModel, Pattern, Safety, SafetyKind, Scalar, SlackNorm,
    StageArgs, StageFn,
};
pub use nlp::{Nlp, NlpShape, SparsityPattern};
pub use qp::{QpBackend, QpStatus, QpStructure};
pub use settings::{
    EigenvalueFix, HessianMode, Multistart, SettingsError, SqpMode, SqpSettings, SqpSettingsBuilder,
};
pub use solver::{OcpSolver, SetupError};
pub use sqp::{ShapeError, SqpSolver};
pub use status::{InputError, KktResiduals, SolveResult, SolveStatus};
pub use transcription::{ModelError, OcpNlp};
