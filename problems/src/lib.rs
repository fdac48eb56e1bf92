//! The paper's controllers as short `ocp!` specs, and the controller layer that drives them.
//!
//! Every paper spec follows `docs/controllers.md`, the single definition shared with the CasADi
//! twins in `codegen/`; [`examples`] holds the specs of the controllers outside the paper, and
//! [`exports`] the spec exports of all of them.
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
