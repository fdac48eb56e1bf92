//! The MPC controller layer: observation -> predicted obstacles -> warm-started solve -> input.
//!
//! One [`MpcController`] wraps one compiled model and its persistent solver. At each step it
//! writes the robot's state as the initial state, the goal and the tuning into the parameters,
//! predicts every human at constant velocity over the horizon (the paper's linear obstacle
//! model, with a disc that may spread as the prediction ages: [`crate::prediction`]), solves
//! warm-started from the previous step's solution shifted by one stage, and returns the first
//! input. When the solve fails it brakes to a full stop (paper, Algorithm 1), counts one
//! solver failure and drops the warm start; so it does, without a solve, when the current state
//! violates a distance constraint, which MPC-DC imposes from `k = 0` (paper eq. 3). A solve
//! stopped by its iteration limit at a feasible point is not a failure (see [`usable`]); one
//! that runs out of the step's time budget ([`SqpSettings::max_time`]) is.
//!
//! When a solve plans to stand still away from the goal, a local minimum of the warm-started
//! solve, the controller solves again from other rollouts and applies the usable plan with the
//! lowest objective ([`crate::escape`]).

use crate::controller::{Action, BrakeReason, Controller, Decision, Observation};
pub use crate::escape::turn_toward;
use crate::escape::Escape;
use crate::prediction::predict;
use ocp_runtime::{Iterate, OcpModel, OcpSolver, SolveResult, SolveStatus, SqpSettings, Violation};
use std::time::{Duration, Instant};

/// How a robot model maps observations to the model's state and inputs to actions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotMap {
    /// `x = [px, py, vx, vy]`, `u = [ax, ay]`.
    DoubleIntegrator,
    /// `x = [px, py, theta]`, `u = [v, omega]`.
    Unicycle,
}

impl RobotMap {
    fn write_state(self, obs: &Observation<'_>, x: &mut [f64]) {
        let r = &obs.robot;
        match self {
            RobotMap::DoubleIntegrator => x[..4].copy_from_slice(&[
                r.position[0],
                r.position[1],
                r.velocity[0],
                r.velocity[1],
            ]),
            RobotMap::Unicycle => {
                x[..3].copy_from_slice(&[r.position[0], r.position[1], r.heading])
            }
        }
    }

    fn action(self, u: &[f64]) -> Action {
        match self {
            RobotMap::DoubleIntegrator => Action::Acceleration([u[0], u[1]]),
            RobotMap::Unicycle => Action::Unicycle {
                v: u[0],
                omega: u[1],
            },
        }
    }
}

