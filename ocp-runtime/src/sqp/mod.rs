//! SQP over a sparse [`Nlp`] with a pluggable [`QpBackend`].
//!
//! Each iteration linearises the constraints, forms the exact Lagrangian Hessian (or the
//! objective's only, [`HessianMode::GaussNewton`]) and convexifies it block by block
//! ([`crate::convexify`]; entries coupling a variable on its bound to others dropped first,
//! [`SqpSettings::decouple_bounds`]), solves the QP for a step `d` and multipliers, and takes a
//! backtracking step on the l1 exact-penalty merit `phi = f + nu * theta`, where `theta` is the
//! l1 norm of the constraint violation. The step is accepted when
//! `phi(z + a d) <= phi(z) + armijo * a * D`, `D = g'd + nu (theta_lin - theta)` the directional
//! derivative (`theta_lin = 0` unless the QP was relaxed). The penalty is raised to
//! `penalty_margin * max |lambda_qp|` whenever that is larger, and to the elastic weight in
//! elastic iterations; the first normal iteration after an elastic phase starts it again from
//! `penalty_init`. When no step length down to `min_step` is accepted, the QP is solved once
//! more to a 1000 times tighter tolerance (by a second solver instance, set up at its first
//! use; the tolerance is not taken below `1e-12`) and the line search repeated: near a
//! solution the residuals of an inexact QP, weighted by the penalty, can outweigh the predicted
//! decrease. A second failure ends the solve with [`SolveStatus::NumericalError`].
//!
//! When a line search accepts less than half of a normal step, the following normal QPs get
//! `mu I` added to their convexified Hessian (Levenberg-Marquardt), `mu` growing tenfold per
//! short step from [`SqpSettings::step_regularization`] and shrinking tenfold per full step:
//! where clipping removed the curvature of the barrier rows, the QP's steps are otherwise
//! too long, and the line search cuts them to a few percent for dozens of iterations.
//!
//! If a QP is infeasible (or the QP solver fails), the elastic QP of [`crate::qp`] is solved
//! instead; its weight grows tenfold per elastic iteration. While the violation exceeds the
//! feasibility tolerance, an elastic iteration counts as having reached a (local) minimiser
//! of the violation when
//! - the first-order conditions of `min theta` within the bounds hold to `1e-5` with the
//!   elastic QP's multipliers divided by the weight (a subgradient of `theta`), or
//! - the elastic QP at its largest weight predicts no decrease of the violation, or
//! - the violation fell by less than 0.1 % in each of 10 consecutive elastic iterations.
//!
//! The first time this happens in a solve (if [`SqpSettings::infeasibility_restart`] is on, the
//! default), the iterate is pushed strictly inside its bounds
//! (by `min(1e-2 max(1, |bound|), 1e-2 range)`, as interior-point methods do), the
//! multipliers, penalty and elastic weight are reset, and the iteration continues: a start
//! on a bound can be a degenerate stationary point of the violation (a linearisation that
//! loses rank there) without being a minimiser. The second time, the solve ends with
//! [`SolveStatus::Infeasible`]; so does a failed line search in elastic mode.
//!
//! A solve stopped by the iteration or time limit at an infeasible iterate returns instead the
//! feasible iterate with the lowest objective seen since its start, if there was one (`best`).
//!
//! A solve that ends `Infeasible`, in a numerical failure or at the iteration limit is then
//! repeated from the NLP's other starting points ([`SqpSettings::multistart`]), and the first
//! that solves is returned.
//!
//! Iterates stay inside the variable bounds (the start is projected onto them and every step
//! is a convex combination), so bounds never enter the merit function.

use crate::active_set::ActiveSetQp;
use crate::clarabel_qp::ClarabelQp;
use crate::convexify::Convexifier;
use crate::nlp::{Nlp, NlpShape};
use crate::qp::{QpAssembly, QpBackend, QpStatus};
use crate::settings::{EigenvalueFix, HessianMode, Multistart, SqpMode, SqpSettings};
use crate::status::{InputError, KktResiduals, SolveResult, SolveStatus};
use std::time::Instant;
use thiserror::Error;

mod best;
mod infeasibility;
mod kkt;
mod multistart;
mod step;

