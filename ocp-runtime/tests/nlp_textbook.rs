//! Textbook problems through the NLP layer, against their published optima
//! (Hock & Schittkowski, "Test Examples for Nonlinear Programming Codes", 1981).

use ocp_runtime::{
    InputError, Nlp, NlpShape, SolveStatus, SparsityPattern, SqpSettings, SqpSolver,
};
use std::time::Duration;

/// A small dense-Hessian NLP defined by closures.
struct Dense {
    shape: NlpShape,
    lower: Vec<f64>,
    upper: Vec<f64>,
    x0: Vec<f64>,
    f: fn(&[f64]) -> f64,
    grad: fn(&[f64], &mut [f64]),
    cons: fn(&[f64], &mut [f64]),
    /// Dense row-major Jacobian `m x n`.
    jac: fn(&[f64], &mut [f64]),
    /// Dense row-major Hessian of `sigma f - lambda' c`.
    hess: fn(&[f64], f64, &[f64], &mut [f64]),
    jbuf: Vec<f64>,
    hbuf: Vec<f64>,
}

impl Dense {
    #[allow(clippy::too_many_arguments)]
    fn new(
        n: usize,
        m_eq: usize,
        m_in: usize,
        lower: &[(usize, f64)],
        upper: &[(usize, f64)],
        x0: &[f64],
        f: fn(&[f64]) -> f64,
        grad: fn(&[f64], &mut [f64]),
        cons: fn(&[f64], &mut [f64]),
        jac: fn(&[f64], &mut [f64]),
        hess: fn(&[f64], f64, &[f64], &mut [f64]),
    ) -> Self {
        let m = m_eq + m_in;
        let jc: Vec<_> = (0..n).flat_map(|c| (0..m).map(move |r| (r, c))).collect();
        let hc: Vec<_> = (0..n).flat_map(|c| (c..n).map(move |r| (r, c))).collect();
        let shape = NlpShape {
            n,
            m_eq,
            m_in,
            lower_bounded: lower.iter().map(|b| b.0).collect(),
            upper_bounded: upper.iter().map(|b| b.0).collect(),
            jacobian: SparsityPattern::from_coords(m, n, &jc).0,
            hessian: SparsityPattern::from_coords(n, n, &hc).0,
            blocks: vec![0..n],
            stages: None,
        };
        Dense {
            shape,
            lower: lower.iter().map(|b| b.1).collect(),
            upper: upper.iter().map(|b| b.1).collect(),
            x0: x0.to_vec(),
            f,
            grad,
            cons,
            jac,
            hess,
            jbuf: vec![0.0; m * n],
            hbuf: vec![0.0; n * n],
        }
    }
}

impl Nlp for Dense {
    fn shape(&self) -> &NlpShape {
        &self.shape
    }
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.lower);
        upper.copy_from_slice(&self.upper);
    }
    fn objective(&mut self, z: &[f64]) -> f64 {
        (self.f)(z)
    }
    fn gradient(&mut self, z: &[f64], g: &mut [f64]) {
        (self.grad)(z, g)
    }
    fn constraints(&mut self, z: &[f64], c: &mut [f64]) {
        (self.cons)(z, c)
    }
    fn jacobian(&mut self, z: &[f64], jac: &mut [f64]) {
        (self.jac)(z, &mut self.jbuf);
        let p = &self.shape.jacobian;
        let n = self.shape.n;
        for (k, (&r, &c)) in p.rows.iter().zip(&p.cols).enumerate() {
            jac[k] = self.jbuf[r * n + c];
        }
    }
    fn hessian(&mut self, z: &[f64], sigma: f64, lambda: &[f64], hess: &mut [f64]) {
        (self.hess)(z, sigma, lambda, &mut self.hbuf);
        let p = &self.shape.hessian;
        let n = self.shape.n;
        for (k, (&r, &c)) in p.rows.iter().zip(&p.cols).enumerate() {
            hess[k] = self.hbuf[r * n + c];
        }
    }
    fn initial_guess(&mut self, z: &mut [f64]) {
        z.copy_from_slice(&self.x0);
    }
}

fn settings() -> SqpSettings {
    SqpSettings::builder()
        .tol(1e-9)
        .max_iter(100)
        .build()
        .unwrap()
}

