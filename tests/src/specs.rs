//! The eight specs of `problems` under their manifest names.

use ocp_runtime::model::OcpModel;
use problems::double_integrator::{DiMpcDc, DiMpcDcbf, DiOurs, DiScmpcCbf};
use problems::unicycle::{UniMpcDc, UniMpcDcbf, UniOurs, UniScmpcCbf};

/// A spec model usable from any thread.
pub type Model = &'static (dyn OcpModel + Sync);

/// Every spec as `(manifest name, model)`, in the order of `docs/controllers.md`.
pub static ALL: [(&str, Model); 8] = [
    ("di_dc", &DiMpcDc),
    ("di_dcbf", &DiMpcDcbf),
    ("di_scmpc", &DiScmpcCbf),
    ("di_ours", &DiOurs),
    ("uni_dc", &UniMpcDc),
    ("uni_dcbf", &UniMpcDcbf),
    ("uni_scmpc", &UniScmpcCbf),
    ("uni_ours", &UniOurs),
];

/// The model of spec `name`, panicking when there is none.
pub fn model(name: &str) -> Model {
    ALL.iter()
        .find(|(n, _)| *n == name)
        .map(|(_, m)| *m)
        .unwrap_or_else(|| panic!("unknown spec {name}"))
}

/// Something to do with a spec's concrete model type (e.g. build an `OcpSolver` for it).
pub trait Visit {
    /// What the visit returns.
    type Out;
    /// Called with the model type of the spec.
    fn visit<M: OcpModel + Default + Send + 'static>(self, spec: &str) -> Self::Out;
}

/// Calls `v` with the model type of spec `name`, panicking when there is none.
pub fn dispatch<V: Visit>(name: &str, v: V) -> V::Out {
    match name {
        "di_dc" => v.visit::<DiMpcDc>(name),
        "di_dcbf" => v.visit::<DiMpcDcbf>(name),
        "di_scmpc" => v.visit::<DiScmpcCbf>(name),
        "di_ours" => v.visit::<DiOurs>(name),
        "uni_dc" => v.visit::<UniMpcDc>(name),
        "uni_dcbf" => v.visit::<UniMpcDcbf>(name),
        "uni_scmpc" => v.visit::<UniScmpcCbf>(name),
        "uni_ours" => v.visit::<UniOurs>(name),
        _ => panic!("unknown spec {name}"),
    }
}
