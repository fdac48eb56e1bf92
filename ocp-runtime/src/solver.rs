//! The user-facing solver of one optimal-control model.
//!
//! ```ignore
//! let mut s = OcpSolver::new(model, SqpSettings::default())?;
//! s.set_initial_state(&x0)?;
//! s.set_params(&p)?;
//! s.set_obstacle(k, i, &[ox, oy, orad])?;      // k = 0..=N, i = 0..M-1
//! let r = s.solve();
//! if r.status.is_ok() { apply(s.input(0)); }
//! s.shift_warm_start();                         // before the next control step
//! ```
//!
//! Every solve leaves its last iterate as the warm start of the next one, also when it failed;
//! call [`OcpSolver::reset_warm_start`] after a failure to start the next solve cold.
//!
//! The primal vector and the multipliers follow the canonical ordering of
//! [`crate::transcription`]. Multipliers use the sign convention of [`crate::nlp`]: for
//! `L = f - lambda' c - mu_l' (z - l) - mu_u' (u - z)`, inequality and bound multipliers are
//! non-negative.

use crate::diagnostics::{Constraint, ConstraintSide, SoftPenalty, Violation};
use crate::model::{ModelLayout, OcpModel};
use crate::nlp::Nlp;
use crate::qp::QpBackend;
use crate::settings::{SettingsError, SqpSettings};
use crate::sqp::{inf_violation, Iterate, ShapeError, SqpSolver};
use crate::status::{InputError, SolveResult};
use crate::structured::{StructuredQp, StructuredSettings};
use crate::transcription::{ModelError, OcpNlp};
use std::time::Duration;
use thiserror::Error;

/// Why a solver could not be set up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Error)]
pub enum SetupError {
    /// The model's declarations are inconsistent.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The transcribed NLP is inconsistent.
    #[error(transparent)]
    Shape(#[from] ShapeError),
}

/// SQP solver of one [`OcpModel`], with warm starting across calls; its QPs go to the
/// backend `B`: the Riccati interior point over the stages with Clarabel behind it
/// ([`StructuredQp`]) unless [`with_backend`](Self::with_backend) chooses another (Clarabel
/// alone: `OcpSolver::<_, ClarabelQp>::with_backend`).
pub struct OcpSolver<M: OcpModel, B: QpBackend = StructuredQp> {
    sqp: SqpSolver<OcpNlp<M>, B>,
    tmp: Vec<f64>,
    mu_lower: Vec<f64>,
    mu_upper: Vec<f64>,
    /// Bound values of [`roll_out_inputs`](Self::roll_out_inputs).
    lo: Vec<f64>,
    up: Vec<f64>,
}

impl<M: OcpModel> OcpSolver<M> {
    /// Transcribes the model and allocates everything, with the structured QP backend at its
    /// default settings ([`StructuredSettings`]). Parameters start at zero.
    pub fn new(model: M, settings: SqpSettings) -> Result<Self, SetupError> {
        Self::with_backend(model, settings, &StructuredSettings::default())
    }
}

impl<M: OcpModel, B: QpBackend> OcpSolver<M, B> {
    /// Transcribes the model and allocates everything, with the QP backend `B` and its own
    /// settings (`OcpSolver::<_, MyBackend>::with_backend(model, settings, &backend)`).
    /// Parameters start at zero.
    pub fn with_backend(
        model: M,
        settings: SqpSettings,
        backend: &B::Settings,
    ) -> Result<Self, SetupError> {
        let nlp = OcpNlp::new(model)?;
        let sqp = SqpSolver::with_backend(nlp, settings, backend)?;
        let sh = sqp.shape();
        let (n, m) = (sh.n, sh.m());
        Ok(OcpSolver {
            tmp: vec![0.0; n.max(m)],
            mu_lower: vec![0.0; n],
            mu_upper: vec![0.0; n],
            lo: vec![0.0; sh.lower_bounded.len()],
            up: vec![0.0; sh.upper_bounded.len()],
            sqp,
        })
    }

    /// The model's layout.
    pub fn layout(&self) -> &'static ModelLayout {
        self.sqp.nlp().layout()
    }
    /// The transcribed NLP (offsets, structure, parameters).
    pub fn nlp(&self) -> &OcpNlp<M> {
        self.sqp.nlp()
    }
    /// The underlying SQP solver.
    pub fn sqp(&self) -> &SqpSolver<OcpNlp<M>, B> {
        &self.sqp
    }
    /// Whether the next solve starts from a stored iterate (a warm start) rather than cold.
    pub fn is_warm(&self) -> bool {
        self.sqp.is_warm()
    }
    /// Number of NLP variables.
    pub fn num_variables(&self) -> usize {
        self.sqp.shape().n
    }
    /// Number of constraint rows (equalities then inequalities).
    pub fn num_constraints(&self) -> usize {
        self.sqp.shape().m()
    }