fn hs71() -> Dense {
    let b: Vec<_> = (0..4).map(|i| (i, 1.0)).collect();
    let u: Vec<_> = (0..4).map(|i| (i, 5.0)).collect();
    Dense::new(
        4,
        1,
        1,
        &b,
        &u,
        &[1.0, 5.0, 5.0, 1.0],
        |x| x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
        |x, g| {
            let s = x[0] + x[1] + x[2];
            g[0] = x[3] * s + x[0] * x[3];
            g[1] = x[0] * x[3];
            g[2] = x[0] * x[3] + 1.0;
            g[3] = x[0] * s;
        },
        |x, c| {
            c[0] = x.iter().map(|v| v * v).sum::<f64>() - 40.0;
            c[1] = x[0] * x[1] * x[2] * x[3] - 25.0;
        },
        |x, j| {
            for i in 0..4 {
                j[i] = 2.0 * x[i];
            }
            j[4] = x[1] * x[2] * x[3];
            j[5] = x[0] * x[2] * x[3];
            j[6] = x[0] * x[1] * x[3];
            j[7] = x[0] * x[1] * x[2];
        },
        |x, s, l, h| {
            h.fill(0.0);
            let set = |h: &mut [f64], r: usize, c: usize, v: f64| {
                h[r * 4 + c] += v;
                if r != c {
                    h[c * 4 + r] += v;
                }
            };
            // objective
            set(h, 0, 0, s * 2.0 * x[3]);
            set(h, 1, 0, s * x[3]);
            set(h, 2, 0, s * x[3]);
            set(h, 3, 0, s * (2.0 * x[0] + x[1] + x[2]));
            set(h, 3, 1, s * x[0]);
            set(h, 3, 2, s * x[0]);
            // equality: 2 I
            for i in 0..4 {
                set(h, i, i, -l[0] * 2.0);
            }
            // inequality: product
            set(h, 1, 0, -l[1] * x[2] * x[3]);
            set(h, 2, 0, -l[1] * x[1] * x[3]);
            set(h, 3, 0, -l[1] * x[1] * x[2]);
            set(h, 2, 1, -l[1] * x[0] * x[3]);
            set(h, 3, 1, -l[1] * x[0] * x[2]);
            set(h, 3, 2, -l[1] * x[0] * x[1]);
        },
    )
}

#[test]
fn hs71_reaches_published_optimum() {
    let mut s = SqpSolver::new(hs71(), settings()).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    let x = s.primal();
    let xs = [1.0, 4.7429994, 3.8211503, 1.3794082];
    for i in 0..4 {
        assert!((x[i] - xs[i]).abs() < 1e-6, "x = {x:?}");
    }
    assert!((r.objective - 17.0140173).abs() < 1e-6, "{r:?}");
    // x1 sits at its lower bound with a positive multiplier; the product row is active.
    assert!(s.lower_bound_multipliers()[0] > 1e-3);
    assert!(s.multipliers()[1] > 1e-3);
    println!("hs71: {r:?}");
}

#[test]
fn hs35_reaches_published_optimum() {
    let lower: Vec<_> = (0..3).map(|i| (i, 0.0)).collect();
    let nlp = Dense::new(
        3,
        0,
        1,
        &lower,
        &[],
        &[0.5, 0.5, 0.5],
        |x| {
            9.0 - 8.0 * x[0] - 6.0 * x[1] - 4.0 * x[2]
                + 2.0 * x[0] * x[0]
                + 2.0 * x[1] * x[1]
                + x[2] * x[2]
                + 2.0 * x[0] * x[1]
                + 2.0 * x[0] * x[2]
        },
        |x, g| {
            g[0] = -8.0 + 4.0 * x[0] + 2.0 * x[1] + 2.0 * x[2];
            g[1] = -6.0 + 4.0 * x[1] + 2.0 * x[0];
            g[2] = -4.0 + 2.0 * x[2] + 2.0 * x[0];
        },
        |x, c| c[0] = 3.0 - x[0] - x[1] - 2.0 * x[2],
        |_, j| j.copy_from_slice(&[-1.0, -1.0, -2.0]),
        |_, s, _, h| {
            h.copy_from_slice(&[4.0, 2.0, 2.0, 2.0, 4.0, 0.0, 2.0, 0.0, 2.0]);
            h.iter_mut().for_each(|v| *v *= s);
        },
    );
    let mut s = SqpSolver::new(nlp, settings()).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    let xs = [4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0];
    for i in 0..3 {
        assert!((s.primal()[i] - xs[i]).abs() < 1e-6, "{:?}", s.primal());
    }
    assert!((r.objective - 1.0 / 9.0).abs() < 1e-8);
}

