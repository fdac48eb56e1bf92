//! The QP answered from a guessed active set, before the interior-point solver is asked.
//!
//! Clarabel cannot be warm-started: each QP costs its 10-15 interior-point iterations even when
//! the previous QP (or the previous control step, shifted) already knows which rows are active.
//! This module takes that knowledge: with the rows of a guessed active set held as equalities
//! and the others dropped, the QP's KKT conditions are one symmetric quasi-definite linear
//! system,
//!
//! ```text
//! [ P     A_W' ] [ d ]   [ -q  ]
//! [ A_W    0   ] [ y ] = [ b_W ],     y = 0 off the working set W,
//! ```
//!
//! factorised once per attempt (QDLDL, on a pattern fixed at setup: rows off the working set
//! keep their entries in the pattern with the value zero). Its solution is the QP's solution
//! exactly when it is primal feasible off `W` (`b - A d >= 0`) and dual feasible on `W`
//! (`y >= 0` on the inequality rows): then every KKT condition of the convex QP holds, and the
//! solution is the one the interior-point method would approach (unique in `d`, the Hessian
//! being positive definite after the convexification). If not, the working set is corrected
//! in the manner of a primal-dual active-set method (rows that are violated join, rows with a
//! negative multiplier leave) a few times; a guess that still fails is abandoned and the QP goes
//! to the interior-point solver. Every accepted answer is verified against the unregularised
//! KKT conditions to the QP tolerance.

use crate::qp::QpStructure;
use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

/// Regularisation of the linear system (removed again by iterative refinement).
const REGULARIZATION: f64 = 1e-9;
/// Most iterative refinement steps against the unregularised system.
const REFINEMENT_STEPS: usize = 3;
/// Refinement stops once the residual is this fraction of the acceptance tolerance.
const REFINEMENT_MARGIN: f64 = 1e-3;
/// A guessed multiplier above this fraction of the largest one puts its row in the guess.
const ACTIVE_FRACTION: f64 = 1e-6;

/// The data of one QP: `P` (upper triangle, the structure's pattern), `q`, `A`, `b`.
#[derive(Clone, Copy)]
struct Data<'a> {
    p: &'a [f64],
    q: &'a [f64],
    a: &'a [f64],
    b: &'a [f64],
}

/// Acceptance tolerances: each row's feasibility relative to its own right-hand side, and
/// stationarity (with the multipliers) in the units of the gradient.
#[derive(Clone, Copy)]
struct Tolerance {
    rows: f64,
    stationarity: f64,
}

impl Tolerance {
    fn times(self, f: f64) -> Tolerance {
        Tolerance {
            rows: f * self.rows,
            stationarity: f * self.stationarity,
        }
    }
}

/// Solves QPs of one structure from a guessed active set; all storage allocated at setup.
pub struct ActiveSetQp {
    n: usize,
    m: usize,
    n_zero: usize,
    max_changes: usize,
    /// The structure's patterns (for products with `P` and `A`).
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    /// Positions in the KKT values of the entries of `P`, of `A` (as `A'` above the diagonal),
    /// of the diagonal of the variable block and of the diagonal of the row block.
    p_map: Vec<usize>,
    a_map: Vec<usize>,
    var_diag: Vec<usize>,
    row_diag: Vec<usize>,
    kkt: Vec<f64>,
    all: Vec<usize>,
    ldl: QDLDLFactorisation<f64>,
    working: Vec<bool>,
    sol: Vec<f64>,
    slack: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
}

