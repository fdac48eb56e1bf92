//! One start of the SQP iteration, phase by phase: form the QP, solve it (elastic when the
//! normal QP fails), judge the elastic phase, and take the step (a line search, or the full
//! step of a real-time iteration). The method is described in the module documentation of
//! [`super`].

use super::infeasibility::VIOLATION_KKT_TOL;
use super::kkt::all_finite;
use super::{inf_violation, l1_violation, SqpSolver};
use crate::nlp::Nlp;
use crate::qp::{QpBackend, QpStatus};
use crate::settings::{HessianMode, SqpMode};
use crate::status::{InputError, SolveResult, SolveStatus};
use crate::timers::{timed, Phase};
use std::time::Instant;

/// A normal step accepted at less than this length raises the step regularisation.
const REGULARIZE_BELOW: f64 = 0.5;
/// Growth (after a short step) and decay (after a full step) of the step regularisation.
const REGULARIZATION_FACTOR: f64 = 10.0;
/// An elastic iteration stalls when the violation falls by less than this fraction.
const STALL_DECREASE: f64 = 1e-3;
/// Consecutive stalled elastic iterations after which the violation counts as minimised.
const STALL_ITERATIONS: usize = 10;
/// An elastic iteration at the largest weight is flat when its QP predicts that a full step
/// lowers the violation by less than this fraction.
const FLAT_DECREASE: f64 = 1e-2;
/// Consecutive flat elastic iterations after which the violation counts as minimised.
const FLAT_ITERATIONS: usize = 3;
/// A flat iteration counts only while the violation the QP predicts stays above this multiple
/// of the feasibility tolerance: near the tolerance a slow approach is still an approach.
const FLAT_FLOOR: f64 = 1e2;
/// Consecutive line searches that shorten the step after which bound decoupling is switched
/// off for the rest of the solve (see [`crate::SqpSettings::decouple_bounds`]).
const DECOUPLING_SHORT_STEPS: usize = 5;
/// An objective or an iterate entry of this magnitude has diverged (IPOPT's
/// `diverging_iterates_tol`).
const DIVERGENCE_SCALE: f64 = 1e20;
/// A step is blind when its curvature in the QP is at most this multiple of the curvature
/// floor (the smallest eigenvalue kept plus the step regularisation).
const BLIND_CURVATURE: f64 = 2.0;
/// Consecutive blind full steps that lower the objective and grow the iterate after which
/// the solve counts as diverging.
const BLIND_STEPS: usize = 10;
/// Initial weight of the l1 merit function, and its weight again after an elastic phase.
const PENALTY_INIT: f64 = 10.0;
/// The merit weight is kept at least this multiple of the largest QP multiplier.
const PENALTY_MARGIN: f64 = 1.1;
/// Initial weight of the elastic variables when a QP is infeasible; it grows tenfold per
/// elastic iteration.
const ELASTIC_PENALTY: f64 = 1e3;
/// Largest weight of the elastic variables.
const ELASTIC_PENALTY_MAX: f64 = 1e8;

/// What one start carries from one SQP iteration to the next.
struct IterationState {
    /// Weight of the l1 merit function.
    nu: f64,
    /// Weight of the elastic variables.
    w_el: f64,
    /// The bound push of the infeasibility restart has been used.
    pushed: bool,
    /// Consecutive elastic iterations without relative progress of the violation.
    stall: usize,
    /// Consecutive flat elastic iterations (see `FLAT_DECREASE`).
    flat: usize,
    /// Violation at the previous elastic iteration (`INFINITY` outside the elastic phase).
    theta_prev: f64,
    /// Consecutive line searches that shortened the step while bounds were decoupled.
    short_steps: usize,
    /// Levenberg-Marquardt regularisation added to the normal QPs' Hessian.
    reg: f64,
    /// The next iteration goes straight to the elastic QP: the line search of a normal step
    /// failed at an infeasible iterate.
    force_elastic: bool,
    /// Consecutive blind full steps (see [`SqpSolver::diverging`]).
    blind_steps: usize,
}

impl IterationState {
    /// The state at the start of a start: initial weights, nothing counted yet.
    fn new() -> Self {
        IterationState {
            nu: PENALTY_INIT,
            w_el: ELASTIC_PENALTY,
            pushed: false,
            stall: 0,
            flat: 0,
            theta_prev: f64::INFINITY,
            short_steps: 0,
            reg: 0.0,
            force_elastic: false,
            blind_steps: 0,
        }
    }
}

