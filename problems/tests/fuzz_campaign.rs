//! The short form of the fuzz campaign (`problems::fuzz`, long form: the `fuzz` binary): every
//! registry MPC controller of each robot on every scene kind, 5000 calls per robot, seeded.
//! No call may panic, return a non-finite or out-of-bounds action, answer a spoiled or a
//! valid observation wrongly, or keep anything from a refused call. Budget overruns are not
//! asserted: they depend on the machine (`docs/validation.md` has the long campaign's).

use problems::fuzz::{Campaign, Report};
use problems::registry::Robot;

const SEED: u64 = 20261218;
const CALLS_PER_ROBOT: usize = 5000;

fn run(robot: Robot) -> Report {
    Campaign::new(SEED, &[robot])
        .expect("the registry's controllers build")
        .run(CALLS_PER_ROBOT)
        .expect("the registry's controllers build")
}

fn assert_clean(robot: Robot, r: &Report) {
    let first = r.findings.first();
    assert!(first.is_none(), "{robot:?}: first finding {first:#?}");
    for (scene, t) in &r.by_scene {
        let what = format!("{robot:?}, {}: {t:?}", scene.name());
        assert!(t.calls > 0, "{what}");
        assert_eq!(t.panics, 0, "{what}");
        assert_eq!(t.non_finite, 0, "{what}");
        assert_eq!(t.bound_violations, 0, "{what}");
        assert_eq!(t.wrong_answers, 0, "{what}");
        assert_eq!(t.not_recovered, 0, "{what}");
    }
    let t = r.total();
    assert!(t.calls >= CALLS_PER_ROBOT, "{t:?}");
    // The expected-answer and recovery checks ran.
    assert!(t.spoiled > CALLS_PER_ROBOT / 5, "{t:?}");
    assert!(t.recovery_checks > 0, "{t:?}");
}

#[test]
fn the_double_integrator_controllers_survive_every_scene_kind() {
    let r = run(Robot::DoubleIntegrator);
    assert_clean(Robot::DoubleIntegrator, &r);
}

#[test]
fn the_unicycle_controllers_survive_every_scene_kind() {
    let r = run(Robot::Unicycle);
    assert_clean(Robot::Unicycle, &r);
}