    /// Sets the initial state `x_init` (length nx).
    pub fn set_initial_state(&mut self, x: &[f64]) -> Result<(), InputError> {
        self.sqp.nlp_mut().set_initial_state(x)
    }
    /// Sets the global parameters (length np, order of `layout().params`).
    pub fn set_params(&mut self, p: &[f64]) -> Result<(), InputError> {
        self.sqp.nlp_mut().set_params(p)
    }
    /// Sets the per-stage parameters of stage `k = 0..=N`.
    pub fn set_stage_params(&mut self, k: usize, s: &[f64]) -> Result<(), InputError> {
        self.sqp.nlp_mut().set_stage_params(k, s)
    }
    /// Sets obstacle `i` at stage `k = 0..=N` (values in the order of `layout().obstacle_fields`).
    pub fn set_obstacle(&mut self, k: usize, i: usize, o: &[f64]) -> Result<(), InputError> {
        self.sqp.nlp_mut().set_obstacle(k, i, o)
    }

    /// Solves from the warm start (or from a rollout of the dynamics with zero inputs when there
    /// is none). Invalid inputs give `SolveStatus::InvalidInput` with the offending entry.
    #[must_use = "the status says whether the plan may be applied"]
    pub fn solve(&mut self) -> SolveResult {
        if let Some(e) = self.sqp.nlp().check_inputs() {
            return SolveResult::invalid(e);
        }
        if self.sqp.is_warm() {
            self.sqp.with_iterate(|nlp, z, _, _, _| {
                let x0 = nlp.initial_state();
                z[..x0.len()].copy_from_slice(x0);
            });
        }
        let r = self.sqp.solve();
        self.cache_bound_multipliers();
        r
    }

    /// Copies the stored iterate's bound multipliers (per bounded variable) into the
    /// per-variable caches that [`lower_bound_multipliers`](Self::lower_bound_multipliers) and
    /// [`upper_bound_multipliers`](Self::upper_bound_multipliers) return.
    fn cache_bound_multipliers(&mut self) {
        let sh = self.sqp.shape();
        self.mu_lower.fill(0.0);
        self.mu_upper.fill(0.0);
        for (&i, &v) in sh
            .lower_bounded
            .iter()
            .zip(self.sqp.lower_bound_multipliers())
        {
            self.mu_lower[i] = v;
        }
        for (&i, &v) in sh
            .upper_bounded
            .iter()
            .zip(self.sqp.upper_bound_multipliers())
        {
            self.mu_upper[i] = v;
        }
    }

    /// The smallest barrier value of the distance constraints at the initial state (see
    /// [`OcpNlp::initial_distance`]); `None` for a model without distance constraints.
    pub fn initial_distance(&self) -> Option<f64> {
        self.sqp.nlp().initial_distance()
    }

    /// Input `u_k` of the current iterate (k = 0..N-1; an empty slice beyond).
    pub fn input(&self, k: usize) -> &[f64] {
        let lay = self.layout();
        if k >= lay.horizon {
            return &[];
        }
        let o = self.nlp().input_offset(k);
        &self.sqp.primal()[o..o + lay.nu()]
    }
    /// State `x_k` of the current iterate (k = 0..=N; an empty slice beyond).
    pub fn state(&self, k: usize) -> &[f64] {
        let lay = self.layout();
        if k > lay.horizon {
            return &[];
        }
        let o = self.nlp().state_offset(k);
        &self.sqp.primal()[o..o + lay.nx()]
    }
    /// The slack block `zeta` (empty without soft constraints).
    pub fn slacks(&self) -> &[f64] {
        &self.sqp.primal()[self.nlp().slack_offset()..]
    }
    /// The whole primal vector `z` in canonical order.
    pub fn primal(&self) -> &[f64] {
        self.sqp.primal()
    }
    /// Constraint multipliers in canonical row order.
    pub fn multipliers(&self) -> &[f64] {
        self.sqp.multipliers()
    }
    /// Lower-bound multipliers of the stored iterate per variable (zero where a variable has
    /// no lower bound): those of the last solve, shifted by
    /// [`shift_warm_start`](Self::shift_warm_start), or set.
    pub fn lower_bound_multipliers(&self) -> &[f64] {
        &self.mu_lower
    }
    /// Upper-bound multipliers of the stored iterate per variable (zero where a variable has
    /// no upper bound), as [`lower_bound_multipliers`](Self::lower_bound_multipliers).
    pub fn upper_bound_multipliers(&self) -> &[f64] {
        &self.mu_upper
    }