/// How the elastic phase judges an elastic iteration.
enum ElasticVerdict {
    /// Take the elastic step.
    Step,
    /// The iterate was pushed into its bounds: iterate again from there.
    Restarted,
    /// The violation is locally minimal above the tolerance.
    Infeasible,
}

/// How a line-search step ended.
enum StepOutcome {
    /// The step was taken.
    Taken,
    /// No step was taken; the next iteration solves the elastic QP.
    Elastic,
    /// The solve ends with this status.
    Stop(SolveStatus),
}

impl<P: Nlp, B: QpBackend> SqpSolver<P, B> {
    /// Runs one start from the stored iterate (or the initial guess) until a verdict.
    pub(super) fn solve_inner(&mut self, t0: Instant) -> SolveResult {
        let mut res = SolveResult::empty(SolveStatus::MaxIterations);
        if let Err(e) = self.begin_start() {
            return SolveResult::invalid(e);
        }
        if !self.eval_first_order() {
            res.status = SolveStatus::NumericalError;
            return res;
        }
        res.objective = self.f;
        let deadline = self.settings.max_time.map(|t| t0 + t);
        self.qp.set_deadline(deadline);
        self.qp_el.set_deadline(deadline);
        self.qp_tight.set_deadline(deadline);
        let full = self.settings.mode == SqpMode::Full;
        let mut it = IterationState::new();
        loop {
            res.kkt = self.residuals(false);
            if full && self.converged(&res.kkt) {
                res.status = SolveStatus::Solved;
                return res;
            }
            if full {
                self.offer_best(res.kkt.feasibility);
            }
            if res.sqp_iterations >= self.settings.max_iter {
                return self.stop_at_limit(res, SolveStatus::MaxIterations);
            }
            if out_of_time(deadline) {
                return self.stop_at_limit(res, SolveStatus::TimeLimit);
            }
            let Some(decoupled) = self.form_qp(&it) else {
                res.status = SolveStatus::NumericalError;
                return res;
            };
            let normal = if it.force_elastic {
                QpStatus::Failed
            } else {
                self.solve_normal_qp(false, &mut res)
            };
            res.sqp_iterations += 1;
            let elastic = normal != QpStatus::Solved;
            let theta_lin = if elastic {
                it.force_elastic = false;
                timed!(self.clock => Phase::ElasticQp; self.elastic_qp(&it, decoupled, &mut res))
            } else {
                Some(0.0)
            };
            if out_of_time(deadline) {
                return self.stop_at_limit(res, SolveStatus::TimeLimit);
            }
            let Some(theta_lin) = theta_lin else {
                res.status = SolveStatus::NumericalError;
                return res;
            };
            // Convergence with the QP multipliers at the current point.
            let kkt_qp = self.residuals(true);
            if full && self.converged(&kkt_qp) {
                self.take_qp_multipliers(1.0);
                res.kkt = kkt_qp;
                res.status = SolveStatus::Solved;
                return res;
            }
            let theta = l1_violation(&self.c, self.shape.m_eq);
            if elastic {
                match self.judge_elastic(&mut it, theta, theta_lin) {
                    ElasticVerdict::Step => {}
                    ElasticVerdict::Restarted => {
                        if !self.eval_first_order() {
                            res.status = SolveStatus::NumericalError;
                            return res;
                        }
                        res.objective = self.f;
                        continue;
                    }
                    ElasticVerdict::Infeasible => return self.infeasible(res),
                }
            } else {
                self.leave_elastic(&mut it);
            }
            it.nu = it.nu.max(PENALTY_MARGIN * self.qp_multiplier_max());
            if !full {
                return self.rti_step(res, elastic, theta_lin);
            }
            match self.take_step(&mut it, theta, theta_lin, elastic, decoupled, &mut res) {
                StepOutcome::Taken => res.objective = self.f,
                StepOutcome::Elastic => {}
                StepOutcome::Stop(SolveStatus::Diverged) => return self.diverged(res),
                StepOutcome::Stop(status) => {
                    res.status = status;
                    return res;
                }
            }
        }
    }

