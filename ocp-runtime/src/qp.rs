//! QP subproblems: their fixed structure, the backend trait, and assembly from NLP data.
//!
//! At an iterate `z` the QP in the step `d` is
//!
//! ```text
//! min 1/2 d' H d + g' d   s.t.  c_E + J_E d = 0,  c_I + J_I d >= 0,  l <= z + d <= u
//! ```
//!
//! written in the conic form `A d + s = b`, `s in K` with `A = [-J; -I_l; I_u]`,
//! `b = [c; z_l - l; u - z_u]`, `K = {0}^m_eq x R+^(m_in + n_l + n_u)`. The conic dual `y`
//! then satisfies `H d + g - J' y_c - y_l + y_u = 0`: it is the NLP multiplier in the sign
//! convention of [`crate::nlp`].
//!
//! The elastic QP relaxes every row with non-negative elastic variables `p, n` (equalities)
//! and `t` (inequalities), weighted `w` in the objective:
//! `c_E + J_E d - p + n = 0`, `c_I + J_I d + t >= 0`; bounds stay hard.

use crate::nlp::{NlpShape, StageLayout};
use crate::settings::SqpSettings;
use std::fmt::Debug;
use std::time::Instant;

/// Fixed structure of one QP: patterns in compressed-column form and the cone sizes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct QpStructure {
    /// Number of QP variables.
    pub n: usize,
    /// Number of conic rows.
    pub m: usize,
    /// Column pointers of the upper-triangular Hessian.
    pub p_colptr: Vec<usize>,
    /// Row indices of the Hessian.
    pub p_rowval: Vec<usize>,
    /// Column pointers of `A`.
    pub a_colptr: Vec<usize>,
    /// Row indices of `A`.
    pub a_rowval: Vec<usize>,
    /// Rows in the zero cone (first).
    pub n_zero: usize,
    /// Rows in the non-negative cone (after the zero cone).
    pub n_nonneg: usize,
    /// The stage structure of the NLP's variables and equality rows, when the QP comes from a
    /// multiple-shooting NLP ([`NlpShape::stages`]); the elastic QP's further variables each
    /// relax one row.
    pub stages: Option<StageLayout>,
}

/// Outcome of one QP solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// A solution was found (possibly to reduced accuracy).
    Solved,
    /// The QP is primal infeasible.
    Infeasible,
    /// The QP solver failed (numerical trouble, iteration limit, unboundedness).
    Failed,
}

/// What the SQP asks of every QP, whichever backend solves it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpRequest {
    /// Accuracy of a solution: absolute and relative duality gap and feasibility.
    pub tol: f64,
    /// Whether the solves will be given deadlines ([`QpBackend::set_deadline`]); a backend may
    /// skip the bookkeeping of a time limit otherwise.
    pub timed: bool,
}

impl QpRequest {
    /// The request of the SQP's QPs under `settings`: [`SqpSettings::qp_tol`], timed when
    /// there is a [`SqpSettings::max_time`].
    pub fn of(settings: &SqpSettings) -> Self {
        QpRequest {
            tol: settings.qp_tol,
            timed: settings.max_time.is_some(),
        }
    }
}

/// A QP solver that keeps its factorisation structure across solves with identical patterns.
pub trait QpBackend {
    /// The backend's own settings: how its algorithm runs, beyond what the [`QpRequest`] asks
    /// (for Clarabel, [`ClarabelSettings`](crate::ClarabelSettings)).
    type Settings: Clone + Debug + Default;
    /// Creates a backend for this structure. It may defer its own setup to the first solve.
    fn create(structure: QpStructure, request: QpRequest, settings: &Self::Settings) -> Self
    where
        Self: Sized;
    /// Solves with new values (`p`, `a` in the order of the structure's patterns).
    fn solve(&mut self, p: &[f64], q: &[f64], a: &[f64], b: &[f64]) -> QpStatus;
    /// Primal solution of the last successful solve.
    fn primal(&self) -> &[f64];
    /// Conic dual of the last successful solve, one per row.
    fn dual(&self) -> &[f64];
    /// Interior-point iterations of the last solve.
    fn iterations(&self) -> usize;
    /// The wall-clock instant by which the following solves must return (`None`: no limit).
    /// A solve still running then stops and reports [`QpStatus::Failed`]. Backends that
    /// cannot stop early may ignore it: the SQP checks the time after every QP.
    fn set_deadline(&mut self, deadline: Option<Instant>) {
        let _ = deadline;
    }
}

/// Builds the QP (and elastic QP) values from NLP data; all buffers preallocated.
#[derive(Clone, Debug)]
pub struct QpAssembly {
    n: usize,
    m_eq: usize,
    m: usize,
    lower: Vec<usize>,
    upper: Vec<usize>,
    jmap: Vec<usize>,
    jmap_el: Vec<usize>,
    /// Values of `A` (normal QP).
    pub a: Vec<f64>,
    /// Right-hand side `b` (normal QP).
    pub b: Vec<f64>,
    /// Values of `A` (elastic QP).
    pub a_el: Vec<f64>,
    /// Right-hand side (elastic QP).
    pub b_el: Vec<f64>,
    /// Linear cost (elastic QP); the normal QP uses the gradient directly.
    pub q_el: Vec<f64>,
}

