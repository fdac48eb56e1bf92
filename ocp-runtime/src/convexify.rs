//! Block-wise convexification of a lower-triangular Hessian.
//!
//! Each block of [`NlpShape::blocks`] (in an OCP: one stage's `(x_k, u_k)`, the terminal state,
//! each slack) is gathered into a dense symmetric matrix. If `B - delta I` has a Cholesky
//! factor the block is kept as it is; otherwise its eigen-decomposition `B = V diag(l) V'` is
//! computed with cyclic Jacobi rotations and the block is replaced by `V diag(max(l, delta)) V'`.
//! The result is the upper triangle of every block, written into the QP Hessian in the
//! compressed-column order of [`Convexifier::upper_pattern`]. All buffers are allocated once.

use crate::nlp::NlpShape;

/// Preallocated state of the block convexification.
#[derive(Clone, Debug)]
pub struct Convexifier {
    /// `(start, size, dense offset)` of each block.
    blocks: Vec<(usize, usize, usize)>,
    /// For each Hessian value: offsets of `(r, c)` and `(c, r)` in the dense storage.
    targets: Vec<(usize, usize)>,
    dense: Vec<f64>,
    work: Vec<f64>,
    vecs: Vec<f64>,
    max_size: usize,
}

impl Convexifier {
    /// Prepares the buffers for a validated shape.
    pub fn new(shape: &NlpShape) -> Self {
        let mut blocks = Vec::with_capacity(shape.blocks.len());
        let mut off = 0;
        let mut max_size = 0;
        for b in &shape.blocks {
            let s = b.end - b.start;
            blocks.push((b.start, s, off));
            off += s * s;
            max_size = max_size.max(s);
        }
        let targets = shape
            .hessian
            .rows
            .iter()
            .zip(&shape.hessian.cols)
            .map(|(&r, &c)| {
                let (start, s, o) = blocks[shape.block_of(c)];
                let (i, j) = (r - start, c - start);
                (o + i * s + j, o + j * s + i)
            })
            .collect();
        Convexifier {
            blocks,
            targets,
            dense: vec![0.0; off],
            work: vec![0.0; max_size * max_size],
            vecs: vec![0.0; max_size * max_size],
            max_size,
        }
    }

    /// Number of upper-triangular entries of the block-diagonal QP Hessian.
    pub fn upper_nnz(&self) -> usize {
        self.blocks.iter().map(|&(_, s, _)| s * (s + 1) / 2).sum()
    }

    /// Compressed-column pattern `(column pointers, row indices)` of the upper triangle of the
    /// block-diagonal matrix, with `extra` further empty columns.
    pub fn upper_pattern(&self, extra: usize) -> (Vec<usize>, Vec<usize>) {
        let mut colptr = vec![0];
        let mut rowval = Vec::with_capacity(self.upper_nnz());
        for &(start, s, _) in &self.blocks {
            for j in 0..s {
                for i in 0..=j {
                    rowval.push(start + i);
                }
                colptr.push(rowval.len());
            }
        }
        for _ in 0..extra {
            colptr.push(rowval.len());
        }
        (colptr, rowval)
    }

    /// Convexifies `hess` (values of the shape's lower-triangular pattern) into `out`
    /// (values of [`upper_pattern`](Self::upper_pattern)). Returns the number of blocks that
    /// needed clipping.
    pub fn convexify(&mut self, hess: &[f64], delta: f64, out: &mut [f64]) -> usize {
        self.dense.fill(0.0);
        for (&(a, b), &v) in self.targets.iter().zip(hess) {
            self.dense[a] = v;
            self.dense[b] = v;
        }
        let mut clipped = 0;
        let mut pos = 0;
        for bi in 0..self.blocks.len() {
            let (_, s, o) = self.blocks[bi];
            let block = &mut self.dense[o..o + s * s];
            if !cholesky_ok(block, s, delta, &mut self.work) {
                clip(block, s, delta, &mut self.work, &mut self.vecs);
                clipped += 1;
            }
            for j in 0..s {
                for i in 0..=j {
                    out[pos] = block[i * s + j];
                    pos += 1;
                }
            }
        }
        debug_assert!(self.max_size * self.max_size <= self.work.len());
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
                // A small relative margin keeps nearly singular blocks out of this branch.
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

/// Replaces the symmetric block by `V diag(max(l, delta)) V'` (cyclic Jacobi).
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
    for i in 0..s {
        for j in 0..s {
            let mut acc = 0.0;
            for k in 0..s {
                acc += v[i * s + k] * a[k * s + k].max(delta) * v[j * s + k];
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
        assert!(!cholesky_ok(&[1.0, 2.0, 2.0, 1.0], 2, 0.0, &mut a));
        assert!(cholesky_ok(&[2.0, 1.0, 1.0, 2.0], 2, 0.0, &mut a));
    }
}
