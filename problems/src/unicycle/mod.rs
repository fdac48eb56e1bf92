//! The paper's controllers for the unicycle `x = [px, py, theta]`, `u = [v, omega]`.
mod mpc_dc;
mod mpc_dcbf;
mod ours;
mod scmpc_cbf;

pub use mpc_dc::UniMpcDc;
pub use mpc_dcbf::UniMpcDcbf;
pub use ours::UniOurs;
pub use scmpc_cbf::UniScmpcCbf;