    /// Loads the bounds and the starting point of a start (the initial guess unless the
    /// stored iterate is warm), checks both, and projects the point onto the bounds.
    fn begin_start(&mut self) -> Result<(), InputError> {
        self.nlp.bounds(&mut self.lo, &mut self.up);
        if let Some(e) = self.check_bounds() {
            return Err(e);
        }
        if !self.warm {
            // Into the scratch point first: a refused guess leaves the iterate as it was.
            self.nlp.initial_guess(&mut self.zt);
            if let Some(index) = self.zt.iter().position(|v| !v.is_finite()) {
                let what = "initial guess";
                return Err(InputError::NonFinite { what, index });
            }
            self.z.copy_from_slice(&self.zt);
            self.lam.fill(0.0);
            self.mul.fill(0.0);
            self.muu.fill(0.0);
        }
        // A NaN would vanish in the projection (`f64::max` drops it), so it is refused here;
        // a refused warm start is dropped, and the iterate zeroed, so that none leaks out.
        let multipliers = self.lam.iter().chain(&self.mul).chain(&self.muu);
        let refused = match self.z.iter().position(|v| !v.is_finite()) {
            Some(index) => Some(("warm start", index)),
            None => multipliers
                .into_iter()
                .position(|v| !v.is_finite())
                .map(|index| ("warm-start multipliers", index)),
        };
        if let Some((what, index)) = refused {
            self.warm = false;
            for v in [&mut self.z, &mut self.lam, &mut self.mul, &mut self.muu] {
                v.fill(0.0);
            }
            return Err(InputError::NonFinite { what, index });
        }
        self.project();
        self.best.clear();
        self.start.save(&self.z, &self.lam, &self.mul, &self.muu);
        // From here on the stored iterate is meaningful even if the solve fails.
        self.warm = true;
        Ok(())
    }

    /// Hessian, convexification (with the step regularisation of normal QPs) and the QP data
    /// at the current iterate. Returns whether bounds were decoupled; `None` if the Hessian
    /// is not finite.
    fn form_qp(&mut self, it: &IterationState) -> Option<bool> {
        let st = self.settings;
        let lam: &[f64] = match st.hessian {
            HessianMode::Exact => &self.lam,
            HessianMode::GaussNewton => &self.zeros,
        };
        timed!(self.clock => Phase::Hessian; self.nlp.hessian(&self.z, 1.0, lam, &mut self.hess));
        if !all_finite(&self.hess) {
            return None;
        }
        let decoupled = st.decouple_bounds && it.short_steps < DECOUPLING_SHORT_STEPS;
        timed!(self.clock => Phase::Assembly; self.assemble(decoupled, it.reg));
        Some(decoupled)
    }

    /// The convexified Hessian (decoupled at the bounds, shifted by `reg`) and the normal QP's
    /// data.
    fn assemble(&mut self, decoupled: bool, reg: f64) {
        let on_bound: &[bool] = if decoupled {
            self.mark_on_bound();
            &self.on_bound
        } else {
            &[]
        };
        let min_eigenvalue = self.settings.min_eigenvalue;
        self.conv
            .convexify_decoupled(&self.hess, on_bound, min_eigenvalue, &mut self.pv);
        if reg > 0.0 {
            self.conv.shift_diagonal(&mut self.pv, reg);
        }
        self.asm
            .fill(&self.z, &self.c, &self.jac, &self.lo, &self.up);
    }

    /// Solves the elastic QP; the step goes to `d` and the dual to `lq`. Returns the
    /// linearised violation at the step, `None` if the QP solver failed.
    fn elastic_qp(
        &mut self,
        it: &IterationState,
        decoupled: bool,
        res: &mut SolveResult,
    ) -> Option<f64> {
        let st = self.settings;
        // The violation is minimised with the coupled Hessian: the elastic steps leave the
        // bounds more often than they keep them.
        if decoupled || it.reg > 0.0 {
            self.conv
                .convexify(&self.hess, st.min_eigenvalue, &mut self.pv);
        }
        self.asm.fill_elastic(
            &self.z, &self.g, &self.c, &self.jac, &self.lo, &self.up, it.w_el,
        );
        let status = self
            .qp_el
            .solve(&self.pv, &self.asm.q_el, &self.asm.a_el, &self.asm.b_el);
        res.qp_iterations += self.qp_el.iterations();
        res.backend_qps += 1;
        res.elastic_iterations += 1;
        if status != QpStatus::Solved {
            return None;
        }
        let (n, k) = (self.shape.n, self.lq.len());
        self.d.copy_from_slice(&self.qp_el.primal()[..n]);
        self.lq.copy_from_slice(&self.qp_el.dual()[..k]);
        Some(self.asm.elastic_violation(self.qp_el.primal()))
    }

