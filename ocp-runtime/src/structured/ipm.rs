//! A primal-dual interior point (Mehrotra's predictor-corrector) on the stage-wise QP.
//!
//! In the conic form of [`crate::qp`], the QP is `min 1/2 d' P d + q' d` subject to the
//! initial and dynamics rows (zero cone) and `C d + s = h`, `s >= 0` (every other row). The
//! iterates satisfy the dynamics exactly: the first is a roll-out of the linearised dynamics
//! and every step solves the Newton system on its null space by the Riccati recursion. The
//! multipliers of the dynamics are recovered from stationarity on the state columns, stage by
//! stage backwards; the dual residual left on the other columns is the one the convergence
//! test reads. The variables of [`SoftRow`]s (elastic variables, slacks) are eliminated row by
//! row in each Newton system: their row enters the stage with the series weight of its own
//! and its bound row's.
//! An [`ElasticPair`] is one column `d` of its stage: the pair's own terms (costs, bound rows)
//! minimised for a given step of `d` leave a diagonal weight and a linear term on `d`.

use super::plan::{ElasticPair, Entry, Plan, SoftRow};
use super::riccati::{self, Stage};
use std::time::Instant;

/// Interior-point iterations before a solve counts as failed.
const MAX_ITER: usize = 50;
/// Fraction of the distance to the boundary one step may cover.
const STEP_FRACTION: f64 = 0.999;
/// Relative accuracy of a certificate of infeasibility ([`Ipm::certifies_infeasibility`]).
const INFEASIBILITY_TOL: f64 = 1e-7;

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Outcome {
    Solved,
    Infeasible,
    /// Not finished: the iteration limit, the deadline, a factorisation or a value.
    Unfinished,
}

/// The non-negative rows `C` in stage-wise form: each row's local columns (of its stage) and
/// their values, rows one after the other.
#[derive(Clone, Debug)]
struct Rows {
    ptr: Vec<usize>,
    cols: Vec<usize>,
    val: Vec<f64>,
}

impl Rows {
    fn new(plan: &Plan) -> Self {
        let mut ptr = vec![0];
        let mut cols = Vec::new();
        for r in &plan.rows {
            cols.extend_from_slice(&r.cols);
            ptr.push(cols.len());
        }
        Rows {
            val: vec![0.0; cols.len()],
            ptr,
            cols,
        }
    }

    /// Row `r`: its local columns and values.
    fn row(&self, r: usize) -> (&[usize], &[f64]) {
        let span = self.ptr[r]..self.ptr[r + 1];
        (&self.cols[span.clone()], &self.val[span])
    }

    /// Sets row `r`'s values from the dense row `dense` over its stage.
    fn gather(&mut self, r: usize, dense: &[f64]) {
        for t in self.ptr[r]..self.ptr[r + 1] {
            self.val[t] = dense[self.cols[t]];
        }
    }

    /// `c_r' w` for the stage vector `w`.
    fn dot(&self, r: usize, w: &[f64]) -> f64 {
        let (cols, vals) = self.row(r);
        cols.iter().zip(vals).map(|(&c, v)| v * w[c]).sum()
    }

    /// `out += y c_r` for the stage vector `out`.
    fn add_to(&self, r: usize, y: f64, out: &mut [f64]) {
        let (cols, vals) = self.row(r);
        for (&c, v) in cols.iter().zip(vals) {
            out[c] += v * y;
        }
    }
}

/// The values of one [`SoftRow`]'s variable `t` during a solve: its entries in its row and
/// its bound row, its diagonal Hessian entry and cost, value and step, its dual residual and
/// its Newton pivot.
#[derive(Clone, Copy, Debug, Default)]
struct Soft {
    a_row: f64,
    a_bound: f64,
    hess: f64,
    cost: f64,
    t: f64,
    dt: f64,
    rd: f64,
    pivot: f64,
}

impl Soft {
    /// The dual residual of `t` at the row multipliers `z`.
    fn residual(&self, sr: &SoftRow, z: &[f64]) -> f64 {
        self.hess * self.t + self.cost + self.a_row * z[sr.row] + self.a_bound * z[sr.bound]
    }
}

