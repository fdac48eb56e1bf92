//! Controllers by name, as the benchmark and the command line ask for them.

use crate::controller::Controller;
use std::fmt;

/// The robot model a controller drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Robot {
    /// Point mass with acceleration input, `x = [px, py, vx, vy]`.
    DoubleIntegrator,
    /// Unicycle with speed and turn-rate input, `x = [px, py, theta]`.
    Unicycle,
}

/// The MPC controllers of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// MPC with distance constraints (paper eq. 3).
    MpcDc,
    /// MPC with hard discrete-time dynamic CBF constraints (eq. 6).
    MpcDcbf,
    /// Soft-constrained MPC with CBF and exact penalty (eq. 13).
    ScmpcCbf,
    /// SCMPC-CBF with the single-step D-GCBF (eq. 16), "Ours".
    Ours,
}

impl Kind {
    /// Every kind, in the order of the paper's tables.
    pub const ALL: [Kind; 4] = [Kind::MpcDc, Kind::MpcDcbf, Kind::ScmpcCbf, Kind::Ours];

    /// Name as printed in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Kind::MpcDc => "MPC-DC",
            Kind::MpcDcbf => "MPC-D-CBF",
            Kind::ScmpcCbf => "SCMPC-CBF",
            Kind::Ours => "Ours",
        }
    }

    /// Whether the controller has a CBF decay rate `gamma`.
    pub fn uses_gamma(self) -> bool {
        !matches!(self, Kind::MpcDc)
    }

    /// Parses a table name (`MPC-DC`, `MPC-D-CBF`, `SCMPC-CBF`, `Ours`), case-insensitively.
    pub fn parse(s: &str) -> Option<Kind> {
        Kind::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s))
    }
}

/// Why a controller could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum RegistryError {
    /// The spec for this robot and kind is not available.
    Unavailable(Robot, Kind),
    /// `gamma` was given where the kind has none, missing where it needs one, or out of (0, 1].
    BadGamma(Option<f64>),
}

impl fmt::Display for RegistryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RegistryError::Unavailable(r, k) => write!(f, "{} is not available for {r:?}", k.name()),
            RegistryError::BadGamma(g) => write!(f, "invalid gamma {g:?}: must be in (0, 1]"),
        }
    }
}

impl std::error::Error for RegistryError {}

/// Builds the MPC controller `kind` for `robot`, with CBF decay rate `gamma` where it has one.
pub fn build(robot: Robot, kind: Kind, gamma: Option<f64>) -> Result<Box<dyn Controller>, RegistryError> {
    let _ = gamma;
    Err(RegistryError::Unavailable(robot, kind))
}
