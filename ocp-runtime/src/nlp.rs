//! A general sparse nonlinear program and its fixed structure.
//!
//! ```text
//! min f(z)   s.t.  c_E(z) = 0   (m_eq rows),   c_I(z) >= 0   (m_in rows),
//!                  z_i >= l_i  (i in lower_bounded),   z_i <= u_i  (i in upper_bounded)
//! ```
//!
//! Constraint rows are stacked `c = [c_E; c_I]`. The Lagrangian is
//! `L = sigma f - lambda' c - mu_l' (z - l) - mu_u' (u - z)` with `lambda_I, mu >= 0`; this sign
//! convention holds for every multiplier this crate reports.
//!
//! Absent bounds are simply not listed: no infinities are ever used.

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
}

impl NlpShape {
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