    /// Judges an elastic iteration with violation `theta` and linearised violation
    /// `theta_lin`: a point that (locally) minimises the violation above the tolerance is
    /// pushed into its bounds the first time ([`crate::SqpSettings::infeasibility_restart`])
    /// and declared infeasible the second; otherwise the weights grow.
    fn judge_elastic(
        &mut self,
        it: &mut IterationState,
        theta: f64,
        theta_lin: f64,
    ) -> ElasticVerdict {
        let st = self.settings;
        it.stall = if theta > (1.0 - STALL_DECREASE) * it.theta_prev {
            it.stall + 1
        } else {
            0
        };
        it.theta_prev = theta;
        let flat = it.w_el >= ELASTIC_PENALTY_MAX
            && theta - theta_lin <= FLAT_DECREASE * theta
            && theta_lin > FLAT_FLOOR * st.tol_feasibility;
        it.flat = if flat { it.flat + 1 } else { 0 };
        if inf_violation(&self.c, self.shape.m_eq) > st.tol_feasibility {
            let (vs, vc) = self.violation_kkt(it.w_el);
            let jscale = self.jac.iter().fold(1.0f64, |a, v| a.max(v.abs()));
            // First-order point of the violation (see `violation_kkt`).
            let kkt_point =
                vs <= VIOLATION_KKT_TOL * jscale && vc <= VIOLATION_KKT_TOL * theta.max(1.0);
            // The linearised violation cannot be reduced although the objective no longer
            // matters in the elastic QP (largest weight).
            let no_decrease =
                it.w_el >= ELASTIC_PENALTY_MAX && theta - theta_lin <= 1e-6 * theta.max(1.0);
            // The QP keeps predicting almost no decrease: the violation is close to
            // stationary, if not to the first-order tolerance above.
            let flat = it.flat >= FLAT_ITERATIONS;
            let stalled = it.stall >= STALL_ITERATIONS;
            if kkt_point || no_decrease || flat || stalled {
                if it.pushed || !st.infeasibility_restart {
                    return ElasticVerdict::Infeasible;
                }
                // Once per solve: the iterate may sit on a degenerate point of the violation
                // (e.g. on a bound where the linearisation loses rank).
                it.pushed = true;
                self.push_into_bounds();
                self.lam.fill(0.0);
                self.mul.fill(0.0);
                self.muu.fill(0.0);
                it.nu = PENALTY_INIT;
                it.w_el = ELASTIC_PENALTY;
                it.stall = 0;
                it.flat = 0;
                it.theta_prev = f64::INFINITY;
                return ElasticVerdict::Restarted;
            }
        }
        it.nu = it.nu.max(it.w_el);
        it.w_el = (it.w_el * 10.0).min(ELASTIC_PENALTY_MAX);
        ElasticVerdict::Step
    }

    /// A normal iteration after elastic ones: the elastic weight (up to
    /// `ELASTIC_PENALTY_MAX`) is no longer needed in the merit function, where it would let
    /// rounding-level constraint residuals outweigh the objective; the multipliers set the
    /// penalty again.
    fn leave_elastic(&mut self, it: &mut IterationState) {
        it.stall = 0;
        it.flat = 0;
        if it.theta_prev.is_finite() {
            it.nu = PENALTY_INIT;
        }
        it.theta_prev = f64::INFINITY;
    }

    /// The real-time iteration: the full step, the QP's multipliers, and the verdict of the
    /// one QP.
    fn rti_step(&mut self, mut res: SolveResult, elastic: bool, theta_lin: f64) -> SolveResult {
        for ((t, z), d) in self.zt.iter_mut().zip(&self.z).zip(&self.d) {
            *t = z + d;
        }
        std::mem::swap(&mut self.z, &mut self.zt);
        self.take_qp_multipliers(1.0);
        if !self.eval_first_order() {
            res.status = SolveStatus::NumericalError;
            return res;
        }
        res.objective = self.f;
        res.kkt = self.residuals(false);
        res.status = if elastic && theta_lin > self.settings.tol_feasibility {
            SolveStatus::Infeasible
        } else {
            SolveStatus::Solved
        };
        res
    }

