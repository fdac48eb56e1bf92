//! The paper's controllers for the unicycle `x = [px, py, theta]`, `u = [v, omega]`.
// The `ocp!` companions of each spec (`<Name>Params`, `<Name>StageParams`, `<Name>Obstacle`)
// go unused: the controllers write parameters and obstacles by name through the solver. The
// specs are expanded by `macro_rules!` here, so the lint sees them as local code.
#[allow(dead_code)]
mod mpc_dc;
#[allow(dead_code)]
mod mpc_dcbf;
#[allow(dead_code)]
mod ours;
#[allow(dead_code)]
mod scmpc_cbf;

pub use mpc_dc::{UniMpcDc, UniMpcDc10, UniMpcDc20};
pub use mpc_dcbf::{UniMpcDcbf, UniMpcDcbf10, UniMpcDcbf20};
pub use ours::{UniOurs, UniOurs10, UniOurs20};
pub use scmpc_cbf::{UniScmpcCbf, UniScmpcCbf10, UniScmpcCbf20};