#[test]
fn hs21_reaches_published_optimum() {
    let nlp = Dense::new(
        2,
        0,
        1,
        &[(0, 2.0), (1, -50.0)],
        &[(0, 50.0), (1, 50.0)],
        &[-1.0, -1.0],
        |x| 0.01 * x[0] * x[0] + x[1] * x[1] - 100.0,
        |x, g| {
            g[0] = 0.02 * x[0];
            g[1] = 2.0 * x[1];
        },
        |x, c| c[0] = 10.0 * x[0] - x[1] - 10.0,
        |_, j| j.copy_from_slice(&[10.0, -1.0]),
        |_, s, _, h| h.copy_from_slice(&[0.02 * s, 0.0, 0.0, 2.0 * s]),
    );
    let mut s = SqpSolver::new(nlp, settings()).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    assert!((s.primal()[0] - 2.0).abs() < 1e-7 && s.primal()[1].abs() < 1e-7);
    assert!((r.objective + 99.96).abs() < 1e-8);
}

#[test]
fn hs6_nonlinear_equality() {
    // min (1 - x1)^2  s.t. 10 (x2 - x1^2) = 0, from (-1.2, 1): x* = (1, 1), f* = 0.
    let nlp = Dense::new(
        2,
        1,
        0,
        &[],
        &[],
        &[-1.2, 1.0],
        |x| (1.0 - x[0]).powi(2),
        |x, g| {
            g[0] = -2.0 * (1.0 - x[0]);
            g[1] = 0.0;
        },
        |x, c| c[0] = 10.0 * (x[1] - x[0] * x[0]),
        |x, j| j.copy_from_slice(&[-20.0 * x[0], 10.0]),
        |_, s, l, h| h.copy_from_slice(&[2.0 * s + 20.0 * l[0], 0.0, 0.0, 0.0]),
    );
    let mut s = SqpSolver::new(nlp, settings()).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    assert!((s.primal()[0] - 1.0).abs() < 1e-6 && (s.primal()[1] - 1.0).abs() < 1e-6);
}

#[test]
fn infeasible_nlp_is_reported() {
    // x1^2 + x2^2 >= 3 cannot hold inside the box [0, 1]^2 (the best is 2, at (1, 1)).
    let nlp = Dense::new(
        2,
        0,
        1,
        &[(0, 0.0), (1, 0.0)],
        &[(0, 1.0), (1, 1.0)],
        &[0.5, 0.5],
        |x| (x[0] - 0.2).powi(2) + (x[1] - 0.1).powi(2),
        |x, g| g.copy_from_slice(&[2.0 * (x[0] - 0.2), 2.0 * (x[1] - 0.1)]),
        |x, c| c[0] = x[0] * x[0] + x[1] * x[1] - 3.0,
        |x, j| j.copy_from_slice(&[2.0 * x[0], 2.0 * x[1]]),
        |_, s, l, h| h.copy_from_slice(&[2.0 * s - 2.0 * l[0], 0.0, 0.0, 2.0 * s - 2.0 * l[0]]),
    );
    let mut s = SqpSolver::new(nlp, settings()).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Infeasible, "{r:?}");
    assert!((r.kkt.feasibility - 1.0).abs() < 1e-6, "{r:?}");
    assert!((s.primal()[0] - 1.0).abs() < 1e-6 && (s.primal()[1] - 1.0).abs() < 1e-6);
}

/// min (x1 - 0.1)^2 + (x2 - 0.1)^2  s.t.  x1 x2 = 0.005,  0 <= x1 <= 2, from (0, 0) (a
/// speed on its lower bound times a heading): x* = (a, a), a = sqrt(0.005). At the start
/// the constraint's gradient vanishes, so the first QP is infeasible and no step reduces
/// the linearised violation, yet the NLP is feasible.
fn degenerate_on_a_bound() -> Dense {
    Dense::new(
        2,
        1,
        0,
        &[(0, 0.0)],
        &[(0, 2.0)],
        &[0.0, 0.0],
        |x| (x[0] - 0.1).powi(2) + (x[1] - 0.1).powi(2),
        |x, g| g.copy_from_slice(&[2.0 * (x[0] - 0.1), 2.0 * (x[1] - 0.1)]),
        |x, c| c[0] = x[0] * x[1] - 0.005,
        |x, j| j.copy_from_slice(&[x[1], x[0]]),
        |_, s, l, h| h.copy_from_slice(&[2.0 * s, -l[0], -l[0], 2.0 * s]),
    )
}

