//! The MPC controller layer: observation -> predicted obstacles -> warm-started solve -> input.
//!
//! One [`MpcController`] wraps one compiled model and its persistent solver. At each step it
//! writes the robot's state as the initial state, the goal and the tuning into the parameters,
//! predicts every human at constant velocity over the horizon (the paper's linear obstacle
//! model), solves warm-started from the previous step's solution shifted by one stage, and returns
//! the first input. When the solve fails it brakes to a full stop (paper, Algorithm 1), counts one
//! solver failure and drops the warm start. A solve stopped by its iteration limit at a feasible
//! point is not a failure (see [`usable`]).
//!
//! A unicycle can come to rest facing away from its goal at a local minimum: with `v = 0` on
//! its bound over the whole horizon the heading has no first-order effect on the cost, and
//! every nearby plan that moves goes away from the goal. When a solve plans such a rest, the
//! controller solves once more from a rollout that turns toward the goal before driving
//! ([`turn_toward`]) and applies whichever usable plan has the lower objective.

use crate::controller::{Action, Controller, Decision, Observation};
use ocp_runtime::{OcpModel, OcpSolver, SolveResult, SolveStatus, SqpSettings};
use std::time::Instant;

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

/// An MPC controller over a compiled model `M`.
///
/// Each step: shift the warm start, load the observation, solve, and apply the first input of
/// a [`usable`] solve, or of the rollout of a solve stopped by a limit or a numerical failure
/// when that rollout is feasible; otherwise brake and start the next solve cold. The unicycle
/// also escapes plans to stay at rest (see `docs/controllers.md`).
pub struct MpcController<M: OcpModel> {
    name: String,
    robot: RobotMap,
    solver: OcpSolver<M>,
    params: Vec<f64>,
    goal_index: [usize; 2],
    dt_index: usize,
    x0: Vec<f64>,
    order: Vec<usize>,
    warm: bool,
    /// The unicycle's `(w_max, v_max)` parameter indices: the rest escape is on when the
    /// model has both.
    escape_params: Option<(usize, usize)>,
    /// The rest escape's buffers: its inputs, and the rest plan kept while it is tried.
    escape_u: Vec<f64>,
    rest_z: Vec<f64>,
    rest_lam: Vec<f64>,
}

/// A planned speed at most this (m/s) over the whole horizon counts as planning to rest.
const REST_SPEED: f64 = 1e-3;

/// Inputs `[v, omega]` per stage that turn a unicycle at `(px, py, theta)` toward `goal` as
/// fast as `w_lim` allows and then drive at `v_max` toward it (the speed scaled by the cosine
/// of the remaining heading error, zero while it exceeds 90 degrees).
pub fn turn_toward(x: &[f64], goal: [f64; 2], dt: f64, w_lim: f64, v_max: f64, u: &mut [f64]) {
    use std::f64::consts::{PI, TAU};
    let target = (goal[1] - x[1]).atan2(goal[0] - x[0]);
    let mut theta = x[2];
    for uk in u.chunks_exact_mut(2) {
        let err = (target - theta + PI).rem_euclid(TAU) - PI;
        let omega = (err / dt).clamp(-w_lim, w_lim);
        let rest = err - omega * dt;
        uk[0] = if rest.abs() < PI / 2.0 {
            v_max * rest.cos()
        } else {
            0.0
        };
        uk[1] = omega;
        theta += omega * dt;
    }
}

/// Why a controller could not be set up.
#[derive(Debug, Clone, PartialEq)]
pub enum SetupError {
    /// The model declares a parameter the tuning does not give.
    MissingParam(&'static str),
    /// The tuning gives a parameter the model does not declare.
    UnknownParam(&'static str),
    /// The solver refused the model.
    Solver(String),
}

impl std::fmt::Display for SetupError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SetupError::MissingParam(p) => write!(f, "the tuning has no value for parameter `{p}`"),
            SetupError::UnknownParam(p) => write!(f, "the model has no parameter `{p}`"),
            SetupError::Solver(e) => write!(f, "solver setup failed: {e}"),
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
        let x0 = vec![0.0; layout.nx()];
        let escape_params = match robot {
            RobotMap::Unicycle => index("w_max").zip(index("v_max")),
            RobotMap::DoubleIntegrator => None,
        };
        let solver =
            OcpSolver::new(model, settings).map_err(|e| SetupError::Solver(e.to_string()))?;
        let (n, m) = (solver.num_variables(), solver.num_constraints());
        Ok(MpcController {
            name: name.into(),
            robot,
            solver,
            params,
            goal_index,
            dt_index,
            x0,
            order: Vec::new(),
            warm: false,
            escape_params,
            escape_u: vec![0.0; layout.horizon * layout.nu()],
            rest_z: vec![0.0; n],
            rest_lam: vec![0.0; m],
        })
    }

