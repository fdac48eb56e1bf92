//! The per-phase timers on whole solves ([`crate::SqpSettings::timers`]): off they never read
//! the clock, on they account for the work of every phase within the solve time.

use crate::test_common as common;

use crate::timers::tests::reads;
use crate::{OcpSolver, Phase, PhaseTimes, SolveResult, SolveStatus, SqpSettings};
use common::{crowd, human_ahead, set_crowd, step, Di, Kind};
use std::time::Duration;

/// Eight closed-loop steps of the crowd, the first one cold; the result of each solve.
fn closed_loop(settings: SqpSettings) -> Vec<SolveResult> {
    let mut s = OcpSolver::new(Di(Kind::Ours), settings).unwrap();
    s.set_params(&Di(Kind::Ours).params([6.0, 0.0], 0.1))
        .unwrap();
    let people = crowd();
    let mut x = [0.0; 4];
    (0..8)
        .map(|t| {
            s.set_initial_state(&x).unwrap();
            set_crowd(&mut s, &people, t as f64 * 0.2, 0.2);
            let r = s.solve();
            assert!(r.status.is_ok(), "{r:?}");
            x = step(&x, s.input(0), 0.2);
            s.shift_warm_start();
            r
        })
        .collect()
}

fn timers(on: bool) -> SqpSettings {
    SqpSettings::builder().timers(on).build().unwrap()
}

#[test]
fn timers_off_never_read_the_clock_and_leave_every_phase_zero() {
    let before = reads();
    for r in closed_loop(timers(false)) {
        assert_eq!(r.phases, PhaseTimes::default(), "{r:?}");
    }
    assert_eq!(reads(), before, "the timers read the clock while off");
}

#[test]
fn timers_on_count_every_phase_within_the_solve_time() {
    let results = closed_loop(timers(true));
    for r in &results {
        let t = &r.phases;
        assert!(
            t.total() <= r.solve_time,
            "{t:?} against {:?}",
            r.solve_time
        );
        // Half the solve at least: the phases cover the solve, not a part of it.
        assert!(
            t.total() * 2 >= r.solve_time,
            "{t:?} against {:?}",
            r.solve_time
        );
        for p in [
            Phase::Functions,
            Phase::Jacobian,
            Phase::Hessian,
            Phase::Assembly,
        ] {
            assert!(t.time(p) > Duration::ZERO, "{p:?} {t:?}");
        }
        assert_eq!(t.count(Phase::Hessian), r.sqp_iterations, "{r:?}");
        assert_eq!(t.count(Phase::GuessedQp), r.guessed_qps, "{r:?}");
        assert_eq!(t.count(Phase::ElasticQp), r.elastic_iterations, "{r:?}");
        let attempts = t.count(Phase::GuessedQp) + t.count(Phase::FailedGuess);
        // Every normal QP is guessed first (an iteration forced into the elastic QP has none).
        let normal = r.sqp_iterations - r.elastic_iterations;
        assert!(attempts >= normal + r.soc_iterations, "{r:?}");
        assert!(attempts <= r.sqp_iterations + r.soc_iterations, "{r:?}");
        assert_eq!(t.count(Phase::Restarts), 0);
    }
    // The cold first solve has no multipliers to guess from: its QPs go to Clarabel.
    let cold = &results[0].phases;
    assert!(cold.count(Phase::BackendQp) > 0, "{cold:?}");
    assert!(cold.time(Phase::BackendQp) > Duration::ZERO, "{cold:?}");
    assert!(results.iter().any(|r| r.phases.count(Phase::GuessedQp) > 0));
}

/// A hard CBF that cannot be met (a human right ahead of a robot at 1 m/s), solved cold: the
/// four restarts of the multistart are charged to `Restarts` whole.
#[test]
fn timers_charge_the_whole_multistart_to_restarts() {
    let settings = timers(true);
    let mut s = human_ahead(Kind::Dcbf, settings);
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Infeasible, "{r:?}");
    let t = &r.phases;
    assert_eq!(t.count(Phase::Restarts), r.restarts, "{r:?}");
    assert!(
        r.restarts > 0 && t.time(Phase::Restarts) > Duration::ZERO,
        "{t:?}"
    );
    // The first start's iterations alone are counted by phase.
    assert!(t.count(Phase::Hessian) < r.sqp_iterations, "{r:?}");
    assert!(t.count(Phase::ElasticQp) > 0, "{t:?}");
    assert!(t.total() <= r.solve_time);
}
