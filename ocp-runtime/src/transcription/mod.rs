//! Multiple shooting of an [`OcpModel`] into an [`Nlp`](crate::nlp::Nlp), in the canonical ordering of
//! `docs/controllers.md`.
//!
//! Variables: `z = [x_0, u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, x_N, zeta]`; the slack block holds,
//! for each soft D-CBF in declaration order, `zeta_k^i` at offset `k*M + i`.
//!
//! Constraint rows, equalities first: `x_0 - x_init` (nx); `x_{k+1} - f(x_k, u_k)` for
//! k = 0..N-1. Then the inequalities `c >= 0`: all `Path` rows for k = 0..N-1 (stage-major), all
//! `StatePath` rows for k = 1..N, then the safety constraints in declaration order, each
//! stage-major then obstacle-major: Distance `h(x_k, o_k^i)` for k = 1..N; (soft) D-CBF
//! `h(x_{k+1}, o_{k+1}^i) - (1-gamma) h(x_k, o_k^i) (+ zeta_k^i)` for k = 0..N-1; D-GCBF
//! `h(x_d, o_d^i) - (1-eta)^d h(x_0, o_0^i)`, one row per obstacle.
//!
//! Bounds: input bounds at k = 0..N-1, state bounds at k = 1..N, `zeta >= 0`.
//!
//! Derivative columns a model states for the input are dropped at the terminal stage (there
//! is no `u_N`).

use crate::model::{ModelLayout, OcpModel, SafetyKind, Scalar, StageArgs, StageFn};
use crate::nlp::{NlpShape, SparsityPattern, StageLayout};
use crate::status::InputError;
use thiserror::Error;

mod eval;
mod rows;

/// The model's declarations are inconsistent; the message says how.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Error)]
#[error("invalid model: {0}")]
pub struct ModelError(pub &'static str);

#[derive(Clone, Copy, Debug)]
struct Dims {
    nx: usize,
    nxu: usize,
    n: usize,
    mo: usize,
    no: usize,
    ns: usize,
}

impl Dims {
    /// Global column of stage-local column `c` at stage `k`, if it exists.
    fn col(&self, k: usize, c: usize) -> Option<usize> {
        (k < self.n || c < self.nx).then_some(k * self.nxu + c)
    }
}

#[derive(Clone, Debug)]
struct Params {
    x_init: Vec<f64>,
    p: Vec<f64>,
    s: Vec<f64>,
    obs: Vec<f64>,
    zero_u: Vec<f64>,
}

impl Params {
    fn args<'a>(&'a self, d: &Dims, z: &'a [f64], k: usize, i: Option<usize>) -> StageArgs<'a> {
        let x0 = k * d.nxu;
        let u = if k < d.n {
            &z[x0 + d.nx..x0 + d.nxu]
        } else {
            &self.zero_u
        };
        self.args_at(d, &z[x0..x0 + d.nx], u, k, i)
    }

    /// The arguments of stage `k` (obstacle `i`) at the state `x` and input `u`.
    fn args_at<'a>(
        &'a self,
        d: &Dims,
        x: &'a [f64],
        u: &'a [f64],
        k: usize,
        i: Option<usize>,
    ) -> StageArgs<'a> {
        StageArgs {
            x,
            u,
            p: &self.p,
            s: &self.s[k * d.ns..(k + 1) * d.ns],
            o: match i {
                Some(i) => &self.obs[(k * d.mo + i) * d.no..(k * d.mo + i + 1) * d.no],
                None => &[],
            },
        }
    }
}

/// One safety constraint as placed in the NLP.
#[derive(Clone, Copy, Debug)]
struct SafetyRows {
    barrier: usize,
    kind: SafetyKind,
    /// First inequality row (index into `c`).
    row: usize,
    /// First slack variable (soft D-CBF only).
    slack: usize,
}

/// Receives Jacobian or Hessian entries in a fixed order.
trait Sink {
    fn put(&mut self, r: usize, c: usize, v: f64);
}

struct Record(Vec<(usize, usize)>);
impl Sink for Record {
    fn put(&mut self, r: usize, c: usize, _v: f64) {
        self.0.push((r, c));
    }
}

