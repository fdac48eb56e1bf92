//! Block-wise convexification of a lower-triangular Hessian.
//!
//! Each block of [`NlpShape::blocks`] (in an OCP: one stage's `(x_k, u_k)`, the terminal state,
//! each slack), or rather each connected component of the Hessian's sparsity graph inside a
//! block, is gathered into a dense symmetric matrix `B`. If `B - delta I` has a Cholesky
//! factor the block is kept as it is; otherwise its eigen-decomposition `B = V diag(l) V'` is
//! computed with cyclic Jacobi rotations and the block is replaced by `V diag(max(l, delta)) V'`.
//! The result is the upper triangle of every component, written into the QP Hessian in the
//! compressed-column order of [`Convexifier::upper_pattern`]. All buffers are allocated once.

use crate::nlp::{NlpShape, SparsityPattern};

/// Preallocated state of the block convexification.
///
/// Each block is first split into the connected components of the Hessian's sparsity graph
/// restricted to it. A block is block-diagonal over its components (after a permutation), so
/// its eigen-decomposition is the union of theirs: clipping component by component gives
/// exactly the clipped block, with a sparser QP Hessian.
#[derive(Clone, Debug)]
pub struct Convexifier {
    /// `(first member, size, dense offset)` of each component; members in `members`.
    comps: Vec<(usize, usize, usize)>,
    /// Variable indices of all components, component after component, increasing within one.
    members: Vec<usize>,
    /// For each Hessian value: offsets of `(r, c)` and `(c, r)` in the dense storage.
    targets: Vec<(usize, usize)>,
    /// For each Hessian value: its `(row, column)`.
    entries: Vec<(usize, usize)>,
    /// For each upper-triangular pair of each component (in iteration order), its position in
    /// the compressed-column QP Hessian.
    out_pos: Vec<usize>,
    /// Position of each variable's diagonal entry in the compressed-column QP Hessian.
    diag_pos: Vec<usize>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    dense: Vec<f64>,
    work: Vec<f64>,
    vecs: Vec<f64>,
}