#[test]
fn degenerate_start_on_a_bound_is_not_infeasible() {
    let mut s = SqpSolver::new(degenerate_on_a_bound(), settings()).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    let a = 0.005f64.sqrt();
    let x = s.primal();
    assert!((x[0] - a).abs() < 1e-6 && (x[1] - a).abs() < 1e-6, "{x:?}");
}

#[test]
fn without_the_restart_a_degenerate_start_is_declared_infeasible() {
    // The same start with the restart from inside the bounds switched off: the stationary
    // point of the violation at the start is taken for a minimiser. This is what the restart
    // is for.
    let st = SqpSettings {
        infeasibility_restart: false,
        ..settings()
    };
    let mut s = SqpSolver::new(degenerate_on_a_bound(), st).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Infeasible, "{r:?}");
}

#[test]
fn flat_minimum_of_the_violation_is_infeasible_promptly() {
    // x1^2 + x2^2 >= 4 and x1^2 + x2^2 <= 1 contradict each other; every point of the annulus
    // 1 <= |x|^2 <= 4 minimises the violation (3), and the objective pulls along it.
    let nlp = Dense::new(
        2,
        0,
        2,
        &[],
        &[],
        &[1.5, 0.1],
        |x| (x[0] - 5.0).powi(2) + (x[1] - 1.0).powi(2),
        |x, g| g.copy_from_slice(&[2.0 * (x[0] - 5.0), 2.0 * (x[1] - 1.0)]),
        |x, c| {
            let r2 = x[0] * x[0] + x[1] * x[1];
            c[0] = r2 - 4.0;
            c[1] = 1.0 - r2;
        },
        |x, j| j.copy_from_slice(&[2.0 * x[0], 2.0 * x[1], -2.0 * x[0], -2.0 * x[1]]),
        |_, s, l, h| {
            let d = 2.0 * s - 2.0 * l[0] + 2.0 * l[1];
            h.copy_from_slice(&[d, 0.0, 0.0, d]);
        },
    );
    let mut s = SqpSolver::new(nlp, settings()).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Infeasible, "{r:?}");
    assert!(r.sqp_iterations < 50, "{r:?}");
    assert!((r.kkt.feasibility - 1.5).abs() < 1.5, "{r:?}");
}

/// `min 0.05 v^2 + (theta - 1)^2 / 2 + 2 v sin(theta)`, `v >= 0`, from `(0, 0)`: the optimum
/// is `(0, 1)` with `v` on its bound (multiplier `2 sin 1`). At the start the Hessian
/// `[[0.1, 2 cos(theta)], [2 cos(theta), 1]]` is indefinite only through the `v`-`theta`
/// coupling, as for a unicycle at rest (`v cos(theta)`).
fn coupled_on_a_bound() -> Dense {
    Dense::new(
        2,
        0,
        0,
        &[(0, 0.0)],
        &[],
        &[0.0, 0.0],
        |x| 0.05 * x[0] * x[0] + 0.5 * (x[1] - 1.0).powi(2) + 2.0 * x[0] * x[1].sin(),
        |x, g| {
            g[0] = 0.1 * x[0] + 2.0 * x[1].sin();
            g[1] = x[1] - 1.0 + 2.0 * x[0] * x[1].cos();
        },
        |_, _| {},
        |_, _| {},
        |x, s, _, h| {
            h[0] = s * 0.1;
            h[1] = s * 2.0 * x[1].cos();
            h[2] = h[1];
            h[3] = s * (1.0 - 2.0 * x[0] * x[1].sin());
        },
    )
}