impl ActiveSetQp {
    /// Builds the KKT pattern of `s` and its symbolic factorisation; `max_changes` corrections
    /// of the working set are tried after the first guess. `None` if the factorisation cannot
    /// be set up (it then never answers).
    pub fn new(s: &QpStructure, max_changes: usize) -> Option<Self> {
        let (n, m) = (s.n, s.m);
        let dim = n + m;
        let mut colptr = Vec::with_capacity(dim + 1);
        let mut rowval = Vec::new();
        colptr.push(0);
        let mut p_map = vec![0; s.p_rowval.len()];
        let mut var_diag = vec![0; n];
        for j in 0..n {
            let mut entries: Vec<(usize, Option<usize>)> = (s.p_colptr[j]..s.p_colptr[j + 1])
                .map(|t| (s.p_rowval[t], Some(t)))
                .collect();
            if entries.iter().any(|&(r, _)| r > j) {
                return None;
            }
            if !entries.iter().any(|&(r, _)| r == j) {
                entries.push((j, None));
            }
            entries.sort_by_key(|&(r, _)| r);
            for (r, t) in entries {
                if let Some(t) = t {
                    p_map[t] = rowval.len();
                }
                if r == j {
                    var_diag[j] = rowval.len();
                }
                rowval.push(r);
            }
            colptr.push(rowval.len());
        }
        // Rows of A: entries of row i become column n + i of the upper triangle.
        let mut by_row: Vec<Vec<(usize, usize)>> = vec![Vec::new(); m];
        for j in 0..n {
            for t in s.a_colptr[j]..s.a_colptr[j + 1] {
                by_row.get_mut(s.a_rowval[t])?.push((j, t));
            }
        }
        let mut a_map = vec![0; s.a_rowval.len()];
        let mut row_diag = vec![0; m];
        for (i, entries) in by_row.iter().enumerate() {
            for &(j, t) in entries {
                a_map[t] = rowval.len();
                rowval.push(j);
            }
            row_diag[i] = rowval.len();
            rowval.push(n + i);
            colptr.push(rowval.len());
        }
        let nnz = rowval.len();
        let pattern = CscMatrix::new(dim, dim, colptr, rowval, vec![0.0; nnz]);
        let signs = (0..dim).map(|k| if k < n { 1 } else { -1 }).collect();
        let opts = QDLDLSettingsBuilder::default()
            .logical(true)
            .Dsigns(signs)
            .build()
            .ok()?;
        let ldl = QDLDLFactorisation::new(&pattern, Some(opts)).ok()?;
        Some(ActiveSetQp {
            n,
            m,
            n_zero: s.n_zero,
            max_changes,
            p_colptr: s.p_colptr.clone(),
            p_rowval: s.p_rowval.clone(),
            a_colptr: s.a_colptr.clone(),
            a_rowval: s.a_rowval.clone(),
            p_map,
            a_map,
            var_diag,
            row_diag,
            kkt: vec![0.0; nnz],
            all: (0..nnz).collect(),
            ldl,
            working: vec![false; m],
            sol: vec![0.0; dim],
            slack: vec![0.0; m],
            x: vec![0.0; n],
            y: vec![0.0; m],
        })
    }

    /// Primal solution of the last successful attempt.
    pub fn primal(&self) -> &[f64] {
        &self.x
    }

    /// Conic dual (one per row, zero off the active set) of the last successful attempt.
    pub fn dual(&self) -> &[f64] {
        &self.y
    }

