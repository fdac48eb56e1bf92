//! Solver settings, built and validated through [`SqpSettingsBuilder`].

use std::time::Duration;
use thiserror::Error;

/// How the Hessian of the QP subproblem is formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum HessianMode {
    /// Exact Hessian of the Lagrangian, made positive semidefinite block by block
    /// (eigenvalues clipped from below at [`SqpSettings::min_eigenvalue`]).
    #[default]
    Exact,
    /// Hessian of the objective only (constraint curvature dropped): the Gauss–Newton
    /// Hessian for least-squares costs. Also convexified block by block.
    GaussNewton,
}

/// Which iteration scheme [`crate::SqpSolver::solve`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SqpMode {
    /// Full SQP: iterate with a line search until the KKT tolerances are met.
    #[default]
    Full,
    /// Real-time iteration: one QP and one full step per call.
    Rti,
}

/// When [`crate::SqpSolver::solve`] tries other starting points before it gives up (see
/// [`SqpSettings::multistart`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Multistart {
    /// Never: every verdict comes from the one start.
    Off,
    /// Before an [`Infeasible`](crate::SolveStatus::Infeasible) verdict.
    #[default]
    Infeasible,
    /// Before every verdict but `Solved` and `TimeLimit`: also after a numerical failure and
    /// at the iteration limit (which then applies to each start, so a call can take
    /// `max_iter` iterations per start).
    Failure,
}

/// A setting with an invalid value.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
#[error("invalid setting `{field}`: {reason}")]
pub struct SettingsError {
    /// Name of the builder method whose value was rejected.
    pub field: &'static str,
    /// Why it was rejected.
    pub reason: &'static str,
}

/// Settings of the SQP solver and of its QP subproblem solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqpSettings {
    /// Maximum number of SQP iterations (QP solves) per call.
    pub max_iter: usize,
    /// Wall-time budget of one call to `solve`, if any. It covers everything the call does:
    /// SQP iterations, the elastic phase, the multistart and the QP solves (the QP backend
    /// is stopped at the deadline, [`QpBackend::set_deadline`](crate::QpBackend::set_deadline)).
    /// When it runs out the call returns
    /// [`SolveStatus::TimeLimit`](crate::SolveStatus::TimeLimit) with the best point it has.
    pub max_time: Option<Duration>,
    /// Tolerance on the stationarity residual `||grad L||_inf / max(1, ||grad f||_inf / 100)`
    /// (see [`KktResiduals::stationarity`](crate::KktResiduals::stationarity)).
    pub tol_stationarity: f64,
    /// Tolerance on the largest constraint violation (absolute, infinity norm).
    pub tol_feasibility: f64,
    /// Tolerance on the largest complementarity product `|lambda_i * c_i|`.
    pub tol_complementarity: f64,
    /// Hessian approximation.
    pub hessian: HessianMode,
    /// Full SQP or real-time iteration.
    pub mode: SqpMode,
    /// Smallest eigenvalue kept in each Hessian block: smaller and negative eigenvalues are
    /// raised to it (negative curvature is removed, not mirrored: mirroring kept steps short
    /// along strongly curved constraints and took more iterations in closed loop).
    pub min_eigenvalue: f64,
    /// Before the convexification, drop the Hessian entries that couple a variable lying on
    /// one of its bounds (to `tol_feasibility`, relative to `max(1, |bound|)`) to other
    /// variables. Where the bound stays active these entries do not act, and the curvature of
    /// the other variables is then kept exactly instead of being clipped (a unicycle at rest,
    /// `v = 0` on its bound: the `v`-`theta` coupling of `v cos(theta)` makes the block
    /// indefinite). Elastic QPs use the coupled Hessian, and after 5 consecutive line searches
    /// that had to shorten the step the solve goes on without decoupling.
    pub decouple_bounds: bool,
    /// Levenberg-Marquardt regularisation after short steps: when the line search accepts
    /// less than half of a normal QP's step, `mu = max(10 mu, step_regularization)` is added
    /// to the diagonal of the following normal QPs' Hessian; every full step divides `mu` by
    /// 10 (to 0 below `step_regularization`). Where the convexified Hessian underestimates the
    /// curvature (clipped barrier rows), the line search otherwise keeps cutting long steps to a
    /// few percent for dozens of iterations. Elastic QPs are never regularised. `0` turns it
    /// off.
    pub step_regularization: f64,
    /// Armijo sufficient-decrease constant.
    pub armijo: f64,
    /// Step-length reduction factor of the backtracking line search.
    pub backtrack: f64,
    /// Try a second-order correction when a full step is rejected.
    pub second_order_correction: bool,
    /// With [`qp_active_set_guess`](Self::qp_active_set_guess): a correction QP that the
    /// guessed active set does not answer goes to the QP solver (`true`) or is skipped, the
    /// line search then backtracking from the full step (`false`). The correction only
    /// repairs the curvature of the constraints along a step already computed, and an
    /// interior-point solve of it costs as much as the step's own QP.
    pub second_order_correction_unguessed: bool,
    /// Before declaring [`Infeasible`](crate::SolveStatus::Infeasible), restart once from the
    /// iterate pushed strictly inside its bounds, with multipliers and penalties reset. This
    /// escapes degenerate points of the violation on a bound (where the linearisation loses
    /// rank, typically a cold start); it costs a second elastic phase on every truly
    /// infeasible problem.
    pub infeasibility_restart: bool,
    /// Which failures of full SQP are first confirmed from other starting points: the NLP's
    /// initial guess (unless the failed solve started there) and each of its alternative
    /// starts ([`Nlp::restart_point`](crate::Nlp::restart_point); for an optimal-control
    /// problem: rollouts with each bounded input at each of its bounds). The first restart
    /// that solves is returned; after an `Infeasible` verdict also the first that stops at a
    /// limit at a feasible point. `Infeasible` then means that the violation has a local
    /// minimiser above the tolerance from every one of these starts, which is as much as a
    /// local method can certify. Costs nothing on problems the first start solves.
    pub multistart: Multistart,
    /// Absolute and relative gap and feasibility tolerance of the QP solver (the backend's own
    /// settings are its [`QpBackend::Settings`](crate::QpBackend::Settings)).
    pub qp_tol: f64,
    /// Answer each normal QP first from a guessed active set (the active-set solver of `docs/performance.md`): the
    /// rows with a positive multiplier at the current iterate (for the second-order
    /// correction: in the QP just solved), held as equalities in one linear solve, with up to
    /// this many corrections of the set (violated rows join, rows with a negative multiplier
    /// leave). Only a solution that satisfies the QP's KKT conditions to `qp_tol` is taken;
    /// otherwise the QP goes to Clarabel. `None`: every QP goes to Clarabel.
    pub qp_active_set_guess: Option<usize>,
    /// Time each phase of a solve (model evaluation, QP assembly, guessed and backend QPs,
    /// elastic phase, line search, restarts) into [`SolveResult::phases`](crate::SolveResult::phases).
    /// Off, the default, no clock is read and the phases stay zero; on, every change of phase
    /// reads the clock once (tens of nanoseconds each, a few dozen per SQP iteration).
    pub timers: bool,
}

