//! The multistart that precedes a failure verdict (see [`SqpSettings::multistart`]).
//!
//! A local method that ends at a minimiser of the constraint violation has only shown that
//! its own iterates cannot reach the feasible set: around obstacles the feasible set has
//! several components (pass left or right of a human), and another start can lie in the
//! basin of a feasible one. The verdict is therefore confirmed from the NLP's initial guess
//! and from each of its alternative starting points before it is reported. The same holds
//! for a numerical failure or the iteration limit (see [`Multistart`]).
//!
//! [`SqpSettings::multistart`]: crate::SqpSettings::multistart
//! [`Multistart`]: crate::Multistart

use super::SqpSolver;
use crate::nlp::Nlp;
use crate::qp::QpBackend;
use crate::status::{SolveResult, SolveStatus};
use std::time::Instant;

impl<P: Nlp, B: QpBackend> SqpSolver<P, B> {
    /// Solves again from the other starting points after `verdict`, the failure of a solve
    /// that started from the initial guess when `from_guess`. Returns the first restart that
    /// solves (after an `Infeasible` verdict also one stopped by a limit at a feasible
    /// point), with the work of every solve counted; otherwise `verdict`, with its iterate
    /// restored and the work of the restarts added.
    pub(super) fn multistart(
        &mut self,
        t0: Instant,
        verdict: SolveResult,
        from_guess: bool,
    ) -> SolveResult {
        self.keep.save(&self.z, &self.lam, &self.mul, &self.muu);
        // The verdict with the work of every start so far.
        let mut total = verdict;
        let starts = self.nlp.restart_points() + usize::from(!from_guess);
        for s in 0..starts {
            if self.settings.max_time.is_some_and(|t| t0.elapsed() >= t) {
                break;
            }
            if from_guess {
                self.nlp.restart_point(s, &mut self.z);
            } else if s == 0 {
                self.nlp.initial_guess(&mut self.z);
            } else {
                self.nlp.restart_point(s - 1, &mut self.z);
            }
            self.lam.fill(0.0);
            self.mul.fill(0.0);
            self.muu.fill(0.0);
            self.warm = true;
            let mut r = self.solve_inner(t0);
            r.restarts = 1;
            let better = match r.status {
                SolveStatus::Solved => true,
                SolveStatus::MaxIterations | SolveStatus::TimeLimit => {
                    verdict.status == SolveStatus::Infeasible
                        && r.kkt.feasibility <= self.settings.tol_feasibility
                }
                _ => false,
            };
            if better {
                r.add_work(&total);
                return r;
            }
            total.add_work(&r);
        }
        self.keep
            .restore(&mut self.z, &mut self.lam, &mut self.mul, &mut self.muu);
        self.warm = true;
        if !self.eval_first_order() {
            total.status = SolveStatus::NumericalError;
        }
        total
    }
}
