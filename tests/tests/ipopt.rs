//! The SQP runtime against the IPOPT fixtures of every model of `problems::exports::MODELS`
//! (`codegen/twins/<name>/fixtures.json`), through the public API only: [`check_fixtures`]
//! with its default settings (the cart-pole with a larger iteration limit, [`iteration_limit`])
//! and the known gaps of `data/known_sqp_gaps.txt`.
//!
//! Runs without the test harness so that the per-model summary is always printed.
//! `IPOPT_CHECK_MULTISTART=off` (or `infeasible`) runs the same check with that multistart
//! mode instead of the check's `failure`, to count what the restarts are worth
//! (`docs/validation.md`); the known gaps then no longer hold. Every model is checked with each
//! QP backend, Clarabel then the structured one; `IPOPT_CHECK_BACKEND=clarabel` (or
//! `structured`) checks with that one only.

use cross_validation::{
    check_fixtures, CheckError, FixtureCheck, FixtureReport, SolverBackend, Twin,
};
use ocp_runtime::{Multistart, OcpModel};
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

/// The SQP iteration limit per start for model `name`: the check's default 200, but 1000 for
/// the cart-pole, whose swing-ups from a random state take up to several hundred iterations
/// (11 of its 60 instances stop at 200, six of them already at IPOPT's objective to 8 digits).
fn iteration_limit(name: &str) -> usize {
    match name {
        "cart_pole" => 1000,
        _ => FixtureCheck::settings().max_iter,
    }
}

/// The multistart mode of `IPOPT_CHECK_MULTISTART`, if set.
fn multistart_override() -> Option<Multistart> {
    let v = std::env::var("IPOPT_CHECK_MULTISTART").ok()?;
    Some(match v.as_str() {
        "off" => Multistart::Off,
        "infeasible" => Multistart::Infeasible,
        "failure" => Multistart::Failure,
        other => panic!("IPOPT_CHECK_MULTISTART must be off, infeasible or failure, not {other:?}"),
    })
}

/// The QP backends to check: `IPOPT_CHECK_BACKEND` (`clarabel` or `structured`), else both.
fn backends() -> Vec<SolverBackend> {
    match std::env::var("IPOPT_CHECK_BACKEND").as_deref() {
        Err(_) => vec![SolverBackend::Clarabel, SolverBackend::Structured],
        Ok("clarabel") => vec![SolverBackend::Clarabel],
        Ok("structured") => vec![SolverBackend::Structured],
        Ok(other) => panic!("IPOPT_CHECK_BACKEND must be clarabel or structured, not {other:?}"),
    }
}

/// Opens a model's twin and checks its fixtures with one QP backend.
struct Run {
    gaps: Vec<usize>,
    backend: SolverBackend,
}

impl Visit for Run {
    type Out = Result<FixtureReport, CheckError>;
    fn visit<M: OcpModel + Default + Send + Sync + 'static>(self, name: &str) -> Self::Out {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../codegen/twins")
            .join(name);
        let twin = Twin::open(dir)?;
        let mut check = FixtureCheck {
            known_gaps: self.gaps,
            backend: self.backend,
            ..FixtureCheck::default()
        };
        check.settings.max_iter = iteration_limit(name);
        if let Some(mode) = multistart_override() {
            check.settings.multistart = mode;
        }
        check_fixtures(&M::default(), &twin, &check)
    }
}

fn main() {
    let mut failed = Vec::new();
    for backend in backends() {
        println!("QP backend: {backend:?}");
        failed.extend(
            check_all(backend)
                .into_iter()
                .map(|m| format!("{m} ({backend:?})")),
        );
    }
    if !failed.is_empty() {
        eprintln!("models that failed: {}", failed.join(", "));
        std::process::exit(1);
    }
}

/// Checks every model with `backend`, prints the reports, and returns the models that failed.
fn check_all(backend: SolverBackend) -> Vec<&'static str> {
    let gaps = known_gaps();
    let mut reports = Vec::new();
    let mut failed = Vec::new();
    for (name, _) in MODELS {
        let mine = gaps.iter().filter(|g| g.0 == name).map(|g| g.1).collect();
        let run = Run {
            gaps: mine,
            backend,
        };
        match visit(name, run).unwrap_or_else(|| panic!("{name}: no model")) {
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
    println!("\nsummary ({backend:?})");
    for r in &reports {
        print!("{r}");
    }
    let total: usize = reports.iter().map(|r| r.instances).sum();
    let known: usize = reports.iter().map(|r| r.known_gaps.len()).sum();
    println!(
        "{total} instances; known gaps (listed in tests/tests/data/known_sqp_gaps.txt): {known}"
    );
    println!(
        "fixtures ({backend:?}): {} passed, {} failed",
        MODELS.len() - failed.len(),
        failed.len()
    );
    failed
}