/// A named parameter value: the tuning of one controller.
pub type ParamValue = (&'static str, f64);

/// Sees every solve an [`MpcController`] makes, the stall escape's included: a benchmark
/// records the instances of a closed loop through it, to replay them with other solvers.
pub trait SolveHook<M: OcpModel>: Send {
    /// Just before a solve: the solver holds the step's initial state, parameters and
    /// obstacles, and the starting point ([`OcpSolver::is_warm`]: the iterate, or cold).
    fn before_solve(&mut self, solver: &OcpSolver<M>);
    /// Right after it, with its result and the wall time of [`OcpSolver::solve`].
    fn after_solve(&mut self, solver: &OcpSolver<M>, result: &SolveResult, time: Duration);
}

/// An MPC controller over a compiled model `M`.
///
/// Each step: shift the warm start, load the observation, solve, and apply the first input of
/// a [`usable`] solve, or of the rollout of a solve stopped by a limit or a numerical failure
/// when that rollout is feasible; otherwise brake and start the next solve cold. A usable plan
/// that stalls is escaped from ([`crate::escape`], `docs/controllers.md`).
pub struct MpcController<M: OcpModel> {
    name: String,
    robot: RobotMap,
    solver: OcpSolver<M>,
    params: Vec<f64>,
    goal_index: [usize; 2],
    dt_index: usize,
    /// Where `ox`, `oy` and `orad` sit among the model's obstacle fields.
    obstacle_slots: [usize; 3],
    /// One obstacle's values in the model's order.
    obstacle: Vec<f64>,
    x0: Vec<f64>,
    order: Vec<usize>,
    /// Spread of the predicted humans' discs ([`crate::prediction::predict`]).
    spread: f64,
    warm: bool,
    /// The stall escape, on when the model has the parameters its rollouts read.
    escape: Option<Escape>,
    /// The escape's buffers: a candidate's inputs, the best usable plan so far (primal,
    /// multipliers, bound multipliers) kept while the others are tried, and the constraint
    /// values of the objective's evaluation.
    escape_u: Vec<f64>,
    best: Iterate,
    constraints: Vec<f64>,
    /// The time budget of one control step (the settings' [`SqpSettings::max_time`]): the
    /// first solve has all of it, the stall escape what is left.
    budget: Option<Duration>,
    /// The worst-violated constraint at the iterate of the last step that braked after a
    /// solve (see [`Controller::failure`]).
    last_violation: Option<Violation>,
    /// Whether the last applied plan's exact penalty was exact (see
    /// [`Controller::penalty_exact`]).
    last_penalty_exact: Option<bool>,
    /// Sees every solve ([`with_hook`](Self::with_hook)).
    hook: Option<Box<dyn SolveHook<M>>>,
}

/// Why a controller could not be set up.
#[derive(Debug, Clone, PartialEq)]
pub enum SetupError {
    /// The model declares a parameter the tuning does not give.
    MissingParam(&'static str),
    /// The tuning gives a parameter the model does not declare.
    UnknownParam(&'static str),
    /// The model's obstacles lack a field the prediction writes (`ox`, `oy`, `orad`).
    MissingObstacleField(&'static str),
    /// The solver refused the model.
    Solver(String),
    /// The prediction spread is negative or not finite.
    BadSpread(f64),
}

impl std::fmt::Display for SetupError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SetupError::MissingParam(p) => write!(f, "the tuning has no value for parameter `{p}`"),
            SetupError::UnknownParam(p) => write!(f, "the model has no parameter `{p}`"),
            SetupError::MissingObstacleField(n) => {
                write!(f, "the model's obstacles have no field `{n}`")
            }
            SetupError::Solver(e) => write!(f, "solver setup failed: {e}"),
            SetupError::BadSpread(s) => {
                write!(f, "invalid prediction spread {s}: must be finite and >= 0")
            }
        }
    }
}

impl std::error::Error for SetupError {}

impl<M: OcpModel> MpcController<M> {
    /// Sets up the controller `name` for `model` with every parameter given in `tuning`
    /// (`gx`, `gy` are written from the observation at each step and may be omitted; `dt` is
    /// overwritten by the observation's time step).
    pub fn new(
        name: impl Into<String>,
        robot: RobotMap,
        model: M,
        settings: SqpSettings,
        tuning: &[ParamValue],
    ) -> Result<Self, SetupError> {
        let layout = model.layout();
        let index = |n: &str| layout.params.iter().position(|p| *p == n);
        let mut params = vec![0.0; layout.np()];
        for (n, v) in tuning {
            params[index(n).ok_or(SetupError::UnknownParam(n))?] = *v;
        }
        let set: Vec<bool> = layout
            .params
            .iter()
            .map(|p| ["gx", "gy"].contains(p) || tuning.iter().any(|(n, _)| n == p))
            .collect();
        if let Some(i) = set.iter().position(|s| !s) {
            return Err(SetupError::MissingParam(layout.params[i]));
        }
        let goal_index = [
            index("gx").ok_or(SetupError::MissingParam("gx"))?,
            index("gy").ok_or(SetupError::MissingParam("gy"))?,
        ];
        let dt_index = index("dt").ok_or(SetupError::MissingParam("dt"))?;
        let field = |n: &'static str| {
            let fields = layout.obstacle_fields;
            fields
                .iter()
                .position(|f| *f == n)
                .ok_or(SetupError::MissingObstacleField(n))
        };
        let obstacle_slots = [field("ox")?, field("oy")?, field("orad")?];
        let x0 = vec![0.0; layout.nx()];
        let escape = match robot {
            RobotMap::Unicycle => index("w_max")
                .zip(index("v_max"))
                .map(|(w_max, v_max)| Escape::Turn { w_max, v_max }),
            RobotMap::DoubleIntegrator => index("a_max")
                .zip(index("v_max"))
                .map(|(a_max, v_max)| Escape::Headings { a_max, v_max }),
        };
        let solver =
            OcpSolver::new(model, settings).map_err(|e| SetupError::Solver(e.to_string()))?;
        let m = solver.num_constraints();
        let best = solver.new_iterate();
        Ok(MpcController {
            name: name.into(),
            robot,
            solver,
            params,
            goal_index,
            dt_index,
            obstacle_slots,
            obstacle: vec![0.0; layout.no()],
            x0,
            order: Vec::new(),
            spread: 0.0,
            warm: false,
            escape,
            escape_u: vec![0.0; layout.horizon * layout.nu()],
            best,
            constraints: vec![0.0; m],
            budget: settings.max_time,
            last_violation: None,
            last_penalty_exact: None,
            hook: None,
        })
    }

    /// The controller with the humans' predicted discs spreading at `spread` times the
    /// human's speed per second of prediction beyond the first stage
    /// ([`crate::prediction::predict`]); 0, the constant-velocity prediction with the humans'
    /// own radii, is the default.
    pub fn with_prediction_spread(mut self, spread: f64) -> Result<Self, SetupError> {
        if !(spread.is_finite() && spread >= 0.0) {
            return Err(SetupError::BadSpread(spread));
        }
        self.spread = spread;
        Ok(self)
    }

    /// The controller with `hook` called around each of its solves ([`SolveHook`]).
    pub fn with_hook(mut self, hook: Box<dyn SolveHook<M>>) -> Self {
        self.hook = Some(hook);
        self
    }

    /// The solver, for inspection of the last solution.
    pub fn solver(&self) -> &OcpSolver<M> {
        &self.solver
    }

    /// One solve, shown to the hook if there is one.
    fn solve(&mut self) -> SolveResult {
        let Some(hook) = self.hook.as_mut() else {
            return self.solver.solve();
        };
        hook.before_solve(&self.solver);
        let start = Instant::now();
        let r = self.solver.solve();
        hook.after_solve(&self.solver, &r, start.elapsed());
        r
    }

    /// Writes the observation into the solver: initial state, parameters, predicted obstacles.
    /// Every human is checked before any is kept or dropped, so a non-finite human is refused
    /// whether or not it would be among the nearest; so is a robot state, goal or time step
    /// that does not [`describe_a_step`].
    fn load(&mut self, obs: &Observation<'_>) -> Result<(), BrakeReason> {
        if let Some(i) = obs.humans.iter().position(|h| !h.is_finite()) {
            return Err(BrakeReason::NonFiniteHuman(i));
        }
        if !describes_a_step(obs) {
            return Err(BrakeReason::InvalidObservation);
        }
        let layout = self.solver.layout();
        self.robot.write_state(obs, &mut self.x0);
        self.params[self.goal_index[0]] = obs.goal[0];
        self.params[self.goal_index[1]] = obs.goal[1];
        self.params[self.dt_index] = obs.time_step;
        if self.solver.set_initial_state(&self.x0).is_err()
            || self.solver.set_params(&self.params).is_err()
        {
            return Err(BrakeReason::InvalidObservation);
        }
        // The model has a fixed number of obstacle slots: with more humans than slots the
        // nearest ones are kept; empty slots are parked far away so they never bind.
        let p = obs.robot.position;
        let dist = |h: &crate::controller::Human| {
            (h.position[0] - p[0]).hypot(h.position[1] - p[1]) - h.radius
        };
        self.order.clear();
        self.order.extend(0..obs.humans.len());
        if obs.humans.len() > layout.obstacles {
            self.order
                .sort_by(|&a, &b| dist(&obs.humans[a]).total_cmp(&dist(&obs.humans[b])));
        }
        for k in 0..=layout.horizon {
            for i in 0..layout.obstacles {
                let o = match self.order.get(i).map(|&j| &obs.humans[j]) {
                    Some(h) => predict(h, k, obs.time_step, self.spread),
                    None => [1e3, 1e3, 0.0],
                };
                for (&slot, v) in self.obstacle_slots.iter().zip(o) {
                    self.obstacle[slot] = v;
                }
                if self.solver.set_obstacle(k, i, &self.obstacle).is_err() {
                    return Err(BrakeReason::InvalidObservation);
                }
            }
        }
        Ok(())
    }

    fn usable(&self, r: &SolveResult) -> bool {
        usable(
            r.status,
            r.kkt.feasibility,
            self.solver.sqp().settings().tol_feasibility,
        )
    }

    /// A solve stopped by the iteration limit or by a numerical failure (a line search
    /// that found no decrease, a QP the QP solver could not solve) before its iterate was
    /// feasible: the iterate's own inputs, rolled out through the exact dynamics with slacks
    /// for the soft rows ([`OcpSolver::roll_out_inputs`]), become the plan if that plan meets
    /// every constraint to the feasibility tolerance. For a controller whose only hard rows are the
    /// dynamics and the bounds this always holds; a hard CBF or D-GCBF row is checked at the
    /// rolled-out states like any other.
    fn usable_after_rollout(&mut self, r: &SolveResult) -> bool {
        matches!(
            r.status,
            SolveStatus::MaxIterations | SolveStatus::NumericalError
        ) && self.solver.roll_out_inputs() <= self.solver.sqp().settings().tol_feasibility
    }

    /// Whether the distance constraints hold at the current state. MPC-DC (paper eq. 3)
    /// imposes them at `k = 0..N-1`; the NLP has rows at `k = 1..N` only, as the one at
    /// `k = 0` is constant ([`OcpSolver::initial_distance`]), so the controller checks it here:
    /// a violation beyond the feasibility tolerance makes the paper's problem infeasible, and
    /// the step fails (brakes) without a solve. A robot braked inside the margin of a human who
    /// stands still therefore stays until the human moves: from there the paper's problem has
    /// no solution, which is the behaviour eq. 3 prescribes. True for a model without distance
    /// constraints.
    fn initial_distance_holds(&self) -> bool {
        let tol = self.solver.sqp().settings().tol_feasibility;
        self.solver.initial_distance().is_none_or(|h| h >= -tol)
    }

    /// Whether the current plan stalls (see [`Escape::stalls`]) away from the goal (farther
    /// from it than the robot's radius, CrowdNav's goal test).
    fn stalls(&self, obs: &Observation<'_>) -> bool {
        let s = &self.solver;
        let (p, g) = (obs.robot.position, obs.goal);
        self.escape.is_some()
            && (p[0] - g[0]).hypot(p[1] - g[1]) > obs.robot.radius
            && Escape::stalls(s.layout().horizon, |k| match self.robot {
                RobotMap::DoubleIntegrator => s.state(k)[2].hypot(s.state(k)[3]),
                RobotMap::Unicycle => s.input(k - 1)[0].abs(),
            })
    }

    /// The stall escape: solves from each of the escape's rollouts and keeps the usable plan
    /// with the lowest objective, the stalled plan in the solver included (its objective
    /// evaluated at the plan itself, which for a plan applied after the rollout of its inputs
    /// is not the solve's); every other plan is dropped. Only converged or feasible candidates
    /// count ([`usable`]). Returns whether a usable plan is in place.
    fn escape_stall(&mut self, obs: &Observation<'_>, start: Instant) -> bool {
        let Some(escape) = self.escape else {
            return true;
        };
        let in_place = self.escape_within_budget(escape, obs, start);
        if let Some(b) = self.budget {
            // The budget the solver was built with, which it accepted then.
            let _ = self.solver.set_max_time(Some(b));
        }
        in_place
    }

    /// [`escape_stall`](Self::escape_stall) with an escape, each candidate solved within what is
    /// left of the step's budget; no candidate is tried once it is spent.
    fn escape_within_budget(
        &mut self,
        escape: Escape,
        obs: &Observation<'_>,
        start: Instant,
    ) -> bool {
        if self.solver.save_iterate(&mut self.best).is_err() {
            // Cannot happen (the iterate was made by this solver); the stalled plan stays.
            return true;
        }
        let mut best = self
            .solver
            .evaluate(self.best.primal(), &mut self.constraints)
            .unwrap_or(f64::INFINITY);
        // A candidate must be lower by a relative margin; anything usable beats a non-finite
        // objective.
        let better = |f: f64, best: f64| {
            f.is_finite() && (!best.is_finite() || f < best - 1e-9 * best.abs().max(1.0))
        };
        // The last solve's plan is in the solver: no restore needed if it is the best.
        let mut best_is_last = true;
        for i in 0..escape.candidates() {
            if let Some(b) = self.budget {
                let left = b.saturating_sub(start.elapsed());
                if left.is_zero() || self.solver.set_max_time(Some(left)).is_err() {
                    break;
                }
            }
            escape.rollout(
                i,
                &self.x0,
                obs.goal,
                obs.time_step,
                &self.params,
                &mut self.escape_u,
            );
            if self
                .solver
                .set_warm_start_from_inputs(&self.escape_u)
                .is_err()
            {
                best_is_last = false;
                continue;
            }
            let r = self.solve();
            best_is_last = self.usable(&r)
                && better(r.objective, best)
                && self.solver.save_iterate(&mut self.best).is_ok();
            if best_is_last {
                best = r.objective;
            }
        }
        best_is_last || self.solver.restore_iterate(&self.best).is_ok()
    }

    /// One control step up to the plan: load the observation, check the current state, solve
    /// and escape a stall. `Ok` when a usable plan is in the solver.
    fn step(&mut self, obs: &Observation<'_>, start: Instant) -> Result<(), BrakeReason> {
        self.load(obs)?;
        if !self.initial_distance_holds() {
            return Err(BrakeReason::DistanceViolated);
        }
        let r = self.solve();
        if r.status == SolveStatus::TimeLimit {
            return Err(BrakeReason::OutOfTime);
        }
        let planned = (self.usable(&r) || self.usable_after_rollout(&r))
            && (!self.stalls(obs) || self.escape_stall(obs, start));
        if planned {
            Ok(())
        } else {
            Err(BrakeReason::NoUsablePlan)
        }
    }
}