    /// Tries to solve `min 1/2 d'Pd + q'd  s.t.  A d + s = b, s in K` (the structure's cones)
    /// with the equality rows and the rows whose entry of `guess` (a previous conic dual)
    /// exceeds a millionth of the largest (at least of 1) as the first working set. True if a
    /// solution satisfying the KKT conditions to `tol` (relative to the data) was found; it is
    /// then in [`primal`](Self::primal) and [`dual`](Self::dual).
    pub fn solve(
        &mut self,
        p: &[f64],
        q: &[f64],
        a: &[f64],
        b: &[f64],
        guess: &[f64],
        tol: f64,
    ) -> bool {
        if p.len() != self.p_map.len()
            || q.len() != self.n
            || a.len() != self.a_map.len()
            || b.len() != self.m
            || guess.len() != self.m
        {
            return false;
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !(finite(p) && finite(q) && finite(a) && finite(b) && finite(guess)) {
            return false;
        }
        let ymax = guess.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
        let threshold = ACTIVE_FRACTION * ymax.max(1.0);
        for (i, w) in self.working.iter_mut().enumerate() {
            *w = i < self.n_zero || guess[i] > threshold;
        }
        // Stationarity in the units of the gradient; each row's feasibility relative to its
        // own right-hand side, so that one far bound does not loosen the test of the others.
        let tol_d = tol * q.iter().fold(1.0f64, |acc, v| acc.max(v.abs()));
        let qp = Data { p, q, a, b };
        let accept = Tolerance {
            rows: tol,
            stationarity: tol_d,
        };
        for _ in 0..=self.max_changes.min(self.m) {
            // `solve_working` leaves the residual at its result in `sol`.
            if !self.solve_working(qp, accept) || !self.residual_within(b, accept) {
                return false;
            }
            // Primal feasibility off the working set, dual feasibility on it (multipliers are
            // in the units of the gradient, so they share the stationarity tolerance).
            let mut changed = false;
            self.slacks(a, b);
            for i in self.n_zero..self.m {
                if self.working[i] && self.y[i] < -tol_d {
                    self.working[i] = false;
                    changed = true;
                } else if !self.working[i] && self.slack[i] < -tol * (1.0 + b[i].abs()) {
                    self.working[i] = true;
                    changed = true;
                }
            }
            if !changed {
                // Clipping the slightly negative multipliers moves stationarity: check again.
                for v in &mut self.y[self.n_zero..] {
                    *v = v.max(0.0);
                }
                return self.stationary_and_on_working_set(qp, accept);
            }
        }
        false
    }

    /// Factorises the KKT system of the working set and solves it with iterative refinement
    /// until the residual is well inside the acceptance tolerances `accept`; the result goes
    /// to `x`, `y` and its residual ([`residual`](Self::residual)) stays in `sol`. False on a
    /// failed factorisation or a non-finite result.
    fn solve_working(&mut self, qp: Data<'_>, accept: Tolerance) -> bool {
        let Data { p, a, .. } = qp;
        let n = self.n;
        self.kkt.fill(0.0);
        for (&k, &v) in self.p_map.iter().zip(p) {
            self.kkt[k] += v;
        }
        for &k in &self.var_diag {
            self.kkt[k] += REGULARIZATION;
        }
        for j in 0..n {
            for t in self.a_colptr[j]..self.a_colptr[j + 1] {
                let on = self.working[self.a_rowval[t]];
                self.kkt[self.a_map[t]] = if on { a[t] } else { 0.0 };
            }
        }
        for (i, &k) in self.row_diag.iter().enumerate() {
            self.kkt[k] = if self.working[i] {
                -REGULARIZATION
            } else {
                -1.0
            };
        }
        self.ldl.update_values(&self.all, &self.kkt);
        if self.ldl.refactor().is_err() {
            return false;
        }
        self.x.fill(0.0);
        self.y.fill(0.0);
        let mut refined = false;
        for step in 0..=REFINEMENT_STEPS {
            // Residual of the unregularised system at the current (x, y).
            self.residual(qp);
            if step > 0 && self.residual_within(qp.b, accept.times(REFINEMENT_MARGIN)) {
                refined = true;
                break;
            }
            self.ldl.solve(&mut self.sol);
            for (v, s) in self.x.iter_mut().zip(&self.sol[..n]) {
                *v += s;
            }
            for (i, (v, s)) in self.y.iter_mut().zip(&self.sol[n..]).enumerate() {
                if self.working[i] {
                    *v += s;
                }
            }
        }
        if !refined {
            // The last correction moved (x, y) after its residual was taken.
            self.residual(qp);
        }
        self.x.iter().chain(&self.y).all(|v| v.is_finite())
    }

    /// `sol = [-q - P x - A_W' y; b_W - A_W x]` (zero on rows off the working set).
    fn residual(&mut self, qp: Data<'_>) {
        let Data { p, q, a, b } = qp;
        let n = self.n;
        let (top, bottom) = self.sol.split_at_mut(n);
        for (r, v) in top.iter_mut().zip(q) {
            *r = -v;
        }
        for j in 0..n {
            for t in self.p_colptr[j]..self.p_colptr[j + 1] {
                let r = self.p_rowval[t];
                top[r] -= p[t] * self.x[j];
                if r != j {
                    top[j] -= p[t] * self.x[r];
                }
            }
        }
        for (i, r) in bottom.iter_mut().enumerate() {
            *r = if self.working[i] { b[i] } else { 0.0 };
        }
        for j in 0..n {
            for t in self.a_colptr[j]..self.a_colptr[j + 1] {
                let i = self.a_rowval[t];
                if self.working[i] {
                    top[j] -= a[t] * self.y[i];
                    bottom[i] -= a[t] * self.x[j];
                }
            }
        }
    }

    /// Whether `(x, y)` is stationary and holds each working row as an equality, to `accept`.
    fn stationary_and_on_working_set(&mut self, qp: Data<'_>, accept: Tolerance) -> bool {
        self.residual(qp);
        self.residual_within(qp.b, accept)
    }

    /// Whether the residual in `sol` (of [`residual`](Self::residual)) is within `tol`:
    /// stationarity, and each working row relative to its right-hand side.
    fn residual_within(&self, b: &[f64], tol: Tolerance) -> bool {
        let (top, bottom) = self.sol.split_at(self.n);
        top.iter().all(|r| r.abs() <= tol.stationarity)
            && bottom
                .iter()
                .zip(b)
                .all(|(r, bi)| r.abs() <= tol.rows * (1.0 + bi.abs()))
    }

    /// `slack[i] = b_i - A_i x`, the conic slack of every row.
    fn slacks(&mut self, a: &[f64], b: &[f64]) {
        let s = &mut self.slack;
        s.copy_from_slice(b);
        for j in 0..self.n {
            for t in self.a_colptr[j]..self.a_colptr[j + 1] {
                s[self.a_rowval[t]] -= a[t] * self.x[j];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `min 1/2 (d0^2 + d1^2) - 2 d0 - 2 d1` (unconstrained minimiser (2, 2)) with the rows
    /// `d0 + d1 = 1` (zero cone), `d0 <= 0.2` and `d1 <= 5` (non-negative cone: `b - A d >= 0`).
    /// The solution is `d = (0.2, 0.8)` with the equality's multiplier 1.2 and the first
    /// inequality's 0.6 (`P d + q + A' y = 0`); the second inequality is inactive.
    fn qp() -> (QpStructure, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let s = QpStructure {
            n: 2,
            m: 3,
            p_colptr: vec![0, 1, 2],
            p_rowval: vec![0, 1],
            // Column 0: rows 0, 1; column 1: rows 0, 2.
            a_colptr: vec![0, 2, 4],
            a_rowval: vec![0, 1, 0, 2],
            n_zero: 1,
            n_nonneg: 2,
            stages: None,
        };
        let (p, q) = (vec![1.0, 1.0], vec![-2.0, -2.0]);
        let (a, b) = (vec![1.0, 1.0, 1.0, 1.0], vec![1.0, 0.2, 5.0]);
        (s, p, q, a, b)
    }

    fn close(x: &[f64], y: &[f64]) -> bool {
        x.iter().zip(y).all(|(a, b)| (a - b).abs() < 1e-9)
    }

    #[test]
    fn the_right_guess_gives_the_solution() {
        let (s, p, q, a, b) = qp();
        let mut g = ActiveSetQp::new(&s, 0).unwrap();
        assert!(g.solve(&p, &q, &a, &b, &[0.0, 1.0, 0.0], 1e-9));
        assert!(close(g.primal(), &[0.2, 0.8]), "{:?}", g.primal());
        assert!(close(g.dual(), &[1.2, 0.6, 0.0]), "{:?}", g.dual());
    }

    #[test]
    fn a_wrong_guess_is_corrected_or_refused() {
        let (s, p, q, a, b) = qp();
        // Nothing guessed active: the first system gives d = (0.5, 0.5), which violates
        // d0 <= 0.2; one correction adds that row.
        let mut none = ActiveSetQp::new(&s, 0).unwrap();
        assert!(!none.solve(&p, &q, &a, &b, &[0.0; 3], 1e-9));
        let mut one = ActiveSetQp::new(&s, 1).unwrap();
        assert!(one.solve(&p, &q, &a, &b, &[0.0; 3], 1e-9));
        assert!(close(one.primal(), &[0.2, 0.8]));
        // Both inequalities guessed active: with the equality the three rows ask for
        // d0 + d1 = 1, d0 = 0.2 and d1 = 5, which no d satisfies; the regularised system's
        // answer misses the working rows and the guess is refused.
        let mut both = ActiveSetQp::new(&s, 3).unwrap();
        assert!(!both.solve(&p, &q, &a, &b, &[0.0, 1.0, 1.0], 1e-9));
    }

    #[test]
    fn a_negative_multiplier_leaves_the_working_set() {
        let (s, p, mut q, a, mut b) = qp();
        // Minimiser (0, 1) on the equality: d0 <= 0.2 is inactive there, and holding it as an
        // equality gives it a negative multiplier; one correction drops it.
        q.copy_from_slice(&[0.0, -2.0]);
        b[1] = 0.2;
        let mut g = ActiveSetQp::new(&s, 0).unwrap();
        assert!(!g.solve(&p, &q, &a, &b, &[0.0, 1.0, 0.0], 1e-9));
        let mut g = ActiveSetQp::new(&s, 1).unwrap();
        assert!(g.solve(&p, &q, &a, &b, &[0.0, 1.0, 0.0], 1e-9));
        assert!(close(g.primal(), &[-0.5, 1.5]), "{:?}", g.primal());
        assert!(close(g.dual(), &[0.5, 0.0, 0.0]), "{:?}", g.dual());
    }

    #[test]
    fn a_far_row_does_not_loosen_the_test_of_the_others() {
        // The QP above with a fourth row, d1 <= 1e12 (a far bound). With nothing guessed
        // active, the first system's d = (0.5, 0.5) violates d0 <= 0.2 by 0.3; a tolerance
        // scaled by the largest right-hand side (1e-9 * 1e12) would accept it.
        let (mut s, p, q, _, _) = qp();
        s.m = 4;
        s.n_nonneg = 3;
        s.a_colptr = vec![0, 2, 5];
        s.a_rowval = vec![0, 1, 0, 2, 3];
        let a = vec![1.0; 5];
        let b = vec![1.0, 0.2, 5.0, 1e12];
        let mut g = ActiveSetQp::new(&s, 0).unwrap();
        assert!(!g.solve(&p, &q, &a, &b, &[0.0; 4], 1e-9));
        let mut g = ActiveSetQp::new(&s, 1).unwrap();
        assert!(g.solve(&p, &q, &a, &b, &[0.0; 4], 1e-9));
        assert!(close(g.primal(), &[0.2, 0.8]), "{:?}", g.primal());
    }

    #[test]
    fn wrong_lengths_are_refused() {
        let (s, p, q, a, b) = qp();
        let mut g = ActiveSetQp::new(&s, 3).unwrap();
        assert!(!g.solve(&p, &q, &a, &b[..2], &[0.0; 3], 1e-9));
        assert!(!g.solve(&p, &q, &a, &b, &[0.0; 2], 1e-9));
    }

    #[test]
    fn non_finite_data_is_refused() {
        let (s, p, mut q, a, mut b) = qp();
        q[0] = f64::NAN;
        let mut g = ActiveSetQp::new(&s, 3).unwrap();
        assert!(!g.solve(&p, &q, &a, &b, &[0.0, 1.0, 0.0], 1e-9));
        // A non-finite value on a row off the working set, or in the guess, is refused too.
        q[0] = -2.0;
        b[2] = f64::INFINITY;
        assert!(!g.solve(&p, &q, &a, &b, &[0.0, 1.0, 0.0], 1e-9));
        b[2] = 5.0;
        assert!(!g.solve(&p, &q, &a, &b, &[0.0, 1.0, f64::NAN], 1e-9));
        assert!(g.solve(&p, &q, &a, &b, &[0.0, 1.0, 0.0], 1e-9));
    }
}
