//! The double integrator's controller layer. The stall escape (`problems::escape`): a robot
//! at rest in the pocket between two humans who stand at their goals, the gap between them too
//! narrow to pass and its goal behind them, is at a local minimum of the MPC problem (the
//! geometry of test case 186 at gamma 0.08, where the robot waited until the time limit), and
//! the controller leaves it by solving from rollouts at other headings. And MPC-DC's distance
//! constraint at the current state, which the NLP has no row for.

mod common;

use common::{loaded_solver, standing, DT};
use ocp_runtime::{OcpSolver, SolveResult, SolveStatus, SqpSettings};
use problems::controller::{Action, BrakeReason, Controller, Human, Observation, RobotState};
use problems::double_integrator::{DiMpcDc, DiOurs};
use problems::escape::STALL_SPEED;
use problems::mpc::SolveHook;
use problems::registry::{self, Kind, Robot};
use std::sync::{Arc, Mutex};
use std::time::Duration;

const GOAL: [f64; 2] = [0.0, 4.0];
const START: [f64; 2] = [3.99, 0.34];
const GAMMA: f64 = 0.08;

/// Two humans standing 1.21 m apart (centre to centre) between the robot and its goal, where
/// the barriers need 1.27 m to let it through; three more parked far away.
fn humans() -> Vec<Human> {
    [[3.97, 0.98], [3.65, -0.19]]
        .into_iter()
        .map(standing)
        .chain(common::far_humans(3))
        .collect()
}

fn robot_at_rest() -> RobotState {
    robot_resting_at(START)
}

fn robot_resting_at(position: [f64; 2]) -> RobotState {
    RobotState {
        position,
        velocity: [0.0, 0.0],
        heading: std::f64::consts::FRAC_PI_2,
        speed: 0.0,
        radius: 0.3,
        v_pref: 1.0,
    }
}

#[test]
fn the_pocket_is_a_local_minimum_of_the_problem() {
    // The premise of the escape: the solver alone, from the plan to stay, plans to stay.
    let mut s = loaded_solver(
        DiOurs,
        registry::settings(),
        Robot::DoubleIntegrator,
        Kind::Ours,
        Some(GAMMA),
        GOAL,
        &[START[0], START[1], 0.0, 0.0],
        &humans(),
    );
    let lay = s.layout();
    s.set_warm_start_from_inputs(&vec![0.0; lay.horizon * lay.nu()])
        .expect("rest plan");
    let r = s.solve();
    assert!(r.status.is_ok(), "{:?}", r.status);
    let vmax = (1..=lay.horizon)
        .map(|k| s.state(k)[2].hypot(s.state(k)[3]))
        .fold(0.0, f64::max);
    assert!(vmax <= STALL_SPEED, "planned speed {vmax}");
}

#[test]
fn the_controller_leaves_the_pocket_around_the_humans() {
    let mut c =
        registry::build(Robot::DoubleIntegrator, Kind::Ours, Some(GAMMA)).expect("controller");
    let humans = humans();
    let mut robot = robot_at_rest();
    let dist_goal = |p: [f64; 2]| (p[0] - GOAL[0]).hypot(p[1] - GOAL[1]);
    let start = dist_goal(robot.position);
    for _ in 0..50 {
        let obs = Observation {
            robot,
            goal: GOAL,
            humans: &humans,
            time_step: DT,
        };
        let d = c.act(&obs);
        assert!(!d.solver_failed);
        let Action::Acceleration(a) = d.action else {
            panic!("not an acceleration: {:?}", d.action)
        };
        // The plant of `crowdnav` and of the model (exact zero-order hold).
        for (j, aj) in a.iter().enumerate() {
            robot.position[j] += robot.velocity[j] * DT + 0.5 * aj * DT * DT;
            robot.velocity[j] += aj * DT;
        }
        for h in &humans[..2] {
            let d = (robot.position[0] - h.position[0]).hypot(robot.position[1] - h.position[1]);
            assert!(d >= 0.6, "touched a human at {:?}", robot.position);
        }
    }
    // Out of the pocket and on the far side of the pair (10 s at 0.8 m/s is 8 m of travel).
    let end = dist_goal(robot.position);
    assert!(end < start - 2.0, "from {start} to {end} m of the goal");
}

