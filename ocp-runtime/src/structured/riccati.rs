//! The Riccati recursion of one Newton system of the stage-wise QP.
//!
//! It solves `min sum_k 1/2 w_k' M_k w_k + q_k' w_k` subject to `x_0 = 0` and
//! `x_{k+1} = F_k w_k`, where `M_k` is the stage Hessian plus the barrier term of the stage's
//! rows. Backward, the cost-to-go `1/2 x' P_k x + p_k' x` eliminates the stage's non-state
//! variables `v_k = K_k x_k + k_k`; forward, the gains roll the step out from `x_0 = 0`.
//! Dense matrices are row-major.

/// Diagonal regularisation of every eliminated block (the interior point's residuals correct
/// the small error it makes in each step).
const REGULARISATION: f64 = 1e-11;

/// The matrices and vectors of one stage. Its local columns are the state `x` (`nx`), the
/// block `u` factored densely and the separable block `s` (`ns`), outside the dynamics,
/// whose columns are eliminated first, one by one.
#[derive(Clone, Debug)]
pub(super) struct Stage {
    pub nw: usize,
    /// State dimension of this stage and of the next (0 at the last stage).
    pub nx: usize,
    pub nf: usize,
    ns: usize,
    /// Stage Hessian, `nw x nw`.
    pub h: Vec<f64>,
    /// Linear cost, `nw`.
    pub g: Vec<f64>,
    /// Dynamics Jacobian `F_k`, `nf x nw`; zero on the separable columns.
    pub f: Vec<f64>,
    /// Dynamics constant: `x_{k+1} = F_k w_k - fb`, `nf`.
    pub fb: Vec<f64>,
    /// `M_k` with the cost-to-go of the next stage added; after the factorisation its
    /// `[x, u]` block holds the Schur complement of the separable block.
    pub m: Vec<f64>,
    /// Inverse pivots of the separable columns, `ns`.
    dinv: Vec<f64>,
    /// Cholesky factor of the `u` block, `nv x nv`.
    l: Vec<f64>,
    /// Feedback `K_k`, `nv x nx`.
    gain: Vec<f64>,
    /// Cost-to-go Hessian `P_k`, `nx x nx`.
    p: Vec<f64>,
    /// Scratch `P_{k+1} F_k`, `nf x nw`.
    pf: Vec<f64>,
    /// Newton right-hand side and solution, `nw`.
    pub q: Vec<f64>,
    pub dw: Vec<f64>,
    /// Cost-to-go gradient `p_k`, the feedforward `k_k` and the linear term with the next
    /// stage's cost-to-go.
    pv: Vec<f64>,
    ff: Vec<f64>,
    mv: Vec<f64>,
    /// Scratch: the columns of a separable column's nonzeros.
    nz: Vec<usize>,
}

impl Stage {
    /// A stage of `nw` columns, the first `nx` its state and the last `ns` separable, whose
    /// dynamics give a next state of `nf` components.
    pub fn new(nw: usize, nx: usize, nf: usize, ns: usize) -> Self {
        let nv = nw - nx - ns;
        Stage {
            nw,
            nx,
            nf,
            ns,
            h: vec![0.0; nw * nw],
            g: vec![0.0; nw],
            f: vec![0.0; nf * nw],
            fb: vec![0.0; nf],
            m: vec![0.0; nw * nw],
            dinv: vec![0.0; ns],
            l: vec![0.0; nv * nv],
            gain: vec![0.0; nv * nx],
            p: vec![0.0; nx * nx],
            pf: vec![0.0; nf * nw],
            q: vec![0.0; nw],
            dw: vec![0.0; nw],
            pv: vec![0.0; nx],
            ff: vec![0.0; nv],
            mv: vec![0.0; nw],
            nz: vec![0; nw],
        }
    }

    /// Columns outside the separable block.
    fn no(&self) -> usize {
        self.nw - self.ns
    }

