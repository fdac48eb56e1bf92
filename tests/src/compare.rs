//! Relative errors and dense views of sparse derivatives.

use ocp_runtime::model::Pattern;

/// `|a - b| / max(1, |b|)`, infinite when either value is not finite.
pub fn rel_err(a: f64, b: f64) -> f64 {
    if !a.is_finite() || !b.is_finite() {
        return f64::INFINITY;
    }
    (a - b).abs() / b.abs().max(1.0)
}

/// Scatters sparse values into a dense column-major `nrows x ncols` matrix.
pub fn scatter(p: &Pattern, values: &[f64]) -> Vec<f64> {
    assert_eq!(values.len(), p.nnz());
    let mut d = vec![0.0; p.nrows * p.ncols];
    for ((&r, &c), &v) in p.rows.iter().zip(p.cols).zip(values) {
        d[c * p.nrows + r] = v;
    }
    d
}

/// Checks that a pattern is well formed: in range, sorted by column then row, no repeats, and
/// lower triangular when `lower` is set. Returns a description of the first problem.
pub fn pattern_problem(p: &Pattern, lower: bool) -> Option<String> {
    if p.rows.len() != p.cols.len() {
        return Some("rows and cols differ in length".into());
    }
    for (k, (&r, &c)) in p.rows.iter().zip(p.cols).enumerate() {
        if r >= p.nrows || c >= p.ncols {
            return Some(format!("entry {k} ({r}, {c}) out of range"));
        }
        if lower && r < c {
            return Some(format!("entry {k} ({r}, {c}) above the diagonal"));
        }
        if k > 0 && (p.cols[k - 1], p.rows[k - 1]) >= (c, r) {
            return Some(format!("entry {k} ({r}, {c}) out of order or repeated"));
        }
    }
    None
}

/// Whether `(r, c)` is an entry of the pattern.
pub fn contains(p: &Pattern, r: usize, c: usize) -> bool {
    p.rows
        .iter()
        .zip(p.cols)
        .any(|(&pr, &pc)| pr == r && pc == c)
}

/// The largest error seen for one quantity, and where.
#[derive(Clone, Debug, Default)]
pub struct Worst {
    /// Largest relative error.
    pub err: f64,
    /// Description of the place of the largest error.
    pub at: String,
}

impl Worst {
    /// Records an error, keeping the largest (a non-finite error always wins).
    pub fn record(&mut self, err: f64, at: impl FnOnce() -> String) {
        if err > self.err || (err.is_nan() && !self.err.is_nan()) {
            self.err = if err.is_nan() { f64::INFINITY } else { err };
            self.at = at();
        }
    }
}
