//! The checks can fail: spoiled copies of a twin (in temporary directories) are caught, and
//! the error says which function, at which point, by how much, or which instance and what.

use cross_validation::{
    check_derivatives, check_export, check_fixtures, CheckError, DerivativeCheck, FixtureCheck,
    Twin, TwinError,
};
use ocp_runtime::model::{FnInfo, ModelLayout, OcpModel, StageArgs, StageFn};
use problems::double_integrator::DiOurs;
use problems::unicycle::UniOurs;
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The twin copied by every test.
const NAME: &str = "di_ours";

/// A temporary copy of the twin of [`NAME`], removed when dropped.
struct Copy {
    dir: PathBuf,
}

impl Copy {
    /// Copies the manifest, the export and the C code; the fixtures only with `fixtures`.
    fn new(tag: &str, fixtures: bool) -> Copy {
        let from = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../codegen/twins")
            .join(NAME);
        let dir = std::env::temp_dir().join(format!("xval-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut files = vec![
            "manifest.json".to_string(),
            "export.json".into(),
            format!("{NAME}.c"),
        ];
        if fixtures {
            files.push("fixtures.json".into());
        }
        for f in files {
            std::fs::copy(from.join(&f), dir.join(&f)).unwrap();
        }
        Copy { dir }
    }

    fn edit(&self, file: &str, f: impl FnOnce(String) -> String) {
        let path = self.dir.join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, f(text)).unwrap();
    }

    /// Makes C function `function` add `delta` to nonzero `index` of its output.
    fn spoil_c(&self, function: &str, index: usize, delta: f64) {
        self.edit(&format!("{NAME}.c"), |c| {
            let head = format!("CASADI_SYMBOL_EXPORT int {function}(const casadi_real** arg");
            let at = c.find(&head).unwrap_or_else(|| panic!("no {function}"));
            let body = at + c[at..].find('\n').unwrap() + 1;
            let end = body + c[body..].find('\n').unwrap();
            let call = c[body..end]
                .trim()
                .trim_start_matches("return ")
                .to_string();
            let spoiled =
                format!("  int rc = {call} if (res[0]) res[0][{index}] += {delta:e}; return rc;");
            format!("{}{spoiled}{}", &c[..body], &c[end..])
        });
    }

    /// Keeps the first `n` instances of the fixtures, after `f` has changed them.
    fn fixtures(&self, n: usize, f: impl FnOnce(&mut Vec<Value>)) {
        self.edit("fixtures.json", |text| {
            let mut v: Value = serde_json::from_str(&text).unwrap();
            let list = v["instances"].as_array_mut().unwrap();
            list.truncate(n);
            f(list);
            serde_json::to_string(&v).unwrap()
        });
    }
}

impl Drop for Copy {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

#[test]
fn a_tampered_export_is_stale() {
    let copy = Copy::new("stale", false);
    copy.edit("export.json", |t| {
        let mut lines: Vec<&str> = t.split('\n').collect();
        let changed = format!("{} ", lines[2]);
        lines[2] = &changed;
        lines.join("\n")
    });
    let twin = Twin::open(&copy.dir).unwrap();
    let err = check_export(&DiOurs, &twin).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, CheckError::Stale { line: 3, .. }), "{text}");
    assert!(text.contains("codegen/generate.py --export"), "{text}");
    assert!(text.contains(&copy.dir.display().to_string()), "{text}");
    // Every check refuses it before comparing anything.
    let err = check_derivatives(&DiOurs, &twin, &DerivativeCheck::default()).unwrap_err();
    assert!(matches!(err, CheckError::Stale { .. }), "{err}");
    // And so is the twin of another model.
    let other = Copy::new("other", false);
    let twin = Twin::open(&other.dir).unwrap();
    let err = check_export(&UniOurs, &twin).unwrap_err();
    assert!(matches!(err, CheckError::Stale { line: 4, .. }), "{err}");
}

/// DiOurs without its export, as a hand-written model would be.
struct HandWritten;

impl OcpModel for HandWritten {
    fn layout(&self) -> &'static ModelLayout {
        DiOurs.layout()
    }
    fn info(&self, f: StageFn) -> &'static FnInfo {
        DiOurs.info(f)
    }
    fn value(&self, f: StageFn, a: &StageArgs<'_>, out: &mut [f64]) {
        DiOurs.value(f, a, out)
    }
    fn jacobian(&self, f: StageFn, a: &StageArgs<'_>, out: &mut [f64]) {
        DiOurs.jacobian(f, a, out)
    }
    fn hessian(&self, f: StageFn, a: &StageArgs<'_>, w: &[f64], out: &mut [f64]) {
        DiOurs.hessian(f, a, w, out)
    }
}

#[test]
fn a_model_without_export_and_a_broken_twin_are_refused() {
    let copy = Copy::new("broken", false);
    let twin = Twin::open(&copy.dir).unwrap();
    let err = check_export(&HandWritten, &twin).unwrap_err();
    assert!(matches!(err, CheckError::NoExport { .. }), "{err}");
    // A directory without a twin, and C code that does not compile.
    let err = Twin::open(copy.dir.join("missing")).unwrap_err();
    assert!(matches!(err, TwinError::Io { .. }), "{err}");
    assert!(err.to_string().contains("manifest.json"), "{err}");
    copy.edit(&format!("{NAME}.c"), |c| format!("{c}\nthis is not C;\n"));
    let err = Twin::open(&copy.dir).unwrap_err();
    assert!(matches!(err, TwinError::Compile { .. }), "{err}");
    assert!(err.to_string().contains("di_ours.c"), "{err}");
}

