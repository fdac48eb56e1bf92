//! The IPOPT fixtures of `codegen/fixtures/<spec>.json`.

use serde::Deserialize;

/// Directory of the fixtures, from this crate's directory.
pub const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../codegen/fixtures");

/// One fixture file.
#[derive(Debug, Deserialize)]
pub struct Fixture {
    /// Spec name.
    pub spec: String,
    /// State dimension.
    pub nx: usize,
    /// Input dimension.
    pub nu: usize,
    /// Horizon.
    #[serde(rename = "N")]
    pub horizon: usize,
    /// Number of obstacles.
    #[serde(rename = "M")]
    pub obstacles: usize,
    /// NLP variable count.
    pub n: usize,
    /// NLP constraint count.
    pub m: usize,
    /// Parameter names, the order of every instance's `p`.
    pub param_names: Vec<String>,
    /// The initial guess IPOPT started from, in words.
    pub initial_guess: String,
    /// The sampled instances.
    pub instances: Vec<Instance>,
}

/// One sampled problem and IPOPT's answer.
#[derive(Debug, Deserialize)]
pub struct Instance {
    /// Index within the file.
    pub id: usize,
    /// Sampling class (`open`, `near`, `collision`, `inside`).
    pub category: String,
    /// Initial state.
    pub x_init: Vec<f64>,
    /// Global parameters in the order of `param_names`.
    pub p: Vec<f64>,
    /// `(N+1) x M x [ox, oy, orad]`.
    pub obstacles: Vec<Vec<[f64; 3]>>,
    /// IPOPT's return status.
    pub status: String,
    /// CasADi's success flag.
    pub success: bool,
    /// IPOPT's objective (when successful).
    pub objective: Option<f64>,
    /// IPOPT's primal solution in canonical order (when successful).
    pub z: Option<Vec<f64>>,
    /// IPOPT's inputs, `N x nu` (when successful).
    pub u: Option<Vec<Vec<f64>>>,
    /// IPOPT's constraint multipliers, CasADi's signs (when successful).
    pub lam_g: Option<Vec<f64>>,
    /// IPOPT's bound multipliers, CasADi's signs (when successful).
    pub lam_x: Option<Vec<f64>>,
}

impl Instance {
    /// The NLP parameter vector `P = [x_init, p, obstacles]` of the `S_nlp_*` functions.
    pub fn nlp_params(&self) -> Vec<f64> {
        let mut v = self.x_init.clone();
        v.extend_from_slice(&self.p);
        v.extend(self.obstacles.iter().flatten().flatten());
        v
    }
}

/// Reads `codegen/fixtures/<spec>.json`, checking its header against itself.
pub fn load(spec: &str) -> Fixture {
    let path = format!("{DIR}/{spec}.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let f: Fixture = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert_eq!(f.spec, spec, "{path}: spec name");
    for i in &f.instances {
        assert_eq!(i.x_init.len(), f.nx, "{path}: instance {} x_init", i.id);
        assert_eq!(
            i.p.len(),
            f.param_names.len(),
            "{path}: instance {} p",
            i.id
        );
        assert_eq!(
            i.obstacles.len(),
            f.horizon + 1,
            "{path}: instance {} stages",
            i.id
        );
        assert!(
            i.obstacles.iter().all(|s| s.len() == f.obstacles),
            "{path}: instance {}",
            i.id
        );
    }
    f
}