impl Default for SqpSettings {
    fn default() -> Self {
        SqpSettings {
            max_iter: 50,
            max_time: None,
            tol_stationarity: 1e-6,
            tol_feasibility: 1e-6,
            tol_complementarity: 1e-6,
            hessian: HessianMode::Exact,
            mode: SqpMode::Full,
            min_eigenvalue: 1e-4,
            decouple_bounds: true,
            step_regularization: 1e-2,
            armijo: 1e-4,
            backtrack: 0.5,
            second_order_correction: true,
            second_order_correction_unguessed: true,
            infeasibility_restart: true,
            multistart: Multistart::Infeasible,
            qp_tol: 1e-9,
            qp_active_set_guess: Some(3),
            timers: false,
        }
    }
}

impl SqpSettings {
    /// A builder starting from the defaults.
    pub fn builder() -> SqpSettingsBuilder {
        SqpSettingsBuilder {
            s: SqpSettings::default(),
        }
    }

    /// Settings for model-predictive control in closed loop, where each solve starts warm
    /// from the previous step's shifted solution and a failed step brakes:
    /// - stationarity to `1e-4` and complementarity to `1e-5` (the plan is re-solved a control
    ///   period later, so tighter tolerances buy nothing the robot can use), QPs to `1e-7`;
    /// - no bound push before an `Infeasible` verdict and no multistart: a controller
    ///   answers "no" at once and brakes instead of searching other starts;
    /// - second-order corrections only where the guessed active set answers their QP.
    ///
    /// There is no time budget: see [`real_time`](Self::real_time).
    pub fn closed_loop() -> SqpSettings {
        SqpSettings {
            tol_stationarity: 1e-4,
            tol_complementarity: 1e-5,
            qp_tol: 1e-7,
            infeasibility_restart: false,
            multistart: Multistart::Off,
            second_order_correction_unguessed: false,
            ..SqpSettings::default()
        }
    }

