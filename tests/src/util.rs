//! Small pieces shared by the checks: a model borrowed as a model, relative errors, the
//! largest error seen and where, and the structure of a model against its twin.

use crate::error::CheckError;
use crate::twin::Twin;
use ocp_runtime::model::{FnInfo, ModelLayout, OcpModel, Pattern, StageArgs, StageFn};

/// A borrowed model, itself a model: the runtime's transcription and solver own their model,
/// the checks only borrow the user's.
pub(crate) struct ByRef<'a, M: ?Sized>(pub &'a M);

impl<M: OcpModel + ?Sized> OcpModel for ByRef<'_, M> {
    fn layout(&self) -> &'static ModelLayout {
        self.0.layout()
    }
    fn info(&self, f: StageFn) -> &'static FnInfo {
        self.0.info(f)
    }
    fn value(&self, f: StageFn, a: &StageArgs<'_>, out: &mut [f64]) {
        self.0.value(f, a, out)
    }
    fn jacobian(&self, f: StageFn, a: &StageArgs<'_>, out: &mut [f64]) {
        self.0.jacobian(f, a, out)
    }
    fn value_jacobian(&self, f: StageFn, a: &StageArgs<'_>, val: &mut [f64], jac: &mut [f64]) {
        self.0.value_jacobian(f, a, val, jac)
    }
    fn hessian(&self, f: StageFn, a: &StageArgs<'_>, weights: &[f64], out: &mut [f64]) {
        self.0.hessian(f, a, weights, out)
    }
    fn spec_json(&self) -> Option<&'static str> {
        self.0.spec_json()
    }
}

/// `|a - b| / max(1, |b|)`, infinite when either value is not finite.
pub(crate) fn rel_err(a: f64, b: f64) -> f64 {
    if !a.is_finite() || !b.is_finite() {
        return f64::INFINITY;
    }
    (a - b).abs() / b.abs().max(1.0)
}

/// Scatters the values of a pattern into a dense column-major `nrows x ncols` matrix.
pub(crate) fn scatter(
    rows: &[usize],
    cols: &[usize],
    nrows: usize,
    values: &[f64],
    dense: &mut [f64],
) {
    dense.fill(0.0);
    for ((&r, &c), &v) in rows.iter().zip(cols).zip(values) {
        dense[c * nrows + r] = v;
    }
}

/// The first problem of a model's pattern: out of range, out of order or repeated, above the
/// diagonal when `lower`.
pub(crate) fn pattern_problem(p: &Pattern, lower: bool) -> Option<String> {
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

/// The largest relative error of one quantity, where it was, and how many entries exceeded
/// the tolerance.
#[derive(Clone, Debug, Default)]
pub(crate) struct Worst {
    pub err: f64,
    pub at: String,
    pub evaluations: usize,
    pub over: usize,
}

impl Worst {
    /// Records one error, keeping the largest (a NaN counts as infinite).
    pub fn record(&mut self, err: f64, tol: f64, at: impl FnOnce() -> String) {
        let err = if err.is_nan() { f64::INFINITY } else { err };
        if !(err <= tol) {
            self.over += 1;
        }
        if err > self.err || (self.at.is_empty() && err > tol) {
            self.err = err;
            self.at = at();
        }
    }
}

/// `[a, b, ...]` with every value in its shortest exact form.
pub(crate) fn vector(v: &[f64]) -> String {
    format!("{v:?}")
}

/// The model's type name.
pub(crate) fn model_name<M: OcpModel + ?Sized>(model: &M) -> String {
    model.layout().name.to_string()
}

/// The [`CheckError::Structure`] of `model` against `twin`, for the reason it is given.
pub(crate) fn structure_error<'a, M: OcpModel + ?Sized>(
    model: &'a M,
    twin: &'a Twin,
) -> impl Fn(String) -> CheckError + 'a {
    move |reason| CheckError::Structure {
        model: model_name(model),
        twin: twin.manifest().name.clone(),
        reason,
    }
}

/// The [`CheckError::Setup`] of `model`: it could not be transcribed, or its solver refused
/// a value.
pub(crate) fn setup_error<M: OcpModel + ?Sized>(
    model: &M,
    reason: impl std::fmt::Display,
) -> CheckError {
    CheckError::Setup {
        model: model_name(model),
        reason: reason.to_string(),
    }
}

/// Checks that the model and the twin have the same sizes and names.
pub(crate) fn check_layout<M: OcpModel + ?Sized>(model: &M, twin: &Twin) -> Result<(), CheckError> {
    let l = model.layout();
    let m = twin.manifest();
    let differ = structure_error(model, twin);
    if m.model != l.name {
        return Err(differ(format!("the twin was built from model {}", m.model)));
    }
    let names = [
        ("states", l.states, &m.states),
        ("inputs", l.inputs, &m.inputs),
        ("parameters", l.params, &m.param_names),
        ("stage parameters", l.stage_params, &m.stage_params),
        ("obstacle fields", l.obstacle_fields, &m.obstacle_fields),
    ];
    for (what, ours, twins) in names {
        if ours.len() != twins.len() || ours.iter().zip(twins).any(|(a, b)| a != b) {
            return Err(differ(format!("{what}: ours {ours:?}, twin {twins:?}")));
        }
    }
    let sizes = [
        ("horizon", l.horizon, m.horizon),
        ("obstacles M", l.obstacles, m.obstacles),
    ];
    for (what, ours, twins) in sizes {
        if ours != twins {
            return Err(differ(format!("{what}: ours {ours}, twin {twins}")));
        }
    }
    Ok(())
}
