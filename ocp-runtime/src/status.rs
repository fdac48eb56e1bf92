//! Outcome of a solve: status, residuals, counters, and input errors.

use crate::timers::PhaseTimes;
use std::time::Duration;
use thiserror::Error;

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SolveStatus {
    /// The KKT residuals met every tolerance (in RTI mode: the one QP was solved).
    Solved,
    /// The iteration limit was reached before convergence. The iterate left is the last one
    /// or, if that one is infeasible, the feasible iterate with the lowest objective seen since
    /// the start (when there was one); the residuals are those of the iterate left.
    MaxIterations,
    /// The wall-time limit was reached before convergence; the iterate left is chosen as for
    /// [`SolveStatus::MaxIterations`].
    TimeLimit,
    /// The constraints cannot be satisfied: the iterates reached a point where the constraint
    /// violation, above the feasibility tolerance, is locally minimal or close to stationary
    /// (the first-order conditions of the violation hold, or the elastic QP at its largest
    /// weight keeps predicting less than 1 % decrease, or the violation stalled), from every
    /// start tried (see [`SqpSettings::multistart`](crate::SqpSettings::multistart)); the
    /// iterate left is the first start's.
    Infeasible,
    /// The objective or the iterates grew without bound: an entry or the objective reached
    /// `1e20`, or ten consecutive full steps along directions where the QP knew no curvature
    /// kept lowering the objective and growing the iterate. The problem is most likely
    /// unbounded below. The iterate left is the one the solve started from, never a point of
    /// the divergence.
    Diverged,
    /// A non-finite value appeared during evaluation, or the QP solver or line search failed
    /// at a feasible iterate. The iterate left is the last one whose values were finite.
    NumericalError,
    /// An input (initial state, parameters, obstacles, bounds) was invalid; nothing was solved.
    InvalidInput,
}

impl SolveStatus {
    /// True only for [`SolveStatus::Solved`]: the primal solution may be applied.
    pub fn is_ok(&self) -> bool {
        matches!(self, SolveStatus::Solved)
    }
}

/// An invalid input, naming the offending entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Error)]
pub enum InputError {
    /// A value is NaN or infinite.
    #[error("{what}[{index}] is not finite")]
    NonFinite {
        /// Which input (`"initial state"`, `"params"`, `"stage params"`, `"obstacle"`, ...).
        what: &'static str,
        /// Index of the entry within that input.
        index: usize,
    },
    /// A slice has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    WrongLength {
        /// Which input.
        what: &'static str,
        /// Length required.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A stage or obstacle index is out of range.
    #[error("{what} index {index} out of range (limit {limit})")]
    OutOfRange {
        /// Which index (`"stage"`, `"obstacle"`).
        what: &'static str,
        /// The index given.
        index: usize,
        /// The exclusive upper limit.
        limit: usize,
    },
    /// A variable's lower bound exceeds its upper bound (index of the NLP variable).
    #[error("bounds of variable {index} are crossed")]
    CrossedBounds {
        /// Which input.
        what: &'static str,
        /// Index of the variable.
        index: usize,
    },
}

impl InputError {
    /// `Ok` when `v` has length `len` and only finite entries; otherwise the first problem,
    /// as `what`.
    pub(crate) fn check(what: &'static str, v: &[f64], len: usize) -> Result<(), InputError> {
        if v.len() != len {
            return Err(InputError::WrongLength {
                what,
                expected: len,
                got: v.len(),
            });
        }
        match v.iter().position(|x| !x.is_finite()) {
            Some(index) => Err(InputError::NonFinite { what, index }),
            None => Ok(()),
        }
    }
}

/// Scaled KKT residuals at the returned point.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct KktResiduals {
    /// `||grad f - J' lambda - mu_lower + mu_upper||_inf / s` with
    /// `s = max(1, ||grad f||_inf / 100)`.
    ///
    /// The scale is IPOPT's gradient-based objective scaling (an objective whose largest
    /// gradient entry exceeds 100 is measured as if scaled down to 100), so that the tolerance
    /// means the same as IPOPT's `tol`. A plain relative measure, `/ max(1, ||grad f||_inf)`,
    /// would let one large exact-penalty weight (the gradient of `alpha * zeta` is `alpha`)
    /// loosen the test on every other variable by that factor.
    pub stationarity: f64,
    /// Largest violation of an equality, an inequality or a bound.
    pub feasibility: f64,
    /// Largest `|lambda_i * c_i|` (and negative multiplier) over inequalities and bounds,
    /// divided by the same `s`: scaling the objective by `1 / s` scales every multiplier
    /// alike. Unscaled, a multiplier at an exact-penalty weight of 5000 would ask for
    /// constraint values below 2e-9 at a tolerance of 1e-5, which rounding in the QP's
    /// solution can miss for many iterations.
    pub complementarity: f64,
}

