//! The paper's controllers for the double integrator `x = [px, py, vx, vy]`, `u = [ax, ay]`.
mod mpc_dc;
mod mpc_dcbf;
mod ours;
mod scmpc_cbf;

pub use mpc_dc::DiMpcDc;
pub use mpc_dcbf::DiMpcDcbf;
pub use ours::DiOurs;
pub use scmpc_cbf::DiScmpcCbf;
