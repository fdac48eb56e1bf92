//! The unicycle controller's ways out of a stall or a brake (`problems::mpc`): the rest escape
//! (a robot at rest facing away from its goal is a local minimum of the MPC problem, and the
//! controller leaves it by turning), and the rollout of a plan stopped by the iteration limit.

mod common;

use common::DT;
use ocp_runtime::{OcpModel, OcpSolver, SqpSettings};
use problems::controller::{Action, Human, Observation, RobotState};
use problems::mpc::turn_toward;
use problems::registry::{self, Kind, Robot};
use problems::unicycle::UniOurs;

const GOAL: [f64; 2] = [4.0, 0.0];

/// Five humans parked far away, where no barrier binds.
fn far_humans() -> Vec<Human> {
    common::far_humans(5).collect()
}

/// At the origin, at rest, facing away from the goal (heading pi).
fn robot_facing_away() -> RobotState {
    RobotState {
        position: [0.0, 0.0],
        velocity: [0.0, 0.0],
        heading: std::f64::consts::PI,
        speed: 0.0,
        radius: 0.3,
        v_pref: 1.0,
    }
}

/// The solver of `kind` (gamma 0.1, the tables' tuning) at `x0` with `goal` and the far humans
/// at every stage, as the controller would load it.
fn solver_among_far_humans<M: OcpModel>(
    model: M,
    kind: Kind,
    settings: SqpSettings,
    goal: [f64; 2],
    x0: [f64; 3],
) -> OcpSolver<M> {
    let humans = far_humans();
    common::loaded_solver(
        model,
        settings,
        Robot::Unicycle,
        kind,
        Some(0.1),
        goal,
        &x0,
        &humans,
    )
}

#[test]
fn rest_facing_away_is_a_local_minimum_of_the_problem() {
    // The premise of the escape: the solver alone, from its cold start, plans to stay.
    let x0 = [0.0, 0.0, std::f64::consts::PI];
    let mut s = solver_among_far_humans(UniOurs, Kind::Ours, registry::settings(), GOAL, x0);
    let lay = s.layout();
    let r = s.solve();
    assert!(r.status.is_ok(), "{:?}", r.status);
    let vmax = (0..lay.horizon).map(|k| s.input(k)[0]).fold(0.0, f64::max);
    assert!(vmax <= 1e-3, "planned speed {vmax}");
}

#[test]
fn the_controller_turns_toward_the_goal_instead_of_resting() {
    let mut c = registry::build(Robot::Unicycle, Kind::Ours, Some(0.1)).expect("controller");
    let humans = far_humans();
    let mut robot = robot_facing_away();
    let mut turned = 0.0;
    for _ in 0..15 {
        let obs = Observation {
            robot,
            goal: GOAL,
            humans: &humans,
            time_step: DT,
        };
        let d = c.act(&obs);
        assert!(!d.solver_failed);
        let Action::Unicycle { v, omega } = d.action else {
            panic!("not a unicycle action: {:?}", d.action)
        };
        // The plant of `crowdnav` and of the model (move along the pre-step heading).
        robot.velocity = [v * robot.heading.cos(), v * robot.heading.sin()];
        robot.position[0] += robot.velocity[0] * DT;
        robot.position[1] += robot.velocity[1] * DT;
        robot.heading += omega * DT;
        robot.speed = v;
        turned += omega * DT;
    }
    assert!(turned.abs() > 2.5, "turned by {turned} rad");
    assert!(
        robot.position[0] > 0.5,
        "did not head for the goal: {:?}",
        robot.position
    );
}

#[test]
fn turn_toward_turns_at_the_limit_then_drives() {
    let (w_lim, v_max) = (1.6, 1.0);
    let mut u = vec![0.0; 20];
    turn_toward(
        &[0.0, 0.0, std::f64::consts::PI],
        GOAL,
        DT,
        w_lim,
        v_max,
        &mut u,
    );
    let (v, w): (Vec<f64>, Vec<f64>) = u.chunks(2).map(|c| (c[0], c[1])).unzip();
    // Pi to turn at 0.32 rad per step: 9 full-rate steps, then the rest of it.
    assert!(w.iter().all(|w| w.abs() <= w_lim + 1e-12));
    assert!((w[0].abs() - w_lim).abs() < 1e-12);
    let total: f64 = w.iter().sum::<f64>() * DT;
    assert!((total.abs() - std::f64::consts::PI).abs() < 1e-9, "{total}");
    // No driving while the goal is more than 90 degrees off, full speed once aligned.
    assert_eq!(v[0], 0.0);
    assert!((v[9] - v_max).abs() < 1e-9, "{v:?}");
}

/// A solve stopped by the iteration limit before any of its iterates is feasible is not
/// applied as it is; its inputs, rolled out through the exact dynamics, are a feasible plan of
/// the soft controller, and the robot follows it instead of braking. One SQP iteration on the
/// unicycle's nonlinear dynamics, the goal off to the left: from the cold start (a rollout,
/// feasible) the solver falls back to that start; from the previous plan shifted to a robot
/// that turned less than planned (its first dynamics row violated) no iterate is feasible.
#[test]
fn an_iteration_limited_plan_is_applied_after_its_rollout() {
    let goal = [1.0, 3.0];
    let st = SqpSettings {
        max_iter: 1,
        ..registry::settings()
    };
    let (x_a, x_b) = ([0.0, 0.0, 0.0], [0.0, 0.0, -0.2]);
    // The premise, on the solver alone.
    let model = problems::unicycle::UniScmpcCbf;
    let mut s = solver_among_far_humans(model, Kind::ScmpcCbf, st, goal, x_a);
    let r = s.solve();
    assert_eq!(r.status, ocp_runtime::SolveStatus::MaxIterations);
    assert!(r.kkt.feasibility <= 1e-6, "the cold start: {:?}", r.kkt);
    assert!(r.best_feasible_iterate, "{r:?}");
    s.shift_warm_start();
    s.set_initial_state(&x_b).expect("state");
    let r = s.solve();
    assert_eq!(r.status, ocp_runtime::SolveStatus::MaxIterations);
    assert!(r.kkt.feasibility > 1e-6, "{:?}", r.kkt);
    assert!(!r.best_feasible_iterate, "{r:?}");
    // The controller, through the same two steps.
    let mut c = registry::build_tuned(Robot::Unicycle, Kind::ScmpcCbf, Some(0.1), &[], st)
        .expect("controller");
    let humans = far_humans();
    let mut robot = robot_facing_away();
    for x in [x_a, x_b] {
        robot.heading = x[2];
        let obs = Observation {
            robot,
            goal,
            humans: &humans,
            time_step: DT,
        };
        let d = c.act(&obs);
        assert!(!d.solver_failed, "{d:?}");
        match d.action {
            Action::Unicycle { v, omega } => assert!(v > 0.0 && omega > 0.0, "{v} {omega}"),
            a => panic!("unexpected action {a:?}"),
        }
    }
}
