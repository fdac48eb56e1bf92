//! Heap allocations per solve, counted by a global allocator of the unit-test binary. Unit
//! tests, because the convexification and the QP assembly are internal.

use crate::convexify::Convexifier;
use crate::qp::{QpAssembly, QpBackend};
use crate::test_common as common;
use crate::{ClarabelQp, Nlp, OcpNlp, OcpSolver, SqpSettings, StructuredCounts};
use common::{crowd, human_ahead, human_ahead_with, set_crowd, step, Di, Kind};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts allocations of the current thread while switched on (tests run in parallel).
struct Counting;
thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    if ON.with(|o| o.get()) {
        COUNT.with(|c| c.set(c.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    COUNT.with(|c| c.set(0));
    ON.with(|o| o.set(true));
    let r = f();
    ON.with(|o| o.set(false));
    (r, COUNT.with(|c| c.get()))
}

/// Evaluation, convexification and QP assembly never allocate.
#[test]
fn evaluation_and_assembly_do_not_allocate() {
    let mut nlp = OcpNlp::new(Di(Kind::Ours)).unwrap();
    nlp.set_initial_state(&[0.0, 0.0, 0.5, 0.0]).unwrap();
    nlp.set_params(&Di(Kind::Ours).params([6.0, 0.0], 0.1))
        .unwrap();
    for k in 0..=common::N {
        for i in 0..common::M {
            nlp.set_obstacle(k, i, &[2.0 + i as f64, 0.5, 0.3]).unwrap();
        }
    }
    let sh = nlp.shape().clone();
    let (n, m) = (sh.n, sh.m());
    let mut conv = Convexifier::new(&sh);
    let (pc, pr) = conv.upper_pattern(0);
    let (mut asm, _, _) = QpAssembly::new(&sh, &pc, &pr);
    let mut z = vec![0.0; n];
    let (mut g, mut c) = (vec![0.0; n], vec![0.0; m]);
    let mut jac = vec![0.0; sh.jacobian.nnz()];
    let mut hess = vec![0.0; sh.hessian.nnz()];
    let mut pv = vec![0.0; pr.len()];
    let lam = vec![0.5; m];
    let (mut lo, mut up) = (
        vec![0.0; sh.lower_bounded.len()],
        vec![0.0; sh.upper_bounded.len()],
    );
    let (_, count) = counted(|| {
        for _ in 0..10 {
            nlp.initial_guess(&mut z);
            nlp.bounds(&mut lo, &mut up);
            let f = nlp.objective(&z);
            nlp.gradient(&z, &mut g);
            nlp.constraints(&z, &mut c);
            nlp.jacobian(&z, &mut jac);
            nlp.hessian(&z, 1.0, &lam, &mut hess);
            conv.convexify(&hess, 1e-4, &mut pv);
            asm.fill(&z, &c, &jac, &lo, &up);
            asm.fill_elastic(&z, &g, &c, &jac, &lo, &up, 1e3);
            assert!(f.is_finite());
        }
    });
    assert_eq!(count, 0);
}

/// QPs the structured backends of `s` have handed to Clarabel, and answered themselves, so
/// far.
fn structured(s: &OcpSolver<Di>) -> [usize; 2] {
    let backends = s.sqp().backends();
    let sum = |f: fn(StructuredCounts) -> usize| backends.iter().map(|b| f(b.counts())).sum();
    [sum(|c| c.fallback), sum(|c| c.riccati)]
}

/// What the counted solves of a test did: QPs, guessed QPs, backend QPs, allocations, and the
/// change of `marker` (counts of the backend's own, zero for one without).
type Counts = (usize, usize, usize, usize, [usize; 2]);

/// The change of a marker's counts.
fn delta(before: [usize; 2], after: [usize; 2]) -> [usize; 2] {
    [after[0] - before[0], after[1] - before[1]]
}

/// Ten warm solves of a robot crossing the crowd, after two of warm-up (the QP solvers are
/// created at the first QP), counted.
fn crowd_solves<B: QpBackend>(
    s: &mut OcpSolver<Di, B>,
    marker: fn(&OcpSolver<Di, B>) -> [usize; 2],
) -> Counts {
    s.set_params(&Di(Kind::Ours).params([6.0, 0.0], 0.1))
        .unwrap();
    let people = crowd();
    let mut x = [0.0; 4];
    let run = |s: &mut OcpSolver<Di, B>, t: usize, x: &mut [f64; 4]| {
        s.set_initial_state(x).unwrap();
        set_crowd(s, &people, t as f64 * 0.2, 0.2);
        let r = s.solve();
        assert!(r.status.is_ok(), "{r:?}");
        *x = step(x, s.input(0), 0.2);
        s.shift_warm_start();
        let qps = r.sqp_iterations + r.elastic_iterations + r.soc_iterations;
        (qps, r.guessed_qps, r.backend_qps)
    };
    for t in 0..2 {
        run(s, t, &mut x);
    }
    let mark = marker(s);
    let (mut qps, mut guessed, mut backend) = (0, 0, 0);
    let (_, count) = counted(|| {
        for t in 2..12 {
            let (q, g, b) = run(s, t, &mut x);
            qps += q;
            guessed += g;
            backend += b;
        }
    });
    println!("allocations over 10 solves ({qps} QPs, {guessed} guessed): {count}");
    assert!(
        guessed > 0,
        "no QP was answered from its guessed active set"
    );
    (qps, guessed, backend, count, delta(mark, marker(s)))
}

/// Whole solves with Clarabel alone. Clarabel 0.11 allocates exactly once per `solve()`: its
/// internal timer tree (`InnerTimer::reset` clears a `HashMap` of sub-timers, dropping the
/// nested maps that the next `start` re-creates). Everything else is allocation-free, the QPs
/// answered from a guessed active set included, so the count must equal the number of QPs
/// that went to Clarabel (`SolveResult::backend_qps`).
#[test]
fn repeated_solves_allocation_count() {
    let mut s = OcpSolver::<_, ClarabelQp>::with_backend(
        Di(Kind::Ours),
        SqpSettings::default(),
        &Default::default(),
    )
    .unwrap();
    let (qps, guessed, backend, count, _) = crowd_solves(&mut s, |_| [0; 2]);
    assert_eq!(
        count, backend,
        "{count} allocations over {qps} QPs, {guessed} guessed, {backend} to Clarabel"
    );
}

/// The same solves with the default, structured backend: only the QPs it hands to Clarabel
/// allocate (once each).
#[test]
fn repeated_solves_allocation_count_structured() {
    let mut s = OcpSolver::new(Di(Kind::Ours), SqpSettings::default()).unwrap();
    let (qps, guessed, backend, count, [fallback, riccati]) = crowd_solves(&mut s, structured);
    assert!(
        riccati > 0,
        "no QP was answered by the Riccati interior point"
    );
    assert_eq!(
        count, fallback,
        "{count} allocations over {qps} QPs, {guessed} guessed, {backend} to the backend, \
         {fallback} of them to Clarabel"
    );
}

/// Three cold solves of an infeasible hard CBF (a human right ahead of a robot moving at
/// 1 m/s), after two of warm-up: the first start and the four restarts of the multistart end
/// `Infeasible`, and the verdict's iterate is restored; counted.
fn infeasible_solves<B: QpBackend>(
    s: &mut OcpSolver<Di, B>,
    marker: fn(&OcpSolver<Di, B>) -> [usize; 2],
) -> Counts {
    let run = |s: &mut OcpSolver<Di, B>| {
        s.reset_warm_start();
        let r = s.solve();
        assert_eq!(r.status, crate::SolveStatus::Infeasible, "{r:?}");
        assert_eq!(r.restarts, 4);
        let qps = r.sqp_iterations + r.elastic_iterations + r.soc_iterations;
        (qps, r.guessed_qps, r.backend_qps)
    };
    for _ in 0..2 {
        run(s);
    }
    let mark = marker(s);
    let (mut qps, mut guessed, mut backend) = (0, 0, 0);
    let (_, count) = counted(|| {
        for _ in 0..3 {
            let (q, g, b) = run(s);
            qps += q;
            guessed += g;
            backend += b;
        }
    });
    println!("allocations over 3 infeasible solves ({qps} QPs, {guessed} guessed): {count}");
    (qps, guessed, backend, count, delta(mark, marker(s)))
}

/// The infeasible solves with Clarabel alone allocate nothing but Clarabel's one allocation per
/// QP (`SolveResult::backend_qps`).
#[test]
fn multistart_allocation_count() {
    let mut s =
        human_ahead_with::<ClarabelQp>(Kind::Dcbf, SqpSettings::default(), &Default::default());
    let (qps, guessed, backend, count, _) = infeasible_solves(&mut s, |_| [0; 2]);
    assert_eq!(
        count, backend,
        "{count} allocations over {qps} QPs, {guessed} guessed, {backend} to Clarabel"
    );
}

/// The infeasible solves with the default, structured backend allocate once per QP it hands to
/// Clarabel (the elastic QPs among them).
#[test]
fn multistart_allocation_count_structured() {
    let mut s = human_ahead(Kind::Dcbf, SqpSettings::default());
    let (qps, guessed, backend, count, [fallback, _]) = infeasible_solves(&mut s, structured);
    assert_eq!(
        count, fallback,
        "{count} allocations over {qps} QPs, {guessed} guessed, {backend} to the backend, \
         {fallback} of them to Clarabel"
    );
}

/// Once created, the structured QP backend's interior point allocates nothing per solve, on
/// the normal QPs and on the elastic QPs (soft rows and elastic pairs).
#[test]
fn structured_qp_solves_do_not_allocate() {
    use crate::qp::{QpBackend, QpStatus};
    use crate::structured::tests::{elastic_qps, qps, request};
    use crate::{StructuredQp, StructuredSettings};
    let settings = StructuredSettings {
        elastic: true,
        ..Default::default()
    };
    let normal = qps(Kind::Ours, 3.0, 0.05, 5);
    let elastic = elastic_qps(Kind::Ours, 0.9, 0.05, 5, 10.0);
    for (s, data) in [normal, elastic] {
        let mut qp = StructuredQp::create(s, request(), &settings);
        let (solved, allocations) = counted(|| {
            let mut solved = 0;
            for d in &data {
                if qp.solve(&d.p, &d.q, &d.a, &d.b) == QpStatus::Solved {
                    solved += 1;
                }
            }
            solved
        });
        assert_eq!(qp.counts().fallback, 0, "a solve went to Clarabel");
        assert!(
            solved >= data.len() / 2,
            "{solved} of {} solved",
            data.len()
        );
        assert_eq!(allocations, 0);
    }
}
