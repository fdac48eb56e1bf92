//! Controllers by name: the ORCA baseline of this crate and the MPC controllers of `problems`.

use crate::orca_policy::OrcaPolicy;
use ocp_runtime::SqpSettings;
use problems::controller::Controller;
use problems::registry::{self, Kind, RegistryError, Robot};
use std::fmt;

/// A controller the benchmark can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// CrowdNav's ORCA robot policy (holonomic velocity commands).
    Orca,
    /// One of the paper's MPC controllers.
    Mpc(Kind),
}

/// Why a controller could not be had.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// The name is not a known controller.
    #[error("unknown controller '{0}' (known: ORCA, MPC-DC, MPC-D-CBF, SCMPC-CBF, Ours)")]
    Unknown(String),
    /// `gamma` is outside (0, 1].
    #[error("gamma must be in (0, 1], got {0}")]
    BadGamma(f64),
    /// The registry could not build it.
    #[error("{0}")]
    Registry(RegistryError),
}

impl ControllerKind {
    /// Every controller, in the order of the paper's tables.
    pub const ALL: [ControllerKind; 5] = [
        ControllerKind::Orca,
        ControllerKind::Mpc(Kind::MpcDc),
        ControllerKind::Mpc(Kind::MpcDcbf),
        ControllerKind::Mpc(Kind::ScmpcCbf),
        ControllerKind::Mpc(Kind::Ours),
    ];

    /// The paper's rows for a robot: the unicycle table has no ORCA row.
    pub fn defaults(robot: Robot) -> Vec<ControllerKind> {
        ControllerKind::ALL
            .into_iter()
            .filter(|c| !(robot == Robot::Unicycle && *c == ControllerKind::Orca))
            .collect()
    }

    /// Parses a table name, case-insensitively.
    pub fn parse(name: &str) -> Result<ControllerKind, ControllerError> {
        let name = name.trim();
        if name.eq_ignore_ascii_case("orca") {
            return Ok(ControllerKind::Orca);
        }
        Kind::parse(name)
            .map(ControllerKind::Mpc)
            .ok_or_else(|| ControllerError::Unknown(name.to_string()))
    }

    /// Parses a comma-separated list.
    pub fn parse_list(list: &str) -> Result<Vec<ControllerKind>, ControllerError> {
        list.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(ControllerKind::parse)
            .collect()
    }

    /// Name as printed in tables.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Orca => "ORCA",
            ControllerKind::Mpc(k) => k.name(),
        }
    }

    /// Whether the controller has a CBF decay rate.
    pub fn uses_gamma(self) -> bool {
        match self {
            ControllerKind::Orca => false,
            ControllerKind::Mpc(k) => k.uses_gamma(),
        }
    }

    /// A fresh instance for `robot` (gamma only where [`Self::uses_gamma`]), with the MPC
    /// tuning `overrides` and solver `settings` as the kind runs them
    /// (`registry::settings_for_kind`; both ignored by ORCA).
    pub fn build(
        self,
        robot: Robot,
        gamma: Option<f64>,
        overrides: &[(String, f64)],
        settings: SqpSettings,
    ) -> Result<Box<dyn Controller>, ControllerError> {
        if let Some(g) = gamma {
            check_gamma(g)?;
        }
        match self {
            ControllerKind::Orca => Ok(Box::new(OrcaPolicy::new())),
            ControllerKind::Mpc(k) => {
                let settings = registry::settings_for_kind(k, settings);
                registry::build_tuned(robot, k, gamma, overrides, settings)
                    .map_err(ControllerError::Registry)
            }
        }
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Checks that `gamma` lies in (0, 1] (`registry::check_gamma`), reporting it in the command
/// line's words.
pub fn check_gamma(gamma: f64) -> Result<f64, ControllerError> {
    registry::check_gamma(gamma).map_err(|_| ControllerError::BadGamma(gamma))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_names_case_insensitively() {
        assert_eq!(ControllerKind::parse("orca"), Ok(ControllerKind::Orca));
        assert_eq!(
            ControllerKind::parse("mpc-d-cbf"),
            Ok(ControllerKind::Mpc(Kind::MpcDcbf))
        );
        assert!(matches!(
            ControllerKind::parse("pid"),
            Err(ControllerError::Unknown(_))
        ));
    }

    #[test]
    fn unicycle_defaults_skip_orca() {
        assert_eq!(ControllerKind::defaults(Robot::Unicycle).len(), 4);
        assert_eq!(ControllerKind::defaults(Robot::DoubleIntegrator).len(), 5);
    }

    #[test]
    fn gamma_range() {
        assert!(check_gamma(1.0).is_ok());
        assert!(check_gamma(0.0).is_err());
        assert!(check_gamma(f64::NAN).is_err());
        assert!(check_gamma(1.5).is_err());
    }
}
