//! A general sparse nonlinear program and its fixed structure (see [`Nlp`]).

use std::ops::Range;

/// A sparsity pattern in compressed-column order: entry `k` at `(rows[k], cols[k])`, sorted by
/// column then row, never repeated.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct SparsityPattern {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Row of each entry.
    pub rows: Vec<usize>,
    /// Column of each entry.
    pub cols: Vec<usize>,
}

impl SparsityPattern {
    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.rows.len()
    }

    /// Builds a pattern from unsorted, possibly repeated coordinates. Returns the pattern and,
    /// for each input coordinate, the index of its entry.
    pub fn from_coords(
        nrows: usize,
        ncols: usize,
        coords: &[(usize, usize)],
    ) -> (Self, Vec<usize>) {
        let mut order: Vec<usize> = (0..coords.len()).collect();
        order.sort_by_key(|&t| (coords[t].1, coords[t].0));
        let mut pat = SparsityPattern {
            nrows,
            ncols,
            ..Default::default()
        };
        let mut map = vec![0; coords.len()];
        for &t in &order {
            let (r, c) = coords[t];
            let last = pat.rows.len();
            if last == 0 || pat.rows[last - 1] != r || pat.cols[last - 1] != c {
                pat.rows.push(r);
                pat.cols.push(c);
            }
            map[t] = pat.rows.len() - 1;
        }
        (pat, map)
    }

    /// Every entry of an `nrows x ncols` matrix, in compressed-column order.
    pub fn dense(nrows: usize, ncols: usize) -> Self {
        SparsityPattern {
            nrows,
            ncols,
            rows: (0..ncols).flat_map(|_| 0..nrows).collect(),
            cols: (0..ncols)
                .flat_map(|c| std::iter::repeat_n(c, nrows))
                .collect(),
        }
    }

    /// The lower triangle (`row >= col`) of an `n x n` matrix, in compressed-column order: the
    /// pattern of a dense Hessian.
    pub fn lower_triangle(n: usize) -> Self {
        let coords = (0..n).flat_map(|c| (c..n).map(move |r| (r, c)));
        let (rows, cols) = coords.unzip();
        SparsityPattern {
            nrows: n,
            ncols: n,
            rows,
            cols,
        }
    }

    /// Reads the pattern's entries out of a dense row-major `nrows x ncols` matrix, in the
    /// pattern's order: `out[k] = dense[rows[k] * ncols + cols[k]]`.
    ///
    /// # Panics
    /// If `dense` is shorter than `nrows * ncols` or `out` shorter than [`nnz`](Self::nnz).
    pub fn gather_row_major(&self, dense: &[f64], out: &mut [f64]) {
        for ((o, &r), &c) in out.iter_mut().zip(&self.rows).zip(&self.cols) {
            *o = dense[r * self.ncols + c];
        }
    }

    /// Sums values given per coordinate, in the order the coordinates were passed to
    /// [`from_coords`](Self::from_coords), into the pattern's order with the map it returned
    /// (repeated coordinates add up).
    ///
    /// # Panics
    /// If `map` and `values` differ in length or `map` points past `out`.
    pub fn scatter(map: &[usize], values: &[f64], out: &mut [f64]) {
        assert_eq!(map.len(), values.len(), "one value per coordinate");
        out.fill(0.0);
        for (&k, &v) in map.iter().zip(values) {
            out[k] += v;
        }
    }

    /// True if the entries are in strict compressed-column order and inside the matrix.
    pub fn is_valid(&self) -> bool {
        self.rows.len() == self.cols.len()
            && self
                .rows
                .iter()
                .zip(&self.cols)
                .all(|(&r, &c)| r < self.nrows && c < self.ncols)
            && self
                .cols
                .iter()
                .zip(&self.rows)
                .zip(self.cols.iter().zip(&self.rows).skip(1))
                .all(|(a, b)| a < b)
    }
}

