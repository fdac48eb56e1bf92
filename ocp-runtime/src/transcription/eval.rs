//! Evaluation of the transcribed NLP: values, derivatives, and the fixed-order walks that
//! define (and fill) the Jacobian and Hessian patterns.

use super::{OcpNlp, Scatter, Sink};
use crate::model::{ModelLayout, OcpModel, SafetyKind, Scalar, SlackNorm, StageFn};
use crate::nlp::{Nlp, NlpShape};

/// Index of barrier value `(b, k, i)`.
fn hidx(n: usize, mo: usize, b: usize, k: usize, i: usize) -> usize {
    (b * (n + 1) + k) * mo + i
}

/// `(input index, bound)` of every finite side of each input bound, lower side first.
fn input_bound_sides(lay: &ModelLayout) -> impl Iterator<Item = (usize, Scalar)> + '_ {
    lay.input_bounds.iter().flat_map(|b| {
        [b.lower, b.upper]
            .into_iter()
            .flatten()
            .map(move |v| (b.index, v))
    })
}

impl<M: OcpModel> OcpNlp<M> {
    /// Writes into `z` the rollout of the dynamics from `x_init` with the inputs nearest to
    /// `inputs` (`N x nu`, stage-major; zero when `None`) strictly inside their bounds (pushed
    /// in by a tenth of a finite range, else by `1e-2 * max(1, |bound|)`): an input on its
    /// bound can make the linearisation degenerate (a unicycle at `v = 0` cannot turn to first
    /// order). The slacks are set just large enough to satisfy the soft rows. `inputs` must
    /// have length `N * nu` and be finite (the caller checks).
    pub(crate) fn rollout(&mut self, z: &mut [f64], inputs: Option<&[f64]>) {
        let d = self.d;
        let nu = d.nxu - d.nx;
        z.fill(0.0);
        if let Some(u) = inputs {
            for k in 0..d.n {
                let o = k * d.nxu + d.nx;
                z[o..o + nu].copy_from_slice(&u[k * nu..(k + 1) * nu]);
            }
        }
        self.rollout_inputs_of(z);
    }

    /// [`rollout`](Self::rollout) with the inputs already in `z`'s input entries (its other
    /// entries are overwritten).
    fn rollout_inputs_of(&mut self, z: &mut [f64]) {
        self.push_inputs_inside(z);
        self.roll_out_states(z);
    }

    /// Moves every input of `z` strictly inside its bounds (see [`rollout`](Self::rollout)).
    fn push_inputs_inside(&self, z: &mut [f64]) {
        let d = self.d;
        let p = &self.par.p;
        for b in self.lay.input_bounds {
            let lo = b.lower.map_or(f64::NEG_INFINITY, |s| s.value(p));
            let hi = b.upper.map_or(f64::INFINITY, |s| s.value(p));
            let push = |v: f64| {
                if (hi - lo).is_finite() {
                    0.1 * (hi - lo)
                } else {
                    1e-2 * v.abs().max(1.0)
                }
            };
            for k in 0..d.n {
                let want = z[k * d.nxu + d.nx + b.index];
                let u = if lo <= hi {
                    want.max(lo + push(lo)).min(hi - push(hi))
                } else {
                    want
                };
                z[k * d.nxu + d.nx + b.index] = if u.is_finite() { u } else { 0.0 };
            }
        }
    }

    /// Overwrites the states of `z` by the rollout of the dynamics from `x_init` with the
    /// inputs of `z` as they are, and the slacks of the softened D-CBF rows by the smallest
    /// values that satisfy them.
    pub(crate) fn roll_out_states(&mut self, z: &mut [f64]) {
        let d = self.d;
        z[..d.nx].copy_from_slice(&self.par.x_init);
        for k in 0..d.n {
            let (head, tail) = z.split_at_mut((k + 1) * d.nxu);
            let a = self.par.args(&d, head, k, None);
            self.model.value(StageFn::Dynamics, &a, &mut tail[..d.nx]);
        }
        self.eval_barriers(z, false);
        for s in &self.safety {
            if let SafetyKind::SoftDcbf { gamma, .. } = s.kind {
                let decay = 1.0 - gamma.value(&self.par.p);
                for k in 0..d.n {
                    for i in 0..d.mo {
                        let hv = |k| self.sc.hv[hidx(d.n, d.mo, s.barrier, k, i)];
                        let v = hv(k + 1) - decay * hv(k);
                        z[s.slack + k * d.mo + i] = if v < 0.0 && v.is_finite() { -v } else { 0.0 };
                    }
                }
            }
        }
    }