/// Whether the robot's state, the goal and the time step of `obs` can describe a control
/// step: every field of the robot's state finite, those its model does not read (the
/// unicycle's velocity, the double integrator's heading, the radius, the preferred speed)
/// included, since a non-finite one says the observation is corrupt; the goal finite; the
/// time step finite and positive (with a zero or negative one the model predicts nothing or
/// runs backwards).
pub fn describes_a_step(obs: &Observation<'_>) -> bool {
    let r = &obs.robot;
    let scalars = [r.heading, r.speed, r.radius, r.v_pref, obs.time_step];
    r.position
        .iter()
        .chain(&r.velocity)
        .chain(&obs.goal)
        .chain(&scalars)
        .all(|v| v.is_finite())
        && obs.time_step > 0.0
}

/// Whether a solve's first input may be applied.
///
/// A converged solve may. So may one stopped by the iteration or time limit at a point that
/// satisfies every constraint to the feasibility tolerance: all hard safety constraints hold there
/// exactly as at a converged point, only optimality is not yet certified (the usual real-time
/// MPC practice). Anything else (infeasible, numerical failure, invalid input) brakes, except
/// that the controller first tries the rollout of the inputs of an iterate stopped by a limit
/// or a numerical failure (see `MpcController`).
pub fn usable(status: SolveStatus, feasibility: f64, tol_feasibility: f64) -> bool {
    match status {
        SolveStatus::Solved => true,
        SolveStatus::MaxIterations | SolveStatus::TimeLimit => feasibility <= tol_feasibility,
        _ => false,
    }
}