/// The values of one [`ElasticPair`] during a solve, `p` then `n`: the coefficients of each in
/// its column `d = p + c_n n`, their entries in their bound rows, costs, values and steps, the
/// dual residuals of their own terms (cost and bound row), their bound rows' Newton weights
/// `D_i`, the weight `G = 1 / sum c_i^2 / D_i` their elimination leaves on `d`, the ratios
/// `G / D_i` and the linear term on `d`.
#[derive(Clone, Copy, Debug, Default)]
struct Pair {
    coef: [f64; 2],
    a_bound: [f64; 2],
    cost: [f64; 2],
    x: [f64; 2],
    dx: [f64; 2],
    rd: [f64; 2],
    weight: [f64; 2],
    g: f64,
    ratio: [f64; 2],
    term: f64,
}

impl Pair {
    /// The Newton right-hand sides of `p` and `n`'s own terms, for the row term `v`.
    fn own_terms(&self, ep: &ElasticPair, v: &[f64]) -> [f64; 2] {
        [0, 1].map(|i| self.rd[i] + self.a_bound[i] * v[ep.bound[i]])
    }

    /// The dual residuals of `p` and `n` (absolute), from those of their own terms and the
    /// reduced residual `rho` of their column.
    fn residuals(&self, own: [f64; 2], rho: f64) -> [f64; 2] {
        [0, 1].map(|i| (own[i] + self.coef[i] * rho).abs())
    }
}

/// The interior point with every buffer of its structure.
#[derive(Clone, Debug)]
pub(super) struct Ipm {
    plan: Plan,
    st: Vec<Stage>,
    /// Primal iterate per stage.
    w: Vec<Vec<f64>>,
    /// Dual residual `P w + q + C' z` per stage.
    rd: Vec<Vec<f64>>,
    /// `C' y` of a certificate of infeasibility, and its multipliers.
    rd_inf: Vec<Vec<f64>>,
    lam_inf: Vec<f64>,
    /// `C`, row by row on the local columns of each row's stage.
    c: Rows,
    h: Vec<f64>,
    s: Vec<f64>,
    z: Vec<f64>,
    ds: Vec<f64>,
    dz: Vec<f64>,
    ri: Vec<f64>,
    cw: Vec<f64>,
    v: Vec<f64>,
    /// The rows' Newton weights and right-hand side terms, with the soft rows' eliminations.
    weight: Vec<f64>,
    v_eff: Vec<f64>,
    soft: Vec<Soft>,
    /// The elastic pairs' values, and the reduced dual residual of each pair's column.
    pairs: Vec<Pair>,
    rho: Vec<f64>,
    /// Conic dual of the zero-cone rows (output), `x_0`, and scratch over a stage.
    lam: Vec<f64>,
    x0: Vec<f64>,
    tmp: Vec<f64>,
    pub iterations: usize,
    /// The factor the QP's cost is divided by in the solve (its duals multiplied by).
    cost_scale: f64,
}

