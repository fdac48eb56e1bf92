//! The paper's controllers as short `ocp!` specs, and the controller layer that drives them.
pub mod controller;
pub mod registry;
