//! SQP over a sparse [`Nlp`] with a pluggable [`QpBackend`].
//!
//! Each iteration linearises the constraints, forms the exact Lagrangian Hessian (or the
//! objective's only, [`HessianMode::GaussNewton`](crate::HessianMode::GaussNewton)) and
//! convexifies it block by block
//! ([`crate::convexify`]; entries coupling a variable on its bound to others dropped first,
//! [`SqpSettings::decouple_bounds`]), solves the QP for a step `d` and multipliers, and takes a
//! backtracking step on the l1 exact-penalty merit `phi = f + nu * theta`, where `theta` is the
//! l1 norm of the constraint violation. The step is accepted when
//! `phi(z + a d) <= phi(z) + armijo * a * D`, `D = g'd + nu (theta_lin - theta)` the directional
//! derivative (`theta_lin = 0` unless the QP was relaxed). The penalty is raised to
//! `1.1 max |lambda_qp|` whenever that is larger, and to the elastic weight in elastic
//! iterations; the first normal iteration after an elastic phase starts it again from its
//! initial `10`. When no step length down to `1e-6` is accepted, the QP is solved once
//! more to a 1000 times tighter tolerance (by a second solver instance, set up at its first
//! use; the tolerance is not taken below `1e-12`) and the line search repeated: near a
//! solution the residuals of an inexact QP, weighted by the penalty, can outweigh the predicted
//! decrease. A second failure ends the solve with [`SolveStatus::NumericalError`] if the
//! iterate is feasible; at an infeasible iterate the next iteration solves the elastic QP
//! instead, so that the elastic phase below judges the violation (a normal step that lowers
//! no merit is what an iteration meets near a minimiser of the violation whose linearisation
//! is still consistent).
//!
//! When a line search accepts less than half of a normal step, the following normal QPs get
//! `mu I` added to their convexified Hessian (Levenberg-Marquardt), `mu` growing tenfold per
//! short step from [`SqpSettings::step_regularization`] and shrinking tenfold per full step:
//! where clipping removed the curvature of the barrier rows, the QP's steps are otherwise
//! too long, and the line search cuts them to a few percent for dozens of iterations.
//!
//! If a QP is infeasible (or the QP solver fails), the elastic QP (the constraints relaxed by
//! elastic variables with an l1 penalty) is solved instead; its weight starts at `1e3` and
//! grows tenfold per elastic iteration up to `1e8`. While the violation exceeds the
//! feasibility tolerance, an elastic iteration counts as having reached a (local) minimiser
//! of the violation when
//! - the first-order conditions of `min theta` within the bounds hold to `1e-5` with the
//!   elastic QP's multipliers divided by the weight (a subgradient of `theta`), or
//! - the elastic QP at its largest weight predicts no decrease of the violation, or a
//!   decrease of less than 1 % in each of 3 consecutive iterations while the violation it
//!   predicts stays above 100 times the feasibility tolerance (the violation is close to
//!   stationary; this can cut a phase that would have found a feasible point later), or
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
//! An iteration diverges when the objective or an entry of the iterate reaches `1e20`
//! (IPOPT's rule), or when ten consecutive full steps were blind, their curvature in the QP
//! no more than twice the floor of the convexification (the QP knew no curvature along them),
//! while they lowered the objective and grew the iterate: the step length is then set by the
//! floor alone, and an objective unbounded below is walked down at `1/floor` per step. The
//! solve ends [`SolveStatus::Diverged`] at its starting point.
//!
//! When [`SqpSettings::max_time`] is set, the deadline is handed to the QP backend, which
//! stops there, and checked at every iteration and after every QP; the solve then ends
//! [`SolveStatus::TimeLimit`] as at the iteration limit.
//!
//! With [`SqpSettings::timers`] on, the result's [`phases`](crate::SolveResult::phases) say
//! where the time of the solve went ([`crate::Phase`]); off, the timers read no clock.
//!
//! Iterates stay inside the variable bounds (the start is projected onto them and every step
//! is a convex combination), so bounds never enter the merit function. A start with a
//! non-finite entry is refused ([`SolveStatus::InvalidInput`]) rather than projected.

use crate::active_set::ActiveSetQp;
use crate::clarabel_qp::{ClarabelQp, ClarabelSettings};
use crate::convexify::Convexifier;
use crate::nlp::{Nlp, NlpShape};
use crate::qp::{QpAssembly, QpBackend, QpRequest, QpStatus};
use crate::settings::{Multistart, SettingsError, SqpMode, SqpSettings};
use crate::status::{InputError, KktResiduals, SolveResult, SolveStatus};
use crate::timers::{timed, Phase, PhaseClock};
use std::time::{Duration, Instant};
use thiserror::Error;

mod best;
mod infeasibility;
mod iterate;
mod iteration;
mod kkt;
mod multistart;
mod step;

use best::BestFeasible;
pub use iterate::Iterate;
use kkt::all_finite;
pub use kkt::{inf_violation, kkt_residuals, l1_violation};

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
    keep: Iterate,
    /// The iterate each start began from (left by a diverging solve).
    start: Iterate,
    /// The feasible iterate with the lowest objective in the current start (see `best`).
    best: BestFeasible,
    f: f64,
    warm: bool,
    /// The per-phase timers ([`SqpSettings::timers`]).
    clock: PhaseClock,
}