    /// Barrier values (and Jacobians) at every stage k = 0..=N and obstacle.
    fn eval_barriers(&mut self, z: &[f64], jac: bool) {
        let d = self.d;
        for b in 0..self.lay.barriers.len() {
            let f = StageFn::Barrier(b);
            let nnz = self.model.info(f).jacobian.nnz();
            for k in 0..=d.n {
                for i in 0..d.mo {
                    let a = self.par.args(&d, z, k, Some(i));
                    let h = hidx(d.n, d.mo, b, k, i);
                    let v = &mut self.sc.hv[h..h + 1];
                    if jac {
                        let o = self.sc.hjoff[b] + (k * d.mo + i) * nnz;
                        let j = &mut self.sc.hj[o..o + nnz];
                        self.model.value_jacobian(f, &a, v, j);
                    } else {
                        self.model.value(f, &a, v);
                    }
                }
            }
        }
    }

    /// Emits every Jacobian entry in a fixed order (barrier Jacobians must be current).
    pub(super) fn jac_walk<S: Sink>(&mut self, z: &[f64], sink: &mut S) {
        let d = self.d;
        let m_eq = self.shape.m_eq;
        for i in 0..d.nx {
            sink.put(i, i, 1.0);
        }
        let stage_fn = |me: &mut Self, f: StageFn, k: usize, r0: usize, sign: f64, s: &mut S| {
            let info = me.model.info(f);
            let nnz = info.jacobian.nnz();
            let a = me.par.args(&d, z, k, None);
            me.model.jacobian(f, &a, &mut me.sc.j[..nnz]);
            let p = &info.jacobian;
            for t in 0..nnz {
                if let Some(c) = d.col(k, p.cols[t]) {
                    s.put(r0 + p.rows[t], c, sign * me.sc.j[t]);
                }
            }
        };
        for k in 0..d.n {
            let r0 = d.nx * (k + 1);
            for i in 0..d.nx {
                sink.put(r0 + i, (k + 1) * d.nxu + i, 1.0);
            }
            stage_fn(self, StageFn::Dynamics, k, r0, -1.0, sink);
        }
        for k in 0..d.n {
            stage_fn(self, StageFn::Path, k, m_eq + k * self.n_path, 1.0, sink);
        }
        let r_sp = m_eq + d.n * self.n_path;
        for k in 1..=d.n {
            stage_fn(
                self,
                StageFn::StatePath,
                k,
                r_sp + (k - 1) * self.n_spath,
                1.0,
                sink,
            );
        }
        for si in 0..self.safety.len() {
            let s = self.safety[si];
            let info = self.model.info(StageFn::Barrier(s.barrier));
            let p = &info.jacobian;
            let nnz = p.nnz();
            let hj = |me: &Self, k: usize, i: usize, t: usize| {
                me.sc.hj[me.sc.hjoff[s.barrier] + (k * d.mo + i) * nnz + t]
            };
            let emit = |me: &Self, row: usize, k: usize, i: usize, w: f64, sink: &mut S| {
                for t in 0..nnz {
                    if let Some(c) = d.col(k, p.cols[t]) {
                        sink.put(row, c, w * hj(me, k, i, t));
                    }
                }
            };
            match s.kind {
                SafetyKind::Distance => {
                    for k in 1..=d.n {
                        for i in 0..d.mo {
                            emit(self, s.row + (k - 1) * d.mo + i, k, i, 1.0, sink);
                        }
                    }
                }
                SafetyKind::Dcbf { gamma } | SafetyKind::SoftDcbf { gamma, .. } => {
                    let decay = 1.0 - gamma.value(&self.par.p);
                    let soft = matches!(s.kind, SafetyKind::SoftDcbf { .. });
                    for k in 0..d.n {
                        for i in 0..d.mo {
                            let row = s.row + k * d.mo + i;
                            // Emitted in column order: x_k, u_k terms before x_{k+1}.
                            emit(self, row, k, i, -decay, sink);
                            emit(self, row, k + 1, i, 1.0, sink);
                            if soft {
                                sink.put(row, s.slack + k * d.mo + i, 1.0);
                            }
                        }
                    }
                }
                SafetyKind::Gcbf { eta, degree } => {
                    let decay = (1.0 - eta.value(&self.par.p)).powi(degree as i32);
                    for i in 0..d.mo {
                        emit(self, s.row + i, 0, i, -decay, sink);
                        emit(self, s.row + i, degree, i, 1.0, sink);
                    }
                }
            }
        }
    }