    /// The solver, for inspection of the last solution.
    pub fn solver(&self) -> &OcpSolver<M> {
        &self.solver
    }

    /// Writes the observation into the solver: initial state, parameters, predicted obstacles.
    fn load(&mut self, obs: &Observation<'_>) -> bool {
        let layout = self.solver.layout();
        self.robot.write_state(obs, &mut self.x0);
        self.params[self.goal_index[0]] = obs.goal[0];
        self.params[self.goal_index[1]] = obs.goal[1];
        self.params[self.dt_index] = obs.time_step;
        if self.solver.set_initial_state(&self.x0).is_err()
            || self.solver.set_params(&self.params).is_err()
        {
            return false;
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
            let t = k as f64 * obs.time_step;
            for i in 0..layout.obstacles {
                let o = match self.order.get(i).map(|&j| &obs.humans[j]) {
                    Some(h) => [
                        h.position[0] + t * h.velocity[0],
                        h.position[1] + t * h.velocity[1],
                        h.radius,
                    ],
                    None => [1e3, 1e3, 0.0],
                };
                if self.solver.set_obstacle(k, i, &o).is_err() {
                    return false;
                }
            }
        }
        true
    }

    fn usable(&self, r: &SolveResult) -> bool {
        usable(
            r.status,
            r.kkt.feasibility,
            self.solver.sqp().settings().tol_feasibility,
        )
    }

    /// A solve stopped by the iteration or time limit or by a numerical failure (a line search
    /// that found no decrease, a QP the QP solver could not solve) before its iterate was
    /// feasible: the iterate's own inputs, rolled out through the exact dynamics with slacks
    /// for the soft rows ([`OcpSolver::roll_out_inputs`]), become the plan if that plan meets
    /// every constraint to the feasibility tolerance. For a controller whose only hard rows are the
    /// dynamics and the bounds this always holds; a hard CBF or D-GCBF row is checked at the
    /// rolled-out states like any other.
    fn usable_after_rollout(&mut self, r: &SolveResult) -> bool {
        matches!(
            r.status,
            SolveStatus::MaxIterations | SolveStatus::TimeLimit | SolveStatus::NumericalError
        ) && self.solver.roll_out_inputs() <= self.solver.sqp().settings().tol_feasibility
    }

    /// Whether the current plan keeps a unicycle at rest over the whole horizon.
    fn plans_rest(&self) -> bool {
        let horizon = self.solver.layout().horizon;
        self.escape_params.is_some()
            && (0..horizon).all(|k| self.solver.input(k)[0].abs() <= REST_SPEED)
    }

    /// The rest escape: solves from [`turn_toward`]'s rollout and keeps that plan if it is
    /// usable and has a lower objective than `rest`, the usable rest plan; otherwise the rest
    /// plan is restored. Returns whether a usable plan is in place (restoring the solver's own
    /// finite vectors cannot fail; if it did, the step counts as a failure).
    fn escape_rest(&mut self, obs: &Observation<'_>, rest: &SolveResult) -> bool {
        let Some((wi, vi)) = self.escape_params else {
            return true;
        };
        self.rest_z.copy_from_slice(self.solver.primal());
        self.rest_lam.copy_from_slice(self.solver.multipliers());
        // Strictly inside the bounds, as the rollout moves every input.
        let (w_lim, v_max) = (0.8 * self.params[wi], self.params[vi]);
        turn_toward(
            &self.x0,
            obs.goal,
            obs.time_step,
            w_lim,
            v_max,
            &mut self.escape_u,
        );
        if self
            .solver
            .set_warm_start_from_inputs(&self.escape_u)
            .is_ok()
        {
            let r = self.solver.solve();
            let lower = r.objective < rest.objective - 1e-9 * rest.objective.abs().max(1.0);
            if self.usable(&r) && lower {
                return true;
            }
        }
        self.solver
            .set_warm_start(&self.rest_z, Some(&self.rest_lam))
            .is_ok()
    }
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

impl<M: OcpModel + Send> Controller for MpcController<M> {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        self.solver.reset_warm_start();
        self.warm = false;
    }

    fn act(&mut self, obs: &Observation<'_>) -> Decision {
        let start = Instant::now();
        if self.warm {
            self.solver.shift_warm_start();
        }
        let ok = self.load(obs) && {
            let r = self.solver.solve();
            (self.usable(&r) || self.usable_after_rollout(&r))
                && (!self.plans_rest() || self.escape_rest(obs, &r))
        };
        let solve_time = Some(start.elapsed());
        if ok {
            self.warm = true;
            let action = self.robot.action(self.solver.input(0));
            Decision {
                action,
                solver_failed: false,
                solve_time,
            }
        } else {
            self.reset();
            Decision {
                action: Action::Brake,
                solver_failed: true,
                solve_time,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