/// The fixed structure of an NLP.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct NlpShape {
    /// Number of variables.
    pub n: usize,
    /// Number of equality rows (first in `c`).
    pub m_eq: usize,
    /// Number of inequality rows (after the equalities).
    pub m_in: usize,
    /// Variables with a lower bound, strictly increasing.
    pub lower_bounded: Vec<usize>,
    /// Variables with an upper bound, strictly increasing.
    pub upper_bounded: Vec<usize>,
    /// Constraint Jacobian pattern, `(m_eq + m_in) x n`.
    pub jacobian: SparsityPattern,
    /// Lower triangle (`row >= col`) of the Lagrangian Hessian, `n x n`.
    pub hessian: SparsityPattern,
    /// A partition of `0..n` into consecutive blocks. Every Hessian entry lies inside one block;
    /// the Hessian is convexified block by block.
    pub blocks: Vec<Range<usize>>,
    /// The stage structure, for an NLP transcribed by multiple shooting (`None`: none stated).
    /// A QP backend may use it ([`crate::StructuredQp`]); nothing else depends on it.
    pub stages: Option<StageLayout>,
}

/// The stage structure of a multiple-shooting NLP over a horizon `N`, as [`crate::OcpNlp`]
/// orders it: variables `[x_0, u_0, ..., x_{N-1}, u_{N-1}, x_N, extra]`, where every extra
/// variable (a slack) belongs to one stage; equality rows `x_0 - x_init` then, per stage,
/// `x_{k+1} - f(x_k, u_k)`, `nx` each.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct StageLayout {
    /// State dimension.
    pub nx: usize,
    /// Input dimension.
    pub nu: usize,
    /// Horizon `N`.
    pub horizon: usize,
    /// The stage (`0..=N`) of each variable after `x_N`, in order.
    pub extra_stage: Vec<usize>,
}

impl NlpShape {
    /// A shape with these patterns, no bounds and one block over all variables.
    pub fn new(
        n: usize,
        m_eq: usize,
        m_in: usize,
        jacobian: SparsityPattern,
        hessian: SparsityPattern,
    ) -> Self {
        NlpShape {
            n,
            m_eq,
            m_in,
            lower_bounded: Vec::new(),
            upper_bounded: Vec::new(),
            jacobian,
            hessian,
            blocks: vec![0..n],
            stages: None,
        }
    }

    /// A shape with a dense Jacobian, a dense (lower-triangle) Hessian, no bounds and one
    /// block.
    pub fn dense(n: usize, m_eq: usize, m_in: usize) -> Self {
        let jacobian = SparsityPattern::dense(m_eq + m_in, n);
        Self::new(n, m_eq, m_in, jacobian, SparsityPattern::lower_triangle(n))
    }

    /// The same shape with lower bounds on the variables `vars` (strictly increasing).
    #[must_use]
    pub fn with_lower_bounds(mut self, vars: Vec<usize>) -> Self {
        self.lower_bounded = vars;
        self
    }

    /// The same shape with upper bounds on the variables `vars` (strictly increasing).
    #[must_use]
    pub fn with_upper_bounds(mut self, vars: Vec<usize>) -> Self {
        self.upper_bounded = vars;
        self
    }

    /// The same shape with the block partition `blocks` (see [`NlpShape::blocks`]).
    #[must_use]
    pub fn with_blocks(mut self, blocks: Vec<Range<usize>>) -> Self {
        self.blocks = blocks;
        self
    }

    /// Total constraint rows.
    pub fn m(&self) -> usize {
        self.m_eq + self.m_in
    }

