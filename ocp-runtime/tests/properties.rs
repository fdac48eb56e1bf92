//! Properties of the NLP layer over random problems of one small family: a strictly convex
//! quadratic objective with random bounds and linear constraints, feasible by construction
//! (every row holds at a random point inside the bounds) or infeasible by construction (one
//! row beyond the largest value it takes on the bounded box).
//!
//! - From any finite start a feasible problem solves to a feasible KKT point, checked here
//!   from the problem's own data, and no worse than the point it was built around.
//! - A NaN or infinite entry of the initial guess is refused (`InvalidInput`) naming
//!   "initial guess" and the entry, as is one in a warm start; a non-finite bound names
//!   "bounds" and the variable.
//! - An infeasible problem is `Infeasible`, reported infeasible, with a violation no smaller
//!   than the one built in.
//! - An objective that is NaN at the start is a `NumericalError` with a finite objective.
//! - Whatever the outcome, the primal iterate and the multipliers left are finite, after a
//!   refused initial guess too.
//!
//! Deterministic: a fixed seed and number of cases, no persisted failures.

use ocp_runtime::{InputError, Nlp, NlpShape, SolveResult, SolveStatus, SqpSettings, SqpSolver};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed};

/// `min 1/2 x'Qx + c'x  s.t.  A_E x = b_E,  A_I x >= b_I,  bounds`, dense.
#[derive(Clone, Debug)]
struct Quadratic {
    shape: NlpShape,
    /// Row-major `n x n`, symmetric positive definite.
    q: Vec<f64>,
    c: Vec<f64>,
    /// Row-major `m x n`.
    a: Vec<f64>,
    b: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    x0: Vec<f64>,
    /// The objective is NaN everywhere.
    nan_objective: bool,
    /// Scratch for the dense Hessian.
    dense: Vec<f64>,
}

impl Quadratic {
    fn n(&self) -> usize {
        self.shape.n
    }

    fn objective_at(&self, x: &[f64]) -> f64 {
        let n = self.n();
        let quad: f64 = (0..n)
            .map(|i| x[i] * (0..n).map(|j| self.q[i * n + j] * x[j]).sum::<f64>())
            .sum();
        0.5 * quad + self.c.iter().zip(x).map(|(c, x)| c * x).sum::<f64>()
    }

    fn gradient_at(&self, x: &[f64], g: &mut [f64]) {
        let n = self.n();
        for (i, gi) in g.iter_mut().enumerate() {
            *gi = self.c[i] + (0..n).map(|j| self.q[i * n + j] * x[j]).sum::<f64>();
        }
    }

    fn constraints_at(&self, x: &[f64], out: &mut [f64]) {
        let n = self.n();
        for (r, o) in out.iter_mut().enumerate() {
            *o = (0..n).map(|j| self.a[r * n + j] * x[j]).sum::<f64>() - self.b[r];
        }
    }
}

impl Nlp for Quadratic {
    fn shape(&self) -> &NlpShape {
        &self.shape
    }
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.lower);
        upper.copy_from_slice(&self.upper);
    }
    fn objective(&mut self, x: &[f64]) -> f64 {
        if self.nan_objective {
            return f64::NAN;
        }
        self.objective_at(x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) {
        self.gradient_at(x, g)
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) {
        self.constraints_at(x, c)
    }
    fn jacobian(&mut self, _x: &[f64], jac: &mut [f64]) {
        self.shape.jacobian.gather_row_major(&self.a, jac);
    }
    fn hessian(&mut self, _x: &[f64], sigma: f64, _lambda: &[f64], hess: &mut [f64]) {
        for (d, q) in self.dense.iter_mut().zip(&self.q) {
            *d = sigma * q;
        }
        self.shape.hessian.gather_row_major(&self.dense, hess);
    }
    fn initial_guess(&mut self, x: &mut [f64]) {
        x.copy_from_slice(&self.x0);
    }
}

/// The random numbers one problem is built from.
#[derive(Clone, Debug)]
struct Spec {
    n: usize,
    m_eq: usize,
    m_in: usize,
    /// `Q = L L' + delta I`.
    l: Vec<f64>,
    delta: f64,
    c: Vec<f64>,
    lower: Vec<Option<f64>>,
    upper: Vec<Option<f64>>,
    /// Where the feasible point lies in each variable's range, as a fraction.
    inside: Vec<f64>,
    rows: Vec<f64>,
    /// How far each inequality holds at the feasible point.
    slack: Vec<f64>,
    x0: Vec<f64>,
}

