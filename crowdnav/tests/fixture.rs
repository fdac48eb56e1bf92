//! The environment and ORCA against CrowdNav + Python-RVO2's own per-step states of test cases
//! 0-2 (dt 0.2, invisible robot, ORCA robot policy).

use crowdnav::env::{Env, EnvConfig};
use crowdnav::episode::{run_episode, EpisodeOutcome};
use crowdnav::orca_policy::OrcaPolicy;
use crowdnav::scenario::Phase;
use serde_json::Value;

const KEY: &str = "states_per_step_robot_px_py_vx_vy_theta_then_humans_px_py_vx_vy";

fn fixture() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/crowdnav_orca_dt0.2_invisible_cases0-2.json"
    ))
    .expect("fixture present");
    serde_json::from_str(&text).expect("fixture parses")
}

fn close(a: f64, b: &Value, what: &str) {
    let b = b.as_f64().expect("number");
    assert!((a - b).abs() <= 1e-6, "{what}: got {a}, expected {b}");
}

#[test]
fn cases_0_to_2_match_crowdnav_step_by_step() {
    let fx = fixture();
    let config = EnvConfig {
        time_step: 0.2,
        ..EnvConfig::default()
    };
    for case_info in fx["cases"].as_array().expect("cases") {
        let case = case_info["case"].as_u64().expect("case") as u32;
        let traj = &fx["traj"][case.to_string()];
        let mut env = Env::new(config, Phase::Test, case).expect("env");
        // Goals as placed.
        let goals = traj["goals"].as_array().expect("goals");
        for (i, h) in env.humans.iter().enumerate() {
            close(h.goal[0], &goals[i + 1][0], "goal x");
            close(h.goal[1], &goals[i + 1][1], "goal y");
        }
        let result = run_episode(&mut env, &mut OrcaPolicy::new(), true);
        let states = traj[KEY].as_array().expect("states");
        assert_eq!(
            result.trajectory.len(),
            states.len(),
            "case {case}: state count"
        );
        for (k, (snap, want)) in result.trajectory.iter().zip(states).enumerate() {
            let want = want.as_array().expect("agents");
            for (j, x) in snap.robot.iter().enumerate() {
                close(*x, &want[0][j], &format!("case {case} step {k} robot {j}"));
            }
            for (i, h) in snap.humans.iter().enumerate() {
                for (j, x) in h.iter().enumerate() {
                    close(
                        *x,
                        &want[i + 1][j],
                        &format!("case {case} step {k} human {i} {j}"),
                    );
                }
            }
        }
        let expected = match case_info["result"].as_str().expect("result") {
            "ReachGoal" => EpisodeOutcome::Success,
            "Collision" => EpisodeOutcome::Collision,
            "Timeout" => EpisodeOutcome::Timeout,
            other => panic!("unknown result {other}"),
        };
        assert_eq!(result.outcome, expected, "case {case}");
        assert_eq!(
            result.steps as u64,
            case_info["steps"].as_u64().expect("steps")
        );
        assert_eq!(
            result.global_time,
            case_info["global_time"].as_f64().expect("time")
        );
    }
}