    /// `F_k' P_{k+1} F_k` added to `m` (outside the separable block, where `F_k` is zero).
    fn add_cost_to_go(&mut self, p_next: &[f64]) {
        let (nf, nw, no) = (self.nf, self.nw, self.no());
        for i in 0..nf {
            let prow = &p_next[i * nf..(i + 1) * nf];
            for j in 0..no {
                let mut acc = 0.0;
                for (r, pr) in prow.iter().enumerate() {
                    acc += pr * self.f[r * nw + j];
                }
                self.pf[i * nw + j] = acc;
            }
        }
        for a in 0..no {
            for b in a..no {
                let mut acc = 0.0;
                for r in 0..nf {
                    acc += self.f[r * nw + a] * self.pf[r * nw + b];
                }
                self.m[a * nw + b] += acc;
                if b != a {
                    self.m[b * nw + a] += acc;
                }
            }
        }
    }

    /// Eliminates the separable columns one by one, the last first, each by its current
    /// diagonal (their rows are sparse, so each elimination touches few entries), then
    /// factors the `u` block of the Schur complement and forms the gain and `P_k`; false if a
    /// pivot is not positive.
    fn eliminate(&mut self) -> bool {
        let (nx, nw, no) = (self.nx, self.nw, self.no());
        let nv = no - nx;
        for i in (0..self.ns).rev() {
            let si = no + i;
            let d = self.m[si * nw + si] + REGULARISATION;
            if !(d > 0.0) {
                return false;
            }
            self.dinv[i] = 1.0 / d;
            let mut nnz = 0;
            for b in 0..si {
                if self.m[si * nw + b] != 0.0 {
                    self.nz[nnz] = b;
                    nnz += 1;
                }
            }
            for (t, &a) in self.nz[..nnz].iter().enumerate() {
                let scaled = self.m[a * nw + si] * self.dinv[i];
                for &b in &self.nz[t..nnz] {
                    let v = scaled * self.m[si * nw + b];
                    self.m[a * nw + b] -= v;
                    if b != a {
                        self.m[b * nw + a] -= v;
                    }
                }
            }
        }
        for i in 0..nv {
            for j in 0..=i {
                self.l[i * nv + j] = self.m[(nx + i) * nw + nx + j];
            }
            self.l[i * nv + i] += REGULARISATION;
        }
        if !cholesky(&mut self.l, nv) {
            return false;
        }
        // gain = -Muu^{-1} Mux, column by column.
        for c in 0..nx {
            for i in 0..nv {
                self.ff[i] = -self.m[(nx + i) * nw + c];
            }
            chol_solve(&self.l, nv, &mut self.ff);
            for i in 0..nv {
                self.gain[i * nx + c] = self.ff[i];
            }
        }
        // P = Mxx + Mxu gain.
        for a in 0..nx {
            for b in a..nx {
                let mut acc = self.m[a * nw + b];
                for i in 0..nv {
                    acc += self.m[a * nw + nx + i] * self.gain[i * nx + b];
                }
                self.p[a * nx + b] = acc;
                self.p[b * nx + a] = acc;
            }
        }
        true
    }

    /// The backward pass of one stage: the linear term with the next stage's cost-to-go
    /// gradient, reduced by the separable block, the feedforward and `p_k`.
    fn backward(&mut self, pv_next: Option<&[f64]>) {
        let (nx, nw, no) = (self.nx, self.nw, self.no());
        let nv = no - nx;
        self.mv.copy_from_slice(&self.q);
        if let Some(pv) = pv_next {
            for j in 0..no {
                let mut acc = 0.0;
                for (r, p) in pv.iter().enumerate() {
                    acc += self.f[r * nw + j] * p;
                }
                self.mv[j] += acc;
            }
        }
        for i in (0..self.ns).rev() {
            let si = no + i;
            let t = self.mv[si] * self.dinv[i];
            for a in 0..si {
                self.mv[a] -= self.m[a * nw + si] * t;
            }
        }
        for i in 0..nv {
            self.ff[i] = -self.mv[nx + i];
        }
        chol_solve(&self.l, nv, &mut self.ff);
        for a in 0..nx {
            let mut acc = self.mv[a];
            for i in 0..nv {
                acc += self.m[a * nw + nx + i] * self.ff[i];
            }
            self.pv[a] = acc;
        }
    }

