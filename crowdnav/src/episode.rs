//! Running one episode: a controller drives the robot until the environment ends it.

use crate::env::{Env, Outcome};
use crate::metrics::{Motion, MotionMeter};
use problems::controller::{Action, BrakeReason, Controller};
use serde::{Deserialize, Serialize};
use std::fmt;

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EpisodeOutcome {
    /// The robot reached its goal.
    Success,
    /// The robot hit a human.
    Collision,
    /// The time limit passed.
    Timeout,
}

impl EpisodeOutcome {
    /// Name as written in result files.
    pub fn as_str(self) -> &'static str {
        match self {
            EpisodeOutcome::Success => "success",
            EpisodeOutcome::Collision => "collision",
            EpisodeOutcome::Timeout => "timeout",
        }
    }
}

/// The state of every agent at one instant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Snapshot {
    /// Simulated time (s).
    pub time: f64,
    /// Robot `[px, py, vx, vy, heading]`.
    pub robot: [f64; 5],
    /// Humans `[px, py, vx, vy]`.
    pub humans: Vec<[f64; 4]>,
    /// Whether the controller's solver failed (and the robot braked) in the step that led
    /// here; false at the start.
    pub solver_failed: bool,
}

impl Snapshot {
    /// The current state of `env` (`solver_failed` false: `run_episode` sets it).
    pub fn of(env: &Env) -> Snapshot {
        let r = &env.robot.state;
        Snapshot {
            time: env.global_time,
            robot: [
                r.position[0],
                r.position[1],
                r.velocity[0],
                r.velocity[1],
                r.heading,
            ],
            humans: env
                .humans
                .iter()
                .map(|h| [h.position[0], h.position[1], h.velocity[0], h.velocity[1]])
                .collect(),
            solver_failed: false,
        }
    }
}

/// A step in which the controller's solver failed and the robot braked.
#[derive(Clone, Debug, PartialEq)]
pub struct FailedStep {
    /// Index of the step, from 0.
    pub step: usize,
    /// Simulated time at the start of the step, when the controller observed (s).
    pub time: f64,
    /// Why the controller braked, as its decision gave it.
    pub reason: Option<BrakeReason>,
    /// The worst-violated constraint the controller named
    /// ([`Controller::failure`]), when it named one.
    pub constraint: Option<String>,
}

impl fmt::Display for FailedStep {
    /// `step 17 (t 3.40 s): brake: the solve gave no usable plan; <constraint>`, without the
    /// part after `;` when no constraint was named.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "step {} (t {:.2} s): brake: ", self.step, self.time)?;
        match &self.reason {
            Some(reason) => write!(f, "{reason}")?,
            None => f.write_str("no reason given")?,
        }
        if let Some(constraint) = &self.constraint {
            write!(f, "; {constraint}")?;
        }
        Ok(())
    }
}

/// Everything measured in one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeResult {
    /// How it ended.
    pub outcome: EpisodeOutcome,
    /// Final `global_time` (s), including the last step.
    pub global_time: f64,
    /// Steps taken.
    pub steps: usize,
    /// Steps flagged as dangerous (clearance below the discomfort distance).
    pub danger_steps: usize,
    /// Steps where the controller's solver failed.
    pub failures: usize,
    /// The steps where the controller's solver failed, in step order (as many as `failures`).
    pub failed_steps: Vec<FailedStep>,
    /// Steps whose applied plan reported whether its exact penalty was exact
    /// ([`Controller::penalty_exact`] not `None`); 0 for controllers without softened lines.
    pub penalty_steps: usize,
    /// Those of `penalty_steps` whose penalty was not exact (`Some(false)`).
    pub inexact_penalty_steps: usize,
    /// Solve times of the steps that reported one (ms).
    pub solve_ms: Vec<f64>,
    /// Smallest robot-human clearance seen (m; negative on collision): the minimum
    /// separation, surface to surface, over every step's relative-motion segment.
    pub min_dist: f64,
    /// Path length, jerk and braking time ([`MotionMeter`]).
    pub motion: Motion,
    /// States from the start to the end, one per step plus the initial one, when recorded.
    pub trajectory: Vec<Snapshot>,
}

impl EpisodeResult {
    /// What a table keeps of the episode.
    pub fn stats(&self) -> EpisodeStats {
        EpisodeStats {
            outcome: self.outcome,
            global_time: self.global_time,
            steps: self.steps,
            danger_steps: self.danger_steps,
            failures: self.failures,
            penalty_steps: self.penalty_steps,
            inexact_penalty_steps: self.inexact_penalty_steps,
            solve_ms_sum: self.solve_ms.iter().sum::<f64>(),
            solve_steps: self.solve_ms.len(),
            solve_ms_max: self.solve_ms.iter().copied().fold(0.0, f64::max),
            min_dist: self.min_dist,
            motion: self.motion,
        }
    }

