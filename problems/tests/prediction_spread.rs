//! The controller plans around the humans' spread discs (`problems::prediction`): MPC-DC's
//! hard distance rows keep the planned states outside the predicted disc of a walking human
//! grown by the spread, and without the spread the same plan enters that grown disc.

mod common;

use common::DT;
use problems::controller::{Controller, Human, Observation, RobotState};
use problems::double_integrator::DiMpcDc;
use problems::mpc::{MpcController, RobotMap, SetupError};
use problems::prediction::predict;
use problems::registry::{self, Kind, Robot, DC_MARGIN, ROBOT_RADIUS, SAMPLING_MARGIN};

const SPREAD: f64 = 0.25;

fn controller(spread: f64) -> Result<MpcController<DiMpcDc>, SetupError> {
    let tuning = registry::tuning(Robot::DoubleIntegrator, Kind::MpcDc, None).expect("tuning");
    MpcController::new(
        "MPC-DC",
        RobotMap::DoubleIntegrator,
        DiMpcDc,
        registry::settings(),
        &tuning,
    )?
    .with_prediction_spread(spread)
}

/// A human walking east at 1 m/s who crosses the robot's path 1.6 m ahead in 2 s (the end of
/// the horizon), first, and four more parked far away.
fn humans() -> Vec<Human> {
    let walker = Human {
        position: [-2.0, 1.6],
        velocity: [1.0, 0.0],
        radius: 0.3,
    };
    std::iter::once(walker)
        .chain(common::far_humans(4))
        .collect()
}

/// The robot at the origin driving north at 0.8 m/s toward its goal 8 m ahead, among `humans`.
fn observation(humans: &[Human]) -> Observation<'_> {
    Observation {
        robot: RobotState {
            position: [0.0, 0.0],
            velocity: [0.0, 0.8],
            heading: std::f64::consts::FRAC_PI_2,
            speed: 0.8,
            radius: 0.3,
            v_pref: 1.0,
        },
        goal: [0.0, 8.0],
        humans,
        time_step: DT,
    }
}

/// The smallest clearance of the planned states `k = 1..N` from the walker's disc spread by
/// `SPREAD`, beyond what MPC-DC's barrier keeps (robot radius, inter-sample margin, margin).
fn clearance_from_spread_disc(c: &MpcController<DiMpcDc>, walker: &Human) -> f64 {
    let horizon = c.solver().layout().horizon;
    (1..=horizon)
        .map(|k| {
            let x = c.solver().state(k);
            let o = predict(walker, k, DT, SPREAD);
            (x[0] - o[0]).hypot(x[1] - o[1]) - (o[2] + ROBOT_RADIUS + SAMPLING_MARGIN + DC_MARGIN)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_plan_keeps_out_of_the_spread_disc_only_with_the_spread() {
    let humans = humans();
    let obs = observation(&humans);
    let mut with = controller(SPREAD).expect("controller");
    let d = with.act(&obs);
    assert!(!d.solver_failed, "{d:?}");
    let kept = clearance_from_spread_disc(&with, &humans[0]);
    assert!(kept >= -1e-6, "clearance {kept} with the spread");

    let mut without = controller(0.0).expect("controller");
    let d = without.act(&obs);
    assert!(!d.solver_failed, "{d:?}");
    let entered = clearance_from_spread_disc(&without, &humans[0]);
    assert!(entered < -0.05, "clearance {entered} without the spread");
}

#[test]
fn a_negative_or_non_finite_spread_is_refused() {
    for bad in [-0.01, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(controller(bad), Err(SetupError::BadSpread(_))),
            "{bad}"
        );
    }
}

/// The registry's controllers predict with [`registry::PREDICTION_SPREAD`] unless `spread` is
/// overridden: the default and an explicit override to that value act alike, and no spread
/// acts otherwise.
#[test]
fn the_registry_builds_its_controllers_with_the_spread() {
    let humans = humans();
    let obs = observation(&humans);
    let first_input = |overrides: &[(String, f64)]| {
        let mut c = registry::build_tuned(
            Robot::DoubleIntegrator,
            Kind::MpcDc,
            None,
            overrides,
            registry::settings(),
        )
        .expect("controller");
        c.act(&obs).action
    };
    let spread = |v: f64| vec![("spread".to_string(), v)];
    let default = first_input(&[]);
    assert_eq!(default, first_input(&spread(registry::PREDICTION_SPREAD)));
    assert_ne!(default, first_input(&spread(0.0)));
}