    /// Emits every lower-triangular Hessian entry of `sigma f - lambda' c` in a fixed order.
    pub(super) fn hess_walk<S: Sink>(&mut self, z: &[f64], sigma: f64, lam: &[f64], sink: &mut S) {
        let d = self.d;
        let m_eq = self.shape.m_eq;
        // Barrier weights from the safety rows.
        self.sc.hw.fill(0.0);
        for s in &self.safety {
            let b = s.barrier;
            let w = |k, i| hidx(d.n, d.mo, b, k, i);
            match s.kind {
                SafetyKind::Distance => {
                    for k in 1..=d.n {
                        for i in 0..d.mo {
                            self.sc.hw[w(k, i)] -= lam[s.row + (k - 1) * d.mo + i];
                        }
                    }
                }
                SafetyKind::Dcbf { gamma } | SafetyKind::SoftDcbf { gamma, .. } => {
                    let decay = 1.0 - gamma.value(&self.par.p);
                    for k in 0..d.n {
                        for i in 0..d.mo {
                            let l = lam[s.row + k * d.mo + i];
                            self.sc.hw[w(k + 1, i)] -= l;
                            self.sc.hw[w(k, i)] += decay * l;
                        }
                    }
                }
                SafetyKind::Gcbf { eta, degree } => {
                    let decay = (1.0 - eta.value(&self.par.p)).powi(degree as i32);
                    for i in 0..d.mo {
                        let l = lam[s.row + i];
                        self.sc.hw[w(degree, i)] -= l;
                        self.sc.hw[w(0, i)] += decay * l;
                    }
                }
            }
        }
        let r_sp = m_eq + d.n * self.n_path;
        for k in 0..=d.n {
            let cost = if k < d.n {
                StageFn::StageCost
            } else {
                StageFn::TerminalCost
            };
            self.stage_hess(z, cost, k, None, Weights::One(sigma), sink);
            if k < d.n {
                let r0 = d.nx * (k + 1);
                self.stage_hess(
                    z,
                    StageFn::Dynamics,
                    k,
                    None,
                    Weights::Rows(r0, 1.0, lam),
                    sink,
                );
                let r0 = m_eq + k * self.n_path;
                self.stage_hess(
                    z,
                    StageFn::Path,
                    k,
                    None,
                    Weights::Rows(r0, -1.0, lam),
                    sink,
                );
            }
            if k >= 1 {
                let r0 = r_sp + (k - 1) * self.n_spath;
                self.stage_hess(
                    z,
                    StageFn::StatePath,
                    k,
                    None,
                    Weights::Rows(r0, -1.0, lam),
                    sink,
                );
            }
            for b in 0..self.lay.barriers.len() {
                for i in 0..d.mo {
                    let w = self.sc.hw[hidx(d.n, d.mo, b, k, i)];
                    self.stage_hess(z, StageFn::Barrier(b), k, Some(i), Weights::One(w), sink);
                }
            }
        }
        for s in &self.safety {
            if let SafetyKind::SoftDcbf {
                penalty,
                norm: SlackNorm::SquaredL2,
                ..
            } = s.kind
            {
                let w = 2.0 * sigma * penalty.value(&self.par.p);
                for v in s.slack..s.slack + d.n * d.mo {
                    sink.put(v, v, w);
                }
            }
        }
    }

