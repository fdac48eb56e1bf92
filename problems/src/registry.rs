//! Controllers by name, as the benchmark and the command line ask for them.

use crate::controller::Controller;
use crate::mpc::{MpcController, ParamValue, RobotMap};
use ocp_runtime::{OcpModel, SqpMode, SqpSettings};
use std::fmt;
use std::time::Duration;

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
    /// A tuning override lies outside the parameter's valid range ([`ParamRange`]).
    OutOfRange {
        /// The parameter.
        name: String,
        /// The value asked for.
        value: f64,
        /// The values it may take.
        range: ParamRange,
    },
    /// The parameter is written from each observation (`dt`, `gx`, `gy`) and cannot be
    /// overridden.
    FromObservation(String),
    /// The controller could not be set up.
    Setup(String),
    /// The `slots` override is not one of the compiled obstacle slot counts ([`Slots`]).
    BadSlots(f64),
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
            RegistryError::OutOfRange { name, value, range } => {
                write!(f, "cannot set `{name}` = {value}: must be {range}")
            }
            RegistryError::FromObservation(n) => write!(
                f,
                "cannot set `{n}`: it is written from each observation ({})",
                if n == "dt" {
                    "the time step"
                } else {
                    "the goal"
                }
            ),
            RegistryError::Setup(e) => write!(f, "{e}"),
            RegistryError::BadSlots(v) => write!(
                f,
                "cannot set `slots` = {v}: the specs are compiled with {} obstacle slots",
                Slots::ALL.map(|s| s.count().to_string()).join(", ")
            ),
        }
    }
}

impl std::error::Error for RegistryError {}

/// The values a tuning parameter may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamRange {
    /// `> 0`: a bound that must leave a non-empty input or speed set (`v_max`, `a_max`,
    /// `w_max`), the exact-penalty weight `alpha`.
    Positive,
    /// `>= 0`: a cost weight, a radius or a margin.
    NonNegative,
    /// `<= 0`: the unicycle's lowest forward speed `v_min`, so that the robot can stand still.
    NonPositive,
    /// `(0, 1]`: the CBF decay rate `gamma`.
    DecayRate,
    /// `[gamma, 1]`: the D-GCBF decay rate `eta` (the paper's `(gamma, 1]`, with `eta = gamma`
    /// allowed so that `gamma = 1` keeps a valid `eta`).
    AtLeastGamma,
}

impl ParamRange {
    /// The range of tuning parameter `name`, `None` for a name that is not tunable.
    pub fn of(name: &str) -> Option<ParamRange> {
        Some(match name {
            "v_max" | "a_max" | "w_max" | "alpha" => ParamRange::Positive,
            "w_pos" | "w_u" | "w_term" | "r_robot" | "margin" => ParamRange::NonNegative,
            "v_min" => ParamRange::NonPositive,
            "gamma" => ParamRange::DecayRate,
            "eta" => ParamRange::AtLeastGamma,
            _ => return None,
        })
    }

    /// Whether finite `value` lies in the range, for a controller whose CBF decay rate is
    /// `gamma` (read by [`ParamRange::AtLeastGamma`] only; without one, `eta` must lie in
    /// `(0, 1]`).
    pub fn contains(self, value: f64, gamma: Option<f64>) -> bool {
        value.is_finite()
            && match self {
                ParamRange::Positive => value > 0.0,
                ParamRange::NonNegative => value >= 0.0,
                ParamRange::NonPositive => value <= 0.0,
                ParamRange::DecayRate => value > 0.0 && value <= 1.0,
                ParamRange::AtLeastGamma => {
                    value >= gamma.unwrap_or(f64::MIN_POSITIVE) && value <= 1.0
                }
            }
    }
}

impl fmt::Display for ParamRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ParamRange::Positive => "finite and > 0",
            ParamRange::NonNegative => "finite and >= 0",
            ParamRange::NonPositive => "finite and <= 0",
            ParamRange::DecayRate => "in (0, 1]",
            ParamRange::AtLeastGamma => "in [gamma, 1]",
        })
    }
}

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
        (true, Some(g)) => {
            let g = check_gamma(g)?;
            t.push(("gamma", g));
            if matches!(kind, Kind::ScmpcCbf | Kind::Ours) {
                t.push(("alpha", ALPHA));
            }
            if kind == Kind::Ours {
                t.push(("eta", ETA.max(g)));
            }
        }
        (false, Some(_)) => return Err(RegistryError::GammaNotUsed(kind)),
        (true, None) => return Err(RegistryError::BadGamma(None)),
    }
    Ok(t)
}

