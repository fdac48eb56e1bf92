//! Step rules of the environment that CrowdNav's code fixes: time accumulation and the timeout,
//! goal reaching, collisions seen on the relative-motion segment, and scenario placement.

use crowdnav::env::{Env, EnvConfig, Outcome};
use crowdnav::scenario::{Crossing, Phase, Scenario, ScenarioConfig};
use problems::controller::Action;

fn empty_world(time_step: f64) -> Env {
    let config = EnvConfig {
        time_step,
        scenario: ScenarioConfig {
            human_num: 0,
            ..ScenarioConfig::default()
        },
        ..EnvConfig::default()
    };
    Env::new(config, Phase::Test, 0).expect("env")
}

#[test]
fn timeout_fires_on_step_122_at_dt_0_2() {
    let mut env = empty_world(0.2);
    let mut steps = 0;
    loop {
        steps += 1;
        if env.steps == 120 {
            assert_eq!(env.global_time, 23.999999999999947);
        }
        let info = env.step(&Action::Brake);
        if info.outcome.is_terminal() {
            assert_eq!(info.outcome, Outcome::Timeout);
            break;
        }
    }
    assert_eq!(steps, 122);
    assert_eq!(env.robot.state.position, [0.0, -4.0]);
}

#[test]
fn goal_reached_within_robot_radius() {
    let mut env = empty_world(0.25);
    // 1 m/s straight up: the goal 8 m away is within 0.3 m after 31 steps (7.75 m).
    let mut outcome = Outcome::Nothing;
    while !outcome.is_terminal() {
        outcome = env.step(&Action::Velocity([0.0, 1.0])).outcome;
    }
    assert_eq!(outcome, Outcome::ReachGoal);
    assert_eq!(env.steps, 31);
}

#[test]
fn collision_uses_the_swept_segment() {
    // One human straight ahead, 2 m away; the robot jumps through it within one step.
    let scenario = Scenario {
        robot: crowdnav::scenario::AgentSpec {
            start: [0.0, -4.0],
            goal: [0.0, 4.0],
            radius: 0.3,
            v_pref: 1.0,
        },
        humans: vec![crowdnav::scenario::AgentSpec {
            start: [0.0, -2.0],
            goal: [0.0, -2.0],
            radius: 0.3,
            v_pref: 1.0,
        }],
    };
    let config = EnvConfig {
        time_step: 1.0,
        ..EnvConfig::default()
    };
    let mut env = Env::from_scenario(config, &scenario);
    // End point (0, 0) is 2 m past the human, but the segment passes through it.
    let info = env.step(&Action::Velocity([0.0, 4.0]));
    assert_eq!(info.outcome, Outcome::Collision);
    assert!(info.min_clearance < 0.0);

    // Braking in front of it: the clearance is 2 - 0.6 = 1.4 m.
    let mut env = Env::from_scenario(config, &scenario);
    let info = env.step(&Action::Brake);
    assert_eq!(info.outcome, Outcome::Nothing);
    assert!((info.min_clearance - 1.4).abs() < 1e-12);
}

#[test]
fn square_crossing_places_humans_on_opposite_sides() {
    let config = ScenarioConfig {
        crossing: Crossing::Square,
        ..ScenarioConfig::default()
    };
    for seed in 1000..1050 {
        let s = Scenario::generate(&config, seed).expect("fits");
        assert_eq!(s.humans.len(), 5);
        for (i, h) in s.humans.iter().enumerate() {
            assert!(h.start[0] * h.goal[0] <= 0.0, "seed {seed}: sides");
            for p in [h.start, h.goal] {
                assert!(p[0].abs() <= 5.0 && p[1].abs() <= 5.0);
            }
            for o in s.humans[..i].iter().chain(std::iter::once(&s.robot)) {
                let d = |a: [f64; 2], b: [f64; 2]| {
                    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
                };
                assert!(d(h.start, o.start) >= 0.8 && d(h.goal, o.goal) >= 0.8);
            }
        }
    }
}

#[test]
fn randomized_attributes_stay_in_range() {
    let config = ScenarioConfig {
        randomize_attributes: true,
        ..ScenarioConfig::default()
    };
    let s = Scenario::generate(&config, 1000).expect("fits");
    let fixed = Scenario::generate(&ScenarioConfig::default(), 1000).expect("fits");
    assert_ne!(s, fixed);
    for h in &s.humans {
        assert!((0.3..0.5).contains(&h.radius) && (0.5..1.5).contains(&h.v_pref));
    }
}

#[test]
fn case_range_is_checked() {
    let config = EnvConfig::default();
    assert!(Env::new(config, Phase::Test, 499).is_ok());
    assert!(Env::new(config, Phase::Test, 500).is_err());
    assert!(Env::new(config, Phase::Val, 100).is_err());
    assert!(Env::new(config, Phase::Train, 100_000).is_ok());
    let bad = EnvConfig {
        time_step: 0.0,
        ..config
    };
    assert!(Env::new(bad, Phase::Test, 0).is_err());
}

#[test]
fn overcrowded_scenario_is_an_error() {
    let config = ScenarioConfig {
        human_num: 200,
        ..ScenarioConfig::default()
    };
    assert!(Scenario::generate(&config, 1000).is_err());
}