struct Scatter<'a> {
    map: &'a [usize],
    out: &'a mut [f64],
    j: usize,
}
impl Sink for Scatter<'_> {
    fn put(&mut self, _r: usize, _c: usize, v: f64) {
        self.out[self.map[self.j]] += v;
        self.j += 1;
    }
}

/// Work buffers for model evaluations.
#[derive(Clone, Debug)]
struct Scratch {
    v: Vec<f64>,
    j: Vec<f64>,
    h: Vec<f64>,
    /// Barrier values, index `hidx(b, k, i)`.
    hv: Vec<f64>,
    /// Barrier Jacobians, `hjoff[b] + (k*M + i) * nnz_b`.
    hj: Vec<f64>,
    /// Barrier Hessian weights, same index as `hv`.
    hw: Vec<f64>,
    hjoff: Vec<usize>,
}

/// An [`OcpModel`] transcribed by multiple shooting into an [`Nlp`](crate::nlp::Nlp).
pub struct OcpNlp<M: OcpModel> {
    model: M,
    lay: &'static ModelLayout,
    d: Dims,
    par: Params,
    shape: NlpShape,
    lower_src: Vec<Scalar>,
    upper_src: Vec<Scalar>,
    n_path: usize,
    n_spath: usize,
    safety: Vec<SafetyRows>,
    slack0: usize,
    sc: Scratch,
    jac_map: Vec<usize>,
    hess_map: Vec<usize>,
    var_src: Vec<usize>,
    row_src: Vec<usize>,
}

/// The rows of every safety line, from row `row` on, with the slacks of the softened ones from
/// variable `slack` on; returns them with the number of rows and of variables.
fn safety_rows(
    lay: &ModelLayout,
    d: &Dims,
    mut row: usize,
    mut slack: usize,
) -> (Vec<SafetyRows>, usize, usize) {
    let mut safety = Vec::new();
    for s in lay.safety {
        let rows = match s.kind {
            SafetyKind::Gcbf { .. } => d.mo,
            _ => d.n * d.mo,
        };
        safety.push(SafetyRows {
            barrier: s.barrier,
            kind: s.kind,
            row,
            slack,
        });
        if matches!(s.kind, SafetyKind::SoftDcbf { .. }) {
            slack += d.n * d.mo;
        }
        row += rows;
    }
    (safety, row, slack)
}

/// A bound: the variable and its value.
type BoundSource = (usize, Scalar);

/// The lower and upper bounds, sorted by variable: input bounds at `k = 0..N-1`, state bounds
/// at `k = 1..N`, and `zeta >= 0` on the variables `slacks`.
fn bound_lists(
    lay: &ModelLayout,
    d: &Dims,
    slacks: std::ops::Range<usize>,
) -> Result<(Vec<BoundSource>, Vec<BoundSource>), ModelError> {
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    for k in 0..=d.n {
        let lists: [(&[crate::model::Bound], usize, bool); 2] = [
            (lay.input_bounds, d.nx, k < d.n),
            (lay.state_bounds, 0, k >= 1),
        ];
        for (bounds, off, active) in lists {
            if !active {
                continue;
            }
            for b in bounds {
                let v = k * d.nxu + off + b.index;
                if let Some(l) = b.lower {
                    lower.push((v, l));
                }
                if let Some(u) = b.upper {
                    upper.push((v, u));
                }
            }
        }
    }
    lower.extend(slacks.map(|v| (v, Scalar::Const(0.0))));
    lower.sort_by_key(|e| e.0);
    upper.sort_by_key(|e| e.0);
    if lower.windows(2).any(|w| w[0].0 == w[1].0) || upper.windows(2).any(|w| w[0].0 == w[1].0) {
        return Err(ModelError("a component is bounded twice on the same side"));
    }
    Ok((lower, upper))
}