#[test]
fn decoupling_a_variable_on_its_bound_keeps_newton_steps() {
    let run = |decouple: bool| {
        let st = SqpSettings {
            decouple_bounds: decouple,
            ..settings()
        };
        let mut s = SqpSolver::new(coupled_on_a_bound(), st).unwrap();
        let r = s.solve();
        assert_eq!(r.status, SolveStatus::Solved, "decouple {decouple}: {r:?}");
        let z = s.primal();
        assert!(z[0].abs() < 1e-8 && (z[1] - 1.0).abs() < 1e-8, "{z:?}");
        let mu = s.lower_bound_multipliers()[0];
        assert!((mu - 2.0 * 1f64.sin()).abs() < 1e-7, "{mu}");
        r.sqp_iterations
    };
    let (decoupled, coupled) = (run(true), run(false));
    // Decoupled, the first QP sees the exact curvature of theta and steps to the optimum; the
    // rest is the QP's own accuracy (measured: 4 iterations).
    assert!(decoupled <= 4, "decoupled: {decoupled} iterations");
    // Clipping the coupled block adds curvature to theta: shorter steps, a linear rate
    // (measured: 13 iterations).
    assert!(
        coupled >= 2 * decoupled,
        "coupled: {coupled}, decoupled: {decoupled}"
    );
}