/// MPC-DC imposes its distance constraint from the current state on (paper eq. 3): with a
/// human standing 0.825 m from the robot's centre, inside the 0.835 m the barrier keeps, the
/// NLP's rows (stages 1..N) are satisfiable by moving 0.02 m away in the first step, but the
/// paper's problem is not, and the controller brakes; at 0.90 m it drives.
#[test]
fn mpc_dc_brakes_when_the_current_state_violates_its_distance_constraint() {
    for (gap, fails) in [(0.825, true), (0.90, false)] {
        // In the open, away from the pocket's humans.
        let at = [0.0, -4.0];
        let humans: Vec<Human> = std::iter::once(standing([at[0], at[1] + gap]))
            .chain(common::far_humans(4))
            .collect();
        let obs = Observation {
            robot: robot_resting_at(at),
            goal: [at[0] + 4.0, at[1]],
            humans: &humans,
            time_step: DT,
        };
        let mut c =
            registry::build(Robot::DoubleIntegrator, Kind::MpcDc, None).expect("controller");
        let d = c.act(&obs);
        assert_eq!(d.solver_failed, fails, "gap {gap}: {d:?}");
        assert_eq!(matches!(d.action, Action::Brake), fails, "gap {gap}: {d:?}");
        let reason = fails.then_some(BrakeReason::DistanceViolated);
        assert_eq!(d.brake_reason, reason, "gap {gap}");
        // The premise: the NLP alone has a solution at both gaps.
        let mut s = loaded_solver(
            DiMpcDc,
            registry::settings(),
            Robot::DoubleIntegrator,
            Kind::MpcDc,
            None,
            obs.goal,
            &[at[0], at[1], 0.0, 0.0],
            &humans,
        );
        assert!(s.solve().status.is_ok(), "gap {gap}");
        assert_eq!(s.initial_distance().map(|h| h < 0.0), Some(fails));
    }
}

/// A robot driving at 0.8 m/s straight at a human 0.9 m ahead: MPC-D-CBF's hard barrier
/// cannot hold, the controller brakes, and it names the safety line that failed. The softened
/// controller drives on, and says that its penalty was not exact (a slack is active), while
/// in the open it is.
#[test]
fn a_failed_step_names_its_constraint_and_soft_steps_report_exactness() {
    let at = [0.0, -4.0];
    let humans: Vec<Human> = std::iter::once(standing([at[0], at[1] + 0.9]))
        .chain(common::far_humans(4))
        .collect();
    let mut robot = robot_resting_at(at);
    robot.velocity = [0.0, 0.8];
    let obs = Observation {
        robot,
        goal: [at[0], at[1] + 8.0],
        humans: &humans,
        time_step: DT,
    };
    // Without the time budget, so that the verdict does not depend on the machine's speed.
    let unbudgeted = SqpSettings {
        max_time: None,
        ..registry::settings_for_kind(Kind::MpcDcbf, registry::settings())
    };
    let mut hard = registry::build_tuned(
        Robot::DoubleIntegrator,
        Kind::MpcDcbf,
        Some(GAMMA),
        &[],
        unbudgeted,
    )
    .expect("controller");
    let d = hard.act(&obs);
    assert_eq!(d.brake_reason, Some(BrakeReason::NoUsablePlan), "{d:?}");
    let why = hard.failure().expect("a failed solve names a constraint");
    assert!(
        why.starts_with("`dcbf(h, gamma)` for obstacle 0 at stage "),
        "{why}"
    );
    assert_eq!(hard.penalty_exact(), None);
    let mut soft =
        registry::build(Robot::DoubleIntegrator, Kind::Ours, Some(GAMMA)).expect("controller");
    let d = soft.act(&obs);
    assert!(!d.solver_failed, "{d:?}");
    assert_eq!(soft.failure(), None);
    assert_eq!(soft.penalty_exact(), Some(false));
    let open: Vec<Human> = common::far_humans(5).collect();
    let d = soft.act(&Observation {
        humans: &open,
        ..obs
    });
    assert!(!d.solver_failed, "{d:?}");
    assert_eq!(soft.penalty_exact(), Some(true));
}

