//! The contract between a model emitted by `ocp-macros` and this runtime.
//!
//! A model describes one optimal-control problem over a horizon of `N` stages:
//!
//! ```text
//! min   sum_{k=0}^{N-1} l(x_k, u_k) + V(x_N) + penalty(slacks)
//! s.t.  x_0 = x_init
//!       x_{k+1} = f(x_k, u_k)                     k = 0..N-1
//!       lower <= u_k <= upper                     k = 0..N-1   (input bounds)
//!       lower <= x_k <= upper                     k = 1..N     (state bounds)
//!       g(x_k, u_k) >= 0                          k = 0..N-1   (path rows that read u)
//!       g_x(x_k) >= 0                             k = 1..N     (path rows on the state only)
//!       safety constraints over barriers h(x_k, o_k^i), i = 0..M-1
//! ```
//!
//! Every function is evaluated at one *stage* from [`StageArgs`]: the stage's state `x`, input
//! `u`, the global parameters `p`, the stage's own parameters `s`, and, for a barrier, the values
//! `o` of one obstacle at that stage. Constraints on the fixed initial state are constant and are
//! never imposed (an initial state slightly outside a bound must not make the problem infeasible).
//!
//! Derivatives are sparse with patterns fixed when the model is compiled: a Jacobian has one row
//! per output and `nx + nu` columns (state first, then input); a Hessian is the lower triangle
//! (`row >= col`) of `sum_i w_i * d^2 F_i / d(x,u)^2` over the same `nx + nu` variables.
//! Structurally zero entries are never stored.

/// A sparsity pattern in coordinate form: value `k` of a matrix sits at `(rows[k], cols[k])`.
///
/// Entries are sorted by column, then by row (compressed-column order), and never repeated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pattern {
    /// Number of rows of the dense matrix.
    pub nrows: usize,
    /// Number of columns of the dense matrix.
    pub ncols: usize,
    /// Row of each stored value.
    pub rows: &'static [usize],
    /// Column of each stored value.
    pub cols: &'static [usize],
}

impl Pattern {
    /// Number of stored (structurally nonzero) values.
    pub const fn nnz(&self) -> usize {
        self.rows.len()
    }
}

/// The arguments of every stage function.
#[derive(Clone, Copy, Debug)]
pub struct StageArgs<'a> {
    /// State at this stage, length `nx`.
    pub x: &'a [f64],
    /// Input at this stage, length `nu` (zeros at the terminal stage).
    pub u: &'a [f64],
    /// Global parameters, length `np`.
    pub p: &'a [f64],
    /// This stage's own parameters, length `ns`.
    pub s: &'a [f64],
    /// One obstacle's values at this stage, length `no` (empty except for barriers).
    pub o: &'a [f64],
}

/// Which function of a model to evaluate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StageFn {
    /// Discrete dynamics `x+ = f(x, u, p, s)`, `nx` outputs.
    Dynamics,
    /// Stage cost `l(x, u, p, s)`, one output.
    StageCost,
    /// Terminal cost `V(x, p, s)`, one output (no input columns).
    TerminalCost,
    /// Path constraint rows `g(x, u, p, s) >= 0` that depend on the input (imposed at k = 0..N-1).
    Path,
    /// Path constraint rows `g(x, p, s) >= 0` on the state only (imposed at k = 1..N).
    StatePath,
    /// Barrier number `b` (declaration order), `h(x, p, s, o)`, one output per obstacle call.
    Barrier(usize),
}

impl StageFn {
    /// Every function of a model with `barriers` barriers: dynamics, stage and terminal cost,
    /// both kinds of path rows, then the barriers in declaration order.
    pub fn all(barriers: usize) -> impl Iterator<Item = StageFn> {
        [
            StageFn::Dynamics,
            StageFn::StageCost,
            StageFn::TerminalCost,
            StageFn::Path,
            StageFn::StatePath,
        ]
        .into_iter()
        .chain((0..barriers).map(StageFn::Barrier))
    }
}

/// What a model states about one of its functions.
#[derive(Clone, Copy, Debug)]
pub struct FnInfo {
    /// Name as written in the spec (`"dynamics"`, `"stage_cost"`, or the barrier's name).
    pub name: &'static str,
    /// Number of outputs.
    pub outputs: usize,
    /// Jacobian pattern, `outputs x (nx + nu)`.
    pub jacobian: Pattern,
    /// Lower-triangular pattern of the weighted Hessian, `(nx + nu) x (nx + nu)`.
    pub hessian: Pattern,
}

/// A scalar in a spec that is either a constant or a scaled parameter: `scale * p[index]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scalar {
    /// A value fixed when the model was compiled.
    Const(f64),
    /// `scale * p[index]`, read from the global parameters at solve time.
    Param {
        /// Index into the global parameter vector.
        index: usize,
        /// Factor applied to the parameter (e.g. `-1.0` for `-a_max`).
        scale: f64,
    },
}

impl Scalar {
    /// The value of this scalar for parameters `p`.
    pub fn value(&self, p: &[f64]) -> f64 {
        match *self {
            Scalar::Const(v) => v,
            Scalar::Param { index, scale } => scale * p[index],
        }
    }
}

/// A box bound on one component of the state or the input. An absent side produces no row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// Component index into the state (or input) vector.
    pub index: usize,
    /// Lower bound, if any.
    pub lower: Option<Scalar>,
    /// Upper bound, if any.
    pub upper: Option<Scalar>,
}

/// How the slacks of a softened constraint are penalised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SlackNorm {
    /// `penalty * sum(zeta)`: an exact penalty for a large enough weight.
    #[default]
    L1,
    /// `penalty * sum(zeta^2)`.
    SquaredL2,
}