    /// Shifts the stored iterate one stage forward (the last input duplicated, the last state
    /// rolled out), multipliers included, for the next control step.
    pub fn shift_warm_start(&mut self) {
        let tmp = &mut self.tmp;
        self.sqp.with_iterate(|nlp, z, lam, mul, muu| {
            nlp.shift_primal(z, tmp);
            nlp.shift_rows(lam, tmp);
            nlp.shift_bounds(mul, muu, tmp);
        });
        self.cache_bound_multipliers();
    }
    /// Sets the multipliers of the first (stage-0) row of each D-CBF chain of the stored
    /// iterate, hard or soft, to zero: after [`shift_warm_start`](Self::shift_warm_start) they
    /// are those of the previous plan's stage-1 rows.
    ///
    /// Call it after the shift when the obstacles' predicted discs grow along the horizon (as
    /// with `problems::prediction`'s spread, which starts at stage 1). The shifted stage-0 row
    /// is then looser than the row whose multiplier it inherited, and that multiplier would
    /// put it into the guessed active set
    /// ([`SqpSettings::qp_active_set_guess`](crate::SqpSettings::qp_active_set_guess)) where
    /// the QP's solution leaves it inactive: the working set becomes inconsistent and the
    /// first QP of the step goes to the QP backend. With constant radii the row and its
    /// predecessor describe the same instant and the same disc, and the shifted multiplier is
    /// the better guess.
    pub fn zero_first_barrier_multipliers(&mut self) {
        self.sqp
            .with_iterate(|nlp, _, lam, _, _| nlp.cold_first_barrier_rows(lam));
    }
    /// Replaces the time budget of the following solves (see [`SqpSolver::set_max_time`]).
    ///
    /// # Errors
    /// A zero budget; the settings are then unchanged.
    pub fn set_max_time(&mut self, budget: Option<Duration>) -> Result<(), SettingsError> {
        self.sqp.set_max_time(budget)
    }
    /// A zeroed [`Iterate`] of this solver's sizes, to keep plans in (see
    /// [`SqpSolver::new_iterate`]).
    pub fn new_iterate(&self) -> Iterate {
        self.sqp.new_iterate()
    }
    /// Copies the current iterate (primal point and every multiplier) into `into`.
    ///
    /// # Errors
    /// `into` was made for another solver's sizes; it is left unchanged.
    pub fn save_iterate(&self, into: &mut Iterate) -> Result<(), InputError> {
        self.sqp.save_iterate(into)
    }
    /// Makes a saved iterate the warm start of the next solve.
    ///
    /// # Errors
    /// `from` was made for another solver's sizes; nothing is changed.
    pub fn restore_iterate(&mut self, from: &Iterate) -> Result<(), InputError> {
        self.sqp.restore_iterate(from)?;
        self.cache_bound_multipliers();
        Ok(())
    }
    /// Forgets the iterate: the next solve starts cold.
    pub fn reset_warm_start(&mut self) {
        self.sqp.reset_warm_start();
    }
    /// Replaces the warm start (primal in canonical order, optional constraint multipliers).
    pub fn set_warm_start(&mut self, z: &[f64], lambda: Option<&[f64]>) -> Result<(), InputError> {
        self.sqp.set_warm_start(z, lambda)?;
        self.cache_bound_multipliers();
        Ok(())
    }
    /// Replaces the bound multipliers of the warm start, per variable in canonical order as
    /// [`lower_bound_multipliers`](Self::lower_bound_multipliers) and
    /// [`upper_bound_multipliers`](Self::upper_bound_multipliers) give them (entries of
    /// variables without that bound are ignored and read back as zero), e.g. to restore a
    /// saved iterate whole; [`set_warm_start`](Self::set_warm_start) keeps them. (The
    /// [`SqpSolver`] method of the same name takes them per bounded variable instead.)
    pub fn set_bound_multipliers(
        &mut self,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), InputError> {
        let n = self.num_variables();
        InputError::check("lower bound multipliers", lower, n)?;
        InputError::check("upper bound multipliers", upper, n)?;
        self.sqp.with_iterate(|nlp, _, _, mul, muu| {
            let sh = nlp.shape();
            for (m, &i) in mul.iter_mut().zip(&sh.lower_bounded) {
                *m = lower[i];
            }
            for (m, &i) in muu.iter_mut().zip(&sh.upper_bounded) {
                *m = upper[i];
            }
        });
        self.cache_bound_multipliers();
        Ok(())
    }

    /// Replaces the warm start by a rollout of the dynamics from the initial state with the
    /// inputs `u` (`N x nu`, stage-major), each moved strictly inside its bounds as in a cold
    /// start, and slacks just large enough for the soft rows; multipliers start at zero. Set
    /// the initial state and parameters first: the rollout and the bounds use them.
    pub fn set_warm_start_from_inputs(&mut self, u: &[f64]) -> Result<(), InputError> {
        let lay = self.layout();
        InputError::check("inputs", u, lay.horizon * lay.nu())?;
        if let Some(e) = self.sqp.nlp().check_inputs() {
            return Err(e);
        }
        let z = &mut self.tmp[..self.sqp.shape().n];
        self.sqp.nlp_mut().rollout(z, Some(u));
        self.sqp.set_warm_start(z, None)?;
        self.cache_bound_multipliers();
        Ok(())
    }

