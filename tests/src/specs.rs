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
