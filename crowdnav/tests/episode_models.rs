//! The episode runner with acceleration and unicycle controllers: counting of solver failures
//! and solve times, and the robot models reaching the goal in an empty world.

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
}