    fn stage_hess<S: Sink>(
        &mut self,
        z: &[f64],
        f: StageFn,
        k: usize,
        obstacle: Option<usize>,
        w: Weights<'_>,
        sink: &mut S,
    ) {
        let d = self.d;
        let info = self.model.info(f);
        let nnz = info.hessian.nnz();
        if nnz == 0 {
            return;
        }
        let outputs = info.outputs;
        let wv = &mut self.sc.v[..outputs];
        match w {
            Weights::One(s) => wv.fill(s),
            Weights::Rows(r0, sign, lam) => {
                for (o, &l) in wv.iter_mut().zip(&lam[r0..r0 + outputs]) {
                    *o = sign * l;
                }
            }
        }
        let h = &mut self.sc.h[..nnz];
        if wv.iter().all(|&x| x == 0.0) {
            h.fill(0.0);
        } else {
            let a = self.par.args(&d, z, k, obstacle);
            self.model.hessian(f, &a, wv, h);
        }
        let p = &info.hessian;
        for t in 0..nnz {
            if let (Some(r), Some(c)) = (d.col(k, p.rows[t]), d.col(k, p.cols[t])) {
                sink.put(r, c, h[t]);
            }
        }
    }
}

#[derive(Clone, Copy)]
enum Weights<'a> {
    One(f64),
    /// `sign * lambda[r0 + j]` for output j.
    Rows(usize, f64, &'a [f64]),
}