/// The safety-constraint kinds over a barrier `h(x, o)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafetyKind {
    /// `h(x_k, o_k) >= 0` at k = 1..N (MPC-DC).
    Distance,
    /// `h(x_{k+1}, o_{k+1}) >= (1 - gamma) h(x_k, o_k)` at k = 0..N-1 (MPC-D-CBF, hard).
    Dcbf {
        /// Decay rate `gamma` in (0, 1].
        gamma: Scalar,
    },
    /// `h(x_{k+1}, o_{k+1}) - (1 - gamma) h(x_k, o_k) + zeta_k >= 0`, `zeta_k >= 0`,
    /// cost `penalty * ||zeta||` (SCMPC-CBF). One slack per obstacle and stage.
    SoftDcbf {
        /// Decay rate `gamma` in (0, 1].
        gamma: Scalar,
        /// Penalty weight `alpha` on the slacks.
        penalty: Scalar,
        /// Norm of the penalty.
        norm: SlackNorm,
    },
    /// `h(x_d, o_d) >= (1 - eta)^d h(x_0, o_0)` for the relative degree `d` (D-GCBF, hard).
    Gcbf {
        /// Decay rate `eta` in (0, 1].
        eta: Scalar,
        /// Relative degree `d >= 1` of the barrier with respect to `u_0`.
        degree: usize,
    },
}

/// One safety constraint of a model: a kind applied to a barrier, for every obstacle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Safety {
    /// Index of the barrier (`StageFn::Barrier(barrier)`).
    pub barrier: usize,
    /// Which constraint is built from it.
    pub kind: SafetyKind,
}

/// Dimensions and declarations of a model, fixed when it was compiled.
#[derive(Clone, Copy, Debug)]
pub struct ModelLayout {
    /// The model's type name.
    pub name: &'static str,
    /// Horizon `N` (number of inputs).
    pub horizon: usize,
    /// State names, in order (`nx = states.len()`).
    pub states: &'static [&'static str],
    /// Input names, in order.
    pub inputs: &'static [&'static str],
    /// Global parameter names, vectors flattened as `name[i]`.
    pub params: &'static [&'static str],
    /// Per-stage parameter names, vectors flattened as `name[i]`.
    pub stage_params: &'static [&'static str],
    /// Number of obstacles `M` in the repeated obstacle group (0 when none is declared).
    pub obstacles: usize,
    /// Names of one obstacle's per-stage values (`no = obstacle_fields.len()`).
    pub obstacle_fields: &'static [&'static str],
    /// Input bounds, one entry per bounded input component.
    pub input_bounds: &'static [Bound],
    /// State bounds, one entry per bounded state component.
    pub state_bounds: &'static [Bound],
    /// Barrier names, in declaration order.
    pub barriers: &'static [&'static str],
    /// Relative degree of each barrier with respect to the input, through the dynamics.
    pub barrier_degrees: &'static [usize],
    /// Safety constraints, in declaration order.
    pub safety: &'static [Safety],
    /// The source text of each `StageFn::Path` row (`"vx * vx + vy * vy <= v_max * v_max"`),
    /// in order, for diagnostics; may be empty for a hand-written model.
    pub path_rows: &'static [&'static str],
    /// The source text of each `StageFn::StatePath` row, in order; may be empty.
    pub state_path_rows: &'static [&'static str],
}

impl ModelLayout {
    /// State dimension.
    pub const fn nx(&self) -> usize {
        self.states.len()
    }
    /// Input dimension.
    pub const fn nu(&self) -> usize {
        self.inputs.len()
    }
    /// Global parameter count.
    pub const fn np(&self) -> usize {
        self.params.len()
    }
    /// Per-stage parameter count.
    pub const fn ns(&self) -> usize {
        self.stage_params.len()
    }
    /// Values per obstacle per stage.
    pub const fn no(&self) -> usize {
        self.obstacle_fields.len()
    }
}

/// A compiled optimal-control model. Implemented by the type that `ocp!` emits.
///
/// Evaluation never allocates. Output slices have exactly the lengths stated by [`FnInfo`]:
/// `outputs` values, `jacobian.nnz()` Jacobian values, `hessian.nnz()` Hessian values, in the
/// order of the pattern. The caller guarantees the argument lengths of [`StageArgs`] and, for the
/// Hessian, `weights.len() == outputs`.
pub trait OcpModel {
    /// Dimensions and declarations.
    fn layout(&self) -> &'static ModelLayout;
    /// What the model states about one function (sparsity patterns, output count).
    fn info(&self, f: StageFn) -> &'static FnInfo;
    /// Function values.
    fn value(&self, f: StageFn, a: &StageArgs<'_>, out: &mut [f64]);
    /// Jacobian values in the order of `info(f).jacobian`.
    fn jacobian(&self, f: StageFn, a: &StageArgs<'_>, out: &mut [f64]);
    /// Values and Jacobian in one call (shares common subexpressions).
    fn value_jacobian(&self, f: StageFn, a: &StageArgs<'_>, val: &mut [f64], jac: &mut [f64]) {
        self.value(f, a, val);
        self.jacobian(f, a, jac);
    }
    /// Lower triangle of `sum_i weights[i] * Hessian(F_i)`, in the order of `info(f).hessian`.
    fn hessian(&self, f: StageFn, a: &StageArgs<'_>, weights: &[f64], out: &mut [f64]);
    /// The spec's portable description as JSON (schema v1, documented in `codegen/README.md`):
    /// layout, bounds, safety lines and every function as an expression DAG. A model emitted by
    /// `ocp!` returns its `SPEC_JSON`; a hand-written one has none.
    fn spec_json(&self) -> Option<&'static str> {
        None
    }
}