    /// The line search along the QP's step (once more with a tighter QP if it fails on a
    /// normal step), the update of the regularisation and the move to the accepted point.
    fn take_step(
        &mut self,
        it: &mut IterationState,
        theta: f64,
        theta_lin: f64,
        elastic: bool,
        decoupled: bool,
        res: &mut SolveResult,
    ) -> StepOutcome {
        let st = self.settings;
        let f_start = self.f;
        let mut alpha = timed!(self.clock => Phase::LineSearch;
            self.line_search(it.nu, theta, theta_lin, elastic, res));
        if alpha.is_none()
            && !elastic
            && timed!(self.clock => Phase::BackendQp; self.tight_step(res))
        {
            it.nu = it.nu.max(PENALTY_MARGIN * self.qp_multiplier_max());
            alpha = timed!(self.clock => Phase::LineSearch;
                self.line_search(it.nu, theta, theta_lin, elastic, res));
        }
        let Some(alpha) = alpha else {
            if elastic {
                return StepOutcome::Stop(SolveStatus::Infeasible);
            }
            // A normal step that does not lower the merit at an infeasible point: the
            // violation is judged by the elastic phase instead.
            if inf_violation(&self.c, self.shape.m_eq) > st.tol_feasibility {
                it.force_elastic = true;
                return StepOutcome::Elastic;
            }
            return StepOutcome::Stop(SolveStatus::NumericalError);
        };
        let floor = st.min_eigenvalue + it.reg;
        if decoupled {
            it.short_steps = if alpha < 1.0 { it.short_steps + 1 } else { 0 };
        }
        let r0 = st.step_regularization;
        if r0 > 0.0 && !elastic {
            if alpha < REGULARIZE_BELOW {
                it.reg = (it.reg * REGULARIZATION_FACTOR).max(r0);
            } else if alpha == 1.0 {
                it.reg /= REGULARIZATION_FACTOR;
                if it.reg < r0 {
                    it.reg = 0.0;
                }
            }
        }
        std::mem::swap(&mut self.z, &mut self.zt);
        self.project();
        self.take_qp_multipliers(alpha);
        if !self.eval_first_order() {
            // Leave the last point whose values were finite.
            std::mem::swap(&mut self.z, &mut self.zt);
            self.eval_first_order();
            return StepOutcome::Stop(SolveStatus::NumericalError);
        }
        let blind = !elastic && alpha == 1.0 && self.f < f_start && self.blind_step(floor);
        it.blind_steps = if blind { it.blind_steps + 1 } else { 0 };
        if self.diverging(it.blind_steps) {
            return StepOutcome::Stop(SolveStatus::Diverged);
        }
        StepOutcome::Taken
    }

    /// Whether the step just taken (from `zt` to `z`, QP step `d`) was blind: its curvature
    /// in the QP was at the floor `floor` (the QP knew no curvature along it) and it grew the
    /// iterate.
    fn blind_step(&self, floor: f64) -> bool {
        let dd: f64 = self.d.iter().map(|v| v * v).sum();
        let grew = inf_norm(&self.z) > inf_norm(&self.zt);
        dd > 0.0
            && grew
            && self.conv.quadratic_form(&self.pv, &self.d) <= BLIND_CURVATURE * floor * dd
    }

    /// Whether the iteration diverges: the objective or an iterate entry reached
    /// `DIVERGENCE_SCALE`, or `blind_steps` consecutive blind full steps lowered the
    /// objective (a direction along which the objective falls without bound).
    fn diverging(&self, blind_steps: usize) -> bool {
        !(self.f.abs() < DIVERGENCE_SCALE && inf_norm(&self.z) < DIVERGENCE_SCALE)
            || blind_steps >= BLIND_STEPS
    }

    /// Ends a diverging solve at the start's iterate: a point of the divergence is no answer.
    fn diverged(&mut self, mut res: SolveResult) -> SolveResult {
        self.start
            .restore(&mut self.z, &mut self.lam, &mut self.mul, &mut self.muu);
        res.status = if self.eval_first_order() {
            SolveStatus::Diverged
        } else {
            SolveStatus::NumericalError
        };
        res.objective = self.f;
        res.kkt = self.residuals(false);
        res
    }

    /// Ends the solve `Infeasible` at a minimiser of the violation, with the elastic QP's
    /// multipliers.
    fn infeasible(&mut self, mut res: SolveResult) -> SolveResult {
        self.take_qp_multipliers(1.0);
        res.kkt = self.residuals(false);
        res.status = SolveStatus::Infeasible;
        res
    }

    /// Ends the solve at a limit (`status`), at the best feasible iterate if the current one
    /// is infeasible.
    fn stop_at_limit(&mut self, mut res: SolveResult, status: SolveStatus) -> SolveResult {
        res.status = if self.fall_back_to_best(&mut res) {
            status
        } else {
            SolveStatus::NumericalError
        };
        res
    }
}

/// Whether the deadline, if any, has passed.
fn out_of_time(deadline: Option<Instant>) -> bool {
    deadline.is_some_and(|d| Instant::now() >= d)
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}
