//! Infeasibility handling of the elastic phase: the first-order test of the violation and
//! the bound push of the restart.

use super::{l1_violation, SqpSolver};
use crate::nlp::Nlp;
use crate::qp::QpBackend;

/// Relative distance of the bound push (see `push_into_bounds`).
const BOUND_PUSH: f64 = 1e-2;
/// Tolerance of the first-order conditions of the violation (see `violation_kkt`).
pub(super) const VIOLATION_KKT_TOL: f64 = 1e-5;

impl<P: Nlp, B: QpBackend> SqpSolver<P, B> {
    /// First-order optimality of the current point for the problem of minimising the l1
    /// violation `theta` within the bounds, with the multipliers of the last elastic QP
    /// (weight `w`) scaled to a subgradient: returns `(stationarity, complementarity)`, the
    /// largest projected-gradient entry of `theta` and `theta + y' c >= 0`.
    pub(super) fn violation_kkt(&mut self, w: f64) -> (f64, f64) {
        let (m_eq, m) = (self.shape.m_eq, self.c.len());
        for (k, y) in self.bs[..m].iter_mut().enumerate() {
            let v = self.lq[k] / w;
            *y = if k < m_eq {
                v.clamp(-1.0, 1.0)
            } else {
                v.clamp(0.0, 1.0)
            };
        }
        // r = -grad theta = J' y.
        self.r.fill(0.0);
        let jp = &self.shape.jacobian;
        for ((&row, &col), &v) in jp.rows.iter().zip(&jp.cols).zip(&self.jac) {
            self.r[col] += v * self.bs[row];
        }
        // z_i + r_i projected onto the bounds, minus z_i.
        for (&i, &l) in self.shape.lower_bounded.iter().zip(&self.lo) {
            self.r[i] = self.r[i].max(l - self.z[i]);
        }
        for (&i, &u) in self.shape.upper_bounded.iter().zip(&self.up) {
            self.r[i] = self.r[i].min(u - self.z[i]);
        }
        let stat = self.r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let yc: f64 = self.bs[..m].iter().zip(&self.c).map(|(y, c)| y * c).sum();
        let comp = l1_violation(&self.c, m_eq) + yc;
        (stat, comp)
    }

    /// Moves every variable strictly inside its bounds, by
    /// `min(1e-2 max(1, |bound|), 1e-2 (upper - lower))` (the bound push of interior-point
    /// methods); variables with equal bounds stay where they are.
    pub(super) fn push_into_bounds(&mut self) {
        let (lb, ub) = (&self.shape.lower_bounded, &self.shape.upper_bounded);
        let range = |i: usize, j: &mut usize, other: &[usize], vals: &[f64], own: f64| {
            while *j < other.len() && other[*j] < i {
                *j += 1;
            }
            if *j < other.len() && other[*j] == i {
                (vals[*j] - own).abs()
            } else {
                f64::INFINITY
            }
        };
        let mut j = 0;
        for (&i, &l) in lb.iter().zip(&self.lo) {
            let r = range(i, &mut j, ub, &self.up, l);
            let p = (BOUND_PUSH * l.abs().max(1.0)).min(BOUND_PUSH * r);
            self.z[i] = self.z[i].max(l + p);
        }
        let mut j = 0;
        for (&i, &u) in ub.iter().zip(&self.up) {
            let r = range(i, &mut j, lb, &self.lo, u);
            let p = (BOUND_PUSH * u.abs().max(1.0)).min(BOUND_PUSH * r);
            self.z[i] = self.z[i].min(u - p);
        }
    }
}
