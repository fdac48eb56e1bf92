//! A robot state, goal or time step that cannot describe the step (a NaN or infinite field,
//! whether or not the robot's model reads it; a time step that is not positive) makes every
//! MPC controller brake with `BrakeReason::InvalidObservation`, and leaves nothing behind.

mod common;

use common::{standing, DT};
use problems::controller::{Action, BrakeReason, Decision, Human, Observation, RobotState};
use problems::fuzz::{set_observation_field, OBSERVATION_FIELDS};
use problems::registry::{self, Kind, Robot};

fn robot() -> RobotState {
    RobotState {
        position: [0.0, -4.0],
        velocity: [0.0, 0.4],
        heading: std::f64::consts::FRAC_PI_2,
        speed: 0.4,
        radius: 0.3,
        v_pref: 1.0,
    }
}

fn obs(humans: &[Human]) -> Observation<'_> {
    Observation {
        robot: robot(),
        goal: [0.0, 4.0],
        humans,
        time_step: DT,
    }
}

/// The observation with field `field` of the robot, the goal or the time step
/// ([`OBSERVATION_FIELDS`]) set to `value`.
fn spoiled(obs: Observation<'_>, field: usize, value: f64) -> Observation<'_> {
    let mut o = obs;
    set_observation_field(&mut o.robot, &mut o.goal, &mut o.time_step, field, value);
    o
}

fn assert_refused(d: &Decision, what: &str) {
    assert_eq!(d.action, Action::Brake, "{what}: {d:?}");
    assert!(d.solver_failed, "{what}");
    assert_eq!(
        d.brake_reason,
        Some(BrakeReason::InvalidObservation),
        "{what}"
    );
}

/// The two numbers of a planned input (NaN for a brake, which fails every comparison).
fn inputs(a: &Action) -> [f64; 2] {
    match *a {
        Action::Acceleration(u) | Action::Velocity(u) => u,
        Action::Unicycle { v, omega } => [v, omega],
        Action::Brake => [f64::NAN; 2],
    }
}

#[test]
fn every_non_finite_robot_field_brakes_every_controller() {
    let humans = [standing([0.5, -2.0])];
    for robot_model in [Robot::DoubleIntegrator, Robot::Unicycle] {
        for kind in Kind::ALL {
            let gamma = kind.uses_gamma().then_some(0.1);
            let mut c = registry::build(robot_model, kind, gamma).expect("controller");
            let good = c.act(&obs(&humans));
            assert_eq!(good.brake_reason, None, "{robot_model:?} {}", kind.name());
            for field in 0..OBSERVATION_FIELDS {
                for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let d = c.act(&spoiled(obs(&humans), field, value));
                    let what = format!("{robot_model:?} {}, field {field} = {value}", kind.name());
                    assert_refused(&d, &what);
                }
            }
        }
    }
}

#[test]
fn a_time_step_that_is_not_positive_brakes() {
    let humans = [standing([0.5, -2.0])];
    for robot_model in [Robot::DoubleIntegrator, Robot::Unicycle] {
        let mut c = registry::build(robot_model, Kind::Ours, Some(0.1)).expect("controller");
        for dt in [0.0, -0.0, -1e-9, -0.2] {
            let d = c.act(&spoiled(obs(&humans), 10, dt));
            assert_refused(&d, &format!("{robot_model:?}, time step {dt}"));
        }
        // The smallest and a large positive time step are accepted.
        for dt in [f64::MIN_POSITIVE, 50.0] {
            let d = c.act(&spoiled(obs(&humans), 10, dt));
            assert_ne!(
                d.brake_reason,
                Some(BrakeReason::InvalidObservation),
                "{robot_model:?}, time step {dt}"
            );
        }
    }
}

#[test]
fn a_refused_observation_leaves_the_controller_as_a_reset_one() {
    let humans = [standing([0.5, -2.0])];
    for robot_model in [Robot::DoubleIntegrator, Robot::Unicycle] {
        let mut c = registry::build(robot_model, Kind::Ours, Some(0.1)).expect("controller");
        let mut fresh = registry::build(robot_model, Kind::Ours, Some(0.1)).expect("controller");
        let first = c.act(&obs(&humans));
        assert_eq!(first.brake_reason, None);
        // A NaN in a field the model does not read (the unicycle's velocity, the double
        // integrator's heading) is refused like any other.
        let unread = if robot_model == Robot::Unicycle { 2 } else { 4 };
        assert_refused(&c.act(&spoiled(obs(&humans), unread, f64::NAN)), "unread");
        // The same plan as a new controller's, to rounding (the last digits may differ).
        let after = c.act(&obs(&humans));
        let reference = fresh.act(&obs(&humans));
        let (a, b) = (inputs(&after.action), inputs(&reference.action));
        assert!(
            (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
            "{robot_model:?}: {after:?} against {reference:?}"
        );
    }
}
