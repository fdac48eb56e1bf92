//! Sparse NLP layer and a specialised SQP over Clarabel for models emitted by `ocp-macros`.
#![warn(missing_docs)]

pub mod model;

pub use model::{
    Bound, FnInfo, ModelLayout, OcpModel, Pattern, Safety, SafetyKind, Scalar, SlackNorm,
    StageArgs, StageFn,
};
