//! The parts of a twin's `manifest.json` (schema `ocp-twin` version 1) that the checks read,
//! and their consistency.

use crate::error::TwinError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The schema name of a manifest.
pub(crate) const SCHEMA: &str = "ocp-twin";
/// The schema version this crate reads.
pub(crate) const VERSION: u32 = 1;

#[derive(Debug, Deserialize)]
pub(crate) struct Manifest {
    pub schema: String,
    pub version: u32,
    pub name: String,
    pub model: String,
    pub c_file: String,
    pub nx: usize,
    pub nu: usize,
    pub np: usize,
    pub ns: usize,
    pub no: usize,
    pub horizon: usize,
    #[serde(rename = "M")]
    pub obstacles: usize,
    pub n: usize,
    pub m: usize,
    #[serde(rename = "nP")]
    pub n_params: usize,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub param_names: Vec<String>,
    pub stage_params: Vec<String>,
    pub obstacle_fields: Vec<String>,
    #[serde(rename = "P_layout")]
    pub p_layout: PLayout,
    pub variables: Vec<Block>,
    pub n_slack: usize,
    pub slack_offset: Option<usize>,
    pub variable_bounds: VariableBounds,
    pub constraints: Constraints,
    pub functions: Functions,
    pub check_ranges: CheckRanges,
}

/// Index ranges of `P = [x_init, p, s_0..s_N, o_0^0..o_N^{M-1}]`.
#[derive(Debug, Deserialize)]
pub(crate) struct PLayout {
    pub x_init: [usize; 2],
    pub p: [usize; 2],
    pub stage_params: [usize; 2],
    pub obstacles: [usize; 2],
}

/// A named half-open index range (variables or constraint rows).
#[derive(Debug, Deserialize)]
pub(crate) struct Block {
    pub name: String,
    pub start: usize,
    pub end: usize,
}

#[derive(Debug, Deserialize)]
pub(crate) struct VariableBounds {
    pub lower: Vec<Option<BoundValue>>,
    pub upper: Vec<Option<BoundValue>>,
}

/// A bound: a constant or `scale * p[index]`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(crate) enum BoundValue {
    Const {
        #[serde(rename = "const")]
        value: f64,
    },
    Param {
        #[allow(dead_code)]
        param: String,
        index: usize,
        scale: f64,
    },
}

impl BoundValue {
    /// The bound for global parameters `p` (checked to have more than `index` entries).
    pub fn value(&self, p: &[f64]) -> f64 {
        match self {
            BoundValue::Const { value } => *value,
            BoundValue::Param { index, scale, .. } => {
                scale * p.get(*index).copied().unwrap_or(f64::NAN)
            }
        }
    }
}

#[derive(Debug, Deserialize)]
pub(crate) struct Constraints {
    pub blocks: Vec<Block>,
    pub kinds: Vec<String>,
}

#[derive(Debug, Deserialize)]
pub(crate) struct Functions {
    pub stage: BTreeMap<String, StageFunctions>,
    pub nlp: NlpFunctions,
}

#[derive(Debug, Deserialize)]
pub(crate) struct StageFunctions {
    pub value: Desc,
    pub jac: Desc,
    pub hess: Desc,
}

#[derive(Debug, Deserialize)]
pub(crate) struct NlpFunctions {
    pub f: Desc,
    pub grad_f: Desc,
    pub g: Desc,
    pub jac_g: Desc,
    pub hess_l: Desc,
}

/// One C function: its name, inputs and output.
#[derive(Debug, Deserialize)]
pub(crate) struct Desc {
    pub name: String,
    pub inputs: Vec<Input>,
    pub output: Output,
}

#[derive(Debug, Deserialize)]
pub(crate) struct Input {
    #[allow(dead_code)]
    pub name: String,
    pub size: usize,
}

#[derive(Debug, Deserialize)]
pub(crate) struct Output {
    pub shape: [usize; 2],
}

/// Per leaf kind, a `[lo, hi]` range per component, for the random points of the derivative
/// checks (`codegen/sampling.py`, `Sampler.check_ranges`).
#[derive(Clone, Debug, Deserialize)]
pub struct CheckRanges {
    /// Per state.
    pub x: Vec<[f64; 2]>,
    /// Per input.
    pub u: Vec<[f64; 2]>,
    /// Per global parameter.
    pub p: Vec<[f64; 2]>,
    /// Per stage parameter.
    pub s: Vec<[f64; 2]>,
    /// Per obstacle field.
    pub o: Vec<[f64; 2]>,
}