impl Ipm {
    pub fn new(plan: Plan) -> Self {
        let nx = plan.nx;
        let last = plan.stages.len() - 1;
        let st: Vec<Stage> = plan
            .stages
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let nf = if k == last { 0 } else { plan.stages[k + 1].nx };
                Stage::new(s.nw(), s.nx, nf, s.separable)
            })
            .collect();
        let w = st.iter().map(|s| vec![0.0; s.nw]).collect::<Vec<_>>();
        let nr = plan.rows.len();
        let nw_max = st.iter().map(|s| s.nw).max().unwrap_or(0);
        Ipm {
            rd: w.clone(),
            rd_inf: w.clone(),
            lam_inf: vec![0.0; plan.n_zero],
            w,
            st,
            c: Rows::new(&plan),
            h: vec![0.0; nr],
            s: vec![0.0; nr],
            z: vec![0.0; nr],
            ds: vec![0.0; nr],
            dz: vec![0.0; nr],
            ri: vec![0.0; nr],
            cw: vec![0.0; nr],
            v: vec![0.0; nr],
            weight: vec![0.0; nr],
            v_eff: vec![0.0; nr],
            soft: vec![Soft::default(); plan.soft.len()],
            pairs: vec![Pair::default(); plan.pairs.len()],
            rho: vec![0.0; plan.pairs.len()],
            lam: vec![0.0; plan.n_zero],
            x0: vec![0.0; nx],
            tmp: vec![0.0; nw_max],
            iterations: 0,
            cost_scale: 1.0,
            plan,
        }
    }

    /// Solves the QP with these values to `tol`. When solved, the primal goes to `x` and the
    /// conic dual to `y`, both in the QP's own ordering.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        p: &[f64],
        q: &[f64],
        a: &[f64],
        b: &[f64],
        tol: f64,
        deadline: Option<Instant>,
        x: &mut [f64],
        y: &mut [f64],
    ) -> Outcome {
        self.iterations = 0;
        if !self.load(p, q, a, b) || !self.start() {
            return Outcome::Unfinished;
        }
        loop {
            let (pres, dres, gap, scale) = self.residuals();
            if !(pres.is_finite() && dres.is_finite() && gap.is_finite()) {
                return Outcome::Unfinished;
            }
            // The dual tests in the QP's own units: the residuals of the scaled cost times
            // `cost_scale` against `tol` times one plus the QP's own scales.
            let unit = 1.0 / self.cost_scale;
            let feasible = pres <= tol * (1.0 + scale[0]);
            if feasible && dres <= tol * (unit + scale[1]) && gap <= tol * (unit + scale[2]) {
                self.write(a, x, y);
                return Outcome::Solved;
            }
            if !feasible && self.certifies_infeasibility() {
                return Outcome::Infeasible;
            }
            if self.iterations >= MAX_ITER || deadline.is_some_and(|d| Instant::now() >= d) {
                return Outcome::Unfinished;
            }
            self.iterations += 1;
            if !self.step() {
                return Outcome::Unfinished;
            }
        }
    }

    /// The stage matrices and the stage-wise rows from the QP's values; false if the
    /// structure's identity entries are not `-1` or a value is not finite.
    fn load(&mut self, p: &[f64], q: &[f64], a: &[f64], b: &[f64]) -> bool {
        if self.plan.identity.iter().any(|&pos| a[pos] != -1.0) {
            return false;
        }
        if !(p.iter().chain(q).chain(a).chain(b).all(|v| v.is_finite())) {
            return false;
        }
        // The elastic QP's cost is divided by its largest linear coefficient (at least the
        // elastic weight, which grows to 1e6 and more), so that its start and its barrier stay
        // in proportion to its rows; the normal QP's cost is taken as it is.
        let sigma = if self.plan.relaxes_rows {
            q.iter().fold(1.0f64, |m, v| m.max(v.abs()))
        } else {
            1.0
        };
        self.cost_scale = sigma;
        for (sp, st) in self.plan.stages.iter().zip(&mut self.st) {
            let nw = st.nw;
            st.h.fill(0.0);
            for &(pos, i, j) in &sp.hessian {
                st.h[i * nw + j] = p[pos] / sigma;
                st.h[j * nw + i] = p[pos] / sigma;
            }
            for (g, &var) in st.g.iter_mut().zip(&sp.vars) {
                *g = q[var] / sigma;
            }
            st.f.fill(0.0);
            for &(pos, i, j) in &sp.dynamics {
                st.f[i * nw + j] = a[pos];
            }
            if let Some(r) = sp.dyn_row {
                st.fb.copy_from_slice(&b[r..r + st.nf]);
            }
        }
        for (x, &bi) in self.x0.iter_mut().zip(b) {
            *x = -bi;
        }
        for (v, sr) in self.soft.iter_mut().zip(&self.plan.soft) {
            v.a_row = a[sr.at_row];
            v.a_bound = a[sr.at_bound];
            v.cost = q[sr.var] / sigma;
            v.hess = sr.at_hessian.map_or(0.0, |pos| p[pos] / sigma);
        }
        for (v, ep) in self.pairs.iter_mut().zip(&self.plan.pairs) {
            let (a_p, a_n) = (a[ep.at_row[0]], a[ep.at_row[1]]);
            if a_p == 0.0 || a_n == 0.0 {
                return false;
            }
            v.coef = [1.0, a_n / a_p];
            v.a_bound = ep.at_bound.map(|pos| a[pos]);
            v.cost = [q[ep.p] / sigma, q[ep.n] / sigma];
            self.st[ep.stage].g[ep.col] = 0.0;
        }
        for (r, row) in self.plan.rows.iter().enumerate() {
            let st = &self.st[row.stage];
            let tmp = &mut self.tmp[..st.nw];
            tmp.fill(0.0);
            let mut rhs = b[self.plan.n_zero + r];
            for &(pos, e) in &row.entries {
                match e {
                    Entry::Local(l) => tmp[l] += a[pos],
                    Entry::Next(i, _) => {
                        for (t, f) in tmp.iter_mut().zip(&st.f[i * st.nw..(i + 1) * st.nw]) {
                            *t += a[pos] * f;
                        }
                        rhs += a[pos] * st.fb[i];
                    }
                    Entry::Initial(i) => rhs -= a[pos] * self.x0[i],
                }
            }
            self.h[r] = rhs;
            self.c.gather(r, tmp);
        }
        true
    }

    /// The first iterate, from the roll-out of the dynamics with the other variables zero:
    /// the least-squares point `min 1/2 w'Pw + q'w + 1/2 |Cw - h|^2` on the dynamics, its
    /// slacks `s = h - Cw` and duals `z = -s`, shifted as Mehrotra's starting point is.
    /// False if its Newton system cannot be factored.
    fn start(&mut self) -> bool {
        if self.plan.fixed_x0 {
            self.w[0][..self.plan.nx].copy_from_slice(&self.x0);
        }
        for v in &mut self.soft {
            v.t = 0.0;
        }
        for v in &mut self.pairs {
            v.x = [0.0; 2];
        }
        for k in 0..self.st.len() {
            let (nx, nw) = (self.st[k].nx, self.st[k].nw);
            self.w[k][nx..].fill(0.0);
            if k + 1 < self.st.len() {
                for r in 0..self.st[k].nf {
                    let st = &self.st[k];
                    let fx: f64 = (0..nw).map(|j| st.f[r * nw + j] * self.w[k][j]).sum();
                    self.w[k + 1][r] = fx - st.fb[r];
                }
            }
        }
        self.row_products();
        for r in 0..self.h.len() {
            self.z[r] = self.cw[r] - self.h[r];
            self.s[r] = 1.0;
        }
        self.dual_residual();
        self.z.fill(1.0);
        if !self.factor() {
            return false;
        }
        self.v.fill(0.0);
        self.newton();
        self.advance(1.0);
        self.row_products();
        for r in 0..self.h.len() {
            self.s[r] = self.h[r] - self.cw[r];
            self.z[r] = -self.s[r];
        }
        // Mehrotra's shifts: both positive, then balanced by their complementarity.
        shift_positive(&mut self.s);
        shift_positive(&mut self.z);
        let sz: f64 = self.s.iter().zip(&self.z).map(|(s, z)| s * z).sum();
        let (sum_s, sum_z): (f64, f64) = (self.s.iter().sum(), self.z.iter().sum());
        let (to_s, to_z) = (0.5 * sz / sum_z, 0.5 * sz / sum_s);
        if to_s.is_finite() && to_z.is_finite() {
            self.s.iter_mut().for_each(|s| *s += to_s);
            self.z.iter_mut().for_each(|z| *z += to_z);
        }
        true
    }

    /// The primal step of length `alpha`: the stages' `w` and the soft rows' `t`.
    fn advance(&mut self, alpha: f64) {
        for (w, st) in self.w.iter_mut().zip(&self.st) {
            for (wi, di) in w.iter_mut().zip(&st.dw) {
                *wi += alpha * di;
            }
        }
        for v in &mut self.soft {
            v.t += alpha * v.dt;
        }
        for v in &mut self.pairs {
            for (x, dx) in v.x.iter_mut().zip(v.dx) {
                *x += alpha * dx;
            }
        }
    }

    /// `C w` per row, the soft rows' `t` included.
    fn row_products(&mut self) {
        for (r, row) in self.plan.rows.iter().enumerate() {
            self.cw[r] = self.c.dot(r, &self.w[row.stage]);
        }
        for (v, sr) in self.soft.iter().zip(&self.plan.soft) {
            self.cw[sr.row] += v.a_row * v.t;
            self.cw[sr.bound] += v.a_bound * v.t;
        }
        for (v, ep) in self.pairs.iter().zip(&self.plan.pairs) {
            for i in 0..2 {
                self.cw[ep.bound[i]] += v.a_bound[i] * v.x[i];
            }
        }
    }

    /// Primal residual, reduced dual residual, complementarity `s' z`, and the scales of the
    /// three tests. Leaves the row residual in `ri`, the dual residual in `rd` and the
    /// dynamics multipliers of the stage-wise form in `lam`.
    fn residuals(&mut self) -> (f64, f64, f64, [f64; 3]) {
        self.row_products();
        let mut pres: f64 = 0.0;
        let mut scale = [0.0f64; 3];
        for r in 0..self.h.len() {
            self.ri[r] = self.cw[r] + self.s[r] - self.h[r];
            pres = pres.max(self.ri[r].abs());
            scale[0] = scale[0].max(self.h[r].abs()).max(self.cw[r].abs());
            scale[1] = scale[1].max(self.z[r].abs());
        }
        let pobj = self.dual_residual();
        for g in self.st.iter().flat_map(|st| &st.g) {
            scale[1] = scale[1].max(g.abs());
        }
        let (mut dres, _) = reduced_residual(
            &self.plan,
            &self.st,
            &self.rd,
            &self.w,
            &mut self.lam,
            &mut self.rho,
        );
        for v in &self.soft {
            scale[1] = scale[1].max(v.cost.abs());
            dres = dres.max(v.rd.abs());
        }
        for (v, &rho) in self.pairs.iter().zip(&self.rho) {
            scale[1] = scale[1].max(v.cost[0].abs()).max(v.cost[1].abs());
            let [rp, rn] = v.residuals(v.rd, rho);
            dres = dres.max(rp).max(rn);
        }
        let gap: f64 = self.s.iter().zip(&self.z).map(|(s, z)| s * z).sum();
        scale[2] = pobj.abs();
        (pres, dres, gap, scale)
    }

    /// `rd = P w + q + C' z` per stage; returns the objective at `w`.
    fn dual_residual(&mut self) -> f64 {
        let mut pobj = 0.0;
        for (k, st) in self.st.iter().enumerate() {
            let (nw, w, rd) = (st.nw, &self.w[k], &mut self.rd[k]);
            for i in 0..nw {
                let hw: f64 = (0..nw).map(|j| st.h[i * nw + j] * w[j]).sum();
                pobj += w[i] * (0.5 * hw + st.g[i]);
                rd[i] = hw + st.g[i];
            }
        }
        for (r, row) in self.plan.rows.iter().enumerate() {
            self.c.add_to(r, self.z[r], &mut self.rd[row.stage]);
        }
        for (v, sr) in self.soft.iter_mut().zip(&self.plan.soft) {
            pobj += v.t * (0.5 * v.hess * v.t + v.cost);
            v.rd = v.residual(sr, &self.z);
        }
        for (v, ep) in self.pairs.iter_mut().zip(&self.plan.pairs) {
            for i in 0..2 {
                pobj += v.cost[i] * v.x[i];
                v.rd[i] = v.cost[i] + v.a_bound[i] * self.z[ep.bound[i]];
            }
        }
        pobj
    }

    /// Whether the duals certify that the rows cannot be met on the dynamics (a Farkas
    /// certificate): with `y = z / max z`, the reduced residual `e` of `C' y` is at most
    /// `INFEASIBILITY_TOL` times `y' (C w - h) > 0`, so that `y' C w`, nearly the same at
    /// every point on the dynamics, exceeds `y' h`; and `|e|' |w|` is at most half of that
    /// margin, so that the margin is not the product of a small residual and a far iterate
    /// (`y' C w` at another point on the dynamics differs from it by `e' (w' - w)`).
    fn certifies_infeasibility(&mut self) -> bool {
        let zmax = self.z.iter().fold(0.0f64, |m, z| m.max(*z));
        if !(zmax > 0.0 && zmax.is_finite()) {
            return false;
        }
        for q in &mut self.rd_inf {
            q.fill(0.0);
        }
        let mut margin = 0.0;
        for (r, row) in self.plan.rows.iter().enumerate() {
            let y = self.z[r] / zmax;
            margin += y * (self.cw[r] - self.h[r]);
            self.c.add_to(r, y, &mut self.rd_inf[row.stage]);
        }
        let (mut residual, mut work) = reduced_residual(
            &self.plan,
            &self.st,
            &self.rd_inf,
            &self.w,
            &mut self.lam_inf,
            &mut self.rho,
        );
        let y = |r: usize| self.z[r] / zmax;
        for (v, sr) in self.soft.iter().zip(&self.plan.soft) {
            let e = (v.a_row * y(sr.row) + v.a_bound * y(sr.bound)).abs();
            residual = residual.max(e);
            work += e * v.t.abs();
        }
        for ((v, ep), &rho) in self.pairs.iter().zip(&self.plan.pairs).zip(&self.rho) {
            let e = v.residuals([0, 1].map(|i| v.a_bound[i] * y(ep.bound[i])), rho);
            residual = residual.max(e[0]).max(e[1]);
            work += e[0] * v.x[0].abs() + e[1] * v.x[1].abs();
        }
        margin > 0.0 && residual <= INFEASIBILITY_TOL * margin && work <= 0.5 * margin
    }

    /// One predictor-corrector step; false if the Newton system could not be factored.
    fn step(&mut self) -> bool {
        let nr = self.h.len();
        if !self.factor() {
            return false;
        }
        let mu = self.s.iter().zip(&self.z).map(|(s, z)| s * z).sum::<f64>() / nr.max(1) as f64;
        // Predictor: complementarity target 0.
        for r in 0..nr {
            self.v[r] = -self.z[r] + self.z[r] * self.ri[r] / self.s[r];
        }
        self.newton();
        let (ap, ad) = self.max_steps(1.0);
        let mu_aff = (0..nr)
            .map(|r| (self.s[r] + ap * self.ds[r]) * (self.z[r] + ad * self.dz[r]))
            .sum::<f64>()
            / nr.max(1) as f64;
        let sigma = if mu > 0.0 {
            (mu_aff / mu).powi(3).min(1.0)
        } else {
            0.0
        };
        // Corrector: the affine step's second-order term and the centring target.
        for r in 0..nr {
            let rc = self.s[r] * self.z[r] + self.ds[r] * self.dz[r] - sigma * mu;
            self.v[r] = (-rc + self.z[r] * self.ri[r]) / self.s[r];
        }
        self.newton();
        let (ap, ad) = self.max_steps(STEP_FRACTION);
        self.advance(ap);
        for r in 0..nr {
            self.s[r] += ap * self.ds[r];
            self.z[r] += ad * self.dz[r];
        }
        true
    }

    /// Forms and factors the Newton system at the weights `z / s`.
    fn factor(&mut self) -> bool {
        for st in &mut self.st {
            st.m.copy_from_slice(&st.h);
        }
        for (w, (z, s)) in self.weight.iter_mut().zip(self.z.iter().zip(&self.s)) {
            *w = z / s;
        }
        // A soft row's `t` eliminated: its row's weight in series with its bound row's.
        for (v, sr) in self.soft.iter_mut().zip(&self.plan.soft) {
            let (wr, wb) = (self.weight[sr.row], self.weight[sr.bound]);
            let own = v.hess + wb * v.a_bound * v.a_bound;
            v.pivot = own + wr * v.a_row * v.a_row;
            self.weight[sr.row] = wr * own / v.pivot;
        }
        for (r, row) in self.plan.rows.iter().enumerate() {
            let (cols, vals) = self.c.row(r);
            riccati::add_rows(&mut self.st[row.stage], cols, vals, self.weight[r]);
        }
        // An elastic pair's `p, n` eliminated for a given `d`. One of `D_p, D_n` is tiny when
        // its variable is far from its bound, so `G` and `G / D_i` are formed without it in
        // a denominator of its own.
        for (v, ep) in self.pairs.iter_mut().zip(&self.plan.pairs) {
            for i in 0..2 {
                v.weight[i] = self.weight[ep.bound[i]] * v.a_bound[i] * v.a_bound[i];
            }
            let [d_p, d_n] = v.weight;
            let sum = d_n + v.coef[1] * v.coef[1] * d_p;
            v.g = d_p * d_n / sum;
            v.ratio = [d_n / sum, d_p / sum];
            let st = &mut self.st[ep.stage];
            st.m[ep.col * st.nw + ep.col] += v.g;
        }
        riccati::factor(&mut self.st)
    }

    /// The Newton step for the row term `v` (`dz = v + W C dw`, `ds = -ri - C dw`), the soft
    /// rows' `dt` from their rows' `c' dw`.
    fn newton(&mut self) {
        for (st, rd) in self.st.iter_mut().zip(&self.rd) {
            st.q.copy_from_slice(rd);
        }
        self.v_eff.copy_from_slice(&self.v);
        for (v, sr) in self.soft.iter().zip(&self.plan.soft) {
            let wr = self.z[sr.row] / self.s[sr.row];
            self.v_eff[sr.row] -= wr * v.a_row * Self::soft_term(v, sr, &self.v) / v.pivot;
        }
        for (r, row) in self.plan.rows.iter().enumerate() {
            self.c.add_to(r, self.v_eff[r], &mut self.st[row.stage].q);
        }
        for (v, ep) in self.pairs.iter_mut().zip(&self.plan.pairs) {
            let t = v.own_terms(ep, &self.v);
            v.term = (0..2).map(|i| v.coef[i] * t[i] * v.ratio[i]).sum();
            self.st[ep.stage].q[ep.col] += v.term;
        }
        riccati::solve(&mut self.st);
        // `C dw` per row, in `ds` until the step is formed.
        for (r, row) in self.plan.rows.iter().enumerate() {
            self.ds[r] = self.c.dot(r, &self.st[row.stage].dw);
        }
        for (v, sr) in self.soft.iter_mut().zip(&self.plan.soft) {
            let wr = self.z[sr.row] / self.s[sr.row];
            v.dt = -(Self::soft_term(v, sr, &self.v) + wr * v.a_row * self.ds[sr.row]) / v.pivot;
            self.ds[sr.row] += v.a_row * v.dt;
            self.ds[sr.bound] += v.a_bound * v.dt;
        }
        for (v, ep) in self.pairs.iter_mut().zip(&self.plan.pairs) {
            // The step of the variable with the larger weight from the pair's multiplier, the
            // other's from `c_p dp + c_n dn = dd`.
            let t = v.own_terms(ep, &self.v);
            let dd = self.st[ep.stage].dw[ep.col];
            let lambda = v.g * dd + v.term;
            let (i, j) = if v.weight[0] >= v.weight[1] {
                (0, 1)
            } else {
                (1, 0)
            };
            v.dx[i] = (lambda * v.coef[i] - t[i]) / v.weight[i];
            v.dx[j] = (dd - v.coef[i] * v.dx[i]) / v.coef[j];
            for i in 0..2 {
                self.ds[ep.bound[i]] += v.a_bound[i] * v.dx[i];
            }
        }
        for r in 0..self.h.len() {
            let cd = self.ds[r];
            self.ds[r] = -self.ri[r] - cd;
            self.dz[r] = self.v[r] + self.z[r] / self.s[r] * cd;
        }
    }

    /// A soft row's `t` right-hand side in the Newton system: its dual residual and the row
    /// terms of its two rows.
    fn soft_term(v: &Soft, sr: &SoftRow, rows: &[f64]) -> f64 {
        v.rd + v.a_row * rows[sr.row] + v.a_bound * rows[sr.bound]
    }

    /// The longest steps in `(0, 1]` keeping `s` (primal) and `z` (dual) positive, times
    /// `fraction`.
    fn max_steps(&self, fraction: f64) -> (f64, f64) {
        let (mut primal, mut dual): (f64, f64) = (1.0, 1.0);
        for r in 0..self.h.len() {
            if self.ds[r] < 0.0 {
                primal = primal.min(-fraction * self.s[r] / self.ds[r]);
            }
            if self.dz[r] < 0.0 {
                dual = dual.min(-fraction * self.z[r] / self.dz[r]);
            }
        }
        (primal, dual)
    }

    /// The solution in the QP's ordering: the primal, the row duals, and the zero-cone duals
    /// with the rows moved through the dynamics added back.
    fn write(&self, a: &[f64], x: &mut [f64], y: &mut [f64]) {
        for (sp, w) in self.plan.stages.iter().zip(&self.w) {
            for (&var, &wi) in sp.vars.iter().zip(w) {
                x[var] = wi;
            }
        }
        for (v, sr) in self.soft.iter().zip(&self.plan.soft) {
            x[sr.var] = v.t;
        }
        for (v, ep) in self.pairs.iter().zip(&self.plan.pairs) {
            x[ep.p] = v.x[0];
            x[ep.n] = v.x[1];
        }
        let nz = self.plan.n_zero;
        y[..nz].copy_from_slice(&self.lam);
        y[nz..].copy_from_slice(&self.z);
        for (row, &z) in self.plan.rows.iter().zip(&self.z) {
            for &(pos, e) in &row.entries {
                match e {
                    Entry::Next(_, r) => y[r] += z * a[pos],
                    Entry::Initial(i) => y[i] += z * a[pos],
                    Entry::Local(_) => {}
                }
            }
        }
        for v in y.iter_mut() {
            *v *= self.cost_scale;
        }
    }
}