/// Checks a CBF decay rate: `gamma` must lie in (0, 1] ([`ParamRange::DecayRate`], the one
/// definition of the range that the tuning, the overrides and the command line share).
pub fn check_gamma(gamma: f64) -> Result<f64, RegistryError> {
    if ParamRange::DecayRate.contains(gamma, None) {
        Ok(gamma)
    } else {
        Err(RegistryError::BadGamma(Some(gamma)))
    }
}

/// The short name of the spec of controller `kind` for `robot`, as `codegen/` names its CasADi
/// twin and [`crate::exports::MODELS`] its export (`di_ours`, `uni_dc`, ...).
pub fn spec_name(robot: Robot, kind: Kind) -> &'static str {
    match (robot, kind) {
        (Robot::DoubleIntegrator, Kind::MpcDc) => "di_dc",
        (Robot::DoubleIntegrator, Kind::MpcDcbf) => "di_dcbf",
        (Robot::DoubleIntegrator, Kind::ScmpcCbf) => "di_scmpc",
        (Robot::DoubleIntegrator, Kind::Ours) => "di_ours",
        (Robot::Unicycle, Kind::MpcDc) => "uni_dc",
        (Robot::Unicycle, Kind::MpcDcbf) => "uni_dcbf",
        (Robot::Unicycle, Kind::ScmpcCbf) => "uni_scmpc",
        (Robot::Unicycle, Kind::Ours) => "uni_ours",
    }
}

/// The number of obstacle slots of a controller's model: the nearest that many humans are
/// constrained. Every spec is compiled with each count (`DiOurs`, `DiOurs10`, `DiOurs20`, ...);
/// the paper's tables use [`Slots::Five`], and the tuning override `slots` chooses another.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Slots {
    /// 5 slots, the paper's (the specs without a suffix).
    #[default]
    Five,
    /// 10 slots (the specs with the suffix `10`).
    Ten,
    /// 20 slots (the specs with the suffix `20`).
    Twenty,
}

impl Slots {
    /// Every slot count, smallest first.
    pub const ALL: [Slots; 3] = [Slots::Five, Slots::Ten, Slots::Twenty];

    /// The number of slots.
    pub fn count(self) -> usize {
        match self {
            Slots::Five => 5,
            Slots::Ten => 10,
            Slots::Twenty => 20,
        }
    }

    /// The slot count `value` (as a tuning override gives it), when it is one that is compiled.
    pub fn of_value(value: f64) -> Option<Slots> {
        Slots::ALL.into_iter().find(|s| s.count() as f64 == value)
    }

    /// The slot count the tuning `overrides` choose (`slots`, the last one given), 5 without
    /// one; a value that is not a compiled count is [`RegistryError::BadSlots`].
    pub fn of_overrides(overrides: &[(String, f64)]) -> Result<Slots, RegistryError> {
        match overrides.iter().rev().find(|(n, _)| n == "slots") {
            None => Ok(Slots::default()),
            Some(&(_, v)) => Slots::of_value(v).ok_or(RegistryError::BadSlots(v)),
        }
    }
}

/// An operation on the compiled `ocp!` model of one controller, generic over the model's type;
/// [`with_model`] runs it with the model of a robot and kind.
pub trait ModelOp {
    /// What the operation returns.
    type Output;
    /// Runs the operation on `model`.
    fn apply<M: OcpModel + Default + Send + 'static>(self, model: M) -> Self::Output;
}

/// Runs `op` on the model of controller `kind` for `robot` with the paper's 5 obstacle slots
/// ([`with_model_slots`]).
pub fn with_model<Op: ModelOp>(robot: Robot, kind: Kind, op: Op) -> Op::Output {
    with_model_slots(robot, kind, Slots::default(), op)
}

