//! The best feasible iterate of a solve, returned when a limit stops the solve elsewhere.
//!
//! A solve stopped by the iteration or time limit leaves its last iterate, and a caller that
//! applies only feasible points (real-time MPC) must then discard it if it is infeasible. An
//! SQP's iterates need not stay feasible: one that slides off a ridge of the objective (which
//! side of an obstacle to pass) leaves the feasible set by a little on its way, and the
//! limit can fall just there, after dozens of feasible iterates. The solver therefore keeps
//! the feasible iterate with the lowest objective seen in the current start and, when a limit
//! ends the solve at an infeasible one, returns that iterate instead; the status stays the
//! limit's, with the residuals of the point returned.

use super::Iterate;
use super::SqpSolver;
use crate::nlp::Nlp;
use crate::qp::QpBackend;
use crate::status::SolveResult;

/// The best feasible iterate of the current start and its objective.
pub(super) struct BestFeasible {
    iterate: Iterate,
    /// Objective of the stored point; `INFINITY` while nothing is stored.
    f: f64,
}

impl BestFeasible {
    pub(super) fn new(n: usize, m: usize, nl: usize, nu: usize) -> Self {
        BestFeasible {
            iterate: Iterate::new(n, m, nl, nu),
            f: f64::INFINITY,
        }
    }

    /// Forgets the stored point (at the start of each solve and each restart).
    pub(super) fn clear(&mut self) {
        self.f = f64::INFINITY;
    }

    fn held(&self) -> bool {
        self.f.is_finite()
    }
}

impl<P: Nlp, B: QpBackend> SqpSolver<P, B> {
    /// Stores the current iterate if it is feasible (to the feasibility tolerance) and its
    /// objective is lower than that of the stored one.
    pub(super) fn offer_best(&mut self, feasibility: f64) {
        if feasibility <= self.settings.tol_feasibility && self.f < self.best.f {
            self.best
                .iterate
                .save(&self.z, &self.lam, &self.mul, &self.muu);
            self.best.f = self.f;
        }
    }

    /// At a limit: if the current iterate is infeasible and a feasible one was stored, makes
    /// that the iterate and updates `res` (objective, residuals, `best_feasible_iterate`).
    /// False only if the stored point no longer evaluates to finite values, which cannot
    /// happen for a point that did.
    pub(super) fn fall_back_to_best(&mut self, res: &mut SolveResult) -> bool {
        if res.kkt.feasibility <= self.settings.tol_feasibility || !self.best.held() {
            return true;
        }
        self.best
            .iterate
            .restore(&mut self.z, &mut self.lam, &mut self.mul, &mut self.muu);
        if !self.eval_first_order() {
            return false;
        }
        res.objective = self.f;
        res.kkt = self.residuals(false);
        res.best_feasible_iterate = true;
        true
    }
}