impl Scratch {
    /// Buffers for the largest function of `model` and for every barrier evaluation.
    fn new<M: OcpModel>(model: &M, d: &Dims, nb: usize) -> Self {
        let maxf = |sel: fn(&crate::model::FnInfo) -> usize| {
            StageFn::all(nb)
                .map(|f| sel(model.info(f)))
                .max()
                .unwrap_or(0)
        };
        let calls = (d.n + 1) * d.mo;
        let mut hjoff = vec![0];
        for b in 0..nb {
            let last = hjoff[b];
            hjoff.push(last + calls * model.info(StageFn::Barrier(b)).jacobian.nnz());
        }
        Scratch {
            v: vec![0.0; maxf(|i| i.outputs)],
            j: vec![0.0; maxf(|i| i.jacobian.nnz())],
            h: vec![0.0; maxf(|i| i.hessian.nnz())],
            hv: vec![0.0; nb * calls],
            hj: vec![0.0; hjoff[nb]],
            hw: vec![0.0; nb * calls],
            hjoff,
        }
    }
}

impl<M: OcpModel> OcpNlp<M> {
    /// Transcribes a model; checks its declarations. Parameters start at zero.
    pub fn new(model: M) -> Result<Self, ModelError> {
        let lay = model.layout();
        let (nx, nu, n) = (lay.nx(), lay.nu(), lay.horizon);
        let nb = lay.barriers.len();
        let d = Dims {
            nx,
            nxu: nx + nu,
            n,
            mo: lay.obstacles,
            no: lay.no(),
            ns: lay.ns(),
        };
        validate(&model, lay)?;
        let out = |f| model.info(f).outputs;
        let (n_path, n_spath) = (out(StageFn::Path), out(StageFn::StatePath));
        let m_eq = nx * (n + 1);
        let first_row = m_eq + n * n_path + n * n_spath;
        let first_slack = n * d.nxu + nx;
        let (safety, m, nvar) = safety_rows(lay, &d, first_row, first_slack);
        let (lower, upper) = bound_lists(lay, &d, first_slack..nvar)?;
        let mut blocks: Vec<_> = (0..n).map(|k| k * d.nxu..(k + 1) * d.nxu).collect();
        blocks.push(n * d.nxu..n * d.nxu + nx);
        blocks.extend((first_slack..nvar).map(|v| v..v + 1));
        let sc = Scratch::new(&model, &d, nb);
        let par = Params {
            x_init: vec![0.0; nx],
            p: vec![0.0; lay.np()],
            s: vec![0.0; (n + 1) * d.ns],
            obs: vec![0.0; (n + 1) * d.mo * d.no],
            zero_u: vec![0.0; nu],
        };
        let mut me = OcpNlp {
            model,
            lay,
            d,
            par,
            shape: NlpShape {
                n: nvar,
                m_eq,
                m_in: m - m_eq,
                lower_bounded: lower.iter().map(|e| e.0).collect(),
                upper_bounded: upper.iter().map(|e| e.0).collect(),
                jacobian: SparsityPattern::default(),
                hessian: SparsityPattern::default(),
                blocks,
                stages: Some(StageLayout {
                    nx,
                    nu,
                    horizon: n,
                    extra_stage: (first_slack..nvar)
                        .map(|v| (v - first_slack) % (n * d.mo) / d.mo)
                        .collect(),
                }),
            },
            lower_src: lower.iter().map(|e| e.1).collect(),
            upper_src: upper.iter().map(|e| e.1).collect(),
            n_path,
            n_spath,
            safety,
            slack0: first_slack,
            sc,
            jac_map: Vec::new(),
            hess_map: Vec::new(),
            var_src: Vec::new(),
            row_src: Vec::new(),
        };
        let z = vec![0.0; nvar];
        let lam = vec![0.0; m];
        let mut rec = Record(Vec::new());
        me.jac_walk(&z, &mut rec);
        let (jp, jmap) = SparsityPattern::from_coords(m, nvar, &rec.0);
        let mut rec = Record(Vec::new());
        me.hess_walk(&z, 1.0, &lam, &mut rec);
        let (hp, hmap) = SparsityPattern::from_coords(nvar, nvar, &rec.0);
        me.shape.jacobian = jp;
        me.shape.hessian = hp;
        me.jac_map = jmap;
        me.hess_map = hmap;
        me.build_shift_tables();
        me.shape
            .validate()
            .map_err(|_| ModelError("inconsistent derivative patterns"))?;
        Ok(me)
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }
    /// The model's layout.
    pub fn layout(&self) -> &'static ModelLayout {
        self.lay
    }
    /// Offset of `x_k` in `z` (k = 0..=N).
    pub fn state_offset(&self, k: usize) -> usize {
        k * self.d.nxu
    }
    /// Offset of `u_k` in `z` (k = 0..N-1).
    pub fn input_offset(&self, k: usize) -> usize {
        k * self.d.nxu + self.d.nx
    }
    /// Offset of the slack block in `z` (equal to `z.len()` when there are no slacks).
    pub fn slack_offset(&self) -> usize {
        self.slack0
    }
    /// The initial state.
    pub fn initial_state(&self) -> &[f64] {
        &self.par.x_init
    }
    /// The global parameters, in the order of `layout().params`.
    pub fn params(&self) -> &[f64] {
        &self.par.p
    }
    /// The per-stage parameters of stage `k` (k = 0..=N; an empty slice beyond).
    pub fn stage_params(&self, k: usize) -> &[f64] {
        let ns = self.d.ns;
        self.par.s.get(k * ns..(k + 1) * ns).unwrap_or(&[])
    }
    /// The values of obstacle `i` at stage `k` (k = 0..=N, i = 0..M-1; an empty slice beyond),
    /// in the order of `layout().obstacle_fields`.
    pub fn obstacle(&self, k: usize, i: usize) -> &[f64] {
        let (mo, no) = (self.d.mo, self.d.no);
        if i >= mo {
            return &[];
        }
        self.par
            .obs
            .get((k * mo + i) * no..(k * mo + i + 1) * no)
            .unwrap_or(&[])
    }

    /// The smallest barrier value of the distance constraints at the initial state and the
    /// stage-0 obstacles, over every distance constraint and obstacle; `None` for a model
    /// without one. The NLP imposes distance rows at `k = 1..N` only, as a row at `k = 0` would
    /// be constant in the decision variables; a controller that states the constraint from
    /// `k = 0` (MPC-DC, paper eq. 3) reads its value here, and a negative one makes that
    /// problem infeasible whatever the solver does. Not finite if an input is not.
    /// Allocates nothing.
    pub fn initial_distance(&self) -> Option<f64> {
        let d = self.d;
        let mut worst: Option<f64> = None;
        let mut v = [0.0];
        for s in self
            .safety
            .iter()
            .filter(|s| s.kind == SafetyKind::Distance)
        {
            for i in 0..d.mo {
                let par = &self.par;
                let a = par.args_at(&d, &par.x_init, &par.zero_u, 0, Some(i));
                self.model.value(StageFn::Barrier(s.barrier), &a, &mut v);
                // The minimum, with a NaN kept once met.
                worst = Some(match worst {
                    Some(w) if w.is_nan() || w <= v[0] => w,
                    _ => v[0],
                });
            }
        }
        worst
    }

    /// Sets `x_init`; the values are stored even when an entry is not finite (the next solve then
    /// reports the error).
    pub fn set_initial_state(&mut self, x: &[f64]) -> Result<(), InputError> {
        store(&mut self.par.x_init, x, "initial state")
    }
    /// Sets the global parameters `p`.
    pub fn set_params(&mut self, p: &[f64]) -> Result<(), InputError> {
        store(&mut self.par.p, p, "params")
    }
    /// Sets the per-stage parameters of stage `k` (k = 0..=N).
    pub fn set_stage_params(&mut self, k: usize, s: &[f64]) -> Result<(), InputError> {
        let ns = self.d.ns;
        check_index("stage", k, self.d.n + 1)?;
        store(&mut self.par.s[k * ns..(k + 1) * ns], s, "stage params")
    }
    /// Sets the values of obstacle `i` at stage `k` (k = 0..=N).
    pub fn set_obstacle(&mut self, k: usize, i: usize, o: &[f64]) -> Result<(), InputError> {
        check_index("stage", k, self.d.n + 1)?;
        check_index("obstacle", i, self.d.mo)?;
        let (mo, no) = (self.d.mo, self.d.no);
        store(
            &mut self.par.obs[(k * mo + i) * no..(k * mo + i + 1) * no],
            o,
            "obstacle",
        )
    }
    /// The first non-finite input, if any (indices: obstacles flattened `(k*M + i)*no + j`,
    /// stage parameters `k*ns + j`).
    pub fn check_inputs(&self) -> Option<InputError> {
        let lists: [(&'static str, &[f64]); 4] = [
            ("initial state", &self.par.x_init),
            ("params", &self.par.p),
            ("stage params", &self.par.s),
            ("obstacle", &self.par.obs),
        ];
        for (what, v) in lists {
            if let Some(index) = v.iter().position(|x| !x.is_finite()) {
                return Some(InputError::NonFinite { what, index });
            }
        }
        None
    }

    /// Shifts a primal vector by one stage in place; `tmp` has length n. The last input is
    /// duplicated and the last state is rolled out with it, `x_N = f(x_{N-1}, u_{N-1})` (with the
    /// current parameters), so that the shifted trajectory satisfies every dynamics row when
    /// the one before did; if the rollout is not finite the last state is duplicated instead.
    pub fn shift_primal(&self, z: &mut [f64], tmp: &mut [f64]) {
        shift(z, &self.var_src, tmp);
        let d = self.d;
        if d.n == 0 {
            return;
        }
        let a = self.par.args(&d, z, d.n - 1, None);
        let next = &mut tmp[..d.nx];
        self.model.value(StageFn::Dynamics, &a, next);
        if next.iter().all(|v| v.is_finite()) {
            let o = d.n * d.nxu;
            z[o..o + d.nx].copy_from_slice(next);
        }
    }
    /// Shifts constraint multipliers by one stage in place; `tmp` has length m.
    pub fn shift_rows(&self, lam: &mut [f64], tmp: &mut [f64]) {
        shift(lam, &self.row_src, tmp);
    }
    /// Sets the multipliers of the first (stage-0) row of each D-CBF chain, hard or soft, to
    /// zero, after [`shift_rows`](Self::shift_rows) gave them those of the previous plan's
    /// stage-1 rows. See
    /// [`OcpSolver::zero_first_barrier_multipliers`](crate::OcpSolver::zero_first_barrier_multipliers)
    /// for when that is the better guess.
    pub fn cold_first_barrier_rows(&self, lam: &mut [f64]) {
        for s in &self.safety {
            if matches!(
                s.kind,
                SafetyKind::Dcbf { .. } | SafetyKind::SoftDcbf { .. }
            ) {
                lam[s.row..s.row + self.d.mo].fill(0.0);
            }
        }
    }
    /// Shifts bound multipliers (in list order) by one stage in place.
    pub fn shift_bounds(&self, lower: &mut [f64], upper: &mut [f64], tmp: &mut [f64]) {
        for (mu, list) in [
            (lower, &self.shape.lower_bounded),
            (upper, &self.shape.upper_bounded),
        ] {
            let t = &mut tmp[..mu.len()];
            t.copy_from_slice(mu);
            for (k, &v) in list.iter().enumerate() {
                let src = self.var_src[v];
                mu[k] = match list.binary_search(&src) {
                    Ok(j) => t[j],
                    Err(_) => t[k],
                };
            }
        }
    }

    fn build_shift_tables(&mut self) {
        let d = self.d;
        let nvar = self.shape.n;
        let mut vs: Vec<usize> = (0..nvar).collect();
        for k in 0..d.n {
            for c in 0..d.nxu {
                let from_k = if c < d.nx {
                    k + 1
                } else {
                    (k + 1).min(d.n - 1)
                };
                if let Some(v) = d.col(from_k, c) {
                    vs[k * d.nxu + c] = v;
                }
            }
        }
        let mut rs: Vec<usize> = (0..self.shape.m()).collect();
        // Stage-indexed row groups: (first row, rows per stage, number of stages).
        let mut groups = vec![(0, d.nx, d.n + 1)];
        let m_eq = self.shape.m_eq;
        groups.push((m_eq, self.n_path, d.n));
        groups.push((m_eq + d.n * self.n_path, self.n_spath, d.n));
        for s in &self.safety {
            if !matches!(s.kind, SafetyKind::Gcbf { .. }) {
                groups.push((s.row, d.mo, d.n));
            }
            if matches!(s.kind, SafetyKind::SoftDcbf { .. }) {
                for k in 0..d.n - 1 {
                    for i in 0..d.mo {
                        vs[s.slack + k * d.mo + i] = s.slack + (k + 1) * d.mo + i;
                    }
                }
            }
        }
        for (r0, per, count) in groups {
            for k in 0..count.saturating_sub(1) {
                for i in 0..per {
                    rs[r0 + k * per + i] = r0 + (k + 1) * per + i;
                }
            }
        }
        self.var_src = vs;
        self.row_src = rs;
    }
}