fn spec() -> impl Strategy<Value = Spec> {
    (2usize..=5, 0usize..=1, 0usize..=3).prop_flat_map(|(n, m_eq, m_in)| {
        let m = m_eq + m_in;
        (
            vec(-1.0..1.0f64, n * n),
            0.1..1.0f64,
            vec(-5.0..5.0f64, n),
            vec(prop::option::of(-3.0..-0.5f64), n),
            vec(prop::option::of(0.5..3.0f64), n),
            vec(0.0..1.0f64, n),
            vec(-1.0..1.0f64, m * n),
            vec(0.0..1.0f64, m_in),
            vec(-10.0..10.0f64, n),
        )
            .prop_map(
                move |(l, delta, c, lower, upper, inside, rows, slack, x0)| Spec {
                    n,
                    m_eq,
                    m_in,
                    l,
                    delta,
                    c,
                    lower,
                    upper,
                    inside,
                    rows,
                    slack,
                    x0,
                },
            )
    })
}

/// The range a variable's feasible point is drawn from: its bounds, or +-3 where it has none.
fn range(s: &Spec, i: usize) -> (f64, f64) {
    (s.lower[i].unwrap_or(-3.0), s.upper[i].unwrap_or(3.0))
}

/// The point every row of the feasible problem holds at.
fn feasible_point(s: &Spec) -> Vec<f64> {
    (0..s.n)
        .map(|i| {
            let (lo, hi) = range(s, i);
            lo + s.inside[i] * (hi - lo)
        })
        .collect()
}

/// The problem of `s`, feasible by construction.
fn feasible(s: &Spec) -> Quadratic {
    let n = s.n;
    let mut q = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            q[i * n + j] = (0..n).map(|k| s.l[i * n + k] * s.l[j * n + k]).sum::<f64>();
        }
        q[i * n + i] += s.delta;
    }
    let bounded = |b: &[Option<f64>]| -> (Vec<usize>, Vec<f64>) {
        b.iter()
            .enumerate()
            .filter_map(|(i, v)| v.map(|v| (i, v)))
            .unzip()
    };
    let (lb, lower) = bounded(&s.lower);
    let (ub, upper) = bounded(&s.upper);
    let xf = feasible_point(s);
    let b = (0..s.m_eq + s.m_in)
        .map(|r| {
            let at = (0..n).map(|j| s.rows[r * n + j] * xf[j]).sum::<f64>();
            if r < s.m_eq {
                at
            } else {
                at - s.slack[r - s.m_eq]
            }
        })
        .collect();
    Quadratic {
        shape: NlpShape::dense(n, s.m_eq, s.m_in)
            .with_lower_bounds(lb)
            .with_upper_bounds(ub),
        q,
        c: s.c.clone(),
        a: s.rows.clone(),
        b,
        lower,
        upper,
        x0: s.x0.clone(),
        nan_objective: false,
        dense: vec![0.0; n * n],
    }
}

/// The problem of `s` with every variable bounded on both sides (the missing sides at +-3)
/// and one more inequality, `a'x >= max over the box of a'x + gap`, that no point meets.
fn infeasible(s: &Spec, a: &[f64], gap: f64) -> Quadratic {
    let boxed = Spec {
        lower: (0..s.n).map(|i| Some(range(s, i).0)).collect(),
        upper: (0..s.n).map(|i| Some(range(s, i).1)).collect(),
        m_in: s.m_in + 1,
        rows: s.rows.iter().chain(a).copied().collect(),
        slack: s.slack.iter().copied().chain([0.0]).collect(),
        ..s.clone()
    };
    let mut p = feasible(&boxed);
    let top: f64 = (0..s.n)
        .map(|i| {
            let (lo, hi) = range(s, i);
            (a[i] * lo).max(a[i] * hi)
        })
        .sum();
    if let Some(last) = p.b.last_mut() {
        *last = top + gap;
    }
    p
}

fn settings() -> SqpSettings {
    SqpSettings {
        max_iter: 100,
        ..SqpSettings::default()
    }
}