    /// Replaces the states of the stored iterate by the rollout of the dynamics from the
    /// initial state with the iterate's own inputs, unchanged, and its slacks by the smallest
    /// values that satisfy the softened rows; multipliers are kept. Returns the largest
    /// violation of the constraints and bounds at the result (infinite if it is not finite):
    /// the dynamics now hold exactly, so what remains is the violation of the hard rows and of
    /// the state bounds. A point with a violation within the feasibility tolerance is a
    /// feasible plan even if the solve that produced the inputs did not converge. Allocates
    /// nothing.
    pub fn roll_out_inputs(&mut self) -> f64 {
        let m = self.sqp.shape().m();
        let (lo, up, c) = (&mut self.lo, &mut self.up, &mut self.tmp[..m]);
        let mut worst = 0.0f64;
        self.sqp.with_nlp_and_primal(|nlp, z| {
            nlp.roll_out_states(z);
            nlp.constraints(z, c);
            nlp.bounds(lo, up);
            let sh = nlp.shape();
            worst = inf_violation(c, sh.m_eq);
            for (&i, &l) in sh.lower_bounded.iter().zip(lo.iter()) {
                worst = worst.max(l - z[i]);
            }
            for (&i, &u) in sh.upper_bounded.iter().zip(up.iter()) {
                worst = worst.max(z[i] - u);
            }
        });
        if worst.is_nan() {
            f64::INFINITY
        } else {
            worst
        }
    }

    /// The worst-violated constraint at the current iterate (the solution after a solve),
    /// named by its declaration, stage and obstacle ([`Violation::describe`] writes it as the
    /// spec did); `None` when every constraint and bound holds to the feasibility tolerance.
    /// Equalities count by their absolute value; a non-finite constraint value counts as an
    /// infinite violation.
    #[must_use]
    pub fn worst_violation(&mut self) -> Option<Violation> {
        let tol = self.sqp.settings().tol_feasibility;
        let (m, m_eq) = (self.num_constraints(), self.sqp.shape().m_eq);
        let c = &mut self.tmp[..m];
        self.sqp.with_nlp_and_primal(|nlp, z| nlp.constraints(z, c));
        let mut worst: Option<(f64, Violation)> = None;
        let mut offer = |amount: f64, source: Option<(Constraint, usize)>| {
            let amount = if amount.is_nan() {
                f64::INFINITY
            } else {
                amount
            };
            if amount > tol && worst.is_none_or(|(a, _)| amount > a) {
                if let Some((constraint, stage)) = source {
                    let v = Violation {
                        constraint,
                        stage,
                        amount,
                    };
                    worst = Some((amount, v));
                }
            }
        };
        let nlp = self.sqp.nlp();
        for (row, &v) in c.iter().enumerate() {
            let amount = if row < m_eq { v.abs() } else { -v };
            offer(amount, nlp.row_source(row));
        }
        nlp.bounds(&mut self.lo, &mut self.up);
        let (sh, z) = (self.sqp.shape(), self.sqp.primal());
        for (&i, &l) in sh.lower_bounded.iter().zip(&self.lo) {
            offer(l - z[i], Some(nlp.bound_source(i, ConstraintSide::Lower)));
        }
        for (&i, &u) in sh.upper_bounded.iter().zip(&self.up) {
            offer(z[i] - u, Some(nlp.bound_source(i, ConstraintSide::Upper)));
        }
        worst.map(|(_, v)| v)
    }

    /// How the exact penalty of the softened safety lines fared at the current iterate: the
    /// largest soft multiplier against the penalty and the active slacks; `None` for a model
    /// without softened lines.
    pub fn soft_penalty(&self) -> Option<SoftPenalty> {
        let tol = self.sqp.settings().tol_feasibility;
        self.sqp
            .nlp()
            .soft_penalty(self.sqp.primal(), self.sqp.multipliers(), tol)
    }

    /// Evaluates the NLP at `z`: returns the objective and writes the constraints `c`
    /// (length [`num_constraints`](Self::num_constraints)), with the current parameters.
    pub fn evaluate(&mut self, z: &[f64], c: &mut [f64]) -> Result<f64, InputError> {
        let (n, m) = (self.num_variables(), self.num_constraints());
        for (what, len, want) in [("primal", z.len(), n), ("constraints", c.len(), m)] {
            if len != want {
                return Err(InputError::WrongLength {
                    what,
                    expected: want,
                    got: len,
                });
            }
        }
        let nlp = self.sqp.nlp_mut();
        nlp.constraints(z, c);
        Ok(nlp.objective(z))
    }
}