    /// Checks patterns, bounds lists and the block partition; returns a description of the
    /// first problem found.
    pub fn validate(&self) -> Result<(), &'static str> {
        let n = self.n;
        if self.jacobian.nrows != self.m() || self.jacobian.ncols != n || !self.jacobian.is_valid()
        {
            return Err("Jacobian pattern has wrong dimensions or order");
        }
        if self.hessian.nrows != n || self.hessian.ncols != n || !self.hessian.is_valid() {
            return Err("Hessian pattern has wrong dimensions or order");
        }
        if self
            .hessian
            .rows
            .iter()
            .zip(&self.hessian.cols)
            .any(|(r, c)| r < c)
        {
            return Err("Hessian pattern is not lower-triangular");
        }
        for list in [&self.lower_bounded, &self.upper_bounded] {
            if list.windows(2).any(|w| w[0] >= w[1]) || list.iter().any(|&i| i >= n) {
                return Err("bound index list not strictly increasing inside 0..n");
            }
        }
        let mut next = 0;
        for b in &self.blocks {
            if b.start != next || b.end <= b.start {
                return Err("blocks do not partition 0..n");
            }
            next = b.end;
        }
        if next != n {
            return Err("blocks do not partition 0..n");
        }
        for (&r, &c) in self.hessian.rows.iter().zip(&self.hessian.cols) {
            let b = self.block_of(c);
            if r >= self.blocks[b].end {
                return Err("Hessian entry outside the block partition");
            }
        }
        Ok(())
    }

    /// Index of the block holding variable `i` (`i < n`).
    pub fn block_of(&self, i: usize) -> usize {
        self.blocks.partition_point(|b| b.end <= i)
    }
}