thread_local! {
    /// The QP Hessian diagonal of every solve through [`Recording`] on this thread.
    static DIAGONALS: std::cell::RefCell<Vec<Vec<f64>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Clarabel behind a backend that records the Hessian diagonal of each solve.
struct Recording {
    inner: ocp_runtime::ClarabelQp,
    diag: Vec<usize>,
}

impl ocp_runtime::QpBackend for Recording {
    type Settings = ocp_runtime::ClarabelSettings;

    fn create(
        structure: ocp_runtime::QpStructure,
        request: ocp_runtime::QpRequest,
        settings: &Self::Settings,
    ) -> Self {
        let diag = (0..structure.n)
            .map(|j| {
                (structure.p_colptr[j]..structure.p_colptr[j + 1])
                    .find(|&k| structure.p_rowval[k] == j)
                    .expect("diagonal in the pattern")
            })
            .collect();
        Recording {
            inner: ocp_runtime::ClarabelQp::create(structure, request, settings),
            diag,
        }
    }
    fn solve(&mut self, p: &[f64], q: &[f64], a: &[f64], b: &[f64]) -> ocp_runtime::QpStatus {
        DIAGONALS.with(|d| {
            d.borrow_mut()
                .push(self.diag.iter().map(|&k| p[k]).collect())
        });
        self.inner.solve(p, q, a, b)
    }
    fn primal(&self) -> &[f64] {
        self.inner.primal()
    }
    fn dual(&self) -> &[f64] {
        self.inner.dual()
    }
    fn iterations(&self) -> usize {
        self.inner.iterations()
    }
}

/// `f = x^4 / 4 - x^2 / 2 + (y - 1)^2` from `x = 0.1`: the curvature in `x` is negative near
/// the start (-0.97), clipping flattens it to 1e-4 and the model's step is 1000 times too long.
fn double_well() -> Dense {
    Dense::new(
        2,
        0,
        0,
        &[],
        &[],
        &[0.1, 0.3],
        |x| x[0].powi(4) / 4.0 - x[0] * x[0] / 2.0 + (x[1] - 1.0).powi(2),
        |x, g| {
            g[0] = x[0].powi(3) - x[0];
            g[1] = 2.0 * (x[1] - 1.0);
        },
        |_, _| {},
        |_, _| {},
        |x, s, _, h| {
            h[0] = s * (3.0 * x[0] * x[0] - 1.0);
            h[1] = 0.0;
            h[2] = 0.0;
            h[3] = 2.0 * s;
        },
    )
}

/// Solves `nlp` with `reg` as the step regularisation; returns the result, the solution and
/// the recorded QP Hessian diagonals (every QP goes to the backend: no active-set guess).
fn solve_recorded(nlp: Dense, reg: f64) -> (ocp_runtime::SolveResult, Vec<f64>, Vec<Vec<f64>>) {
    DIAGONALS.with(|d| d.borrow_mut().clear());
    let st = SqpSettings {
        step_regularization: reg,
        qp_active_set_guess: None,
        ..settings()
    };
    let mut s =
        SqpSolver::<Dense, Recording>::with_backend(nlp, st, &Default::default()).expect("solver");
    let r = s.solve();
    let diag = DIAGONALS.with(|d| d.borrow().clone());
    (r, s.primal().to_vec(), diag)
}

#[test]
fn short_steps_regularise_the_following_qps() {
    let (r0, z0, d0) = solve_recorded(double_well(), 0.0);
    let (r1, z1, d1) = solve_recorded(double_well(), 1e-2);
    for (r, z) in [(&r0, &z0), (&r1, &z1)] {
        assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
        // A minimum of the double well: x = +-1, y = 1.
        assert!(
            (z[0].abs() - 1.0).abs() < 1e-6 && (z[1] - 1.0).abs() < 1e-6,
            "{z:?}"
        );
    }
    // The first QP sees the clipped curvature 1e-4 in x; its step is cut to about 1e-3 of
    // its length, so the next normal QP of the regularised solve, at the same iterate, has
    // exactly 1e-2 added to the diagonal.
    // (QP 1 is the second-order correction of the rejected full step, same Hessian.)
    assert_eq!(d0[..2], d1[..2], "the first QPs are the same");
    assert_eq!(d0[0], vec![1e-4, 2.0], "clipped curvature in x");
    let shift: Vec<f64> = d1[2].iter().zip(&d0[2]).map(|(a, b)| a - b).collect();
    for s in &shift {
        assert!((s - 1e-2).abs() < 1e-12, "diagonal shift {shift:?}");
    }
    // Full steps near the minimum take the regularisation away again: the last QP has the
    // exact curvature 2 in y.
    let last = d1.last().expect("QPs recorded");
    assert!((last[1] - 2.0).abs() < 1e-12, "last diagonal {last:?}");
    println!(
        "SQP iterations without / with regularisation: {} / {}",
        r0.sqp_iterations, r1.sqp_iterations
    );
}

/// min (x - 2)^2  s.t.  1.99 - x^3 / 4 >= 0, from the feasible x = 0, where the constraint's
/// gradient vanishes: the first QP sees no constraint and steps to its unconstrained minimiser
/// x = 2, where the constraint is violated by 0.01 (the merit accepts the full step, the
/// violation weighing 10 * 0.01 against the objective's fall from 4 to 0). The solution is
/// x* = 7.96^(1/3).
fn overshooting_step() -> Dense {
    Dense::new(
        1,
        0,
        1,
        &[],
        &[],
        &[0.0],
        |x| (x[0] - 2.0).powi(2),
        |x, g| g[0] = 2.0 * (x[0] - 2.0),
        |x, c| c[0] = 1.99 - x[0].powi(3) / 4.0,
        |x, j| j[0] = -0.75 * x[0] * x[0],
        |x, s, l, h| h[0] = 2.0 * s + l[0] * 1.5 * x[0],
    )
}

#[test]
fn a_limit_at_an_infeasible_iterate_returns_the_best_feasible_one() {
    // Stopped after the one iteration that left the feasible set: the start comes back.
    let st = SqpSettings::builder().max_iter(1).build().unwrap();
    let mut s = SqpSolver::new(overshooting_step(), st).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::MaxIterations, "{r:?}");
    assert_eq!(s.primal(), &[0.0], "{r:?}");
    assert_eq!(r.kkt.feasibility, 0.0, "{r:?}");
    assert_eq!(r.objective, 4.0, "{r:?}");
    assert!(r.best_feasible_iterate, "{r:?}");
    // Allowed to converge, the same solver reaches the solution on the boundary.
    let mut s = SqpSolver::new(overshooting_step(), settings()).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    assert!(!r.best_feasible_iterate, "{r:?}");
    assert!(
        (s.primal()[0] - 7.96f64.cbrt()).abs() < 1e-8,
        "{:?}",
        s.primal()
    );
}

/// min -x1^3 - x2  (no constraints, no bounds) from (1, 0): unbounded below, along
/// directions of negative or no curvature.
fn unbounded_below(x0: [f64; 2]) -> Dense {
    Dense::new(
        2,
        0,
        0,
        &[],
        &[],
        &x0,
        |x| -x[0].powi(3) - x[1],
        |x, g| g.copy_from_slice(&[-3.0 * x[0] * x[0], -1.0]),
        |_, _| {},
        |_, _| {},
        |x, s, _, h| h.copy_from_slice(&[-6.0 * s * x[0], 0.0, 0.0, 0.0]),
    )
}

