//! The multistart before a failure verdict (`SqpSettings::multistart`), on a one-variable NLP
//! whose violation has a local minimiser outside the feasible set.
//!
//! `min (x + 1)^2  s.t.  c(x) = x^3 - 3x - 3 >= 0,  -3 <= x <= 3`. `c` has a local maximum
//! `c(-1) = -1` where the objective is stationary too: from the left the elastic phase climbs
//! to `x = -1` and stops at a minimiser of the violation. The feasible set is `x >= r`,
//! `r = 2.1038...` the real root of `c`, which is also the solution.

use ocp_runtime::{
    Multistart, Nlp, NlpShape, SolveStatus, SparsityPattern, SqpSettings, SqpSolver,
};

/// The NLP above, with a chosen initial guess and alternative starts; `shift` lowers `c`
/// (a shift of 10 or more leaves no feasible point in the box).
struct Cubic {
    shape: NlpShape,
    guess: f64,
    starts: Vec<f64>,
    shift: f64,
}

impl Cubic {
    fn new(guess: f64, starts: &[f64], shift: f64) -> Self {
        let p = SparsityPattern::from_coords(1, 1, &[(0, 0)]).0;
        Cubic {
            shape: NlpShape {
                n: 1,
                m_eq: 0,
                m_in: 1,
                lower_bounded: vec![0],
                upper_bounded: vec![0],
                jacobian: p.clone(),
                hessian: p,
                blocks: vec![0..1],
                stages: None,
            },
            guess,
            starts: starts.to_vec(),
            shift,
        }
    }
}

impl Nlp for Cubic {
    fn shape(&self) -> &NlpShape {
        &self.shape
    }
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower[0] = -3.0;
        upper[0] = 3.0;
    }
    fn objective(&mut self, z: &[f64]) -> f64 {
        (z[0] + 1.0).powi(2)
    }
    fn gradient(&mut self, z: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (z[0] + 1.0);
    }
    fn constraints(&mut self, z: &[f64], c: &mut [f64]) {
        c[0] = z[0].powi(3) - 3.0 * z[0] - 3.0 - self.shift;
    }
    fn jacobian(&mut self, z: &[f64], jac: &mut [f64]) {
        jac[0] = 3.0 * z[0] * z[0] - 3.0;
    }
    fn hessian(&mut self, z: &[f64], sigma: f64, lambda: &[f64], hess: &mut [f64]) {
        hess[0] = 2.0 * sigma - lambda[0] * 6.0 * z[0];
    }
    fn initial_guess(&mut self, z: &mut [f64]) {
        z[0] = self.guess;
    }
    fn restart_points(&self) -> usize {
        self.starts.len()
    }
    fn restart_point(&mut self, index: usize, z: &mut [f64]) {
        z[0] = self.starts[index];
    }
}

/// The real root of `x^3 - 3x - 3` (Cardano).
fn root() -> f64 {
    let d = (9.0f64 / 4.0 - 1.0).sqrt();
    (1.5 + d).cbrt() + (1.5 - d).cbrt()
}

fn settings(multistart: Multistart) -> SqpSettings {
    SqpSettings::builder()
        .tol(1e-8)
        .multistart(multistart)
        .build()
        .unwrap()
}

fn solve(nlp: Cubic, multistart: Multistart) -> (ocp_runtime::SolveResult, f64) {
    let mut s = SqpSolver::new(nlp, settings(multistart)).unwrap();
    let r = s.solve();
    (r, s.primal()[0])
}

#[test]
fn one_start_ends_at_a_minimiser_of_the_violation() {
    let (r, x) = solve(Cubic::new(-1.5, &[3.0], 0.0), Multistart::Off);
    assert_eq!(r.status, SolveStatus::Infeasible, "{r:?}");
    assert!((x + 1.0).abs() < 1e-4, "x = {x}");
    assert!((r.kkt.feasibility - 1.0).abs() < 1e-6, "{r:?}");
    assert_eq!(r.restarts, 0);
}

#[test]
fn a_restart_reaches_the_feasible_solution() {
    let (r, x) = solve(Cubic::new(-1.5, &[-2.5, 3.0], 0.0), Multistart::Infeasible);
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    assert!((x - root()).abs() < 1e-7, "x = {x}, root {}", root());
    // -2.5 leads back to the minimiser of the violation; 3.0 is the second restart.
    assert_eq!(r.restarts, 2);
    let (alone, _) = solve(Cubic::new(3.0, &[], 0.0), Multistart::Off);
    assert!(
        r.sqp_iterations > alone.sqp_iterations,
        "the work of every start is counted"
    );
}

#[test]
fn a_warm_started_failure_restarts_from_the_initial_guess_first() {
    let mut s =
        SqpSolver::new(Cubic::new(3.0, &[], 0.0), settings(Multistart::Infeasible)).unwrap();
    s.set_warm_start(&[-1.5], None).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    assert_eq!(r.restarts, 1);
    assert!((s.primal()[0] - root()).abs() < 1e-7);
}

#[test]
fn a_true_infeasibility_is_reported_with_its_own_iterate() {
    // c(x) = x^3 - 3x - 23 is at most c(3) = -5 in the box: every start ends infeasible (at
    // x = -1 or at the bound x = 3, the global minimiser of the violation).
    let (alone, x_alone) = solve(Cubic::new(-1.5, &[-2.5, 3.0], 20.0), Multistart::Off);
    let (r, x) = solve(Cubic::new(-1.5, &[-2.5, 3.0], 20.0), Multistart::Infeasible);
    assert_eq!(alone.status, SolveStatus::Infeasible, "{alone:?}");
    assert_eq!(r.status, SolveStatus::Infeasible, "{r:?}");
    assert_eq!(r.restarts, 2);
    // The verdict is the first start's, at its own point.
    assert_eq!(x, x_alone);
    assert_eq!(r.kkt, alone.kkt);
    assert!(r.sqp_iterations > alone.sqp_iterations);
}

#[test]
fn only_the_failure_mode_restarts_at_the_iteration_limit() {
    let limited = |m| {
        let st = SqpSettings {
            max_iter: 1,
            ..settings(m)
        };
        let mut s = SqpSolver::new(Cubic::new(-1.5, &[2.2], 0.0), st).unwrap();
        let r = s.solve();
        (r, s.primal()[0])
    };
    let (once, x_once) = limited(Multistart::Infeasible);
    assert_eq!(once.status, SolveStatus::MaxIterations, "{once:?}");
    assert_eq!((once.restarts, once.sqp_iterations), (0, 1));
    // One iteration from 2.2 does not solve either: the first start's verdict and iterate stay.
    let (again, x_again) = limited(Multistart::Failure);
    assert_eq!(again.status, SolveStatus::MaxIterations, "{again:?}");
    assert_eq!((again.restarts, again.sqp_iterations), (1, 2));
    assert_eq!(x_again, x_once);
    // Two iterations do not end the first start (its verdict takes three); from a start at
    // the solution one iteration certifies it.
    let st = |m| SqpSettings {
        max_iter: 2,
        ..settings(m)
    };
    let near = || Cubic::new(-1.5, &[root()], 0.0);
    let mut s = SqpSolver::new(near(), st(Multistart::Infeasible)).unwrap();
    assert_eq!(s.solve().status, SolveStatus::MaxIterations);
    let mut s = SqpSolver::new(near(), st(Multistart::Failure)).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    assert_eq!((r.restarts, r.sqp_iterations), (1, 3), "{r:?}");
    assert!((s.primal()[0] - root()).abs() < 1e-7);
}
