//! The paper's controllers as short `ocp!` specs, and the controller layer that drives them.
//!
//! Every spec follows `docs/controllers.md`, the single definition shared with the CasADi twins
//! in `codegen/`.
#![warn(missing_docs)]

pub mod controller;
pub mod double_integrator;
pub mod escape;
pub mod examples;
pub mod exports;
pub mod fuzz;
pub mod mpc;
pub mod prediction;
pub mod registry;
pub mod unicycle;