/// Runs `op` on the model of controller `kind` for `robot` with `slots` obstacle slots: the
/// one place that maps a robot, kind and slot count to the model it is compiled from.
pub fn with_model_slots<Op: ModelOp>(robot: Robot, kind: Kind, slots: Slots, op: Op) -> Op::Output {
    use crate::double_integrator as di;
    use crate::unicycle as uni;
    use Kind::{MpcDc, MpcDcbf, Ours, ScmpcCbf};
    use Robot::{DoubleIntegrator as Di, Unicycle as Uni};
    use Slots::{Five, Ten, Twenty};
    match (robot, kind, slots) {
        (Di, MpcDc, Five) => op.apply(di::DiMpcDc),
        (Di, MpcDc, Ten) => op.apply(di::DiMpcDc10),
        (Di, MpcDc, Twenty) => op.apply(di::DiMpcDc20),
        (Di, MpcDcbf, Five) => op.apply(di::DiMpcDcbf),
        (Di, MpcDcbf, Ten) => op.apply(di::DiMpcDcbf10),
        (Di, MpcDcbf, Twenty) => op.apply(di::DiMpcDcbf20),
        (Di, ScmpcCbf, Five) => op.apply(di::DiScmpcCbf),
        (Di, ScmpcCbf, Ten) => op.apply(di::DiScmpcCbf10),
        (Di, ScmpcCbf, Twenty) => op.apply(di::DiScmpcCbf20),
        (Di, Ours, Five) => op.apply(di::DiOurs),
        (Di, Ours, Ten) => op.apply(di::DiOurs10),
        (Di, Ours, Twenty) => op.apply(di::DiOurs20),
        (Uni, MpcDc, Five) => op.apply(uni::UniMpcDc),
        (Uni, MpcDc, Ten) => op.apply(uni::UniMpcDc10),
        (Uni, MpcDc, Twenty) => op.apply(uni::UniMpcDc20),
        (Uni, MpcDcbf, Five) => op.apply(uni::UniMpcDcbf),
        (Uni, MpcDcbf, Ten) => op.apply(uni::UniMpcDcbf10),
        (Uni, MpcDcbf, Twenty) => op.apply(uni::UniMpcDcbf20),
        (Uni, ScmpcCbf, Five) => op.apply(uni::UniScmpcCbf),
        (Uni, ScmpcCbf, Ten) => op.apply(uni::UniScmpcCbf10),
        (Uni, ScmpcCbf, Twenty) => op.apply(uni::UniScmpcCbf20),
        (Uni, Ours, Five) => op.apply(uni::UniOurs),
        (Uni, Ours, Ten) => op.apply(uni::UniOurs10),
        (Uni, Ours, Twenty) => op.apply(uni::UniOurs20),
    }
}

/// The wall-clock budget of one control step in real time ([`real_time_settings`]): half the
/// 0.2 s control period, so that a step that runs out still leaves time to apply the brake. A
/// solve stopped by it brakes (a solver failure,
/// [`BrakeReason::OutOfTime`](crate::controller::BrakeReason)), and the stall escape tries no
/// further rollouts once it is spent.
pub const SOLVE_BUDGET: Duration = Duration::from_millis(100);

/// The SQP settings every paper controller uses: [`SqpSettings::closed_loop`], without a
/// wall-clock budget, so that a table's outcome is the same on every machine (a budget makes
/// a step's outcome depend on the machine's speed); [`real_time_settings`] adds one.
///
/// Closed-loop settings, not the runtime's defaults: feasibility stays at `1e-6` (the CBF and
/// bound rows are the safety guarantee), while stationarity, complementarity and the QP
/// tolerance are looser; in the closed-loop bench (`problems/benches/closed_loop.rs`) this
/// takes about 30 % fewer interior-point iterations per step with the same statuses, and the
/// first input stays within about 1e-3 (p99) of the fully converged one. Without the restart
/// from inside the bounds and without multistart a failed solve brakes at once, as with the
/// paper's single-start IPOPT; restarts help the hard baselines most and would take the
/// tables past their time budget (`docs/controllers.md`). Second-order corrections the
/// guessed active set cannot answer are skipped: an interior-point solve of one costs as much
/// as the step's own QP (`docs/performance.md`).
pub fn settings() -> SqpSettings {
    SqpSettings::closed_loop()
}