impl<M: OcpModel> MpcController<M> {
    /// Keeps what the step's solve says about its constraints: the worst violation when it
    /// braked after a solve, the penalty's exactness when its plan is applied.
    ///
    /// The violation is that of the iterate's inputs rolled out through the exact dynamics
    /// (the plan as the robot would drive it; the warm start is dropped after a brake anyway):
    /// an iterate of the elastic phase spreads its violation over the dynamics rows, which
    /// would name a dynamics row instead of the safety line or bound that cannot hold.
    fn record_diagnostics(&mut self, step: Result<(), BrakeReason>) {
        let solved = matches!(
            step,
            Err(BrakeReason::OutOfTime) | Err(BrakeReason::NoUsablePlan)
        );
        self.last_violation = if solved {
            self.solver.roll_out_inputs();
            self.solver.worst_violation()
        } else {
            None
        };
        self.last_penalty_exact = match step {
            Ok(()) => self.solver.soft_penalty().map(|p| p.is_exact()),
            Err(_) => None,
        };
    }
}

impl<M: OcpModel + Send> Controller for MpcController<M> {
    fn name(&self) -> &str {
        &self.name
    }

    fn failure(&self) -> Option<String> {
        self.last_violation
            .map(|v| v.describe(self.solver.layout()))
    }