    /// Mean solve time per control step (ms), 0 when none was reported.
    pub fn solve_ms_mean(&self) -> f64 {
        self.stats().solve_ms_mean()
    }

    /// Largest solve time (ms), 0 when none was reported.
    pub fn solve_ms_max(&self) -> f64 {
        self.stats().solve_ms_max
    }
}

/// What a table keeps of one episode ([`EpisodeResult::stats`]): its outcome and counts, with
/// the solve times reduced to their sum, number and largest value, from which every figure of
/// `cases.jsonl` and `summary.csv` is computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStats {
    /// How it ended.
    pub outcome: EpisodeOutcome,
    /// Final `global_time` (s), including the last step.
    pub global_time: f64,
    /// Steps taken.
    pub steps: usize,
    /// Steps flagged as dangerous.
    pub danger_steps: usize,
    /// Steps where the controller's solver failed.
    pub failures: usize,
    /// Steps whose applied plan reported the exactness of its penalty.
    pub penalty_steps: usize,
    /// Those of `penalty_steps` whose penalty was not exact.
    pub inexact_penalty_steps: usize,
    /// Sum of the solve times of the steps that reported one (ms), in step order.
    pub solve_ms_sum: f64,
    /// Steps that reported a solve time.
    pub solve_steps: usize,
    /// Largest solve time (ms), 0 when none was reported.
    pub solve_ms_max: f64,
    /// Smallest robot-human clearance seen (m).
    pub min_dist: f64,
    /// Path length, jerk and braking time.
    pub motion: Motion,
}

impl EpisodeStats {
    /// Mean solve time per control step (ms), 0 when none was reported.
    pub fn solve_ms_mean(&self) -> f64 {
        if self.solve_steps == 0 {
            0.0
        } else {
            self.solve_ms_sum / self.solve_steps as f64
        }
    }

    /// The share of the episode's steps flagged as dangerous (CrowdNav's discomfort: the
    /// clearance of a step that did not end the episode was below the discomfort distance),
    /// 0 for an episode without steps.
    pub fn discomfort(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.danger_steps as f64 / self.steps as f64
        }
    }
}

/// Runs `controller` in `env` until the episode ends; calls `reset()` first. Records the
/// trajectory when `record` is set. After every step it asks the controller about the
/// decision it just made: on a solver failure for the violated constraint
/// ([`Controller::failure`], kept in [`EpisodeResult::failed_steps`]), otherwise whether the
/// penalty of its plan was exact ([`Controller::penalty_exact`], counted). The robot's motion
/// is measured after every step ([`MotionMeter`]).
pub fn run_episode(env: &mut Env, controller: &mut dyn Controller, record: bool) -> EpisodeResult {
    controller.reset();
    let mut result = EpisodeResult {
        outcome: EpisodeOutcome::Timeout,
        global_time: 0.0,
        steps: 0,
        danger_steps: 0,
        failures: 0,
        failed_steps: Vec::new(),
        penalty_steps: 0,
        inexact_penalty_steps: 0,
        solve_ms: Vec::new(),
        min_dist: f64::INFINITY,
        motion: Motion::default(),
        trajectory: Vec::new(),
    };
    let dt = env.config().time_step;
    let mut meter = MotionMeter::new(env.robot.state.position, env.robot.state.velocity, dt);
    if record {
        result.trajectory.push(Snapshot::of(env));
    }
    loop {
        let humans = env.human_observations();
        let (step, time) = (env.steps, env.global_time);
        let decision = controller.act(&env.observation(&humans));
        if decision.solver_failed {
            result.failures += 1;
            result.failed_steps.push(FailedStep {
                step,
                time,
                reason: decision.brake_reason,
                constraint: controller.failure(),
            });
        } else if let Some(exact) = controller.penalty_exact() {
            result.penalty_steps += 1;
            result.inexact_penalty_steps += usize::from(!exact);
        }
        if let Some(t) = decision.solve_time {
            result.solve_ms.push(t.as_secs_f64() * 1e3);
        }
        let info = env.step(&decision.action);
        result.min_dist = result.min_dist.min(info.min_clearance);
        let braked = matches!(decision.action, Action::Brake);
        meter.step(env.robot.state.position, env.robot.state.velocity, braked);
        if record {
            let mut snap = Snapshot::of(env);
            snap.solver_failed = decision.solver_failed;
            result.trajectory.push(snap);
        }
        let end = match info.outcome {
            Outcome::Nothing => None,
            Outcome::Danger => {
                result.danger_steps += 1;
                None
            }
            Outcome::Timeout => Some(EpisodeOutcome::Timeout),
            Outcome::Collision => Some(EpisodeOutcome::Collision),
            Outcome::ReachGoal => Some(EpisodeOutcome::Success),
        };
        if let Some(outcome) = end {
            result.outcome = outcome;
            result.global_time = env.global_time;
            result.steps = env.steps;
            result.motion = meter.motion();
            return result;
        }
    }
}