impl<P: Nlp> SqpSolver<P> {
    /// An SQP solver whose QPs go to Clarabel ([`ClarabelQp`]); see
    /// [`with_backend`](Self::with_backend) for another QP backend.
    ///
    /// # Errors
    /// The NLP's structure is inconsistent ([`NlpShape::validate`]).
    pub fn new(nlp: P, settings: SqpSettings) -> Result<Self, ShapeError> {
        Self::with_backend(nlp, settings, &ClarabelSettings::default())
    }
}

impl<P: Nlp, B: QpBackend> SqpSolver<P, B> {
    /// Validates the NLP's structure and allocates every buffer, with the QP backend `B` and
    /// its own settings (`SqpSolver::<_, MyBackend>::with_backend(nlp, settings, &backend)`).
    ///
    /// # Errors
    /// The NLP's structure is inconsistent ([`NlpShape::validate`]).
    pub fn with_backend(
        nlp: P,
        settings: SqpSettings,
        backend: &B::Settings,
    ) -> Result<Self, ShapeError> {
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
                QpRequest {
                    tol: (settings.qp_tol * 1e-3).max(1e-12).min(settings.qp_tol),
                    ..QpRequest::of(&settings)
                },
                backend,
            ),
            guess: settings
                .qp_active_set_guess
                .and_then(|k| ActiveSetQp::new(&s, k)),
            yg: vec![0.0; m + nl + nu],
            qp: B::create(s, QpRequest::of(&settings), backend),
            qp_el: B::create(s_el, QpRequest::of(&settings), backend),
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
            keep: Iterate::new(n, m, nl, nu),
            start: Iterate::new(n, m, nl, nu),
            best: BestFeasible::new(n, m, nl, nu),
            f: f64::INFINITY,
            warm: false,
            clock: PhaseClock::new(settings.timers),
            shape,
            nlp,
            settings,
        })
    }

    /// The three QP backends: normal, elastic and tight QPs.
    #[cfg(test)]
    pub(crate) fn backends(&self) -> [&B; 3] {
        [&self.qp, &self.qp_el, &self.qp_tight]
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
    /// Constraint multipliers `lambda` (`[equalities; inequalities]`, sign of [`Nlp`]).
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
    /// Replaces the time budget of the following solves ([`SqpSettings::max_time`]), e.g. to
    /// give a solve what is left of a control period. The QP solves are stopped at the
    /// deadline only when the solver was created with a budget; otherwise the budget is
    /// checked between them.
    ///
    /// # Errors
    /// A zero budget; the settings are then unchanged.
    pub fn set_max_time(&mut self, budget: Option<Duration>) -> Result<(), SettingsError> {
        let s = SqpSettings {
            max_time: budget,
            ..self.settings
        };
        s.validate()?;
        self.settings = s;
        Ok(())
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
    #[must_use = "the status says whether the primal point may be used"]
    pub fn solve(&mut self) -> SolveResult {
        let t0 = Instant::now();
        self.clock.start(t0);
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
            self.clock.hold_for_restarts();
            res = self.multistart(t0, res, from_guess);
            self.clock.release(res.restarts);
        }
        res.phases = self.clock.stop();
        res.solve_time = t0.elapsed();
        res.feasible = res.status != SolveStatus::InvalidInput
            && res.kkt.feasibility <= self.settings.tol_feasibility;
        if !res.objective.is_finite() {
            res.objective = f64::INFINITY;
        }
        res
    }

    /// Solves the normal QP at the current data, first from a guessed active set if the
    /// settings ask for it, then with the QP backend. The guess is the current multipliers,
    /// or for the second-order correction (`soc`: right-hand side `bs`) the duals of the QP
    /// just solved. The step goes to `d` and the conic dual to `lq`; for the correction the
    /// corrected point `z + d_soc` goes to `zt` instead and `lq` is kept.
    pub(super) fn solve_normal_qp(&mut self, soc: bool, res: &mut SolveResult) -> QpStatus {
        let b = if soc { &self.bs } else { &self.asm.b };
        let back = self
            .guess
            .is_some()
            .then(|| self.clock.enter(Phase::GuessedQp));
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
        if let Some(back) = back {
            let phase = if guessed {
                Phase::GuessedQp
            } else {
                Phase::FailedGuess
            };
            self.clock.leave_as(phase, back);
        }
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
                let status = timed!(self.clock => Phase::BackendQp;
                    self.qp.solve(&self.pv, &self.g, &self.asm.a, b));
                res.qp_iterations += self.qp.iterations();
                res.backend_qps += 1;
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
        timed!(self.clock => Phase::Functions;
            self.f = self.nlp.objective(&self.z);
            self.nlp.gradient(&self.z, &mut self.g);
            self.nlp.constraints(&self.z, &mut self.c);
        );
        timed!(self.clock => Phase::Jacobian; self.nlp.jacobian(&self.z, &mut self.jac));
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
