//! The SQP runtime against the IPOPT fixtures of every model of `problems::exports::MODELS`
//! (`codegen/twins/<name>/fixtures.json`), through the public API only: [`check_fixtures`]
//! with its default settings and the known gaps of `data/known_sqp_gaps.txt`.
//!
//! Runs without the test harness so that the per-model summary is always printed.

use cross_validation::{check_fixtures, CheckError, FixtureCheck, FixtureReport, Twin};
use ocp_runtime::OcpModel;
use problems::exports::{visit, Visit, MODELS};
use std::path::Path;

/// Instances on which the SQP is known not to reach IPOPT's outcome yet, as `model id` lines.
///
/// Every other instance must pass; a listed instance that now passes fails the check, so the
/// list can only shrink and always says exactly where the solver falls short.
const KNOWN_GAPS: &str = include_str!("data/known_sqp_gaps.txt");

/// The known gaps, as `(model, id)`; a line that is not a comment must name a model and an id.
fn known_gaps() -> Vec<(String, usize)> {
    KNOWN_GAPS
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let mut w = l.split_whitespace();
            let model = w.next().unwrap_or_default().to_string();
            let id = w.next().and_then(|i| i.parse().ok());
            let id = id.unwrap_or_else(|| panic!("known_sqp_gaps.txt: {l:?} is not `model id`"));
            assert!(
                MODELS.iter().any(|(n, _)| *n == model),
                "known_sqp_gaps.txt: {model} is not a model"
            );
            (model, id)
        })
        .collect()
}

/// Opens a model's twin and checks its fixtures.
struct Run {
    gaps: Vec<usize>,
}

impl Visit for Run {
    type Out = Result<FixtureReport, CheckError>;
    fn visit<M: OcpModel + Default + Send + Sync + 'static>(self, name: &str) -> Self::Out {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../codegen/twins")
            .join(name);
        let twin = Twin::open(dir)?;
        let check = FixtureCheck {
            known_gaps: self.gaps,
            ..FixtureCheck::default()
        };
        check_fixtures(&M::default(), &twin, &check)
    }
}

fn main() {
    let gaps = known_gaps();
    let mut reports = Vec::new();
    let mut failed = Vec::new();
    for (name, _) in MODELS {
        let mine = gaps.iter().filter(|g| g.0 == name).map(|g| g.1).collect();
        match visit(name, Run { gaps: mine }).unwrap_or_else(|| panic!("{name}: no model")) {
            Ok(r) => {
                println!("{}", r.summary_line());
                reports.push(r);
            }
            Err(CheckError::Fixtures(r)) => {
                println!("{}", r.summary_line());
                failed.push(name);
                reports.push(*r);
            }
            Err(e) => {
                println!("{name}: {e}");
                failed.push(name);
            }
        }
    }
    println!("\nsummary");
    for r in &reports {
        print!("{r}");
    }
    let total: usize = reports.iter().map(|r| r.instances).sum();
    let known: usize = reports.iter().map(|r| r.known_gaps.len()).sum();
    println!(
        "{total} instances; known gaps (listed in tests/tests/data/known_sqp_gaps.txt): {known}"
    );
    println!(
        "fixtures: {} passed, {} failed",
        MODELS.len() - failed.len(),
        failed.len()
    );
    if !failed.is_empty() {
        eprintln!("models that failed: {}", failed.join(", "));
        std::process::exit(1);
    }
}