impl KktResiduals {
    /// Residuals that are all NaN-free and infinite, used before anything was computed.
    pub fn unknown() -> Self {
        KktResiduals {
            stationarity: f64::INFINITY,
            feasibility: f64::INFINITY,
            complementarity: f64::INFINITY,
        }
    }
}

/// Summary of one call to `solve`. The primal and dual vectors stay in the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveResult {
    /// How the solve ended.
    pub status: SolveStatus,
    /// The invalid input, when `status == InvalidInput`.
    pub input_error: Option<InputError>,
    /// SQP iterations (QP subproblems solved, elastic ones included).
    pub sqp_iterations: usize,
    /// Interior-point iterations summed over all QPs.
    pub qp_iterations: usize,
    /// QPs handed to the QP backend (normal, elastic, second-order-correction and tighter
    /// QPs), whatever their outcome.
    pub backend_qps: usize,
    /// QPs answered from a guessed active set without the interior-point solver
    /// ([`SqpSettings::qp_active_set_guess`](crate::SqpSettings::qp_active_set_guess)).
    pub guessed_qps: usize,
    /// Number of SQP iterations that needed the elastic (l1-relaxed) QP.
    pub elastic_iterations: usize,
    /// Number of second-order-correction QPs (not counted in `sqp_iterations`).
    pub soc_iterations: usize,
    /// Second-order corrections given up because the guessed active set did not answer their
    /// QP ([`SqpSettings::second_order_correction_unguessed`](crate::SqpSettings::second_order_correction_unguessed)
    /// off); counted in `soc_iterations` too.
    pub skipped_corrections: usize,
    /// Solves restarted from other starting points after a failure
    /// ([`SqpSettings::multistart`](crate::SqpSettings::multistart)); the counters above
    /// include their iterations.
    pub restarts: usize,
    /// The returned point is not the last iterate but the best feasible one before it: a limit
    /// stopped the solve at an infeasible iterate (see [`SolveStatus::MaxIterations`]).
    pub best_feasible_iterate: bool,
    /// The returned point meets every constraint and bound to the feasibility tolerance.
    /// After a limit ([`SolveStatus::MaxIterations`], [`SolveStatus::TimeLimit`]) this says
    /// whether the point may be applied.
    pub feasible: bool,
    /// Objective at the returned point (`NaN` never: infinite when unknown).
    pub objective: f64,
    /// KKT residuals at the returned point and multipliers.
    pub kkt: KktResiduals,
    /// Wall time of the call.
    pub solve_time: Duration,
    /// Wall time and entries per phase of the call, restarts included; all zero unless
    /// [`SqpSettings::timers`](crate::SqpSettings::timers) is on.
    pub phases: PhaseTimes,
}

impl SolveResult {
    /// A result with `status` and nothing done yet: no iterations, unknown residuals.
    pub(crate) fn empty(status: SolveStatus) -> Self {
        SolveResult {
            status,
            input_error: None,
            sqp_iterations: 0,
            qp_iterations: 0,
            backend_qps: 0,
            guessed_qps: 0,
            elastic_iterations: 0,
            soc_iterations: 0,
            skipped_corrections: 0,
            restarts: 0,
            best_feasible_iterate: false,
            feasible: false,
            objective: f64::INFINITY,
            kkt: KktResiduals::unknown(),
            solve_time: Duration::ZERO,
            phases: PhaseTimes::default(),
        }
    }

    /// Adds the iteration counters of `other` (SQP, interior-point, elastic, SOC, restarts).
    pub(crate) fn add_work(&mut self, other: &SolveResult) {
        self.sqp_iterations += other.sqp_iterations;
        self.qp_iterations += other.qp_iterations;
        self.backend_qps += other.backend_qps;
        self.guessed_qps += other.guessed_qps;
        self.elastic_iterations += other.elastic_iterations;
        self.soc_iterations += other.soc_iterations;
        self.skipped_corrections += other.skipped_corrections;
        self.restarts += other.restarts;
    }

    pub(crate) fn invalid(e: InputError) -> Self {
        SolveResult {
            input_error: Some(e),
            ..Self::empty(SolveStatus::InvalidInput)
        }
    }
}