#[test]
fn a_nan_in_the_initial_guess_is_invalid_input_bounded_or_not() {
    // Bounded variable: a projection onto the bounds would silently replace the NaN.
    let mut nlp = hs71();
    nlp.x0[2] = f64::NAN;
    let mut s = SqpSolver::new(nlp, settings()).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::InvalidInput, "{r:?}");
    assert_eq!(
        r.input_error,
        Some(InputError::NonFinite {
            what: "initial guess",
            index: 2
        })
    );
    assert!(!r.feasible);
    // Nothing of the refused guess is left in the iterate.
    assert!(s.primal().iter().all(|v| v.is_finite()), "{:?}", s.primal());
    // Unbounded variable.
    let mut nlp = unbounded_below([1.0, 0.0]);
    nlp.x0[1] = f64::INFINITY;
    let r = SqpSolver::new(nlp, settings()).unwrap().solve();
    assert_eq!(r.status, SolveStatus::InvalidInput, "{r:?}");
    assert_eq!(
        r.input_error,
        Some(InputError::NonFinite {
            what: "initial guess",
            index: 1
        })
    );
}

#[test]
fn a_nan_put_into_the_warm_start_is_invalid_input() {
    let mut s = SqpSolver::new(hs71(), settings()).unwrap();
    assert_eq!(s.solve().status, SolveStatus::Solved);
    s.with_nlp_and_primal(|_, z| z[0] = f64::NAN);
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::InvalidInput, "{r:?}");
    assert_eq!(
        r.input_error,
        Some(InputError::NonFinite {
            what: "warm start",
            index: 0
        })
    );
    // The refused warm start is dropped: no NaN is left, and the next solve starts cold.
    assert!(s.primal().iter().all(|v| v.is_finite()), "{:?}", s.primal());
    assert!(!s.is_warm());
    assert_eq!(s.solve().status, SolveStatus::Solved);
}

#[test]
fn an_unbounded_problem_is_diverged_and_leaves_its_start() {
    for x0 in [[1.0, 0.0], [0.0, 0.0]] {
        let mut s = SqpSolver::new(unbounded_below(x0), settings()).unwrap();
        let r = s.solve();
        assert_eq!(r.status, SolveStatus::Diverged, "from {x0:?}: {r:?}");
        assert_eq!(s.primal(), &x0[..], "the iterate left is the start");
        assert_eq!(r.objective, -x0[0].powi(3) - x0[1]);
        assert!(r.sqp_iterations < 50, "{r:?}");
    }
}

#[test]
fn an_infeasible_equality_is_infeasible_from_any_start() {
    // x1^2 + x2^2 = -1 has no solution; the violation is least at the origin.
    for x0 in [[0.5, 0.5], [0.0, 0.0], [2.0, -1.0]] {
        let nlp = Dense::new(
            2,
            1,
            0,
            &[],
            &[],
            &x0,
            |x| x[0] + x[1],
            |_, g| g.copy_from_slice(&[1.0, 1.0]),
            |x, c| c[0] = x[0] * x[0] + x[1] * x[1] + 1.0,
            |x, j| j.copy_from_slice(&[2.0 * x[0], 2.0 * x[1]]),
            |_, _, l, h| h.copy_from_slice(&[-2.0 * l[0], 0.0, 0.0, -2.0 * l[0]]),
        );
        let mut s = SqpSolver::new(nlp, settings()).unwrap();
        let r = s.solve();
        assert_eq!(r.status, SolveStatus::Infeasible, "from {x0:?}: {r:?}");
        assert!((r.kkt.feasibility - 1.0).abs() < 1e-3, "{r:?}");
        assert!(!r.feasible);
    }
}

#[test]
fn a_spent_budget_stops_the_solve_with_time_limit() {
    let st = SqpSettings::builder()
        .tol(1e-9)
        .max_time(Duration::from_nanos(1))
        .build()
        .unwrap();
    let mut s = SqpSolver::new(hs71(), st).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::TimeLimit, "{r:?}");
    assert_eq!(r.sqp_iterations, 0);
    // HS71's start (1, 5, 5, 1) violates the equality x'x = 40 (it is 52).
    assert!(!r.feasible);
    assert!(s.primal().iter().all(|v| v.is_finite()));
}

#[test]
fn a_solved_problem_is_feasible() {
    let r = SqpSolver::new(hs71(), settings()).unwrap().solve();
    assert_eq!(r.status, SolveStatus::Solved);
    assert!(r.feasible, "{r:?}");
}
