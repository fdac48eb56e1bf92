//! The step of one SQP iteration: backtracking on the l1 merit, the second-order correction,
//! and the retry with a tighter QP.

use super::{all_finite, l1_violation, SqpSolver};
use crate::nlp::Nlp;
use crate::qp::{QpBackend, QpStatus};
use crate::status::SolveResult;

/// Smallest step length tried before the line search gives up.
const MIN_STEP: f64 = 1e-6;

impl<P: Nlp, B: QpBackend> SqpSolver<P, B> {
    /// Backtracking on the l1 merit `f + nu * theta` along `d` (with a second-order
    /// correction of a rejected full step); returns the accepted step length, with the trial
    /// point in `zt` and its objective in `f`.
    pub(super) fn line_search(
        &mut self,
        nu: f64,
        theta: f64,
        theta_lin: f64,
        elastic: bool,
        res: &mut SolveResult,
    ) -> Option<f64> {
        let st = self.settings;
        let phi0 = self.f + nu * theta;
        let gd: f64 = self.g.iter().zip(&self.d).map(|(a, b)| a * b).sum();
        let dd = (gd + nu * (theta_lin - theta)).min(0.0);
        let slack = 1e-14 * phi0.abs().max(1.0);
        let mut alpha = 1.0;
        loop {
            for ((t, z), d) in self.zt.iter_mut().zip(&self.z).zip(&self.d) {
                *t = z + alpha * d;
            }
            let ft = self.nlp.objective(&self.zt);
            self.nlp.constraints(&self.zt, &mut self.ct);
            let finite = ft.is_finite() && all_finite(&self.ct);
            if finite {
                let phit = ft + nu * l1_violation(&self.ct, self.shape.m_eq);
                if phit <= phi0 + st.armijo * alpha * dd + slack {
                    self.f = ft;
                    return Some(alpha);
                }
            }
            if alpha == 1.0
                && finite
                && !elastic
                && st.second_order_correction
                && self.second_order_correction(res)
            {
                let ft = self.nlp.objective(&self.zt);
                self.nlp.constraints(&self.zt, &mut self.ct);
                if ft.is_finite() && all_finite(&self.ct) {
                    let phit = ft + nu * l1_violation(&self.ct, self.shape.m_eq);
                    if phit <= phi0 + st.armijo * dd + slack {
                        self.f = ft;
                        return Some(alpha);
                    }
                }
            }
            alpha *= st.backtrack;
            if alpha < MIN_STEP {
                return None;
            }
        }
    }

    /// Solves the normal QP again to a tolerance 1000 times tighter (not below 1e-12): near a
    /// solution, the step of an inexact QP can fail to decrease the merit function when its
    /// constraint residuals, weighted by the penalty, exceed the predicted decrease. On success
    /// the step and the QP multipliers are replaced.
    pub(super) fn tight_step(&mut self, res: &mut SolveResult) -> bool {
        let status = self
            .qp_tight
            .solve(&self.pv, &self.g, &self.asm.a, &self.asm.b);
        res.qp_iterations += self.qp_tight.iterations();
        res.backend_qps += 1;
        if status != QpStatus::Solved {
            return false;
        }
        self.d.copy_from_slice(self.qp_tight.primal());
        self.lq.copy_from_slice(self.qp_tight.dual());
        true
    }

    /// Second-order correction of a rejected full step: solves the QP again with the
    /// constraint values `c(z + d) - J d` and, on success, writes `z + d_soc` into `zt`.
    fn second_order_correction(&mut self, res: &mut SolveResult) -> bool {
        let m = self.c.len();
        self.bs.copy_from_slice(&self.asm.b);
        self.bs[..m].copy_from_slice(&self.ct);
        let jp = &self.shape.jacobian;
        for ((&r, &c), &v) in jp.rows.iter().zip(&jp.cols).zip(&self.jac) {
            self.bs[r] -= v * self.d[c];
        }
        let status = self.solve_normal_qp(true, res);
        res.soc_iterations += 1;
        status == QpStatus::Solved
    }
}
