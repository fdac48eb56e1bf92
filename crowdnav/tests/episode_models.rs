//! The episode runner with acceleration and unicycle controllers: counting of solver failures
//! and solve times, the failed steps and penalty exactness a controller reports, and the robot
//! models reaching the goal in an empty world.

#![allow(clippy::manual_is_multiple_of)]

use crowdnav::env::{Env, EnvConfig};
use crowdnav::episode::{run_episode, EpisodeOutcome};
use crowdnav::metrics::Summary;
use crowdnav::scenario::{Phase, ScenarioConfig};
use problems::controller::{Action, BrakeReason, Controller, Decision, Observation};
use std::time::Duration;

/// A PD law on the double integrator that brakes (reporting a failure) every tenth step.
struct PdAccel {
    step: usize,
    resets: usize,
}

impl Controller for PdAccel {
    fn name(&self) -> &str {
        "pd"
    }
    fn reset(&mut self) {
        self.step = 0;
        self.resets += 1;
    }
    fn act(&mut self, obs: &Observation<'_>) -> Decision {
        self.step += 1;
        if self.step % 10 == 0 {
            return Decision {
                action: Action::Brake,
                solver_failed: true,
                brake_reason: Some(BrakeReason::NoUsablePlan),
                solve_time: Some(Duration::from_millis(2)),
            };
        }
        let r = &obs.robot;
        // Track a velocity towards the goal, slowing down near it.
        let d = [obs.goal[0] - r.position[0], obs.goal[1] - r.position[1]];
        let dist = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
        let speed = dist.min(1.0);
        let a: Vec<f64> = (0..2)
            .map(|i| ((speed * d[i] / dist - r.velocity[i]) / obs.time_step).clamp(-1.0, 1.0))
            .collect();
        Decision {
            action: Action::Acceleration([a[0], a[1]]),
            solver_failed: false,
            brake_reason: None,
            solve_time: Some(Duration::from_millis(1)),
        }
    }
}

/// Turn towards the goal and drive.
struct Steer;

impl Controller for Steer {
    fn name(&self) -> &str {
        "steer"
    }
    fn reset(&mut self) {}
    fn act(&mut self, obs: &Observation<'_>) -> Decision {
        let r = &obs.robot;
        let bearing = (obs.goal[1] - r.position[1]).atan2(obs.goal[0] - r.position[0]);
        let err = (bearing - r.heading)
            .sin()
            .atan2((bearing - r.heading).cos());
        Decision {
            action: Action::Unicycle {
                v: 1.0,
                omega: (2.0 * err).clamp(-2.0, 2.0),
            },
            solver_failed: false,
            brake_reason: None,
            solve_time: None,
        }
    }
}

/// Drives straight to the goal at 1 m/s with velocity commands, except that it brakes at
/// steps 2, 5 and 7 (counting from 0) with the failures below, and reports an exact penalty
/// for its other plans before step 10 (inexact at steps 1 and 4) and none from step 10 on.
struct Scripted {
    /// The index of the step last decided.
    step: Option<usize>,
}

/// The constraint `Scripted` names after its brake at step 2.
const VIOLATED: &str = "`dcbf(h, gamma)` for obstacle 0 at stage 2, violated by 1.2e-1";

impl Controller for Scripted {
    fn name(&self) -> &str {
        "scripted"
    }
    fn reset(&mut self) {
        self.step = None;
    }
    fn act(&mut self, obs: &Observation<'_>) -> Decision {
        let step = self.step.map_or(0, |s| s + 1);
        self.step = Some(step);
        let reason = match step {
            2 => Some(BrakeReason::NoUsablePlan),
            5 => Some(BrakeReason::OutOfTime),
            _ => None,
        };
        if matches!(step, 2 | 5 | 7) {
            return Decision {
                action: Action::Brake,
                solver_failed: true,
                brake_reason: reason,
                solve_time: Some(Duration::from_millis(3)),
            };
        }
        let r = &obs.robot;
        let d = [obs.goal[0] - r.position[0], obs.goal[1] - r.position[1]];
        let dist = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
        Decision {
            action: Action::Velocity([d[0] / dist, d[1] / dist]),
            solver_failed: false,
            brake_reason: None,
            solve_time: Some(Duration::from_millis(1)),
        }
    }
    fn failure(&self) -> Option<String> {
        (self.step == Some(2)).then(|| VIOLATED.to_string())
    }
    fn penalty_exact(&self) -> Option<bool> {
        // Also on the braking steps, which the runner must not count.
        match self.step? {
            1 | 4 | 5 => Some(false),
            s if s < 10 => Some(true),
            _ => None,
        }
    }
}