fn config() -> Config {
    Config {
        cases: 256,
        failure_persistence: None,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(20261218),
        ..Config::default()
    }
}

/// Whether every number the solver leaves (primal, multipliers, bound multipliers) is finite.
fn finite_iterate(s: &SqpSolver<Quadratic>) -> bool {
    s.primal()
        .iter()
        .chain(s.multipliers())
        .chain(s.lower_bound_multipliers())
        .chain(s.upper_bound_multipliers())
        .all(|v| v.is_finite())
}

/// The largest violation of a row or bound at `x`.
fn violation(p: &Quadratic, x: &[f64]) -> f64 {
    let mut c = vec![0.0; p.shape.m()];
    p.constraints_at(x, &mut c);
    let rows = c.iter().enumerate().map(|(r, &v)| {
        if r < p.shape.m_eq {
            v.abs()
        } else {
            (-v).max(0.0)
        }
    });
    let lower = p
        .shape
        .lower_bounded
        .iter()
        .zip(&p.lower)
        .map(|(&i, &l)| (l - x[i]).max(0.0));
    let upper = p
        .shape
        .upper_bounded
        .iter()
        .zip(&p.upper)
        .map(|(&i, &u)| (x[i] - u).max(0.0));
    rows.chain(lower).chain(upper).fold(0.0, f64::max)
}

/// The stationarity residual `||grad f - A' lambda - mu_l + mu_u||_inf` at the solver's
/// point and multipliers, scaled as the solver scales it (`max(1, ||grad f||_inf / 100)`).
fn stationarity(s: &SqpSolver<Quadratic>) -> f64 {
    let p = s.nlp();
    let (n, x) = (p.n(), s.primal());
    let mut r = vec![0.0; n];
    p.gradient_at(x, &mut r);
    let scale = (r.iter().fold(0.0f64, |m, g| m.max(g.abs())) / 100.0).max(1.0);
    for (row, &lam) in s.multipliers().iter().enumerate() {
        for j in 0..n {
            r[j] -= p.a[row * n + j] * lam;
        }
    }
    for (&i, &mu) in p
        .shape
        .lower_bounded
        .iter()
        .zip(s.lower_bound_multipliers())
    {
        r[i] -= mu;
    }
    for (&i, &mu) in p
        .shape
        .upper_bounded
        .iter()
        .zip(s.upper_bound_multipliers())
    {
        r[i] += mu;
    }
    r.iter().fold(0.0f64, |m, v| m.max(v.abs())) / scale
}

fn solve(p: Quadratic) -> (SqpSolver<Quadratic>, SolveResult) {
    let mut s = SqpSolver::new(p, settings()).expect("a valid shape");
    let r = s.solve();
    (s, r)
}

