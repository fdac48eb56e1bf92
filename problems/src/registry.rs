//! Controllers by name, as the benchmark and the command line ask for them.

use crate::controller::Controller;
use crate::mpc::{MpcController, ParamValue, RobotMap};
use ocp_runtime::{Multistart, OcpModel, SqpMode, SqpSettings};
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
    /// `gamma` is missing where the kind needs one, or is outside (0, 1].
    BadGamma(Option<f64>),
    /// `gamma` was given for a kind that has none (MPC-DC).
    GammaNotUsed(Kind),
    /// A tuning override names no parameter of the controller (or is not finite).
    BadOverride(String, f64),
    /// The `spread` override is negative or not finite.
    BadSpread(f64),
    /// The controller could not be set up.
    Setup(String),
}

impl fmt::Display for RegistryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RegistryError::Unavailable(r, k) => {
                write!(f, "{} is not available for {r:?}", k.name())
            }
            RegistryError::BadGamma(Some(g)) => write!(f, "invalid gamma {g}: must be in (0, 1]"),
            RegistryError::BadGamma(None) => write!(f, "this controller needs a gamma in (0, 1]"),
            RegistryError::GammaNotUsed(k) => write!(f, "{} takes no gamma", k.name()),
            RegistryError::BadOverride(n, v) => {
                write!(f, "cannot set `{n}` = {v}: not a finite value of a tunable parameter of this controller")
            }
            RegistryError::BadSpread(v) => {
                write!(f, "cannot set `spread` = {v}: must be finite and >= 0")
            }
            RegistryError::Setup(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RegistryError {}

/// The tuning shared by every controller of one robot (see `docs/controllers.md` for why).
pub fn base_tuning(robot: Robot) -> Vec<ParamValue> {
    let mut t = vec![
        ("dt", 0.2),
        ("w_pos", 1.0),
        ("w_u", 0.1),
        ("w_term", 10.0),
        ("r_robot", ROBOT_RADIUS + SAMPLING_MARGIN),
    ];
    match robot {
        Robot::DoubleIntegrator => t.extend([("v_max", SPEED_LIMIT), ("a_max", 1.0)]),
        Robot::Unicycle => t.extend([("v_min", 0.0), ("v_max", SPEED_LIMIT), ("w_max", 2.0)]),
    }
    t
}

/// The MPC robot's speed bound (m/s), below CrowdNav's preferred speed of 1 m/s: the best
/// success of "Ours" at gamma 0.08 summed over both robots on CrowdNav's training cases
/// (`docs/controllers.md`).
pub const SPEED_LIMIT: f64 = 0.8;
/// Safety margin of MPC-DC (paper: epsilon = 0.2).
pub const DC_MARGIN: f64 = 0.2;
/// The robot's radius in CrowdNav (m).
pub const ROBOT_RADIUS: f64 = 0.3;
/// Inter-sample margin added to the robot's radius in every barrier (m).
///
/// The barriers hold at the sampling instants only, while CrowdNav checks collisions on the
/// straight relative-motion segment of each step. Two endpoints at distance `R` whose chord is
/// `L` long keep the chord at `sqrt(R^2 - L^2/4)`; with the largest relative displacement per step
/// `L = (1 + 1) m/s * 0.2 s = 0.4 m` and `R - 0.3 - 0.3 >= 0.035`, the chord stays outside the
/// 0.6 m collision distance. On 40 cases (Ours, gamma 0.1) S is 0.85 with it, 0.75 without.
pub const SAMPLING_MARGIN: f64 = 0.035;
/// D-GCBF decay rate `eta` of "Ours": 1, the one-step safeguard `h(x_1) >= 0`.
///
/// A tighter single-step constraint is infeasible more often, and every infeasible step brakes
/// the robot in the humans' way; smaller values gain nothing on the training cases
/// (`docs/controllers.md`).
pub const ETA: f64 = 1.0;
/// Spread of the predicted humans' discs ([`crate::prediction`]): each grows by 0.25 times the
/// human's speed per second of prediction beyond the first stage, 0.45 m at the end of the
/// 2 s horizon for a human walking at 1 m/s. Chosen on 300 training cases, for both robots, as
/// the value with the highest success of "Ours" at gamma 0.08 summed over the two robots
/// (`docs/controllers.md`); the tuning override `spread` replaces it.
pub const PREDICTION_SPREAD: f64 = 0.25;
/// Exact-penalty weight `alpha` of the softened D-CBF: above the largest CBF multiplier of the
/// hard problem that `estimate-alpha` finds over its 300 sampled states (4.1e3), and above
/// 99.9 % of those met in closed loop on CrowdNav's training cases; ten and forty times larger
/// weights change no success rate by more than chance (`docs/controllers.md`).
pub const ALPHA: f64 = 5000.0;

/// The full tuning of one controller: the robot's base plus the kind's safety parameters.
pub fn tuning(
    robot: Robot,
    kind: Kind,
    gamma: Option<f64>,
) -> Result<Vec<ParamValue>, RegistryError> {
    let mut t = base_tuning(robot);
    match (kind.uses_gamma(), gamma) {
        (false, None) => t.push(("margin", DC_MARGIN)),
        (true, Some(g)) if g > 0.0 && g <= 1.0 => {
            t.push(("gamma", g));
            if matches!(kind, Kind::ScmpcCbf | Kind::Ours) {
                t.push(("alpha", ALPHA));
            }
            if kind == Kind::Ours {
                t.push(("eta", ETA.max(g)));
            }
        }
        (false, Some(_)) => return Err(RegistryError::GammaNotUsed(kind)),
        _ => return Err(RegistryError::BadGamma(gamma)),
    }
    Ok(t)
}

/// The SQP settings every paper controller uses.
///
/// Closed-loop settings, not the runtime's defaults: feasibility stays at `1e-6` (the CBF and
/// bound rows are the safety guarantee), while the scaled stationarity is `1e-4`, the
/// complementarity `1e-5` and the QP tolerance `1e-7`, and Clarabel may step 99.9 % of the way
/// to the cone boundary instead of 99 %. In the closed-loop bench
/// (`problems/benches/closed_loop.rs`, double-integrator "Ours") this takes about 30 % fewer
/// interior-point iterations per control step than the defaults, with the same statuses and
/// the same closed-loop outcome (goals reached, clearance); the first input stays within about
/// 1e-3 (p99) of the fully converged one. See `docs/performance.md`.
///
/// No restart from inside the bounds before an `Infeasible` verdict
/// ([`SqpSettings::infeasibility_restart`]): without it an infeasible verdict takes fewer SQP
/// iterations, which saves the hard controllers 10-18 % of their solve time while changing
/// their success by at most one episode per row (`docs/performance.md`).
///
/// No multistart either ([`SqpSettings::multistart`]): a failed solve brakes at once, as
/// with the paper's single-start IPOPT. Restarts help the hard baselines most, leave "Ours"
/// at gamma 0.08 as it is, and would take the tables past their time budget
/// (`docs/controllers.md`).
///
/// A second-order correction whose QP the guessed active set does not answer is skipped
/// ([`SqpSettings::second_order_correction_unguessed`] off): in the closed-loop bench of
/// `docs/performance.md` an interior-point solve of such a correction cost as much as the
/// step's own QP, and skipping it lowers the p99 of a step by about a fifth (the same SQP
/// iterations to within 1 %).
pub fn settings() -> SqpSettings {
    SqpSettings::builder()
        .tol_stationarity(1e-4)
        .tol_complementarity(1e-5)
        .qp_tol(1e-7)
        .qp_max_step_fraction(0.999)
        .infeasibility_restart(false)
        .multistart(Multistart::Off)
        .second_order_correction_unguessed(false)
        .build()
        .unwrap_or_default()
}

/// [`settings`] with the iteration scheme `mode`: full SQP (the tables' default) or one
/// real-time iteration per control step.
pub fn settings_for(mode: SqpMode) -> SqpSettings {
    SqpSettings { mode, ..settings() }
}

/// The SQP iteration limit of the softened controllers (SCMPC-CBF and Ours), against the
/// runtime's 50 for the hard ones.
///
/// A softened problem is always feasible, so a solve stopped by the limit is only cut short:
/// at 50 such solves end 1e-6 to 5e-5 outside the double integrator's speed limit, a solver
/// failure; at 200 none remain on Table I, Table II or the training cases, and the longest
/// step stays within the 200 ms control period (`docs/controllers.md`).
/// The hard controllers keep 50: there a long solve mostly ends in an infeasibility
/// verdict, and a limit of 100 brings MPC-D-CBF's longest step to 181 ms.
pub const SOFT_ITERATION_LIMIT: usize = 200;

/// `settings` as controller `kind` runs them: for the softened kinds (SCMPC-CBF, Ours) with the
/// iteration limit [`SOFT_ITERATION_LIMIT`], for the others unchanged. One real-time
/// iteration per step ([`SqpMode::Rti`]) is unaffected.
pub fn settings_for_kind(kind: Kind, settings: SqpSettings) -> SqpSettings {
    match kind {
        Kind::ScmpcCbf | Kind::Ours => SqpSettings {
            max_iter: SOFT_ITERATION_LIMIT,
            ..settings
        },
        Kind::MpcDc | Kind::MpcDcbf => settings,
    }
}

/// Builds the MPC controller `kind` for `robot`, with CBF decay rate `gamma` where it has one,
/// and the closed-loop settings ([`settings`] through [`settings_for_kind`]).
pub fn build(
    robot: Robot,
    kind: Kind,
    gamma: Option<f64>,
) -> Result<Box<dyn Controller>, RegistryError> {
    build_tuned(robot, kind, gamma, &[], settings_for_kind(kind, settings()))
}

/// Like [`build`], with some parameters of the tuning replaced (`("a_max", 2.0)`, ...).
///
/// A name that is neither in the robot's tuning nor a safety parameter of some kind (`margin`,
/// `gamma`, `alpha`, `eta`) is an error, so a typo is never ignored; a safety parameter of
/// another kind does not apply and is skipped, so one list serves a whole table.
/// `gx`, `gy` and `dt` are written from each observation and cannot be overridden. `spread`
/// is the controller's prediction spread ([`PREDICTION_SPREAD`]), finite and `>= 0`.
/// `settings` are the solver's ([`settings`], or [`settings_for`] one real-time iteration per
/// step, possibly with other changes such as a multistart).
pub fn build_tuned(
    robot: Robot,
    kind: Kind,
    gamma: Option<f64>,
    overrides: &[(String, f64)],
    settings: SqpSettings,
) -> Result<Box<dyn Controller>, RegistryError> {
    use crate::double_integrator as di;
    use crate::unicycle as uni;
    let mut t = tuning(robot, kind, gamma)?;
    let safety_names = ["margin", "gamma", "alpha", "eta"];
    let mut spread = PREDICTION_SPREAD;
    for (name, value) in overrides {
        if name == "spread" {
            if !(value.is_finite() && *value >= 0.0) {
                return Err(RegistryError::BadSpread(*value));
            }
            spread = *value;
            continue;
        }
        match t.iter_mut().find(|(n, _)| n == name) {
            Some(entry) if value.is_finite() => entry.1 = *value,
            // A safety parameter of another kind (e.g. `alpha` for MPC-D-CBF) does not apply.
            None if value.is_finite() && safety_names.contains(&name.as_str()) => {}
            _ => return Err(RegistryError::BadOverride(name.clone(), *value)),
        }
    }
    let map = match robot {
        Robot::DoubleIntegrator => RobotMap::DoubleIntegrator,
        Robot::Unicycle => RobotMap::Unicycle,
    };
    let setup = Setup {
        name: kind.name(),
        map,
        settings,
        tuning: &t,
        spread,
    };
    match (robot, kind) {
        (Robot::DoubleIntegrator, Kind::MpcDc) => setup.boxed(di::DiMpcDc),
        (Robot::DoubleIntegrator, Kind::MpcDcbf) => setup.boxed(di::DiMpcDcbf),
        (Robot::DoubleIntegrator, Kind::ScmpcCbf) => setup.boxed(di::DiScmpcCbf),
        (Robot::DoubleIntegrator, Kind::Ours) => setup.boxed(di::DiOurs),
        (Robot::Unicycle, Kind::MpcDc) => setup.boxed(uni::UniMpcDc),
        (Robot::Unicycle, Kind::MpcDcbf) => setup.boxed(uni::UniMpcDcbf),
        (Robot::Unicycle, Kind::ScmpcCbf) => setup.boxed(uni::UniScmpcCbf),
        (Robot::Unicycle, Kind::Ours) => setup.boxed(uni::UniOurs),
    }
}

/// Everything a controller is built from, but its model.
struct Setup<'a> {
    name: &'a str,
    map: RobotMap,
    settings: SqpSettings,
    tuning: &'a [ParamValue],
    spread: f64,
}

