//! The parts of `codegen/generated/manifest.json` that the checks read.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// Path of the manifest, from this crate's directory.
pub const PATH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../codegen/generated/manifest.json"
);

/// The whole manifest.
#[derive(Debug, Deserialize)]
pub struct Manifest {
    /// Horizon shared by every spec.
    pub horizon: usize,
    /// Number of obstacles shared by every spec.
    #[serde(rename = "M")]
    pub obstacles: usize,
    /// Specs by name (`di_dc`, ...).
    pub specs: BTreeMap<String, Spec>,
}

/// One spec's dimensions, names and functions.
#[derive(Debug, Deserialize)]
pub struct Spec {
    /// `di` or `uni`.
    pub robot: String,
    /// `dc`, `dcbf`, `scmpc` or `ours`.
    pub kind: String,
    /// State dimension.
    pub nx: usize,
    /// Input dimension.
    pub nu: usize,
    /// Global parameter count.
    pub np: usize,
    /// Global parameter names, in order.
    pub param_names: Vec<String>,
    /// Horizon.
    pub horizon: usize,
    /// Number of obstacles.
    #[serde(rename = "M")]
    pub obstacles: usize,
    /// Per-stage values of one obstacle, in order.
    pub obstacle_fields: Vec<String>,
    /// NLP variable count.
    pub n: usize,
    /// NLP constraint count.
    pub m: usize,
    /// NLP parameter count.
    #[serde(rename = "nP")]
    pub n_params: usize,
    /// Number of slack variables.
    pub n_slack: usize,
    /// Offset of the slack block in `z`.
    pub slack_offset: Option<usize>,
    /// Bounds of every NLP variable.
    pub variable_bounds: VariableBounds,
    /// Constraint rows.
    pub constraints: Constraints,
    /// Generated C functions.
    pub functions: Functions,
}

/// Lower and upper bounds of the NLP variables, one entry per variable.
#[derive(Debug, Deserialize)]
pub struct VariableBounds {
    /// Lower bounds (`None` for none).
    pub lower: Vec<Option<BoundValue>>,
    /// Upper bounds (`None` for none).
    pub upper: Vec<Option<BoundValue>>,
}

/// A bound: a constant or `scale * p[index]`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum BoundValue {
    /// `{"const": v}`.
    Const {
        /// The value.
        #[serde(rename = "const")]
        value: f64,
    },
    /// `{"param": name, "index": i, "scale": s}`.
    Param {
        /// Parameter name.
        param: String,
        /// Index into the spec's parameters.
        index: usize,
        /// Factor.
        scale: f64,
    },
}

impl BoundValue {
    /// The bound's value for parameters `p` (spec order).
    pub fn value(&self, p: &[f64]) -> f64 {
        match self {
            BoundValue::Const { value } => *value,
            BoundValue::Param { index, scale, .. } => scale * p[*index],
        }
    }
}

/// The constraint rows of the NLP.
#[derive(Debug, Deserialize)]
pub struct Constraints {
    /// `eq` or `ineq`, one per row.
    pub kinds: Vec<String>,
}

/// The generated functions of one spec.
#[derive(Debug, Deserialize)]
pub struct Functions {
    /// Stage functions by name; `None` where the spec has none.
    pub stage: BTreeMap<String, Option<StageFunctions>>,
    /// NLP functions by role (`f`, `grad_f`, `g`, `jac_g`).
    pub nlp: BTreeMap<String, Desc>,
}

/// The value, Jacobian and Hessian twins of one stage function.
#[derive(Debug, Deserialize)]
pub struct StageFunctions {
    /// Value.
    pub value: Desc,
    /// Dense Jacobian.
    pub jac: Desc,
    /// Dense weighted Hessian.
    pub hess: Desc,
}

/// One generated C function.
#[derive(Debug, Deserialize)]
pub struct Desc {
    /// C symbol name.
    pub name: String,
    /// Output description.
    pub output: Output,
}

/// Shape of a function's single output.
#[derive(Debug, Deserialize)]
pub struct Output {
    /// `[rows, cols]`.
    pub shape: [usize; 2],
}

/// The manifest, read once.
pub fn get() -> &'static Manifest {
    static M: OnceLock<Manifest> = OnceLock::new();
    M.get_or_init(|| {
        let text = std::fs::read_to_string(PATH).unwrap_or_else(|e| panic!("{PATH}: {e}"));
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{PATH}: {e}"))
    })
}

/// One spec of the manifest, panicking when it is absent.
pub fn spec(name: &str) -> &'static Spec {
    get()
        .specs
        .get(name)
        .unwrap_or_else(|| panic!("spec {name} is not in the manifest"))
}
