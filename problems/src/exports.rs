//! The spec exports of every model in the workspace (schema v1 of `codegen/README.md`), and
//! their committed copies in `codegen/exports/`.
//!
//! `cargo run -p problems --bin export-specs -- codegen/exports` writes one `<name>.json` per
//! model of [`MODELS`]; the test of this module fails when a committed file differs from the
//! model's `SPEC_JSON`.

use crate::double_integrator::{DiMpcDc, DiMpcDcbf, DiOurs, DiScmpcCbf};
use crate::examples::{bicycle::Bicycle, cart_pole::CartPole, point_mass_3d::PointMass3d};
use crate::unicycle::{UniMpcDc, UniMpcDcbf, UniOurs, UniScmpcCbf};
use ocp_runtime::OcpModel;
use std::io;
use std::path::{Path, PathBuf};

/// A model usable from any thread.
pub type Model = &'static (dyn OcpModel + Sync);

/// Declares [`MODELS`] and [`visit`] from one list, so that the two cannot disagree.
macro_rules! models {
    ($($name:literal => $ty:ident),* $(,)?) => {
        /// Every model as `(export name, model)`: the paper's eight specs under their manifest
        /// names (`codegen/README.md`), then the three examples under their example names.
        pub static MODELS: [(&str, Model); [$($name),*].len()] = [$(($name, &$ty)),*];

        /// Calls `v` with the concrete type of model `name` of [`MODELS`]; `None` for a name
        /// that is not there.
        pub fn visit<V: Visit>(name: &str, v: V) -> Option<V::Out> {
            match name {
                $($name => Some(v.visit::<$ty>(name)),)*
                _ => None,
            }
        }
    };
}

/// Something to do with the concrete type of a model of [`MODELS`] (build an `OcpSolver` for
/// it, check it against its twin), see [`visit`].
pub trait Visit {
    /// What the visit returns.
    type Out;
    /// Called with the model type of the model named `name`.
    fn visit<M: OcpModel + Default + Send + Sync + 'static>(self, name: &str) -> Self::Out;
}

models! {
    "di_dc" => DiMpcDc,
    "di_dcbf" => DiMpcDcbf,
    "di_scmpc" => DiScmpcCbf,
    "di_ours" => DiOurs,
    "uni_dc" => UniMpcDc,
    "uni_dcbf" => UniMpcDcbf,
    "uni_scmpc" => UniScmpcCbf,
    "uni_ours" => UniOurs,
    "point_mass_3d" => PointMass3d,
    "bicycle" => Bicycle,
    "cart_pole" => CartPole,
}

/// The command that rewrites the committed exports, for messages.
pub const COMMAND: &str = "cargo run -p problems --bin export-specs -- codegen/exports";

/// The export of `model`, or an error naming the model when it has none (a hand-written
/// model).
pub fn export(name: &str, model: Model) -> io::Result<&'static str> {
    model.spec_json().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("model {name} has no spec export"),
        )
    })
}

/// The file of export `name` in `dir`.
pub fn path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.json"))
}

/// Writes `<dir>/<name>.json` for every model of [`MODELS`] (creating `dir`) and returns the
/// paths written.
pub fn write_all(dir: &Path) -> io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    for (name, model) in MODELS {
        let file = path(dir, name);
        std::fs::write(&file, export(name, model)?)?;
        written.push(file);
    }
    Ok(written)
}

/// The models whose file in `dir` is missing or differs from their export, each with the
/// reason.
pub fn stale(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for (name, model) in MODELS {
        let file = path(dir, name);
        let reason = match (std::fs::read_to_string(&file), export(name, model)) {
            (_, Err(e)) => Some(e.to_string()),
            (Err(e), _) => Some(format!("{}: {e}", file.display())),
            (Ok(text), Ok(json)) if text != json => {
                Some(format!("{} differs from the model", file.display()))
            }
            _ => None,
        };
        out.extend(reason);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The registry's models under their export names: `registry::spec_name` and [`MODELS`]
    /// name each paper spec alike.
    #[test]
    fn the_registry_names_each_paper_spec_as_its_export() {
        use crate::registry::{self, Kind, ModelOp, Robot};
        struct Json;
        impl ModelOp for Json {
            type Output = Option<&'static str>;
            fn apply<M: OcpModel + Default + Send + 'static>(self, m: M) -> Self::Output {
                m.spec_json()
            }
        }
        for robot in [Robot::DoubleIntegrator, Robot::Unicycle] {
            for kind in Kind::ALL {
                let name = registry::spec_name(robot, kind);
                let model = MODELS.iter().find(|(n, _)| *n == name).map(|m| m.1);
                let model = model.unwrap_or_else(|| panic!("no export named {name}"));
                assert_eq!(
                    registry::with_model(robot, kind, Json),
                    model.spec_json(),
                    "{name}"
                );
            }
        }
    }

    /// `visit` hands over the type of each model of `MODELS` under its name, and nothing else.
    #[test]
    fn visit_hands_over_the_type_of_each_model() {
        struct Name;
        impl Visit for Name {
            type Out = &'static str;
            fn visit<M: OcpModel + Default + Send + Sync + 'static>(self, _: &str) -> Self::Out {
                M::default().layout().name
            }
        }
        for (name, model) in MODELS {
            assert_eq!(visit(name, Name), Some(model.layout().name), "{name}");
        }
        assert_eq!(visit("no_such_model", Name), None);
    }

    #[test]
    fn committed_exports_are_current() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../codegen/exports");
        let stale = stale(&dir);
        assert!(
            stale.is_empty(),
            "stale spec exports (rerun `{COMMAND}` from the workspace root):\n{}",
            stale.join("\n")
        );
    }

    #[test]
    fn a_written_folder_is_current_until_a_file_changes() {
        let dir = std::env::temp_dir().join(format!("ocp-exports-{}", std::process::id()));
        let files = write_all(&dir).expect("write");
        assert_eq!(files.len(), MODELS.len());
        assert_eq!(stale(&dir), Vec::<String>::new());
        std::fs::write(&files[3], "{}").expect("spoil");
        std::fs::remove_file(&files[5]).expect("remove");
        let stale = stale(&dir);
        std::fs::remove_dir_all(&dir).expect("clean up");
        assert_eq!(stale.len(), 2, "{stale:?}");
        assert!(stale[0].contains("di_ours.json differs"), "{}", stale[0]);
        assert!(stale[1].contains("uni_dcbf.json"), "{}", stale[1]);
    }

    #[test]
    fn names_are_unique_and_exports_name_their_model() {
        for (k, (name, model)) in MODELS.iter().enumerate() {
            assert!(MODELS[..k].iter().all(|(n, _)| n != name), "{name} twice");
            let json = export(name, *model).expect("export");
            let head = format!("\"name\": \"{}\"", model.layout().name);
            assert!(json.contains(&head), "{name}: no {head}");
        }
    }
}