impl Setup<'_> {
    fn boxed<M: OcpModel + Send + 'static>(
        self,
        model: M,
    ) -> Result<Box<dyn Controller>, RegistryError> {
        MpcController::new(self.name, self.map, model, self.settings, self.tuning)
            .and_then(|c| c.with_prediction_spread(self.spread))
            .map(|c| Box::new(c) as Box<dyn Controller>)
            .map_err(|e| RegistryError::Setup(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_loop_settings_build_and_differ_from_the_defaults() {
        // `settings()` falls back to the defaults if its builder rejects a value; this catches
        // such a silent fallback.
        let s = settings();
        assert!(s.validate().is_ok());
        assert_ne!(s, SqpSettings::default());
        assert_eq!(s.qp_max_step_fraction, 0.999);
        assert_eq!(settings_for(SqpMode::Rti).mode, SqpMode::Rti);
        assert_eq!(
            SqpSettings {
                mode: SqpMode::Full,
                ..settings_for(SqpMode::Rti)
            },
            s
        );
    }

    #[test]
    fn only_the_softened_kinds_get_the_longer_iteration_limit() {
        let base = settings();
        assert!(base.max_iter < SOFT_ITERATION_LIMIT);
        for kind in Kind::ALL {
            let s = settings_for_kind(kind, settings_for(SqpMode::Rti));
            assert_eq!(s.mode, SqpMode::Rti);
            let s = settings_for_kind(kind, base);
            let soft = matches!(kind, Kind::ScmpcCbf | Kind::Ours);
            let want = if soft {
                SOFT_ITERATION_LIMIT
            } else {
                base.max_iter
            };
            assert_eq!(s.max_iter, want, "{}", kind.name());
            assert_eq!(
                SqpSettings {
                    max_iter: base.max_iter,
                    ..s
                },
                base
            );
        }
    }

    #[test]
    fn the_prediction_spread_is_overridden_and_checked() {
        let build = |v: f64| {
            build_tuned(
                Robot::DoubleIntegrator,
                Kind::Ours,
                Some(0.1),
                &[("spread".to_string(), v)],
                settings(),
            )
        };
        assert!(build(0.0).is_ok());
        assert!(build(0.5).is_ok());
        for bad in [-0.1, f64::NAN, f64::INFINITY] {
            assert!(
                matches!(build(bad), Err(RegistryError::BadSpread(_))),
                "{bad}"
            );
        }
    }
}