impl Convexifier {
    /// Prepares the buffers for a validated shape.
    pub fn new(shape: &NlpShape) -> Self {
        let n = shape.n;
        // Union-find over Hessian entries (all inside blocks).
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(p: &mut [usize], mut i: usize) -> usize {
            while p[i] != i {
                p[i] = p[p[i]];
                i = p[i];
            }
            i
        }
        for (&r, &c) in shape.hessian.rows.iter().zip(&shape.hessian.cols) {
            let (a, b) = (find(&mut parent, r), find(&mut parent, c));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
        let mut comp_of = vec![usize::MAX; n];
        let mut lists: Vec<Vec<usize>> = Vec::new();
        for i in 0..n {
            let root = find(&mut parent, i);
            if comp_of[root] == usize::MAX {
                comp_of[root] = lists.len();
                lists.push(Vec::new());
            }
            comp_of[i] = comp_of[root];
            lists[comp_of[i]].push(i);
        }
        let mut comps = Vec::with_capacity(lists.len());
        let mut members = Vec::with_capacity(n);
        let mut local = vec![0usize; n];
        let mut off = 0;
        let mut max_size = 0;
        for l in &lists {
            comps.push((members.len(), l.len(), off));
            for (k, &v) in l.iter().enumerate() {
                local[v] = k;
            }
            members.extend_from_slice(l);
            off += l.len() * l.len();
            max_size = max_size.max(l.len());
        }
        let targets = shape
            .hessian
            .rows
            .iter()
            .zip(&shape.hessian.cols)
            .map(|(&r, &c)| {
                let (_, s, o) = comps[comp_of[c]];
                let (i, j) = (local[r], local[c]);
                (o + i * s + j, o + j * s + i)
            })
            .collect();
        // Upper-triangular pairs (row <= col) of every component, in iteration order.
        let mut pairs = Vec::new();
        for &(first, s, _) in &comps {
            let mem = &members[first..first + s];
            for j in 0..s {
                for i in 0..=j {
                    pairs.push((mem[i], mem[j]));
                }
            }
        }
        let (pat, out_pos) = SparsityPattern::from_coords(n, n, &pairs);
        // Every variable is in one component, so every diagonal entry is in the pattern.
        let mut diag_pos = vec![0usize; n];
        for (&(r, c), &p) in pairs.iter().zip(&out_pos) {
            if r == c {
                diag_pos[r] = p;
            }
        }
        let mut colptr = vec![0usize; n + 1];
        for &c in &pat.cols {
            colptr[c + 1] += 1;
        }
        for j in 0..n {
            colptr[j + 1] += colptr[j];
        }
        let entries = shape
            .hessian
            .rows
            .iter()
            .zip(&shape.hessian.cols)
            .map(|(&r, &c)| (r, c))
            .collect();
        Convexifier {
            entries,
            comps,
            members,
            targets,
            out_pos,
            diag_pos,
            colptr,
            rowval: pat.rows,
            dense: vec![0.0; off],
            work: vec![0.0; max_size * max_size],
            vecs: vec![0.0; max_size * max_size],
        }
    }

    /// Compressed-column pattern `(column pointers, row indices)` of the upper triangle of the
    /// QP Hessian, with `extra` further empty columns.
    pub fn upper_pattern(&self, extra: usize) -> (Vec<usize>, Vec<usize>) {
        let mut colptr = self.colptr.clone();
        let last = *colptr.last().unwrap_or(&0);
        colptr.extend(std::iter::repeat_n(last, extra));
        (colptr, self.rowval.clone())
    }

    /// `d' P d` for the symmetric matrix `P` whose upper triangle `p` holds (values of
    /// [`upper_pattern`](Self::upper_pattern)).
    pub fn quadratic_form(&self, p: &[f64], d: &[f64]) -> f64 {
        let mut q = 0.0;
        for j in 0..self.colptr.len() - 1 {
            for k in self.colptr[j]..self.colptr[j + 1] {
                let i = self.rowval[k];
                let w = if i == j { 1.0 } else { 2.0 };
                q += w * p[k] * d[i] * d[j];
            }
        }
        q
    }

    /// Adds `mu` to every diagonal entry of `out` (values of
    /// [`upper_pattern`](Self::upper_pattern)).
    pub fn shift_diagonal(&self, out: &mut [f64], mu: f64) {
        for &p in &self.diag_pos {
            out[p] += mu;
        }
    }

    /// Convexifies `hess` (values of the shape's lower-triangular pattern) into `out`
    /// (values of [`upper_pattern`](Self::upper_pattern)). Returns the number of components
    /// that needed clipping.
    pub fn convexify(&mut self, hess: &[f64], delta: f64, out: &mut [f64]) -> usize {
        self.convexify_decoupled(hess, &[], delta, out)
    }

    /// Like [`convexify`](Self::convexify), after dropping every Hessian entry that couples a
    /// variable `i` with `on_bound[i]` to another variable (`on_bound` empty: none).
    ///
    /// On the subspace where those variables stay on their bounds the dropped entries do not
    /// act, so the QP keeps the exact curvature of the other variables wherever that is
    /// positive definite, instead of clipping an eigenvalue that only the coupling made
    /// negative (the unicycle's `v`-`theta` term at `v = 0`).
    pub fn convexify_decoupled(
        &mut self,
        hess: &[f64],
        on_bound: &[bool],
        delta: f64,
        out: &mut [f64],
    ) -> usize {
        self.dense.fill(0.0);
        for ((&(a, b), &v), &(r, c)) in self.targets.iter().zip(hess).zip(&self.entries) {
            if r != c && !on_bound.is_empty() && (on_bound[r] || on_bound[c]) {
                continue;
            }
            self.dense[a] = v;
            self.dense[b] = v;
        }
        let mut clipped = 0;
        let mut pos = 0;
        for ci in 0..self.comps.len() {
            let (_, s, o) = self.comps[ci];
            let block = &mut self.dense[o..o + s * s];
            if !cholesky_ok(block, s, delta, &mut self.work) {
                clip(block, s, delta, &mut self.work, &mut self.vecs);
                clipped += 1;
            }
            for j in 0..s {
                for i in 0..=j {
                    out[self.out_pos[pos]] = block[i * s + j];
                    pos += 1;
                }
            }
        }
        let _ = &self.members;
        clipped
    }
}

/// True if `B - delta I` (dense, `s x s`) has a Cholesky factorisation with positive pivots.
fn cholesky_ok(b: &[f64], s: usize, delta: f64, l: &mut [f64]) -> bool {
    for j in 0..s {
        for i in j..s {
            let mut v = b[i * s + j] - if i == j { delta } else { 0.0 };
            for k in 0..j {
                v -= l[i * s + k] * l[j * s + k];
            }
            if i == j {
                // A small relative margin keeps nearly singular blocks out of this branch; the
                // negated comparison also rejects NaN.
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                if !(v > 1e-12 * (1.0 + b[i * s + i].abs())) {
                    return false;
                }
                l[j * s + j] = v.sqrt();
            } else {
                l[i * s + j] = v / l[j * s + j];
            }
        }
    }
    true
}

/// Replaces the symmetric block by `V diag(max(l, delta)) V'`, from cyclic Jacobi rotations.
fn clip(b: &mut [f64], s: usize, delta: f64, a: &mut [f64], v: &mut [f64]) {
    let a = &mut a[..s * s];
    let v = &mut v[..s * s];
    a.copy_from_slice(b);
    v.fill(0.0);
    for i in 0..s {
        v[i * s + i] = 1.0;
    }
    let scale: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..60 {
        let mut off = 0.0;
        for p in 0..s {
            for q in p + 1..s {
                off += a[p * s + q] * a[p * s + q];
            }
        }
        if off.sqrt() <= 1e-15 * scale || !off.is_finite() {
            break;
        }
        for p in 0..s {
            for q in p + 1..s {
                let apq = a[p * s + q];
                if apq.abs() <= 1e-300 {
                    continue;
                }
                let theta = (a[q * s + q] - a[p * s + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * c;
                for k in 0..s {
                    let akp = a[k * s + p];
                    let akq = a[k * s + q];
                    a[k * s + p] = c * akp - sn * akq;
                    a[k * s + q] = sn * akp + c * akq;
                }
                for k in 0..s {
                    let apk = a[p * s + k];
                    let aqk = a[q * s + k];
                    a[p * s + k] = c * apk - sn * aqk;
                    a[q * s + k] = sn * apk + c * aqk;
                }
                for k in 0..s {
                    let vkp = v[k * s + p];
                    let vkq = v[k * s + q];
                    v[k * s + p] = c * vkp - sn * vkq;
                    v[k * s + q] = sn * vkp + c * vkq;
                }
            }
        }
    }
    for k in 0..s {
        let l = a[k * s + k];
        a[k * s + k] = l.max(delta);
    }
    for i in 0..s {
        for j in 0..s {
            let mut acc = 0.0;
            for k in 0..s {
                acc += v[i * s + k] * a[k * s + k] * v[j * s + k];
            }
            b[i * s + j] = acc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_clip_recovers_spectrum() {
        // [[1, 2], [2, 1]] has eigenvalues 3 and -1 with vectors (1,1)/sqrt2, (1,-1)/sqrt2.
        let mut b = vec![1.0, 2.0, 2.0, 1.0];
        let mut a = vec![0.0; 4];
        let mut v = vec![0.0; 4];
        clip(&mut b, 2, 0.0, &mut a, &mut v);
        // Clipping -1 to 0 leaves 3 * (1,1)(1,1)'/2.
        for x in &b {
            assert!((x - 1.5).abs() < 1e-12, "{b:?}");
        }
        // Clipping -1 to 1 gives 3 P1 + 1 P2 = [[2, 1], [1, 2]].
        let mut b = vec![1.0, 2.0, 2.0, 1.0];
        clip(&mut b, 2, 1.0, &mut a, &mut v);
        for (x, want) in b.iter().zip([2.0, 1.0, 1.0, 2.0]) {
            assert!((x - want).abs() < 1e-12, "{b:?}");
        }
        assert!(!cholesky_ok(&[1.0, 2.0, 2.0, 1.0], 2, 0.0, &mut a));
        assert!(cholesky_ok(&[2.0, 1.0, 1.0, 2.0], 2, 0.0, &mut a));
    }

    /// One 2x2 block `[[0.1, 2], [2, 1]]` (lower triangle: (0,0), (1,0), (1,1)), indefinite.
    fn coupled_pair() -> Convexifier {
        let shape = NlpShape {
            n: 2,
            hessian: SparsityPattern {
                nrows: 2,
                ncols: 2,
                rows: vec![0, 1, 1],
                cols: vec![0, 0, 1],
            },
            blocks: vec![0..2],
            ..Default::default()
        };
        Convexifier::new(&shape)
    }

    #[test]
    fn decoupling_a_variable_on_its_bound_keeps_the_other_curvature() {
        let hess = [0.1, 2.0, 1.0];
        let mut conv = coupled_pair();
        assert_eq!(conv.upper_pattern(0).1.len(), 3);
        // Coupled: the negative eigenvalue is clipped, the diagonal grows.
        let mut out = vec![0.0; 3];
        assert_eq!(conv.convexify(&hess, 1e-4, &mut out), 1);
        assert!(
            out[0] > 0.5 && out[2] > 1.0 && out[1].abs() > 0.5,
            "{out:?}"
        );
        // Variable 0 on its bound: the coupling is dropped and both diagonal entries are
        // exact; the block is positive definite, so nothing is clipped.
        let mut out = vec![0.0; 3];
        assert_eq!(
            conv.convexify_decoupled(&hess, &[true, false], 1e-4, &mut out),
            0
        );
        assert_eq!(out, vec![0.1, 0.0, 1.0]);
        // An empty mask is the coupled convexification.
        let mut again = vec![0.0; 3];
        conv.convexify_decoupled(&hess, &[], 1e-4, &mut again);
        let mut plain = vec![0.0; 3];
        conv.convexify(&hess, 1e-4, &mut plain);
        assert_eq!(again, plain);
    }
}