impl QpAssembly {
    /// Builds both structures (normal, elastic) for a validated shape with the Hessian pattern
    /// `(p_colptr, p_rowval)` over the `n` NLP variables.
    pub fn new(
        shape: &NlpShape,
        p_colptr: &[usize],
        p_rowval: &[usize],
    ) -> (Self, QpStructure, QpStructure) {
        let (n, m_eq, m_in, m) = (shape.n, shape.m_eq, shape.m_in, shape.m());
        let (nl, nu) = (shape.lower_bounded.len(), shape.upper_bounded.len());
        let nel = 2 * m_eq + m_in;
        let jac = &shape.jacobian;
        let mut colstart = vec![0usize; n + 1];
        for &c in &jac.cols {
            colstart[c + 1] += 1;
        }
        for j in 0..n {
            colstart[j + 1] += colstart[j];
        }
        let build = |elastic: bool| {
            let mut colptr = vec![0];
            let mut rowval = Vec::new();
            let mut vals = Vec::new();
            let mut jmap = vec![0; jac.nnz()];
            let (mut il, mut iu) = (0, 0);
            for j in 0..n {
                for t in colstart[j]..colstart[j + 1] {
                    jmap[t] = rowval.len();
                    rowval.push(jac.rows[t]);
                    vals.push(0.0);
                }
                if il < nl && shape.lower_bounded[il] == j {
                    rowval.push(m + il);
                    vals.push(-1.0);
                    il += 1;
                }
                if iu < nu && shape.upper_bounded[iu] == j {
                    rowval.push(m + nl + iu);
                    vals.push(1.0);
                    iu += 1;
                }
                colptr.push(rowval.len());
            }
            let mut pcol = p_colptr.to_vec();
            if elastic {
                let e0 = m + nl + nu;
                for k in 0..nel {
                    // p_i: row i, +1; n_i: row i, -1; t_i: row m_eq + i, -1.
                    let (row, sign) = if k < m_eq { (k, 1.0) } else { (k - m_eq, -1.0) };
                    rowval.push(row);
                    vals.push(sign);
                    rowval.push(e0 + k);
                    vals.push(-1.0);
                    colptr.push(rowval.len());
                    pcol.push(*p_colptr.last().unwrap_or(&0));
                }
            }
            let rows = m + nl + nu + if elastic { nel } else { 0 };
            let s = QpStructure {
                n: n + if elastic { nel } else { 0 },
                m: rows,
                p_colptr: pcol,
                p_rowval: p_rowval.to_vec(),
                a_colptr: colptr,
                a_rowval: rowval,
                n_zero: m_eq,
                n_nonneg: rows - m_eq,
                stages: shape.stages.clone(),
            };
            (s, vals, jmap)
        };
        let (s, a, jmap) = build(false);
        let (s_el, a_el, jmap_el) = build(true);
        let asm = QpAssembly {
            n,
            m_eq,
            m,
            lower: shape.lower_bounded.clone(),
            upper: shape.upper_bounded.clone(),
            jmap,
            jmap_el,
            b: vec![0.0; s.m],
            b_el: vec![0.0; s_el.m],
            q_el: vec![0.0; s_el.n],
            a,
            a_el,
        };
        (asm, s, s_el)
    }

    /// Fills the normal QP from the NLP data at `z`.
    pub fn fill(&mut self, z: &[f64], c: &[f64], jac: &[f64], lo: &[f64], up: &[f64]) {
        for (&k, &v) in self.jmap.iter().zip(jac) {
            self.a[k] = -v;
        }
        fill_b(&mut self.b, self.m, z, c, &self.lower, &self.upper, lo, up);
    }

    /// Fills the elastic QP from the NLP data at `z`, elastic weight `w`.
    #[allow(clippy::too_many_arguments)]
    pub fn fill_elastic(
        &mut self,
        z: &[f64],
        g: &[f64],
        c: &[f64],
        jac: &[f64],
        lo: &[f64],
        up: &[f64],
        w: f64,
    ) {
        for (&k, &v) in self.jmap_el.iter().zip(jac) {
            self.a_el[k] = -v;
        }
        let nb = self.m + self.lower.len() + self.upper.len();
        fill_b(
            &mut self.b_el[..nb],
            self.m,
            z,
            c,
            &self.lower,
            &self.upper,
            lo,
            up,
        );
        self.b_el[nb..].fill(0.0);
        self.q_el[..self.n].copy_from_slice(g);
        self.q_el[self.n..].fill(w);
        let _ = self.m_eq;
    }

    /// Linearised l1 violation of the elastic solution `x` (sum of the elastic variables).
    pub fn elastic_violation(&self, x: &[f64]) -> f64 {
        x[self.n..].iter().map(|v| v.max(0.0)).sum()
    }
}

#[allow(clippy::too_many_arguments)]
fn fill_b(
    b: &mut [f64],
    m: usize,
    z: &[f64],
    c: &[f64],
    lower: &[usize],
    upper: &[usize],
    lo: &[f64],
    up: &[f64],
) {
    b[..m].copy_from_slice(c);
    let nl = lower.len();
    for (k, (&i, &l)) in lower.iter().zip(lo).enumerate() {
        b[m + k] = z[i] - l;
    }
    for (k, (&i, &u)) in upper.iter().zip(up).enumerate() {
        b[m + nl + k] = u - z[i];
    }
}