#[test]
fn wrong_c_functions_are_reported_with_function_point_entry_and_amount() {
    let copy = Copy::new("wrong-c", false);
    // The first state of the dynamics off by 1e-6; a stage cost Hessian entry (row 5 = ay,
    // column 0 = px) that our pattern does not have; the first nonzero of the NLP Jacobian.
    copy.spoil_c("di_ours_dynamics", 0, 1e-6);
    copy.spoil_c("di_ours_stage_cost_hess", 5, 0.5);
    copy.spoil_c("di_ours_nlp_jac_g", 0, 1e-3);
    let twin = Twin::open(&copy.dir).unwrap();
    let check = DerivativeCheck {
        points: 10,
        nlp_points: 2,
        ..DerivativeCheck::default()
    };
    let err = check_derivatives(&DiOurs, &twin, &check).unwrap_err();
    println!("{err}");
    let CheckError::Derivatives(failure) = &err else {
        panic!("{err}")
    };
    let found: BTreeSet<(&str, &str)> = failure
        .report
        .mismatches()
        .map(|c| (c.function.as_str(), c.part.as_str()))
        .collect();
    let expected: BTreeSet<(&str, &str)> = [
        ("dynamics", "value"),
        ("dynamics", "value_jacobian value"),
        ("stage_cost", "hessian"),
        ("stage_cost", "hessian pattern"),
        ("nlp", "jac_g"),
    ]
    .into_iter()
    .collect();
    assert_eq!(found, expected, "{err}");
    let get = |f: &str, p: &str| {
        let c = failure
            .report
            .mismatches()
            .find(|c| c.function == f && c.part == p);
        c.unwrap().clone()
    };
    let dynamics = get("dynamics", "value");
    assert_eq!((dynamics.over, dynamics.evaluations), (10, 10));
    assert!(
        dynamics.max_error > 1e-7 && dynamics.max_error <= 1e-6 * 1.001,
        "{dynamics:?}"
    );
    for part in [
        "at point",
        "x=[",
        "u=[",
        "p=[",
        "o=[",
        "entry (0, 0): ours",
        ", twin ",
        "relative error",
    ] {
        assert!(dynamics.worst.contains(part), "{part}: {}", dynamics.worst);
    }
    let hessian = get("stage_cost", "hessian");
    assert!(
        hessian.worst.contains("w=[") && hessian.worst.contains("entry (5, 0): ours 0.0, twin"),
        "{}",
        hessian.worst
    );
    let pattern = get("stage_cost", "hessian pattern");
    assert!(
        pattern.worst.contains("entry (5, 0): twin")
            && pattern.worst.contains("outside our pattern"),
        "{}",
        pattern.worst
    );
    let jac = get("nlp", "jac_g");
    assert!(
        jac.worst.contains("at NLP point")
            && jac.worst.contains("entry (initial_state[0], x_0[px])"),
        "{}",
        jac.worst
    );
    let text = err.to_string();
    assert!(
        text.contains("function dynamics value: 10 entries beyond the tolerance over 10 points"),
        "{text}"
    );
}

#[test]
fn spoiled_fixtures_and_a_closed_gap_are_reported() {
    let copy = Copy::new("fixtures", true);
    // Instances 0, 2 and 3 are solved by IPOPT, 1 is infeasible. IPOPT's multipliers of
    // instance 0 doubled: its own solution fails the KKT check.
    copy.fixtures(4, |list| {
        assert_eq!(list[1]["status"], "Infeasible_Problem_Detected");
        for v in list[0]["lam_g"].as_array_mut().unwrap() {
            *v = Value::from(v.as_f64().unwrap() * 2.0);
        }
    });
    let twin = Twin::open(&copy.dir).unwrap();
    let check = FixtureCheck {
        known_gaps: vec![2],
        ..FixtureCheck::default()
    };
    let err = check_fixtures(&DiOurs, &twin, &check).unwrap_err();
    println!("{err}");
    let CheckError::Fixtures(rep) = &err else {
        panic!("{err}")
    };
    assert_eq!(
        (rep.instances, rep.agreed, rep.infeasible_agreed),
        (4, 3, 1),
        "{rep}"
    );
    assert_eq!(rep.failures.len(), 1, "{rep}");
    assert_eq!(rep.failures[0].id, 0);
    assert!(
        rep.failures[0]
            .what
            .contains("IPOPT's own solution fails the KKT check: stationarity"),
        "{rep}"
    );
    assert_eq!(rep.stale_gaps, vec![2], "{rep}");
    assert!(
        err.to_string()
            .contains("instance 2 is listed as a known gap but passes"),
        "{err}"
    );
}

#[test]
fn a_solver_that_falls_short_is_reported_unless_listed() {
    let copy = Copy::new("short", true);
    copy.fixtures(4, |_| ());
    let twin = Twin::open(&copy.dir).unwrap();
    let mut check = FixtureCheck::default();
    check.settings.max_iter = 1;
    let err = check_fixtures(&DiOurs, &twin, &check).unwrap_err();
    let CheckError::Fixtures(rep) = &err else {
        panic!("{err}")
    };
    let ids: Vec<usize> = rep.failures.iter().map(|f| f.id).collect();
    assert_eq!(ids, [0, 1, 2, 3], "{rep}");
    assert!(
        rep.failures[0]
            .what
            .contains("instance 0 (near): IPOPT Solve_Succeeded, ours MaxIterations"),
        "{rep}"
    );
    assert!(
        rep.failures[1]
            .what
            .contains("instance 1 (near): IPOPT Infeasible_Problem_Detected, ours MaxIterations"),
        "{rep}"
    );
    // Listed as known gaps, the same failures pass, and are still reported.
    check.known_gaps = ids;
    let rep = check_fixtures(&DiOurs, &twin, &check).unwrap();
    assert_eq!(rep.known_gaps.len(), 4);
    assert!(rep.to_string().contains("known gap: instance 3"), "{rep}");
}