impl<M: OcpModel> Nlp for OcpNlp<M> {
    fn shape(&self) -> &NlpShape {
        &self.shape
    }

    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        for (o, s) in lower.iter_mut().zip(&self.lower_src) {
            *o = s.value(&self.par.p);
        }
        for (o, s) in upper.iter_mut().zip(&self.upper_src) {
            *o = s.value(&self.par.p);
        }
    }

    fn objective(&mut self, z: &[f64]) -> f64 {
        let d = self.d;
        let mut f = 0.0;
        for k in 0..=d.n {
            let fun = if k < d.n {
                StageFn::StageCost
            } else {
                StageFn::TerminalCost
            };
            let a = self.par.args(&d, z, k, None);
            self.model.value(fun, &a, &mut self.sc.v[..1]);
            f += self.sc.v[0];
        }
        for s in &self.safety {
            if let SafetyKind::SoftDcbf { penalty, norm, .. } = s.kind {
                let w = penalty.value(&self.par.p);
                let zs = &z[s.slack..s.slack + d.n * d.mo];
                f += match norm {
                    SlackNorm::L1 => w * zs.iter().sum::<f64>(),
                    SlackNorm::SquaredL2 => w * zs.iter().map(|v| v * v).sum::<f64>(),
                };
            }
        }
        f
    }

    fn gradient(&mut self, z: &[f64], g: &mut [f64]) {
        let d = self.d;
        g.fill(0.0);
        for k in 0..=d.n {
            let fun = if k < d.n {
                StageFn::StageCost
            } else {
                StageFn::TerminalCost
            };
            let info = self.model.info(fun);
            let nnz = info.jacobian.nnz();
            let a = self.par.args(&d, z, k, None);
            self.model.jacobian(fun, &a, &mut self.sc.j[..nnz]);
            for t in 0..nnz {
                if let Some(c) = d.col(k, info.jacobian.cols[t]) {
                    g[c] += self.sc.j[t];
                }
            }
        }
        for s in &self.safety {
            if let SafetyKind::SoftDcbf { penalty, norm, .. } = s.kind {
                let w = penalty.value(&self.par.p);
                for v in s.slack..s.slack + d.n * d.mo {
                    g[v] = match norm {
                        SlackNorm::L1 => w,
                        SlackNorm::SquaredL2 => 2.0 * w * z[v],
                    };
                }
            }
        }
    }

    fn constraints(&mut self, z: &[f64], c: &mut [f64]) {
        let d = self.d;
        let m_eq = self.shape.m_eq;
        for i in 0..d.nx {
            c[i] = z[i] - self.par.x_init[i];
        }
        for k in 0..d.n {
            let r0 = d.nx * (k + 1);
            let a = self.par.args(&d, z, k, None);
            self.model
                .value(StageFn::Dynamics, &a, &mut c[r0..r0 + d.nx]);
            let next = &z[(k + 1) * d.nxu..(k + 1) * d.nxu + d.nx];
            for (ci, &x) in c[r0..r0 + d.nx].iter_mut().zip(next) {
                *ci = x - *ci;
            }
        }
        let np = self.n_path;
        for k in 0..d.n {
            let r0 = m_eq + k * np;
            let a = self.par.args(&d, z, k, None);
            self.model.value(StageFn::Path, &a, &mut c[r0..r0 + np]);
        }
        let (r_sp, nsp) = (m_eq + d.n * np, self.n_spath);
        for k in 1..=d.n {
            let r0 = r_sp + (k - 1) * nsp;
            let a = self.par.args(&d, z, k, None);
            self.model
                .value(StageFn::StatePath, &a, &mut c[r0..r0 + nsp]);
        }
        self.eval_barriers(z, false);
        let hv = &self.sc.hv;
        for s in &self.safety {
            let h = |k, i| hv[hidx(d.n, d.mo, s.barrier, k, i)];
            match s.kind {
                SafetyKind::Distance => {
                    for k in 1..=d.n {
                        for i in 0..d.mo {
                            c[s.row + (k - 1) * d.mo + i] = h(k, i);
                        }
                    }
                }
                SafetyKind::Dcbf { gamma } | SafetyKind::SoftDcbf { gamma, .. } => {
                    let decay = 1.0 - gamma.value(&self.par.p);
                    let soft = matches!(s.kind, SafetyKind::SoftDcbf { .. });
                    for k in 0..d.n {
                        for i in 0..d.mo {
                            let mut v = h(k + 1, i) - decay * h(k, i);
                            if soft {
                                v += z[s.slack + k * d.mo + i];
                            }
                            c[s.row + k * d.mo + i] = v;
                        }
                    }
                }
                SafetyKind::Gcbf { eta, degree } => {
                    let decay = (1.0 - eta.value(&self.par.p)).powi(degree as i32);
                    for i in 0..d.mo {
                        c[s.row + i] = h(degree, i) - decay * h(0, i);
                    }
                }
            }
        }
    }

    fn jacobian(&mut self, z: &[f64], jac: &mut [f64]) {
        self.eval_barriers(z, true);
        jac.fill(0.0);
        let map = std::mem::take(&mut self.jac_map);
        let mut s = Scatter {
            map: &map,
            out: jac,
            j: 0,
        };
        self.jac_walk(z, &mut s);
        self.jac_map = map;
    }

    fn hessian(&mut self, z: &[f64], sigma: f64, lambda: &[f64], hess: &mut [f64]) {
        hess.fill(0.0);
        let map = std::mem::take(&mut self.hess_map);
        let mut s = Scatter {
            map: &map,
            out: hess,
            j: 0,
        };
        self.hess_walk(z, sigma, lambda, &mut s);
        self.hess_map = map;
    }

    fn initial_guess(&mut self, z: &mut [f64]) {
        self.rollout(z, None);
    }

    /// One per finite side of each input bound.
    fn restart_points(&self) -> usize {
        input_bound_sides(self.lay).count()
    }

    /// The rollout with every input zero except one held at one of its bounds over the
    /// whole horizon (moved inside as in [`initial_guess`](Nlp::initial_guess)), in the order
    /// of the input bounds, lower side first.
    fn restart_point(&mut self, index: usize, z: &mut [f64]) {
        let d = self.d;
        z.fill(0.0);
        if let Some((j, v)) = input_bound_sides(self.lay).nth(index) {
            let v = v.value(&self.par.p);
            for k in 0..d.n {
                z[k * d.nxu + d.nx + j] = if v.is_finite() { v } else { 0.0 };
            }
        }
        self.rollout_inputs_of(z);
    }
}
