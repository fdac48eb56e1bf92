//! Every model of `problems::exports::MODELS` against its twin in `codegen/twins/<name>/`,
//! through the public API only: the twin is current ([`check_export`]) and the model's stage
//! functions and whole NLP give the twin's values and derivatives ([`check_derivatives`]).

use cross_validation::{check_derivatives, check_export, CheckError, DerivativeCheck, Twin};
use problems::exports::MODELS;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

fn twins() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../codegen/twins")
}

/// Every model checked with 1000 stage points and 20 NLP points; the models are shared among
/// the cores.
#[test]
fn every_model_has_the_derivatives_of_its_twin() {
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|sc| {
        for _ in 0..workers {
            sc.spawn(|| {
                while let Some((k, (name, model))) = MODELS
                    .iter()
                    .enumerate()
                    .nth(next.fetch_add(1, Ordering::Relaxed))
                {
                    let check = DerivativeCheck {
                        seed: 1 + k as u64,
                        ..DerivativeCheck::default()
                    };
                    let result = Twin::open(twins().join(name))
                        .map_err(CheckError::from)
                        .and_then(|twin| check_derivatives(*model, &twin, &check));
                    results.lock().unwrap().push((k, *name, result));
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap();
    results.sort_by_key(|r| r.0);
    let mut failed = Vec::new();
    for (_, name, r) in results {
        match r {
            Ok(report) => {
                assert!(report.max_error() <= 1e-10, "{name}");
                print!("{report}");
            }
            Err(e) => failed.push(format!("{name}: {e}")),
        }
    }
    assert!(failed.is_empty(), "\n{}", failed.join("\n"));
}

/// Every twin directory belongs to a model, every model has one, and each is current.
#[test]
fn every_twin_is_a_current_twin_of_a_model() {
    let dirs: BTreeSet<String> = std::fs::read_dir(twins())
        .expect("codegen/twins")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    let models: BTreeSet<String> = MODELS.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(dirs, models, "twin directories and models");
    for (name, model) in MODELS {
        let twin = Twin::open(twins().join(name)).unwrap();
        assert_eq!(twin.name(), name);
        assert_eq!(twin.model_name(), model.layout().name);
        check_export(model, &twin).unwrap();
    }
}