/// What a hook saw of one solve: the data, the starting point, and the outcome.
struct Seen {
    x0: Vec<f64>,
    p: Vec<f64>,
    obstacles: Vec<Vec<f64>>,
    /// The warm start, `None` when cold.
    start: Option<Start>,
    status: SolveStatus,
    u0: Vec<f64>,
}

/// A warm start as the bench records it: primal point, multipliers, bound multipliers per
/// variable.
struct Start {
    z: Vec<f64>,
    lam: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

struct Recorder {
    log: Arc<Mutex<Vec<Seen>>>,
}

impl SolveHook<DiOurs> for Recorder {
    fn before_solve(&mut self, s: &OcpSolver<DiOurs>) {
        let lay = s.layout();
        let nlp = s.nlp();
        let start = s.is_warm().then(|| Start {
            z: s.primal().to_vec(),
            lam: s.multipliers().to_vec(),
            lower: s.lower_bound_multipliers().to_vec(),
            upper: s.upper_bound_multipliers().to_vec(),
        });
        let obstacles = (0..=lay.horizon)
            .flat_map(|k| (0..lay.obstacles).map(move |i| (k, i)))
            .map(|(k, i)| nlp.obstacle(k, i).to_vec())
            .collect();
        self.log.lock().unwrap().push(Seen {
            x0: nlp.initial_state().to_vec(),
            p: nlp.params().to_vec(),
            obstacles,
            start,
            status: SolveStatus::InvalidInput,
            u0: Vec::new(),
        });
    }

    fn after_solve(&mut self, s: &OcpSolver<DiOurs>, r: &SolveResult, _: Duration) {
        let mut log = self.log.lock().unwrap();
        let seen = log.last_mut().expect("before_solve came first");
        seen.status = r.status;
        seen.u0 = s.input(0).to_vec();
    }
}

/// The hook sees every solve of a step, the stall escape's included (the pocket's first plan
/// stalls, so the step makes more than one), and what it sees is enough to replay each solve
/// in a fresh solver to the same status and first input.
#[test]
fn the_solve_hook_sees_every_solve_and_each_one_replays() {
    let log = Arc::new(Mutex::new(Vec::new()));
    let settings = registry::settings_for_kind(Kind::Ours, registry::settings());
    let setup = registry::Setup::new(
        Robot::DoubleIntegrator,
        Kind::Ours,
        Some(GAMMA),
        &[],
        settings,
    )
    .expect("setup");
    let recorder = Recorder {
        log: Arc::clone(&log),
    };
    let mut c = setup
        .controller(DiOurs)
        .expect("controller")
        .with_hook(Box::new(recorder));
    let humans = humans();
    let obs = Observation {
        robot: robot_at_rest(),
        goal: GOAL,
        humans: &humans,
        time_step: DT,
    };
    for _ in 0..2 {
        assert!(!c.act(&obs).solver_failed);
    }
    let log = log.lock().unwrap();
    assert!(log.len() > 2, "{} solves in two steps", log.len());
    assert!(
        log[0].start.is_none(),
        "the first solve of the episode starts cold"
    );
    let mut s = OcpSolver::new(DiOurs, settings).expect("solver");
    let lay = s.layout();
    for (j, seen) in log.iter().enumerate() {
        s.set_initial_state(&seen.x0).unwrap();
        s.set_params(&seen.p).unwrap();
        for (n, o) in seen.obstacles.iter().enumerate() {
            s.set_obstacle(n / lay.obstacles, n % lay.obstacles, o)
                .unwrap();
        }
        match &seen.start {
            None => s.reset_warm_start(),
            Some(w) => {
                s.set_warm_start(&w.z, Some(&w.lam)).unwrap();
                s.set_bound_multipliers(&w.lower, &w.upper).unwrap();
            }
        }
        let r = s.solve();
        assert_eq!(r.status, seen.status, "solve {j}");
        assert_eq!(s.input(0), &seen.u0[..], "solve {j}");
    }
}