#[test]
fn failed_steps_and_penalty_exactness_are_recorded() {
    let mut env = empty_env();
    let e = run_episode(&mut env, &mut Scripted { step: None }, false);
    assert_eq!(e.outcome, EpisodeOutcome::Success);
    assert_eq!(e.failures, 3);
    let lines: Vec<String> = e.failed_steps.iter().map(|f| f.to_string()).collect();
    assert_eq!(
        lines,
        [
            format!("step 2 (t 0.40 s): brake: the solve gave no usable plan; {VIOLATED}"),
            "step 5 (t 1.00 s): brake: the solve ran out of its time budget".to_string(),
            "step 7 (t 1.40 s): brake: no reason given".to_string(),
        ]
    );
    let steps: Vec<usize> = e.failed_steps.iter().map(|f| f.step).collect();
    assert_eq!(steps, [2, 5, 7]);
    assert!((e.failed_steps[1].time - 1.0).abs() < 1e-9);
    assert_eq!(e.failed_steps[0].reason, Some(BrakeReason::NoUsablePlan));
    assert_eq!(e.failed_steps[1].constraint, None);
    // Steps 0..=9 but the three brakes report exactness; 1 and 4 were inexact.
    assert_eq!((e.penalty_steps, e.inexact_penalty_steps), (7, 2));
    let stats = e.stats();
    assert_eq!((stats.penalty_steps, stats.inexact_penalty_steps), (7, 2));
    assert_eq!(Summary::of([&e]).inexact_penalty_share, Some(2.0 / 7.0));
}

fn empty_env() -> Env {
    let config = EnvConfig {
        time_step: 0.2,
        scenario: ScenarioConfig {
            human_num: 0,
            ..ScenarioConfig::default()
        },
        ..EnvConfig::default()
    };
    Env::new(config, Phase::Test, 3).expect("env")
}

#[test]
fn double_integrator_counts_failures_and_solve_times() {
    let mut c = PdAccel { step: 0, resets: 0 };
    let mut env = empty_env();
    let e = run_episode(&mut env, &mut c, true);
    assert_eq!(c.resets, 1);
    assert_eq!(e.outcome, EpisodeOutcome::Success);
    assert_eq!(e.failures, e.steps / 10);
    // Every tenth call brakes: steps 9, 19, ... counting from 0.
    let failed: Vec<usize> = e.failed_steps.iter().map(|f| f.step).collect();
    let want: Vec<usize> = (1..=e.steps / 10).map(|k| 10 * k - 1).collect();
    assert_eq!(failed, want);
    assert_eq!(e.solve_ms.len(), e.steps);
    assert_eq!(e.solve_ms_max(), 2.0);
    let s = Summary::of([&e]);
    assert_eq!(s.failures_per_episode, (e.steps / 10) as f64);
    // Velocities obey the double integrator: v_{k+1} - v_k is a*dt with |a| <= 1, except on
    // braking steps, which stop the robot where it is.
    for (k, w) in e.trajectory.windows(2).enumerate() {
        if (k + 1) % 10 == 0 {
            assert_eq!(
                [w[1].robot[0], w[1].robot[1]],
                [w[0].robot[0], w[0].robot[1]]
            );
            assert_eq!([w[1].robot[2], w[1].robot[3]], [0.0, 0.0]);
            continue;
        }
        for i in 0..2 {
            assert!((w[1].robot[2 + i] - w[0].robot[2 + i]).abs() <= 0.2 + 1e-12);
        }
    }
}

#[test]
fn unicycle_reaches_the_goal() {
    let mut env = empty_env();
    let e = run_episode(&mut env, &mut Steer, true);
    assert_eq!(e.outcome, EpisodeOutcome::Success);
    // Straight up at 1 m/s: within 0.3 m of (0, 4) after 39 steps (7.8 m).
    assert_eq!(e.steps, 39);
    assert!(e.solve_ms.is_empty());
    // A controller that reports nothing leaves nothing to record.
    assert!(e.failed_steps.is_empty());
    assert_eq!((e.penalty_steps, e.inexact_penalty_steps), (0, 0));
    assert_eq!(Summary::of([&e]).inexact_penalty_share, None);
}