/// A non-finite value: NaN, +inf or -inf.
fn non_finite() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn a_feasible_problem_solves_to_a_feasible_kkt_point(s in spec()) {
        let p = feasible(&s);
        let reference = p.objective_at(&feasible_point(&s));
        let (solver, r) = solve(p);
        prop_assert_eq!(r.status, SolveStatus::Solved, "{:?}", r);
        prop_assert!(r.feasible, "{:?}", r);
        prop_assert!(finite_iterate(&solver));
        let x = solver.primal();
        let p = solver.nlp();
        prop_assert!(violation(p, x) <= 1e-6, "violation {}", violation(p, x));
        prop_assert!(stationarity(&solver) <= 1e-5, "stationarity {}", stationarity(&solver));
        prop_assert!(solver.multipliers()[s.m_eq..].iter().all(|&l| l >= -1e-8));
        prop_assert!(solver.lower_bound_multipliers().iter().all(|&l| l >= -1e-8));
        prop_assert!(solver.upper_bound_multipliers().iter().all(|&l| l >= -1e-8));
        // Convex: the KKT point is the minimum, no worse than the point the rows hold at.
        prop_assert!(r.objective <= reference + 1e-6 * reference.abs().max(1.0));
        prop_assert!((r.objective - p.objective_at(x)).abs() <= 1e-9 * r.objective.abs().max(1.0));
    }

    #[test]
    fn a_non_finite_initial_guess_is_refused_naming_its_entry(
        s in spec(),
        at in any::<prop::sample::Index>(),
        value in non_finite(),
    ) {
        let mut p = feasible(&s);
        let index = at.index(s.n);
        p.x0[index] = value;
        let (solver, r) = solve(p);
        prop_assert_eq!(r.status, SolveStatus::InvalidInput);
        prop_assert!(!r.feasible && !r.objective.is_nan());
        let want = InputError::NonFinite { what: "initial guess", index };
        prop_assert_eq!(r.input_error, Some(want));
        let text = format!("initial guess[{}]", index);
        prop_assert!(want.to_string().contains(&text));
        // The next solve starts from the initial guess again, not from what was refused.
        prop_assert!(!solver.is_warm());
    }

    #[test]
    fn a_refused_initial_guess_leaves_a_finite_primal(
        s in spec(),
        at in any::<prop::sample::Index>(),
        value in non_finite(),
    ) {
        let mut p = feasible(&s);
        p.x0[at.index(s.n)] = value;
        let (solver, r) = solve(p);
        prop_assert_eq!(r.status, SolveStatus::InvalidInput);
        prop_assert!(finite_iterate(&solver), "primal {:?}", solver.primal());
    }

    #[test]
    fn a_non_finite_warm_start_is_refused_and_changes_nothing(
        s in spec(),
        at in any::<prop::sample::Index>(),
        value in non_finite(),
    ) {
        let (mut solver, first) = solve(feasible(&s));
        prop_assert_eq!(first.status, SolveStatus::Solved);
        let mut z = solver.primal().to_vec();
        let index = at.index(s.n);
        z[index] = value;
        let e = solver.set_warm_start(&z, None);
        prop_assert_eq!(e, Err(InputError::NonFinite { what: "primal", index }));
        prop_assert!(finite_iterate(&solver));
        let again = solver.solve();
        prop_assert_eq!(again.status, SolveStatus::Solved);
        prop_assert!((again.objective - first.objective).abs() <= 1e-8 * first.objective.abs().max(1.0));
    }

    #[test]
    fn a_non_finite_bound_is_refused_naming_its_variable(
        s in spec(),
        at in any::<prop::sample::Index>(),
        value in non_finite(),
        upper in any::<bool>(),
    ) {
        let mut p = feasible(&s);
        let (list, values) = if upper {
            (&p.shape.upper_bounded, &mut p.upper)
        } else {
            (&p.shape.lower_bounded, &mut p.lower)
        };
        prop_assume!(!list.is_empty());
        let k = at.index(list.len());
        let index = list[k];
        values[k] = value;
        let (solver, r) = solve(p);
        prop_assert_eq!(r.status, SolveStatus::InvalidInput);
        prop_assert_eq!(r.input_error, Some(InputError::NonFinite { what: "bounds", index }));
        prop_assert!(finite_iterate(&solver));
    }

    #[test]
    fn an_infeasible_problem_is_reported_infeasible(
        s in spec(),
        a in vec(prop_oneof![-1.0..-0.1f64, 0.1..1.0f64], 5),
        gap in 0.1..2.0f64,
    ) {
        let (solver, r) = solve(infeasible(&s, &a[..s.n], gap));
        prop_assert_eq!(r.status, SolveStatus::Infeasible, "{:?}", r);
        prop_assert!(!r.feasible);
        prop_assert!(finite_iterate(&solver));
        prop_assert!(!r.objective.is_nan());
        // No point violates the built-in row by less than `gap`, and the report says so.
        prop_assert!(r.kkt.feasibility >= gap * (1.0 - 1e-9), "{:?}", r);
        let v = violation(solver.nlp(), solver.primal());
        prop_assert!(v >= gap * (1.0 - 1e-9) && (v - r.kkt.feasibility).abs() <= 1e-9 * v, "{} {:?}", v, r);
    }

    #[test]
    fn an_objective_that_is_nan_at_the_start_is_a_numerical_error(s in spec()) {
        let mut p = feasible(&s);
        p.nan_objective = true;
        let (solver, r) = solve(p);
        prop_assert_eq!(r.status, SolveStatus::NumericalError);
        prop_assert!(!r.objective.is_nan(), "{:?}", r);
        prop_assert!(finite_iterate(&solver));
    }
}