    fn penalty_exact(&self) -> Option<bool> {
        self.last_penalty_exact
    }

    fn reset(&mut self) {
        self.solver.reset_warm_start();
        self.warm = false;
    }

    fn act(&mut self, obs: &Observation<'_>) -> Decision {
        let start = Instant::now();
        if self.warm {
            self.solver.shift_warm_start();
            if self.spread > 0.0 {
                // A growing disc makes the shifted stage-0 barrier multipliers a poor guess.
                self.solver.zero_first_barrier_multipliers();
            }
        }
        let step = self.step(obs, start);
        let solve_time = Some(start.elapsed());
        self.record_diagnostics(step);
        match step {
            Ok(()) => {
                self.warm = true;
                let action = self.robot.action(self.solver.input(0));
                Decision {
                    action,
                    solver_failed: false,
                    brake_reason: None,
                    solve_time,
                }
            }
            Err(reason) => {
                self.reset();
                Decision {
                    action: Action::Brake,
                    solver_failed: true,
                    brake_reason: Some(reason),
                    solve_time,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    ocp::ocp! {
        /// A point whose obstacles name their radius `r`, not `orad`.
        struct OtherFields;
        horizon = 2;
        states { px, py }
        inputs { vx, vy }
        params { dt, gx, gy }
        obstacles[1] { ox, oy, r }
        dynamics { px = px + dt * vx; py = py + dt * vy; }
        stage_cost { (px - gx).powi(2) + (py - gy).powi(2) + vx * vx + vy * vy }
        barrier h { (px - ox).hypot(py - oy) - r }
        distance(h);
    }

    #[test]
    fn obstacle_fields_are_found_by_name() {
        let tuning = [("dt", 0.2)];
        let settings = SqpSettings::closed_loop();
        let c = MpcController::new(
            "x",
            RobotMap::DoubleIntegrator,
            OtherFields,
            settings,
            &tuning,
        );
        assert_eq!(c.err(), Some(SetupError::MissingObstacleField("orad")));
    }

    #[test]
    fn only_feasible_points_are_usable() {
        assert!(usable(SolveStatus::Solved, 1.0, 1e-6));
        assert!(usable(SolveStatus::MaxIterations, 1e-7, 1e-6));
        assert!(usable(SolveStatus::TimeLimit, 1e-6, 1e-6));
        assert!(!usable(SolveStatus::MaxIterations, 1e-3, 1e-6));
        assert!(!usable(SolveStatus::MaxIterations, f64::NAN, 1e-6));
        for s in [
            SolveStatus::Infeasible,
            SolveStatus::NumericalError,
            SolveStatus::InvalidInput,
        ] {
            assert!(!usable(s, 0.0, 1e-6));
        }
    }
}