/// [`settings`] with the real-time budget [`SOLVE_BUDGET`] per control step
/// ([`SqpSettings::real_time`]), as a robot runs them.
pub fn real_time_settings() -> SqpSettings {
    SqpSettings {
        max_time: Some(SOLVE_BUDGET),
        ..settings()
    }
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

/// `tuning` with `overrides` applied, and the prediction spread ([`PREDICTION_SPREAD`]
/// unless `spread` is overridden).
///
/// A name that is neither in the robot's tuning nor a safety parameter of some kind (`margin`,
/// `gamma`, `alpha`, `eta`) is an error, so a typo is never ignored; a safety parameter of
/// another kind does not apply and is skipped, so one list serves a whole table. Every value
/// must lie in its parameter's [`ParamRange`] (`eta` at least the `gamma` in force after the
/// overrides), the skipped ones included. `gx`, `gy` and `dt` are written from each
/// observation and cannot be overridden. `spread` must be finite and `>= 0`. `slots` is not
/// part of the tuning and is skipped ([`Slots::of_overrides`] reads it).
pub fn apply_overrides(
    mut t: Vec<ParamValue>,
    overrides: &[(String, f64)],
) -> Result<(Vec<ParamValue>, f64), RegistryError> {
    let safety_names = ["margin", "gamma", "alpha", "eta"];
    let mut spread = PREDICTION_SPREAD;
    for (name, value) in overrides {
        if name == "slots" {
            // The model's slot count: chosen by `build_tuned` ([`Slots::of_overrides`]).
            continue;
        }
        if name == "spread" {
            if !(value.is_finite() && *value >= 0.0) {
                return Err(RegistryError::BadSpread(*value));
            }
            spread = *value;
            continue;
        }
        if ["dt", "gx", "gy"].contains(&name.as_str()) {
            return Err(RegistryError::FromObservation(name.clone()));
        }
        let range = ParamRange::of(name);
        match (t.iter_mut().find(|(n, _)| n == name), range) {
            (Some(entry), Some(_)) if value.is_finite() => entry.1 = *value,
            // A safety parameter of another kind (e.g. `alpha` for MPC-D-CBF) does not apply.
            (None, Some(_)) if value.is_finite() && safety_names.contains(&name.as_str()) => {}
            _ => return Err(RegistryError::BadOverride(name.clone(), *value)),
        }
    }
    let gamma = t.iter().find(|(n, _)| *n == "gamma").map(|p| p.1);
    for (name, value) in overrides {
        if let Some(range) = ParamRange::of(name) {
            if !range.contains(*value, gamma) {
                return Err(RegistryError::OutOfRange {
                    name: name.clone(),
                    value: *value,
                    range,
                });
            }
        }
    }
    // A gamma override may rise above the tuning's own `eta`.
    if let Some(&(_, eta)) = t.iter().find(|(n, _)| *n == "eta") {
        if !ParamRange::AtLeastGamma.contains(eta, gamma) {
            return Err(RegistryError::OutOfRange {
                name: "eta".to_string(),
                value: eta,
                range: ParamRange::AtLeastGamma,
            });
        }
    }
    Ok((t, spread))
}

/// Like [`build`], with some parameters of the tuning replaced (`("a_max", 2.0)`, ...), as
/// [`apply_overrides`] replaces them, and the model with the obstacle slots that `slots`
/// chooses ([`Slots::of_overrides`], 5 without it). `settings` are the solver's ([`settings`], or
/// [`settings_for`] one real-time iteration per step, possibly with other changes such as a
/// multistart).
pub fn build_tuned(
    robot: Robot,
    kind: Kind,
    gamma: Option<f64>,
    overrides: &[(String, f64)],
    settings: SqpSettings,
) -> Result<Box<dyn Controller>, RegistryError> {
    let setup = Setup::new(robot, kind, gamma, overrides, settings)?;
    with_model_slots(robot, kind, setup.slots, setup)
}

/// Everything a registry controller is built from, but its model, checked: the tuning with
/// its overrides applied ([`apply_overrides`]), the prediction spread and the slot count.
#[derive(Clone, Debug)]
pub struct Setup {
    kind: Kind,
    map: RobotMap,
    tuning: Vec<ParamValue>,
    spread: f64,
    slots: Slots,
    settings: SqpSettings,
}

impl Setup {
    /// The setup of controller `kind` for `robot`, as [`build_tuned`] takes its arguments.
    ///
    /// # Errors
    /// Those of [`tuning`] and [`apply_overrides`], then a slot count that is not compiled
    /// ([`Slots::of_overrides`]).
    pub fn new(
        robot: Robot,
        kind: Kind,
        gamma: Option<f64>,
        overrides: &[(String, f64)],
        settings: SqpSettings,
    ) -> Result<Setup, RegistryError> {
        let (tuning, spread) = apply_overrides(tuning(robot, kind, gamma)?, overrides)?;
        let slots = Slots::of_overrides(overrides)?;
        let map = match robot {
            Robot::DoubleIntegrator => RobotMap::DoubleIntegrator,
            Robot::Unicycle => RobotMap::Unicycle,
        };
        Ok(Setup {
            kind,
            map,
            tuning,
            spread,
            slots,
            settings,
        })
    }

    /// The obstacle slots of the model this setup needs ([`with_model_slots`]).
    pub fn slots(&self) -> Slots {
        self.slots
    }

    /// The controller on `model`, typed: `model` must be the one [`with_model_slots`] gives
    /// this robot, kind and [`slots`](Self::slots) (a [`ModelOp`] receives it), which a caller
    /// needs to reach the solver or to add a [`SolveHook`](crate::mpc::SolveHook).
    pub fn controller<M: OcpModel>(&self, model: M) -> Result<MpcController<M>, RegistryError> {
        let name = self.kind.name();
        MpcController::new(name, self.map, model, self.settings, &self.tuning)
            .and_then(|c| c.with_prediction_spread(self.spread))
            .map_err(|e| RegistryError::Setup(e.to_string()))
    }
}

impl ModelOp for Setup {
    type Output = Result<Box<dyn Controller>, RegistryError>;

    fn apply<M: OcpModel + Default + Send + 'static>(self, model: M) -> Self::Output {
        let c = self.controller(model)?;
        Ok(Box::new(c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_loop_settings_build_and_differ_from_the_defaults() {
        let s = settings();
        assert!(s.validate().is_ok());
        assert_eq!(
            s.max_time, None,
            "a table's outcome must not depend on the machine"
        );
        assert_eq!(
            real_time_settings(),
            SqpSettings::real_time(SOLVE_BUDGET).expect("a positive budget")
        );
        assert_ne!(s, SqpSettings::default());
        assert_eq!(s.qp_tol, 1e-7);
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
    fn gamma_must_lie_in_the_unit_interval() {
        assert_eq!(check_gamma(1.0), Ok(1.0));
        assert_eq!(check_gamma(0.08), Ok(0.08));
        for bad in [0.0, -0.1, 1.000001, f64::NAN, f64::INFINITY] {
            assert!(
                matches!(check_gamma(bad), Err(RegistryError::BadGamma(Some(_)))),
                "{bad}"
            );
            let t = tuning(Robot::DoubleIntegrator, Kind::Ours, Some(bad));
            assert!(matches!(t, Err(RegistryError::BadGamma(Some(_)))), "{bad}");
        }
        assert_eq!(
            tuning(Robot::Unicycle, Kind::MpcDcbf, None),
            Err(RegistryError::BadGamma(None))
        );
    }

    #[test]
    fn every_robot_and_kind_has_its_own_model() {
        struct Name;
        impl ModelOp for Name {
            type Output = (&'static str, usize);
            fn apply<M: OcpModel + Default + Send + 'static>(self, m: M) -> Self::Output {
                (m.layout().name, m.layout().nx())
            }
        }
        let names = ["MpcDc", "MpcDcbf", "ScmpcCbf", "Ours"];
        for (kind, name) in Kind::ALL.into_iter().zip(names) {
            let (di, di_nx) = with_model(Robot::DoubleIntegrator, kind, Name);
            assert_eq!((di, di_nx), (format!("Di{name}").as_str(), 4));
            let (uni, uni_nx) = with_model(Robot::Unicycle, kind, Name);
            assert_eq!((uni, uni_nx), (format!("Uni{name}").as_str(), 3));
        }
    }

    fn build_with(robot: Robot, kind: Kind, name: &str, v: f64) -> Result<(), RegistryError> {
        let gamma = kind.uses_gamma().then_some(0.1);
        let overrides = [(name.to_string(), v)];
        build_tuned(robot, kind, gamma, &overrides, settings()).map(|_| ())
    }

    #[test]
    fn every_tuning_override_is_checked_against_its_range() {
        use Robot::{DoubleIntegrator as Di, Unicycle as Uni};
        let refused = [
            (Di, Kind::Ours, "a_max", -1.0),
            (Di, Kind::Ours, "a_max", 0.0),
            (Di, Kind::MpcDc, "v_max", 0.0),
            (Uni, Kind::Ours, "w_max", -2.0),
            (Uni, Kind::Ours, "v_min", 0.5),
            (Di, Kind::Ours, "r_robot", -5.0),
            (Di, Kind::Ours, "w_pos", -1.0),
            (Di, Kind::Ours, "w_u", -0.1),
            (Uni, Kind::MpcDc, "w_term", -10.0),
            (Di, Kind::MpcDc, "margin", -0.2),
            (Di, Kind::Ours, "gamma", 5.0),
            (Di, Kind::Ours, "gamma", 0.0),
            (Di, Kind::Ours, "eta", 5.0),
            // Below the gamma of 0.1.
            (Di, Kind::Ours, "eta", 0.05),
            (Di, Kind::ScmpcCbf, "alpha", 0.0),
            // A safety parameter of another kind is skipped, but its value is still checked.
            (Di, Kind::MpcDcbf, "alpha", -1.0),
            (Di, Kind::MpcDc, "gamma", 2.0),
        ];
        for (robot, kind, name, v) in refused {
            let e = build_with(robot, kind, name, v);
            assert!(
                matches!(&e, Err(RegistryError::OutOfRange { name: n, .. }) if n == name),
                "{robot:?} {} {name}={v}: {e:?}",
                kind.name()
            );
            let text = e.err().map(|e| e.to_string()).unwrap_or_default();
            assert!(text.contains(name) && text.contains("must be"), "{text}");
        }
        let accepted = [
            (Di, Kind::Ours, "a_max", 2.0),
            (Di, Kind::Ours, "w_pos", 0.0),
            (Di, Kind::Ours, "r_robot", 0.0),
            (Uni, Kind::Ours, "v_min", -1.0),
            (Di, Kind::Ours, "eta", 0.1),
            (Di, Kind::Ours, "eta", 1.0),
            (Di, Kind::Ours, "gamma", 1.0),
            (Di, Kind::ScmpcCbf, "alpha", 150.0),
            (Di, Kind::MpcDc, "margin", 0.0),
        ];
        for (robot, kind, name, v) in accepted {
            let r = build_with(robot, kind, name, v);
            assert!(r.is_ok(), "{robot:?} {} {name}={v}: {r:?}", kind.name());
        }
    }

    #[test]
    fn parameters_written_from_the_observation_cannot_be_overridden() {
        for name in ["dt", "gx", "gy"] {
            let e = build_with(Robot::DoubleIntegrator, Kind::Ours, name, 5.0);
            assert_eq!(e, Err(RegistryError::FromObservation(name.to_string())));
        }
        let text = RegistryError::FromObservation("dt".into()).to_string();
        assert!(text.contains("time step"), "{text}");
    }

    #[test]
    fn every_slot_count_has_its_model() {
        struct Count;
        impl ModelOp for Count {
            type Output = (&'static str, usize);
            fn apply<M: OcpModel + Default + Send + 'static>(self, m: M) -> Self::Output {
                (m.layout().name, m.layout().obstacles)
            }
        }
        for robot in [Robot::DoubleIntegrator, Robot::Unicycle] {
            for kind in Kind::ALL {
                let (five, n) = with_model(robot, kind, Count);
                assert_eq!(n, 5);
                for slots in Slots::ALL {
                    let (name, n) = with_model_slots(robot, kind, slots, Count);
                    assert_eq!(n, slots.count(), "{name}");
                    let suffix = if slots == Slots::Five {
                        String::new()
                    } else {
                        slots.count().to_string()
                    };
                    assert_eq!(name, format!("{five}{suffix}"));
                }
            }
        }
    }

    #[test]
    fn the_slot_count_is_an_override_of_the_compiled_counts() {
        let over = |v: f64| [("slots".to_string(), v)];
        assert_eq!(Slots::of_overrides(&[]), Ok(Slots::Five));
        assert_eq!(Slots::of_overrides(&over(10.0)), Ok(Slots::Ten));
        assert_eq!(Slots::of_overrides(&over(20.0)), Ok(Slots::Twenty));
        for bad in [0.0, 4.0, 7.5, 15.0, -5.0, f64::NAN, f64::INFINITY] {
            assert_eq!(
                Slots::of_overrides(&over(bad)).map_err(|e| e.to_string().contains("5, 10, 20")),
                Err(true),
                "{bad}"
            );
            let built = build_tuned(
                Robot::Unicycle,
                Kind::Ours,
                Some(0.1),
                &over(bad),
                settings(),
            );
            assert!(matches!(built, Err(RegistryError::BadSlots(_))), "{bad}");
        }
        for v in [5.0, 10.0, 20.0] {
            let built = build_tuned(
                Robot::DoubleIntegrator,
                Kind::MpcDc,
                None,
                &over(v),
                settings(),
            );
            assert!(built.is_ok(), "{v}");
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