use best::{BestFeasible, SavedIterate};
use infeasibility::VIOLATION_KKT_TOL;
use kkt::all_finite;
pub use kkt::{inf_violation, kkt_residuals, l1_violation};

/// A normal step accepted at less than this length raises the step regularisation.
const REGULARIZE_BELOW: f64 = 0.5;
/// Growth (after a short step) and decay (after a full step) of the step regularisation.
const REGULARIZATION_FACTOR: f64 = 10.0;
/// An elastic iteration stalls when the violation falls by less than this fraction.
const STALL_DECREASE: f64 = 1e-3;
/// Consecutive stalled elastic iterations after which the violation counts as minimised.
const STALL_ITERATIONS: usize = 10;
/// Consecutive line searches that shorten the step after which bound decoupling is switched
/// off for the rest of the solve (see [`SqpSettings::decouple_bounds`]).
const DECOUPLING_SHORT_STEPS: usize = 5;

/// The NLP's structure is inconsistent; the message says how.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Error)]
#[error("invalid NLP structure: {0}")]
pub struct ShapeError(pub &'static str);

/// An SQP solver owning its NLP and all work buffers.
pub struct SqpSolver<P: Nlp, B: QpBackend = ClarabelQp> {
    nlp: P,
    settings: SqpSettings,
    shape: NlpShape,
    conv: Convexifier,
    asm: QpAssembly,
    qp: B,
    qp_el: B,
    /// The normal QP at a tighter tolerance (see `tight_step`).
    qp_tight: B,
    /// The normal QP from a guessed active set (see `solve_normal_qp`).
    guess: Option<ActiveSetQp>,
    /// The current multipliers as one conic dual, `[lambda; mu_l; mu_u]`: the guess of a
    /// normal QP.
    yg: Vec<f64>,
    z: Vec<f64>,
    zt: Vec<f64>,
    g: Vec<f64>,
    c: Vec<f64>,
    ct: Vec<f64>,
    jac: Vec<f64>,
    hess: Vec<f64>,
    pv: Vec<f64>,
    lo: Vec<f64>,
    up: Vec<f64>,
    lam: Vec<f64>,
    mul: Vec<f64>,
    muu: Vec<f64>,
    lq: Vec<f64>,
    d: Vec<f64>,
    on_bound: Vec<bool>,
    zeros: Vec<f64>,
    r: Vec<f64>,
    bs: Vec<f64>,
    /// The iterate of an `Infeasible` verdict, kept while the multistart runs.
    keep: SavedIterate,
    /// The feasible iterate with the lowest objective in the current start (see `best`).
    best: BestFeasible,
    f: f64,
    warm: bool,
}

impl<P: Nlp, B: QpBackend> SqpSolver<P, B> {
    /// Validates the NLP's structure and allocates every buffer.
    pub fn new(nlp: P, settings: SqpSettings) -> Result<Self, ShapeError> {
        let shape = nlp.shape().clone();
        shape.validate().map_err(ShapeError)?;
        let conv = Convexifier::new(&shape);
        let (pc, pr) = conv.upper_pattern(0);
        let (asm, s, s_el) = QpAssembly::new(&shape, &pc, &pr);
        let (n, m) = (shape.n, shape.m());
        let (nl, nu) = (shape.lower_bounded.len(), shape.upper_bounded.len());
        Ok(SqpSolver {
            qp_tight: B::create(
                s.clone(),
                &SqpSettings {
                    qp_tol: (settings.qp_tol * 1e-3).max(1e-12).min(settings.qp_tol),
                    ..settings
                },
            ),
            guess: settings
                .qp_active_set_guess
                .and_then(|k| ActiveSetQp::new(&s, k)),
            yg: vec![0.0; m + nl + nu],
            qp: B::create(s, &settings),
            qp_el: B::create(s_el, &settings),
            conv,
            asm,
            z: vec![0.0; n],
            zt: vec![0.0; n],
            g: vec![0.0; n],
            c: vec![0.0; m],
            ct: vec![0.0; m],
            jac: vec![0.0; shape.jacobian.nnz()],
            hess: vec![0.0; shape.hessian.nnz()],
            pv: vec![0.0; pr.len()],
            lo: vec![0.0; nl],
            up: vec![0.0; nu],
            lam: vec![0.0; m],
            mul: vec![0.0; nl],
            muu: vec![0.0; nu],
            lq: vec![0.0; m + nl + nu],
            d: vec![0.0; n],
            on_bound: vec![false; n],
            zeros: vec![0.0; m],
            r: vec![0.0; n],
            bs: vec![0.0; m + nl + nu],
            keep: SavedIterate::new(n, m, nl, nu),
            best: BestFeasible::new(n, m, nl, nu),
            f: f64::INFINITY,
            warm: false,
            shape,
            nlp,
            settings,
        })
    }

    /// The NLP.
    pub fn nlp(&self) -> &P {
        &self.nlp
    }
    /// The NLP, mutably (to change its parameters).
    pub fn nlp_mut(&mut self) -> &mut P {
        &mut self.nlp
    }
    /// The settings in use.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }
    /// The NLP's structure.
    pub fn shape(&self) -> &NlpShape {
        &self.shape
    }
    /// Current primal iterate (the solution after a successful solve).
    pub fn primal(&self) -> &[f64] {
        &self.z
    }
    /// Constraint multipliers `lambda` (`[equalities; inequalities]`, sign of [`crate::nlp`]).
    pub fn multipliers(&self) -> &[f64] {
        &self.lam
    }
    /// Multipliers of the lower bounds, in the order of `shape().lower_bounded`.
    pub fn lower_bound_multipliers(&self) -> &[f64] {
        &self.mul
    }
    /// Multipliers of the upper bounds, in the order of `shape().upper_bounded`.
    pub fn upper_bound_multipliers(&self) -> &[f64] {
        &self.muu
    }
    /// Forgets the iterate: the next solve starts from the NLP's initial guess.
    pub fn reset_warm_start(&mut self) {
        self.warm = false;
    }
    /// Sets the starting point and multipliers of the next solve (lengths must match; a
    /// mismatch is reported and nothing is changed).
    pub fn set_warm_start(&mut self, z: &[f64], lambda: Option<&[f64]>) -> Result<(), InputError> {
        InputError::check("primal", z, self.z.len())?;
        if let Some(l) = lambda {
            InputError::check("multipliers", l, self.lam.len())?;
            self.lam.copy_from_slice(l);
        } else {
            self.lam.fill(0.0);
            self.mul.fill(0.0);
            self.muu.fill(0.0);
        }
        self.z.copy_from_slice(z);
        self.warm = true;
        Ok(())
    }

    /// Replaces the multipliers of the lower and upper bounds (in the order of
    /// `shape().lower_bounded` and `shape().upper_bounded`) of the warm start, e.g. to replay
    /// a recorded iterate whole; [`set_warm_start`](Self::set_warm_start) keeps them.
    /// (`OcpSolver::set_bound_multipliers` takes them per variable instead.)
    pub fn set_bound_multipliers(
        &mut self,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), InputError> {
        InputError::check("lower bound multipliers", lower, self.mul.len())?;
        InputError::check("upper bound multipliers", upper, self.muu.len())?;
        self.mul.copy_from_slice(lower);
        self.muu.copy_from_slice(upper);
        Ok(())
    }

    /// Calls `f` with the NLP and, mutably, the primal iterate and all multipliers
    /// (constraints, lower bounds, upper bounds), e.g. to shift them.
    pub fn with_iterate<R>(
        &mut self,
        f: impl FnOnce(&P, &mut [f64], &mut [f64], &mut [f64], &mut [f64]) -> R,
    ) -> R {
        f(
            &self.nlp,
            &mut self.z,
            &mut self.lam,
            &mut self.mul,
            &mut self.muu,
        )
    }
    /// Calls `f` with the NLP and the primal iterate, both mutably (e.g. to replace part of the
    /// iterate by an evaluation of the NLP).
    pub fn with_nlp_and_primal<R>(&mut self, f: impl FnOnce(&mut P, &mut [f64]) -> R) -> R {
        f(&mut self.nlp, &mut self.z)
    }
    /// True when the next solve starts from the stored iterate.
    pub fn is_warm(&self) -> bool {
        self.warm
    }

    /// Runs SQP (or one real-time iteration) from the stored iterate, or from the initial guess
    /// after construction or [`reset_warm_start`](Self::reset_warm_start).
    pub fn solve(&mut self) -> SolveResult {
        let t0 = Instant::now();
        let from_guess = !self.warm;
        let mut res = self.solve_inner(t0);
        let retry = match (self.settings.mode, self.settings.multistart) {
            (SqpMode::Rti, _) | (_, Multistart::Off) => false,
            (_, Multistart::Infeasible) => res.status == SolveStatus::Infeasible,
            (_, Multistart::Failure) => matches!(
                res.status,
                SolveStatus::Infeasible | SolveStatus::NumericalError | SolveStatus::MaxIterations
            ),
        };
        if retry {
            res = self.multistart(t0, res, from_guess);
        }
        res.solve_time = t0.elapsed();
        if !res.objective.is_finite() {
            res.objective = f64::INFINITY;
        }
        res
    }

    fn solve_inner(&mut self, t0: Instant) -> SolveResult {
        let st = self.settings;
        let mut res = SolveResult::empty(SolveStatus::MaxIterations);
        self.nlp.bounds(&mut self.lo, &mut self.up);
        if let Some(e) = self.check_bounds() {
            return SolveResult::invalid(e);
        }
        if !self.warm {
            self.nlp.initial_guess(&mut self.z);
            self.lam.fill(0.0);
            self.mul.fill(0.0);
            self.muu.fill(0.0);
        }
        self.project();
        self.best.clear();
        // From here on the stored iterate is meaningful even if the solve fails.
        self.warm = true;
        if !self.eval_first_order() {
            res.status = SolveStatus::NumericalError;
            return res;
        }
        res.objective = self.f;
        let mut nu = st.penalty_init;
        let mut w_el = st.elastic_penalty;
        // Infeasibility handling: one bound push per solve, and the stall counter of the
        // elastic phase (consecutive elastic iterations without relative progress).
        let mut pushed = false;
        let mut stall = 0usize;
        let mut theta_prev = f64::INFINITY;
        // Consecutive shortened steps with bound decoupling; at the limit it stays off.
        let mut short_steps = 0usize;
        // Step regularisation added to the QP Hessian's diagonal (normal QPs only).
        let mut reg = 0.0f64;
        let (n, m) = (self.shape.n, self.shape.m());
        let (nl, nu_b) = (self.lo.len(), self.up.len());
        loop {
            let kkt = self.residuals(false);
            res.kkt = kkt;
            if self.converged(&kkt) && st.mode == SqpMode::Full {
                res.status = SolveStatus::Solved;
                return res;
            }
            if st.mode == SqpMode::Full {
                self.offer_best(kkt.feasibility);
            }
            let limit = if res.sqp_iterations >= st.max_iter {
                Some(SolveStatus::MaxIterations)
            } else if st.max_time.is_some_and(|t| t0.elapsed() >= t) {
                Some(SolveStatus::TimeLimit)
            } else {
                None
            };
            if let Some(status) = limit {
                res.status = if self.fall_back_to_best(&mut res) {
                    status
                } else {
                    SolveStatus::NumericalError
                };
                return res;
            }
            // Hessian and convexification (plus the step regularisation of normal QPs).
            let lam: &[f64] = match st.hessian {
                HessianMode::Exact => &self.lam,
                HessianMode::GaussNewton => &self.zeros,
            };
            self.nlp.hessian(&self.z, 1.0, lam, &mut self.hess);
            if !all_finite(&self.hess) {
                res.status = SolveStatus::NumericalError;
                return res;
            }
            let mirror = st.eigenvalue_fix == EigenvalueFix::Mirror;
            let decoupled = st.decouple_bounds && short_steps < DECOUPLING_SHORT_STEPS;
            let on_bound: &[bool] = if decoupled {
                self.mark_on_bound();
                &self.on_bound
            } else {
                &[]
            };
            self.conv.convexify_decoupled(
                &self.hess,
                on_bound,
                st.min_eigenvalue,
                mirror,
                &mut self.pv,
            );
            if reg > 0.0 {
                self.conv.shift_diagonal(&mut self.pv, reg);
            }
            // QP, elastic if needed.
            self.asm
                .fill(&self.z, &self.c, &self.jac, &self.lo, &self.up);
            let status = self.solve_normal_qp(false, &mut res);
            res.sqp_iterations += 1;
            let mut theta_lin = 0.0;
            let elastic = status != QpStatus::Solved;
            if elastic {
                // The violation is minimised with the coupled Hessian: the elastic steps leave
                // the bounds more often than they keep them.
                if decoupled || reg > 0.0 {
                    self.conv
                        .convexify(&self.hess, st.min_eigenvalue, mirror, &mut self.pv);
                }
                self.asm.fill_elastic(
                    &self.z, &self.g, &self.c, &self.jac, &self.lo, &self.up, w_el,
                );
                let s2 = self
                    .qp_el
                    .solve(&self.pv, &self.asm.q_el, &self.asm.a_el, &self.asm.b_el);
                res.qp_iterations += self.qp_el.iterations();
                res.elastic_iterations += 1;
                if s2 != QpStatus::Solved {
                    res.status = SolveStatus::NumericalError;
                    return res;
                }
                self.d.copy_from_slice(&self.qp_el.primal()[..n]);
                self.lq.copy_from_slice(&self.qp_el.dual()[..m + nl + nu_b]);
                theta_lin = self.asm.elastic_violation(self.qp_el.primal());
            }
            // Convergence with the QP multipliers at the current point.
            let kkt_qp = self.residuals(true);
            if self.converged(&kkt_qp) && st.mode == SqpMode::Full {
                self.take_qp_multipliers(1.0);
                res.kkt = kkt_qp;
                res.status = SolveStatus::Solved;
                return res;
            }
            let theta = l1_violation(&self.c, self.shape.m_eq);
            if elastic {
                let theta_inf = inf_violation(&self.c, self.shape.m_eq);
                stall = if theta > (1.0 - STALL_DECREASE) * theta_prev {
                    stall + 1
                } else {
                    0
                };
                theta_prev = theta;
                if theta_inf > st.tol_feasibility {
                    let (vs, vc) = self.violation_kkt(w_el);
                    let jscale = self.jac.iter().fold(1.0f64, |a, v| a.max(v.abs()));
                    // First-order point of the violation (see `violation_kkt`).
                    let kkt_point = vs <= VIOLATION_KKT_TOL * jscale
                        && vc <= VIOLATION_KKT_TOL * theta.max(1.0);
                    // The linearised violation cannot be reduced although the objective no
                    // longer matters in the elastic QP (largest weight).
                    let no_decrease = w_el >= st.elastic_penalty_max
                        && theta - theta_lin <= 1e-6 * theta.max(1.0);
                    let stalled = stall >= STALL_ITERATIONS;
                    if kkt_point || no_decrease || stalled {
                        if !pushed && st.infeasibility_restart {
                            // Once per solve: the iterate may sit on a degenerate point of
                            // the violation (e.g. on a bound where the linearisation loses
                            // rank); restart from a point strictly inside the bounds.
                            pushed = true;
                            self.push_into_bounds();
                            self.lam.fill(0.0);
                            self.mul.fill(0.0);
                            self.muu.fill(0.0);
                            nu = st.penalty_init;
                            w_el = st.elastic_penalty;
                            stall = 0;
                            theta_prev = f64::INFINITY;
                            if !self.eval_first_order() {
                                res.status = SolveStatus::NumericalError;
                                return res;
                            }
                            res.objective = self.f;
                            continue;
                        }
                        // The point (locally) minimises the violation: accept the elastic
                        // multipliers and report infeasibility.
                        self.take_qp_multipliers(1.0);
                        res.kkt = self.residuals(false);
                        res.status = SolveStatus::Infeasible;
                        return res;
                    }
                }
                nu = nu.max(w_el);
                w_el = (w_el * 10.0).min(st.elastic_penalty_max);
            } else {
                stall = 0;
                // Leaving the elastic phase: its weight (up to `elastic_penalty_max`) is no
                // longer needed in the merit function, where it would let rounding-level
                // constraint residuals outweigh the objective; the multipliers set it again.
                if theta_prev.is_finite() {
                    nu = st.penalty_init;
                }
                theta_prev = f64::INFINITY;
            }
            nu = nu.max(st.penalty_margin * self.qp_multiplier_max());
            if st.mode == SqpMode::Rti {
                self.zt.copy_from_slice(&self.z);
                for (a, b) in self.zt.iter_mut().zip(&self.d) {
                    *a += b;
                }
                self.f = self.nlp.objective(&self.zt);
                std::mem::swap(&mut self.z, &mut self.zt);
                self.take_qp_multipliers(1.0);
                if !self.eval_first_order() {
                    res.status = SolveStatus::NumericalError;
                    return res;
                }
                res.objective = self.f;
                res.kkt = self.residuals(false);
                res.status = if elastic && theta_lin > st.tol_feasibility {
                    SolveStatus::Infeasible
                } else {
                    SolveStatus::Solved
                };
                return res;
            }
            // Line search on the l1 merit; if it fails on a normal QP's step, once more with
            // the step of a QP solved to a tighter tolerance.
            let mut alpha = self.line_search(nu, theta, theta_lin, elastic, &mut res);
            if alpha.is_none() && !elastic && self.tight_step(&mut res) {
                nu = nu.max(st.penalty_margin * self.qp_multiplier_max());
                alpha = self.line_search(nu, theta, theta_lin, elastic, &mut res);
            }
            let Some(alpha) = alpha else {
                res.status = if elastic {
                    SolveStatus::Infeasible
                } else {
                    SolveStatus::NumericalError
                };
                return res;
            };
            if decoupled {
                short_steps = if alpha < 1.0 { short_steps + 1 } else { 0 };
            }
            let r0 = st.step_regularization;
            if r0 > 0.0 && !elastic {
                if alpha < REGULARIZE_BELOW {
                    reg = (reg * REGULARIZATION_FACTOR).max(r0);
                } else if alpha == 1.0 {
                    reg /= REGULARIZATION_FACTOR;
                    if reg < r0 {
                        reg = 0.0;
                    }
                }
            }
            std::mem::swap(&mut self.z, &mut self.zt);
            self.project();
            self.take_qp_multipliers(alpha);
            if !self.eval_first_order() {
                res.status = SolveStatus::NumericalError;
                return res;
            }
            res.objective = self.f;
        }
    }

    /// Solves the normal QP at the current data, first from a guessed active set if the
    /// settings ask for it, then with the QP backend. The guess is the current multipliers,
    /// or for the second-order correction (`soc`: right-hand side `bs`) the duals of the QP
    /// just solved. The step goes to `d` and the conic dual to `lq`; for the correction the
    /// corrected point `z + d_soc` goes to `zt` instead and `lq` is kept.
    pub(super) fn solve_normal_qp(&mut self, soc: bool, res: &mut SolveResult) -> QpStatus {
        let b = if soc { &self.bs } else { &self.asm.b };
        let guessed = match self.guess.as_mut() {
            Some(g) => {
                let guess = if soc {
                    &self.lq
                } else {
                    let (ml, nl) = (self.lam.len(), self.mul.len());
                    self.yg[..ml].copy_from_slice(&self.lam);
                    self.yg[ml..ml + nl].copy_from_slice(&self.mul);
                    self.yg[ml + nl..].copy_from_slice(&self.muu);
                    &self.yg
                };
                g.solve(
                    &self.pv,
                    &self.g,
                    &self.asm.a,
                    b,
                    guess,
                    self.settings.qp_tol,
                )
            }
            None => false,
        };
        if soc
            && !guessed
            && self.guess.is_some()
            && !self.settings.second_order_correction_unguessed
        {
            res.skipped_corrections += 1;
            return QpStatus::Failed;
        }
        let (x, y) = match &self.guess {
            Some(g) if guessed => {
                res.guessed_qps += 1;
                (g.primal(), g.dual())
            }
            _ => {
                let status = self.qp.solve(&self.pv, &self.g, &self.asm.a, b);
                res.qp_iterations += self.qp.iterations();
                if status != QpStatus::Solved {
                    return status;
                }
                (self.qp.primal(), self.qp.dual())
            }
        };
        if soc {
            for ((t, z), d) in self.zt.iter_mut().zip(&self.z).zip(x) {
                *t = z + d;
            }
        } else {
            self.d.copy_from_slice(x);
            self.lq.copy_from_slice(y);
        }
        QpStatus::Solved
    }

    /// Objective, gradient, constraints and Jacobian at `z`; false if anything is not finite.
    fn eval_first_order(&mut self) -> bool {
        self.f = self.nlp.objective(&self.z);
        self.nlp.gradient(&self.z, &mut self.g);
        self.nlp.constraints(&self.z, &mut self.c);
        self.nlp.jacobian(&self.z, &mut self.jac);
        self.f.is_finite() && all_finite(&self.g) && all_finite(&self.c) && all_finite(&self.jac)
    }

    fn check_bounds(&self) -> Option<InputError> {
        let what = "bounds";
        if let Some(k) = self.lo.iter().position(|v| !v.is_finite()) {
            return Some(InputError::NonFinite {
                what,
                index: self.shape.lower_bounded[k],
            });
        }
        if let Some(k) = self.up.iter().position(|v| !v.is_finite()) {
            return Some(InputError::NonFinite {
                what,
                index: self.shape.upper_bounded[k],
            });
        }
        let (lb, ub) = (&self.shape.lower_bounded, &self.shape.upper_bounded);
        let mut j = 0;
        for (k, &i) in lb.iter().enumerate() {
            while j < ub.len() && ub[j] < i {
                j += 1;
            }
            if j < ub.len() && ub[j] == i && self.lo[k] > self.up[j] {
                return Some(InputError::CrossedBounds { what, index: i });
            }
        }
        None
    }

    /// Marks the variables lying on a bound (see [`SqpSettings::decouple_bounds`]).
    fn mark_on_bound(&mut self) {
        let tol = self.settings.tol_feasibility;
        self.on_bound.fill(false);
        for (&i, &l) in self.shape.lower_bounded.iter().zip(&self.lo) {
            self.on_bound[i] |= self.z[i] - l <= tol * l.abs().max(1.0);
        }
        for (&i, &u) in self.shape.upper_bounded.iter().zip(&self.up) {
            self.on_bound[i] |= u - self.z[i] <= tol * u.abs().max(1.0);
        }
    }

    fn project(&mut self) {
        for (&i, &l) in self.shape.lower_bounded.iter().zip(&self.lo) {
            self.z[i] = self.z[i].max(l);
        }
        for (&i, &u) in self.shape.upper_bounded.iter().zip(&self.up) {
            self.z[i] = self.z[i].min(u);
        }
    }

    /// Largest absolute constraint multiplier of the last QP (the exact-penalty threshold).
    fn qp_multiplier_max(&self) -> f64 {
        let m = self.lam.len();
        self.lq[..m].iter().fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// `lambda += alpha (lambda_qp - lambda)`, same for the bound multipliers.
    fn take_qp_multipliers(&mut self, alpha: f64) {
        let m = self.lam.len();
        let nl = self.mul.len();
        let blend = |a: &mut f64, b: f64| *a += alpha * (b - *a);
        for (a, &b) in self.lam.iter_mut().zip(&self.lq[..m]) {
            blend(a, b);
        }
        for (a, &b) in self.mul.iter_mut().zip(&self.lq[m..m + nl]) {
            blend(a, b);
        }
        for (a, &b) in self.muu.iter_mut().zip(&self.lq[m + nl..]) {
            blend(a, b);
        }
    }

    fn converged(&self, k: &KktResiduals) -> bool {
        let s = &self.settings;
        k.stationarity <= s.tol_stationarity
            && k.feasibility <= s.tol_feasibility
            && k.complementarity <= s.tol_complementarity
    }

    /// KKT residuals at the stored point, with the last QP's multipliers or with the current
    /// ones.
    fn residuals(&mut self, qp_multipliers: bool) -> KktResiduals {
        let (m, nl) = (self.lam.len(), self.mul.len());
        let (lam, mul, muu) = if qp_multipliers {
            let (l, rest) = self.lq.split_at(m);
            let (ml, mu) = rest.split_at(nl);
            (l, ml, mu)
        } else {
            (&self.lam[..], &self.mul[..], &self.muu[..])
        };
        kkt_residuals(
            &self.shape,
            &self.z,
            &self.g,
            &self.c,
            &self.jac,
            &self.lo,
            &self.up,
            lam,
            mul,
            muu,
            &mut self.r,
        )
    }
}
