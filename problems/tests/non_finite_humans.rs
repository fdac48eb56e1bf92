//! A human whose position, velocity or radius is NaN or infinite makes the MPC controllers
//! brake with that reason, whether the humans fit the model's obstacle slots or the nearest
//! ones are selected.

mod common;

use common::{far_humans, standing, DT};
use problems::controller::{Action, BrakeReason, Human, Observation, RobotState};
use problems::registry::{self, Kind, Robot};

fn robot() -> RobotState {
    RobotState {
        position: [0.0, -4.0],
        velocity: [0.0, 0.0],
        heading: std::f64::consts::FRAC_PI_2,
        speed: 0.0,
        radius: 0.3,
        v_pref: 1.0,
    }
}

/// `n` humans: one standing 2 m ahead of the robot, the rest far away.
fn crowd(n: usize) -> Vec<Human> {
    std::iter::once(standing([0.5, -2.0]))
        .chain(far_humans(n - 1))
        .collect()
}

/// The robot at rest, its goal 8 m ahead, among `humans`.
fn obs(humans: &[Human]) -> Observation<'_> {
    Observation {
        robot: robot(),
        goal: [0.0, 4.0],
        humans,
        time_step: DT,
    }
}

/// Each way of spoiling one human: a field set to `value`.
fn spoiled(h: Human, field: usize, value: f64) -> Human {
    let mut h = h;
    match field {
        0 => h.position[0] = value,
        1 => h.position[1] = value,
        2 => h.velocity[0] = value,
        3 => h.velocity[1] = value,
        _ => h.radius = value,
    }
    h
}

#[test]
fn a_non_finite_human_brakes_with_its_index_for_any_number_of_humans() {
    for robot_model in [Robot::DoubleIntegrator, Robot::Unicycle] {
        // 5 humans fill the model's obstacle slots; with 6 and 9 the nearest 5 are kept.
        for n in [3, 5, 6, 9] {
            let mut c = registry::build(robot_model, Kind::Ours, Some(0.1)).expect("controller");
            let good = crowd(n);
            let d = c.act(&obs(&good));
            assert!(
                !d.solver_failed,
                "{robot_model:?}, {n} finite humans: {d:?}"
            );
            assert_eq!(d.brake_reason, None);
            // The farthest human is the one a selection of the nearest would drop.
            let last = n - 1;
            for field in 0..5 {
                for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut humans = good.clone();
                    humans[last] = spoiled(humans[last], field, value);
                    let d = c.act(&obs(&humans));
                    let what = format!("{robot_model:?}, {n} humans, field {field} = {value}");
                    assert_eq!(d.action, Action::Brake, "{what}: {d:?}");
                    assert!(d.solver_failed, "{what}");
                    assert_eq!(
                        d.brake_reason,
                        Some(BrakeReason::NonFiniteHuman(last)),
                        "{what}"
                    );
                }
            }
        }
    }
}