/// Shifts `v` by a constant to non-negative entries: by 1.5 times its least entry when that
/// is negative, by a small amount when it is zero (Mehrotra's first shift).
fn shift_positive(v: &mut [f64]) {
    let least = v.iter().fold(f64::INFINITY, |m, x| m.min(*x));
    let shift = (-1.5 * least).max(0.0) + if least <= 0.0 { 1e-8 } else { 0.0 };
    v.iter_mut().for_each(|x| *x += shift);
}

/// The multipliers `lam` of the zero-cone rows of the stage-wise form from stationarity on
/// the state columns of `rd`, stage by stage backwards; returns the largest residual left on
/// the other columns but the elastic pairs' (whose residuals go to `rho`), and the sum of
/// those residuals' magnitudes times the magnitudes of `w` there.
fn reduced_residual(
    plan: &Plan,
    st: &[Stage],
    rd: &[Vec<f64>],
    w: &[Vec<f64>],
    lam: &mut [f64],
    rho: &mut [f64],
) -> (f64, f64) {
    let mut dres: f64 = 0.0;
    let mut work = 0.0;
    for k in (0..st.len()).rev() {
        let (nx, nf, nw) = (st[k].nx, st[k].nf, st[k].nw);
        let sp = &plan.stages[k];
        for c in 0..nw {
            let mut r = rd[k][c];
            if let Some(d) = sp.dyn_row {
                let next = &lam[d..d + nf];
                r += (0..nf).map(|i| st[k].f[i * nw + c] * next[i]).sum::<f64>();
            }
            match sp.fix_row {
                // The rows that give x_k: the initial rows or the previous stage's dynamics.
                Some(f) if c < nx => lam[f + c] = r,
                _ => match sp.pair_of[c] {
                    Some(i) => rho[i] = r,
                    None => {
                        dres = dres.max(r.abs());
                        work += r.abs() * w[k][c].abs();
                    }
                },
            }
        }
    }
    (dres, work)
}