/// A sparse NLP. Evaluation must not allocate; the caller passes buffers of the lengths given
/// by [`NlpShape`].
///
/// ```text
/// min f(z)   s.t.  c_E(z) = 0   (m_eq rows),   c_I(z) >= 0   (m_in rows),
///                  z_i >= l_i  (i in lower_bounded),   z_i <= u_i  (i in upper_bounded)
/// ```
///
/// Constraint rows are stacked `c = [c_E; c_I]`. The Lagrangian is
/// `L = sigma f - lambda' c - mu_l' (z - l) - mu_u' (u - z)` with `lambda_I, mu >= 0`; this sign
/// convention holds for every multiplier this crate reports.
///
/// Absent bounds are simply not listed: no infinities are ever used.
///
/// # Example
///
/// `min (x1 - 2)^2 + (x2 - 1)^2` subject to `x2 - x1^2 >= 0` and `2 - x1 - x2 >= 0`, whose
/// solution is `(1, 1)` with multipliers `(2/3, 2/3)`:
///
/// ```
/// use ocp_runtime::{Nlp, NlpShape, SolveStatus, SqpSettings, SqpSolver};
///
/// struct Textbook {
///     shape: NlpShape,
///     dense: [f64; 4],
/// }
///
/// impl Nlp for Textbook {
///     fn shape(&self) -> &NlpShape {
///         &self.shape
///     }
///     fn bounds(&self, _lower: &mut [f64], _upper: &mut [f64]) {}
///     fn objective(&mut self, x: &[f64]) -> f64 {
///         (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2)
///     }
///     fn gradient(&mut self, x: &[f64], g: &mut [f64]) {
///         g.copy_from_slice(&[2.0 * (x[0] - 2.0), 2.0 * (x[1] - 1.0)]);
///     }
///     fn constraints(&mut self, x: &[f64], c: &mut [f64]) {
///         c.copy_from_slice(&[x[1] - x[0] * x[0], 2.0 - x[0] - x[1]]);
///     }
///     fn jacobian(&mut self, x: &[f64], jac: &mut [f64]) {
///         // Row-major 2 x 2, read out in the pattern's (column) order.
///         self.dense = [-2.0 * x[0], 1.0, -1.0, -1.0];
///         self.shape.jacobian.gather_row_major(&self.dense, jac);
///     }
///     fn hessian(&mut self, _x: &[f64], sigma: f64, lambda: &[f64], hess: &mut [f64]) {
///         // Hessian of sigma f - lambda' c: only c1 = x2 - x1^2 is curved.
///         self.dense = [2.0 * sigma + 2.0 * lambda[0], 0.0, 0.0, 2.0 * sigma];
///         self.shape.hessian.gather_row_major(&self.dense, hess);
///     }
/// }
///
/// let nlp = Textbook { shape: NlpShape::dense(2, 0, 2), dense: [0.0; 4] };
/// let mut solver = SqpSolver::new(nlp, SqpSettings::default()).expect("a valid shape");
/// let result = solver.solve();
/// assert_eq!(result.status, SolveStatus::Solved);
/// assert!((solver.primal()[0] - 1.0).abs() < 1e-6 && (solver.primal()[1] - 1.0).abs() < 1e-6);
/// assert!((solver.multipliers()[0] - 2.0 / 3.0).abs() < 1e-6);
/// ```
pub trait Nlp {
    /// The fixed structure.
    fn shape(&self) -> &NlpShape;
    /// Bound values, in the order of `lower_bounded` and `upper_bounded`.
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    /// Objective value.
    fn objective(&mut self, z: &[f64]) -> f64;
    /// Objective gradient, dense, length `n`.
    fn gradient(&mut self, z: &[f64], g: &mut [f64]);
    /// Constraint values `[c_E; c_I]`.
    fn constraints(&mut self, z: &[f64], c: &mut [f64]);
    /// Jacobian values in the order of `shape().jacobian`.
    fn jacobian(&mut self, z: &[f64], jac: &mut [f64]);
    /// Lower triangle of the Hessian of `sigma f - lambda' c`, in the order of
    /// `shape().hessian`.
    fn hessian(&mut self, z: &[f64], sigma: f64, lambda: &[f64], hess: &mut [f64]);
    /// A starting point (the solver projects it onto the bounds).
    fn initial_guess(&mut self, z: &mut [f64]) {
        z.fill(0.0);
    }
    /// Number of alternative starting points offered to the multistart that precedes an
    /// `Infeasible` verdict ([`SqpSettings::multistart`](crate::SqpSettings::multistart)).
    /// None by default.
    fn restart_points(&self) -> usize {
        0
    }
    /// Writes alternative starting point `index < restart_points()` into `z` (the solver
    /// projects it onto the bounds).
    fn restart_point(&mut self, index: usize, z: &mut [f64]) {
        let _ = index;
        self.initial_guess(z);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_and_lower_triangle_patterns_are_valid_and_complete() {
        let d = SparsityPattern::dense(2, 3);
        assert!(d.is_valid());
        assert_eq!(d.rows, [0, 1, 0, 1, 0, 1]);
        assert_eq!(d.cols, [0, 0, 1, 1, 2, 2]);
        let l = SparsityPattern::lower_triangle(3);
        assert!(l.is_valid());
        assert_eq!(l.rows, [0, 1, 2, 1, 2, 2]);
        assert_eq!(l.cols, [0, 0, 0, 1, 1, 2]);
        assert_eq!(NlpShape::dense(3, 1, 1).validate(), Ok(()));
        assert_eq!(NlpShape::dense(3, 1, 1).blocks, vec![0..3]);
    }

    #[test]
    fn gather_reads_column_order_and_scatter_sums_repeats() {
        let d = SparsityPattern::dense(2, 2);
        let mut out = [0.0; 4];
        d.gather_row_major(&[1.0, 2.0, 3.0, 4.0], &mut out);
        assert_eq!(out, [1.0, 3.0, 2.0, 4.0]);
        let (p, map) = SparsityPattern::from_coords(2, 2, &[(1, 1), (0, 0), (1, 1)]);
        let mut vals = [9.0; 2];
        SparsityPattern::scatter(&map, &[1.0, 2.0, 0.5], &mut vals);
        assert_eq!((p.rows, p.cols), (vec![0, 1], vec![0, 1]));
        assert_eq!(vals, [2.0, 1.5]);
    }

    #[test]
    fn a_shape_with_bounds_out_of_range_is_refused() {
        let s = NlpShape::dense(2, 0, 0).with_lower_bounds(vec![0, 2]);
        assert!(s.validate().is_err());
        let s = NlpShape::dense(2, 0, 0)
            .with_upper_bounds(vec![1])
            .with_blocks(vec![0..1, 1..2]);
        // The dense Hessian couples the two blocks.
        assert!(s.validate().is_err());
    }
}