impl Manifest {
    /// Reads and checks `path`.
    pub fn read(path: &Path) -> Result<Manifest, TwinError> {
        let text = std::fs::read_to_string(path).map_err(|source| TwinError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let m: Manifest = serde_json::from_str(&text).map_err(|source| TwinError::Json {
            path: path.to_path_buf(),
            source,
        })?;
        m.validate().map_err(|reason| TwinError::Format {
            path: path.to_path_buf(),
            reason,
        })?;
        Ok(m)
    }

    /// The first inconsistency of the manifest, if any.
    fn validate(&self) -> Result<(), String> {
        if self.schema != SCHEMA || self.version != VERSION {
            return Err(format!(
                "schema {:?} version {}, this crate reads {SCHEMA:?} version {VERSION}",
                self.schema, self.version
            ));
        }
        let lists = [
            ("states", self.states.len(), self.nx),
            ("inputs", self.inputs.len(), self.nu),
            ("param_names", self.param_names.len(), self.np),
            ("stage_params", self.stage_params.len(), self.ns),
            ("obstacle_fields", self.obstacle_fields.len(), self.no),
            ("check_ranges.x", self.check_ranges.x.len(), self.nx),
            ("check_ranges.u", self.check_ranges.u.len(), self.nu),
            ("check_ranges.p", self.check_ranges.p.len(), self.np),
            ("check_ranges.s", self.check_ranges.s.len(), self.ns),
            ("check_ranges.o", self.check_ranges.o.len(), self.no),
            (
                "variable_bounds.lower",
                self.variable_bounds.lower.len(),
                self.n,
            ),
            (
                "variable_bounds.upper",
                self.variable_bounds.upper.len(),
                self.n,
            ),
            ("constraints.kinds", self.constraints.kinds.len(), self.m),
        ];
        for (what, got, want) in lists {
            if got != want {
                return Err(format!("{what} has {got} entries, the sizes say {want}"));
            }
        }
        let (nx, nxu, n_stage) = (self.nx, self.nx + self.nu, self.horizon + 1);
        let slack_offset = self.horizon * nxu + nx;
        if self.n != slack_offset + self.n_slack {
            return Err(format!(
                "n = {} is not N (nx + nu) + nx + n_slack = {}",
                self.n,
                slack_offset + self.n_slack
            ));
        }
        if self.n_slack > 0 && self.slack_offset != Some(slack_offset) {
            return Err(format!(
                "slack_offset {:?}, expected {slack_offset}",
                self.slack_offset
            ));
        }
        let p = &self.p_layout;
        let ends = [
            ("x_init", p.x_init, 0, nx),
            ("p", p.p, nx, nx + self.np),
            (
                "stage_params",
                p.stage_params,
                nx + self.np,
                nx + self.np + n_stage * self.ns,
            ),
            (
                "obstacles",
                p.obstacles,
                nx + self.np + n_stage * self.ns,
                self.n_params,
            ),
        ];
        for (what, got, a, b) in ends {
            if got != [a, b] {
                return Err(format!("P_layout.{what} is {got:?}, expected [{a}, {b}]"));
            }
        }
        let np_want = nx + self.np + n_stage * (self.ns + self.obstacles * self.no);
        if self.n_params != np_want {
            return Err(format!("nP = {}, expected {np_want}", self.n_params));
        }
        for (kind, ranges) in [
            ("x", &self.check_ranges.x),
            ("u", &self.check_ranges.u),
            ("p", &self.check_ranges.p),
            ("s", &self.check_ranges.s),
            ("o", &self.check_ranges.o),
        ] {
            for (i, [lo, hi]) in ranges.iter().enumerate() {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(format!("check_ranges.{kind}[{i}] = [{lo}, {hi}]"));
                }
            }
        }
        for (j, b) in self
            .variable_bounds
            .lower
            .iter()
            .chain(&self.variable_bounds.upper)
            .enumerate()
        {
            if let Some(BoundValue::Param { index, .. }) = b {
                if *index >= self.np {
                    return Err(format!(
                        "bound {} reads parameter {index} of {}",
                        j % self.n.max(1),
                        self.np
                    ));
                }
            }
        }
        if let Some(k) = self
            .constraints
            .kinds
            .iter()
            .find(|k| *k != "eq" && *k != "ineq")
        {
            return Err(format!(
                "constraint kind {k:?} (expected \"eq\" or \"ineq\")"
            ));
        }
        Ok(())
    }

    /// The name of variable `j`: `x_3[vy]`, `u_0[ax]`, `zeta[7]`.
    pub fn variable_name(&self, j: usize) -> String {
        let Some(b) = self.variables.iter().find(|b| b.start <= j && j < b.end) else {
            return format!("z[{j}]");
        };
        let i = j - b.start;
        let names = match b.name.chars().next() {
            Some('x') if b.name != "x" => &self.states,
            Some('u') => &self.inputs,
            _ => return format!("{}[{i}]", b.name),
        };
        match names.get(i) {
            Some(n) => format!("{}[{n}]", b.name),
            None => format!("{}[{i}]", b.name),
        }
    }

    /// The name of constraint row `r`: `dynamics[12]`.
    pub fn row_name(&self, r: usize) -> String {
        match self
            .constraints
            .blocks
            .iter()
            .find(|b| b.start <= r && r < b.end)
        {
            Some(b) => format!("{}[{}]", b.name, r - b.start),
            None => format!("row {r}"),
        }
    }
}
