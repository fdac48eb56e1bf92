//! The paper's controllers for the double integrator `x = [px, py, vx, vy]`, `u = [ax, ay]`.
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

pub use mpc_dc::{DiMpcDc, DiMpcDc10, DiMpcDc20};
pub use mpc_dcbf::{DiMpcDcbf, DiMpcDcbf10, DiMpcDcbf20};
pub use ours::{DiOurs, DiOurs10, DiOurs20};
pub use scmpc_cbf::{DiScmpcCbf, DiScmpcCbf10, DiScmpcCbf20};