fn shift(v: &mut [f64], src: &[usize], tmp: &mut [f64]) {
    let t = &mut tmp[..v.len()];
    t.copy_from_slice(v);
    for (a, &s) in v.iter_mut().zip(src) {
        *a = t[s];
    }
}

fn check_index(what: &'static str, index: usize, limit: usize) -> Result<(), InputError> {
    if index >= limit {
        return Err(InputError::OutOfRange { what, index, limit });
    }
    Ok(())
}

fn store(dst: &mut [f64], src: &[f64], what: &'static str) -> Result<(), InputError> {
    if dst.len() != src.len() {
        return Err(InputError::WrongLength {
            what,
            expected: dst.len(),
            got: src.len(),
        });
    }
    dst.copy_from_slice(src);
    match src.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(InputError::NonFinite { what, index }),
        None => Ok(()),
    }
}

fn validate<M: OcpModel>(model: &M, lay: &ModelLayout) -> Result<(), ModelError> {
    let (nx, nu, n) = (lay.nx(), lay.nu(), lay.horizon);
    if n == 0 || nx == 0 {
        return Err(ModelError("horizon and state dimension must be positive"));
    }
    let nb = lay.barriers.len();
    let mut fns = vec![
        (StageFn::Dynamics, Some(nx)),
        (StageFn::StageCost, Some(1)),
        (StageFn::TerminalCost, Some(1)),
        (StageFn::Path, None),
        (StageFn::StatePath, None),
    ];
    fns.extend((0..nb).map(|b| (StageFn::Barrier(b), Some(1))));
    for (f, want) in fns {
        let i = model.info(f);
        if want.is_some_and(|w| w != i.outputs) {
            return Err(ModelError("a function has the wrong number of outputs"));
        }
        let (j, h) = (&i.jacobian, &i.hessian);
        if j.nrows != i.outputs || j.ncols != nx + nu || h.nrows != nx + nu || h.ncols != nx + nu {
            return Err(ModelError("a derivative pattern has the wrong dimensions"));
        }
        for p in [j, h] {
            let ok = p.rows.len() == p.cols.len()
                && p.rows
                    .iter()
                    .zip(p.cols)
                    .all(|(&r, &c)| r < p.nrows && c < p.ncols)
                && (1..p.nnz()).all(|t| (p.cols[t - 1], p.rows[t - 1]) < (p.cols[t], p.rows[t]));
            if !ok {
                return Err(ModelError("a pattern is not in compressed-column order"));
            }
        }
        if h.rows.iter().zip(h.cols).any(|(r, c)| r < c) {
            return Err(ModelError("a Hessian pattern is not lower-triangular"));
        }
    }
    for s in lay.safety {
        if s.barrier >= nb {
            return Err(ModelError("a safety constraint names an unknown barrier"));
        }
        if let SafetyKind::Gcbf { degree, .. } = s.kind {
            if degree == 0 || degree > n {
                return Err(ModelError("a D-GCBF degree must lie in 1..=N"));
            }
        }
        if !matches!(s.kind, SafetyKind::Gcbf { .. }) || lay.obstacles > 0 {
            continue;
        }
    }
    let ok_bounds = |b: &[crate::model::Bound], dim| b.iter().all(|b| b.index < dim);
    if !ok_bounds(lay.input_bounds, nu) || !ok_bounds(lay.state_bounds, nx) {
        return Err(ModelError("a bound names an unknown component"));
    }
    Ok(())
}