    /// The forward pass of one stage from its state step in `dw[..nx]`.
    fn forward(&mut self) {
        let (nx, nw, no) = (self.nx, self.nw, self.no());
        let nv = no - nx;
        for i in 0..nv {
            let mut acc = self.ff[i];
            for c in 0..nx {
                acc += self.gain[i * nx + c] * self.dw[c];
            }
            self.dw[nx + i] = acc;
        }
        for i in 0..self.ns {
            let si = no + i;
            let mut acc = self.mv[si];
            for a in 0..si {
                acc += self.m[si * nw + a] * self.dw[a];
            }
            self.dw[si] = -acc * self.dinv[i];
        }
    }
}

/// Adds the barrier term `sum_r W_r c_r c_r'` of a stage's rows to its `m`, rows given by
/// their local columns and values.
pub(super) fn add_rows(st: &mut Stage, cols: &[usize], vals: &[f64], weight: f64) {
    let nw = st.nw;
    for (a, (&ca, &va)) in cols.iter().zip(vals).enumerate() {
        let wa = weight * va;
        for (&cb, &vb) in cols[a..].iter().zip(&vals[a..]) {
            let add = wa * vb;
            st.m[ca * nw + cb] += add;
            if cb != ca {
                st.m[cb * nw + ca] += add;
            }
        }
    }
}

/// The backward factorisation over all stages, whose `m` holds the stage Hessian with the
/// barrier terms; false if an eliminated block is not positive definite.
pub(super) fn factor(stages: &mut [Stage]) -> bool {
    for k in (0..stages.len()).rev() {
        let (head, tail) = stages.split_at_mut(k + 1);
        let st = &mut head[k];
        if let Some(next) = tail.first() {
            st.add_cost_to_go(&next.p);
        }
        if !st.eliminate() {
            return false;
        }
    }
    true
}

/// Solves the factored system for the right-hand sides in every stage's `q`; the step goes to
/// every stage's `dw`.
pub(super) fn solve(stages: &mut [Stage]) {
    for k in (0..stages.len()).rev() {
        let (head, tail) = stages.split_at_mut(k + 1);
        head[k].backward(tail.first().map(|next| &next.pv[..]));
    }
    let nx = stages[0].nx;
    stages[0].dw[..nx].fill(0.0);
    for k in 0..stages.len() {
        let (head, tail) = stages.split_at_mut(k + 1);
        let st = &mut head[k];
        st.forward();
        if let Some(next) = tail.first_mut() {
            let (nw, no) = (st.nw, st.no());
            for r in 0..st.nf {
                next.dw[r] = (0..no).map(|j| st.f[r * nw + j] * st.dw[j]).sum();
            }
        }
    }
}

/// In-place lower Cholesky factor of the symmetric `n x n` matrix in `a` (lower triangle
/// read); false if it is not positive definite.
fn cholesky(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    true
}

/// Solves `L L' x = b` in place with the factor of [`cholesky`].
fn chol_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_and_refuses_an_indefinite_matrix() {
        let mut a = vec![4.0, 0.0, 2.0, 3.0];
        assert!(cholesky(&mut a, 2));
        let mut b = vec![2.0, 1.0];
        chol_solve(&a, 2, &mut b);
        // [[4, 2], [2, 3]] x = [2, 1]: x = (0.5, 0).
        assert!((b[0] - 0.5).abs() < 1e-15 && b[1].abs() < 1e-15, "{b:?}");
        let mut bad = vec![1.0, 0.0, 2.0, 1.0];
        assert!(!cholesky(&mut bad, 2));
    }
}
