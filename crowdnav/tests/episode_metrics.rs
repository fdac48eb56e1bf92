//! The extended metrics of one hand-computed episode, end to end: a scripted controller drives
//! the robot past a standing human, and the episode's path length, discomfort, minimum
//! separation, jerk and braking time, in the episode and in its `cases.jsonl` record, are the
//! numbers worked out below.

use crowdnav::controllers::ControllerKind;
use crowdnav::env::{Env, EnvConfig};
use crowdnav::episode::{run_episode, EpisodeOutcome};
use crowdnav::scenario::{AgentSpec, Scenario};
use crowdnav::table::{CaseRecord, Row};
use problems::controller::{Action, BrakeReason, Controller, Decision, Observation};

/// Plays `actions` in order, braking (as a failed solve) where the action is a brake.
struct Script {
    actions: Vec<Action>,
    next: usize,
}

impl Controller for Script {
    fn name(&self) -> &str {
        "script"
    }
    fn reset(&mut self) {
        self.next = 0;
    }
    fn act(&mut self, _obs: &Observation<'_>) -> Decision {
        let action = self
            .actions
            .get(self.next)
            .copied()
            .unwrap_or(Action::Brake);
        self.next += 1;
        let braked = action == Action::Brake;
        Decision {
            action,
            solver_failed: braked,
            brake_reason: braked.then_some(BrakeReason::NoUsablePlan),
            solve_time: None,
        }
    }
}

/// The robot (radius 0.25) starts at rest at (0, -4) with its goal at (0, 0); one human
/// (radius 0.25) stands at its own goal (0.625, -2), so ORCA keeps it still. With `dt = 0.5`
/// the script is: 2 m/s up, brake, then 2 m/s up three times.
///
/// | step | robot from -> to | step velocity | clearance (swept segment)       | outcome  |
/// |------|------------------|---------------|---------------------------------|----------|
/// | 0    | (0,-4) -> (0,-3) | (0, 2)        | |(0.625, 1)| - 0.5 = 0.679       | nothing  |
/// | 1    | (0,-3) -> (0,-3) | brake         | |(0.625, 1)| - 0.5 = 0.679       | nothing  |
/// | 2    | (0,-3) -> (0,-2) | (0, 2)        | 0.625 - 0.5 = 0.125 (at the end) | danger   |
/// | 3    | (0,-2) -> (0,-1) | (0, 2)        | 0.625 - 0.5 = 0.125 (at start)   | danger   |
/// | 4    | (0,-1) -> (0, 0) | (0, 2)        | |(0.625, 1)| - 0.5 = 0.679       | goal     |
///
/// - path length: 1 + 0 + 1 + 1 + 1 = 4 m;
/// - discomfort: 2 dangerous steps of 5 = 0.4 (the last step ends the episode and is not
///   counted, as in CrowdNav);
/// - minimum separation: 0.125 m;
/// - jerk: the velocities v_0..v_5 are (0,0), (0,2), (0,0), (0,2), (0,2), (0,2) (the y
///   components below); a_k = (v_{k+1} - v_k) / 0.5 = 4, -4, 4, 0, 0;
///   j_k = (a_{k+1} - a_k) / 0.5 = -16, 16, -8, 0; mean of j^2 = (256 + 256 + 64 + 0) / 4 = 144;
/// - braking: 1 step of 0.5 s.
#[test]
fn a_hand_computed_episode() {
    let scenario = Scenario {
        robot: AgentSpec {
            start: [0.0, -4.0],
            goal: [0.0, 0.0],
            radius: 0.25,
            v_pref: 2.0,
        },
        humans: vec![AgentSpec {
            start: [0.625, -2.0],
            goal: [0.625, -2.0],
            radius: 0.25,
            v_pref: 1.0,
        }],
    };
    let config = EnvConfig {
        time_step: 0.5,
        ..EnvConfig::default()
    };
    let up = Action::Velocity([0.0, 2.0]);
    let mut script = Script {
        actions: vec![up, Action::Brake, up, up, up],
        next: 0,
    };
    let mut env = Env::from_scenario(config, &scenario);
    let e = run_episode(&mut env, &mut script, true);
    assert_eq!(e.outcome, EpisodeOutcome::Success);
    assert_eq!((e.steps, e.danger_steps, e.failures), (5, 2, 1));
    // The human stood still: every recorded human position is its start.
    assert!(e
        .trajectory
        .iter()
        .all(|s| s.humans[0] == [0.625, -2.0, 0.0, 0.0]));
    assert_eq!(e.min_dist, 0.125);
    assert_eq!(e.motion.path_length, 4.0);
    assert_eq!((e.motion.jerk_sq_sum, e.motion.jerk_terms), (576.0, 4));
    assert_eq!(e.motion.mean_squared_jerk(), Some(144.0));
    assert_eq!((e.motion.brake_steps, e.motion.brake_time), (1, 0.5));
    let stats = e.stats();
    assert_eq!(stats.discomfort(), 0.4);

    let row = Row {
        controller: ControllerKind::Orca,
        gamma: None,
    };
    let record = CaseRecord::new(&row, 7, &stats, 25.0);
    let v = serde_json::to_value(&record).expect("json");
    assert_eq!(v["min_dist"], 0.125);
    assert_eq!(v["path_length"], 4.0);
    assert_eq!(v["discomfort"], 0.4);
    assert_eq!(v["jerk"], 144.0);
    assert_eq!(v["brake_time"], 0.5);
    // The new fields come after every field of earlier versions, in this order.
    let line = serde_json::to_string(&record).expect("json");
    let at = |name: &str| line.find(&format!("\"{name}\":")).expect(name);
    let order = [
        "min_dist",
        "path_length",
        "discomfort",
        "jerk",
        "brake_time",
    ]
    .map(at);
    assert!(order.windows(2).all(|w| w[0] < w[1]), "{line}");
    assert!(line.ends_with("\"brake_time\":0.5}"), "{line}");
}

/// An episode of one step has no jerk: its record says `null`.
#[test]
fn one_step_has_no_jerk() {
    let scenario = Scenario {
        robot: AgentSpec {
            start: [0.0, -0.5],
            goal: [0.0, 0.0],
            radius: 0.25,
            v_pref: 1.0,
        },
        humans: vec![],
    };
    let config = EnvConfig {
        time_step: 0.5,
        ..EnvConfig::default()
    };
    let mut script = Script {
        actions: vec![Action::Velocity([0.0, 1.0])],
        next: 0,
    };
    let e = run_episode(
        &mut Env::from_scenario(config, &scenario),
        &mut script,
        false,
    );
    assert_eq!((e.outcome, e.steps), (EpisodeOutcome::Success, 1));
    assert_eq!(e.motion.path_length, 0.5);
    assert_eq!(e.motion.mean_squared_jerk(), None);
    let row = Row {
        controller: ControllerKind::Orca,
        gamma: None,
    };
    let v = serde_json::to_value(CaseRecord::new(&row, 0, &e.stats(), 25.0)).expect("json");
    assert_eq!(v["jerk"], serde_json::Value::Null);
    // No human: no clearance, recorded as null as before.
    assert_eq!(v["min_dist"], serde_json::Value::Null);
}