    /// [`closed_loop`](Self::closed_loop) with a wall-clock budget per solve
    /// ([`max_time`](Self::max_time)): SQP iterations, elastic phase and QP solves together
    /// return within `budget` (plus the last QP iteration or function evaluation under way),
    /// with [`SolveStatus::TimeLimit`](crate::SolveStatus::TimeLimit) when it runs out.
    ///
    /// # Errors
    /// A zero budget.
    pub fn real_time(budget: Duration) -> Result<SqpSettings, SettingsError> {
        let s = SqpSettings {
            max_time: Some(budget),
            ..SqpSettings::closed_loop()
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks every value; the builder calls this.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let err = |field, reason| Err(SettingsError { field, reason });
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.max_iter == 0 {
            return err("max_iter", "must be at least 1");
        }
        if let Some(t) = self.max_time {
            if t.is_zero() {
                return err("max_time", "must be positive");
            }
        }
        for (field, v) in [
            ("tol_stationarity", self.tol_stationarity),
            ("tol_feasibility", self.tol_feasibility),
            ("tol_complementarity", self.tol_complementarity),
            ("qp_tol", self.qp_tol),
        ] {
            if !positive(v) {
                return err(field, "must be finite and positive");
            }
        }
        if !(self.step_regularization.is_finite() && self.step_regularization >= 0.0) {
            return err("step_regularization", "must be finite and non-negative");
        }
        if !(self.min_eigenvalue.is_finite() && self.min_eigenvalue >= 0.0) {
            return err("min_eigenvalue", "must be finite and non-negative");
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return err("armijo", "must lie in (0, 0.5)");
        }
        if !(self.backtrack > 0.0 && self.backtrack < 1.0) {
            return err("backtrack", "must lie in (0, 1)");
        }
        Ok(())
    }
}

/// Builder of [`SqpSettings`]; [`build`](SqpSettingsBuilder::build) validates.
#[derive(Clone, Debug)]
pub struct SqpSettingsBuilder {
    s: SqpSettings,
}

macro_rules! setter {
    ($(#[$doc:meta] $name:ident: $ty:ty),* $(,)?) => {
        $(#[$doc] #[must_use] pub fn $name(mut self, v: $ty) -> Self { self.s.$name = v; self })*
    };
}

impl SqpSettingsBuilder {
    setter! {
        /// See [`SqpSettings::max_iter`].
        max_iter: usize,
        /// See [`SqpSettings::tol_stationarity`].
        tol_stationarity: f64,
        /// See [`SqpSettings::tol_feasibility`].
        tol_feasibility: f64,
        /// See [`SqpSettings::tol_complementarity`].
        tol_complementarity: f64,
        /// See [`SqpSettings::hessian`].
        hessian: HessianMode,
        /// See [`SqpSettings::mode`].
        mode: SqpMode,
        /// See [`SqpSettings::min_eigenvalue`].
        min_eigenvalue: f64,
        /// See [`SqpSettings::decouple_bounds`].
        decouple_bounds: bool,
        /// See [`SqpSettings::step_regularization`].
        step_regularization: f64,
        /// See [`SqpSettings::armijo`].
        armijo: f64,
        /// See [`SqpSettings::backtrack`].
        backtrack: f64,
        /// See [`SqpSettings::second_order_correction`].
        second_order_correction: bool,
        /// See [`SqpSettings::second_order_correction_unguessed`].
        second_order_correction_unguessed: bool,
        /// See [`SqpSettings::infeasibility_restart`].
        infeasibility_restart: bool,
        /// See [`SqpSettings::multistart`].
        multistart: Multistart,
        /// See [`SqpSettings::qp_tol`].
        qp_tol: f64,
        /// See [`SqpSettings::qp_active_set_guess`].
        qp_active_set_guess: Option<usize>,
        /// See [`SqpSettings::timers`].
        timers: bool,
    }

    /// See [`SqpSettings::max_time`].
    #[must_use]
    pub fn max_time(mut self, v: Duration) -> Self {
        self.s.max_time = Some(v);
        self
    }

    /// Sets all three KKT tolerances at once.
    #[must_use]
    pub fn tol(self, v: f64) -> Self {
        self.tol_stationarity(v)
            .tol_feasibility(v)
            .tol_complementarity(v)
    }

    /// Validates and returns the settings.
    pub fn build(self) -> Result<SqpSettings, SettingsError> {
        self.s.validate()?;
        Ok(self.s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_presets_validate_and_real_time_refuses_a_zero_budget() {
        assert_eq!(SqpSettings::closed_loop().validate(), Ok(()));
        assert_eq!(SqpSettings::closed_loop().max_time, None);
        let rt = SqpSettings::real_time(Duration::from_millis(20)).unwrap();
        assert_eq!(rt.max_time, Some(Duration::from_millis(20)));
        assert_eq!(
            SqpSettings {
                max_time: None,
                ..rt
            },
            SqpSettings::closed_loop()
        );
        let e = SqpSettings::real_time(Duration::ZERO).unwrap_err();
        assert_eq!(e.field, "max_time");
    }
}
