//! The macro-generated stage functions of every spec against their CasADi C twins: values,
//! Jacobians and weighted Hessians at random points, and the completeness of the sparsity
//! patterns.

use cross_validation::casadi::Function;
use cross_validation::compare::{contains, pattern_problem, rel_err, scatter, Worst};
use cross_validation::{manifest, sample, specs};
use ocp_runtime::model::{OcpModel, StageArgs, StageFn};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::collections::{BTreeMap, BTreeSet};

/// Random points per spec.
const POINTS: usize = 1000;
/// Relative tolerance `|a - b| <= TOL * max(1, |b|)`.
const TOL: f64 = 1e-10;

/// One stage function and its three C twins.
struct Twin {
    name: String,
    f: StageFn,
    barrier: bool,
    value: Function,
    jac: Function,
    hess: Function,
}

/// The stage function a manifest name stands for.
fn stage_fn(name: &str, barriers: usize) -> StageFn {
    match name {
        "dynamics" => StageFn::Dynamics,
        "stage_cost" => StageFn::StageCost,
        "terminal_cost" => StageFn::TerminalCost,
        "path" => StageFn::Path,
        "state_path" => StageFn::StatePath,
        "barrier" => {
            assert_eq!(barriers, 1, "the manifest has one barrier per spec");
            StageFn::Barrier(0)
        }
        _ => panic!("unknown stage function {name} in the manifest"),
    }
}

/// Pairs every macro function with its twin, checking that neither side has one the other lacks.
fn twins(spec: &str, model: &dyn OcpModel) -> Vec<Twin> {
    let m = manifest::spec(spec);
    let l = model.layout();
    let n = l.nx() + l.nu();
    let mut out = Vec::new();
    let mut seen = Vec::new();
    for (name, fns) in &m.functions.stage {
        let f = stage_fn(name, l.barriers.len());
        let info = model.info(f);
        seen.push(f);
        let Some(fns) = fns else {
            assert_eq!(
                info.outputs, 0,
                "{spec}: {name} has no twin but {} outputs",
                info.outputs
            );
            continue;
        };
        let shape = |d: &manifest::Desc| d.output.shape;
        assert_eq!(
            shape(&fns.value),
            [info.outputs, 1],
            "{spec}: {name} outputs"
        );
        assert_eq!(
            shape(&fns.jac),
            [info.outputs, n],
            "{spec}: {name} Jacobian shape"
        );
        assert_eq!(shape(&fns.hess), [n, n], "{spec}: {name} Hessian shape");
        assert_eq!(
            info.jacobian.nrows, info.outputs,
            "{spec}: {name} Jacobian rows"
        );
        assert_eq!(info.jacobian.ncols, n, "{spec}: {name} Jacobian columns");
        assert_eq!(
            (info.hessian.nrows, info.hessian.ncols),
            (n, n),
            "{spec}: {name}"
        );
        if let Some(p) = pattern_problem(&info.jacobian, false) {
            panic!("{spec}: {name} Jacobian pattern: {p}");
        }
        if let Some(p) = pattern_problem(&info.hessian, true) {
            panic!("{spec}: {name} Hessian pattern: {p}");
        }
        out.push(Twin {
            name: name.clone(),
            f,
            barrier: matches!(f, StageFn::Barrier(_)),
            value: Function::get(&fns.value.name),
            jac: Function::get(&fns.jac.name),
            hess: Function::get(&fns.hess.name),
        });
    }
    let all = [
        StageFn::Dynamics,
        StageFn::StageCost,
        StageFn::TerminalCost,
        StageFn::Path,
    ];
    let barriers = (0..l.barriers.len()).map(StageFn::Barrier);
    for f in all.into_iter().chain([StageFn::StatePath]).chain(barriers) {
        let outputs = model.info(f).outputs;
        assert!(
            outputs == 0 || seen.contains(&f),
            "{spec}: {f:?} ({outputs} outputs) has no twin"
        );
    }
    out
}

/// Maps values given in the order `from` to the order `to`, by name.
fn by_name(values: &[f64], from: &[&str], to: &[String]) -> Vec<f64> {
    to.iter()
        .map(|name| {
            let i = from.iter().position(|f| f == name);
            values[i.unwrap_or_else(|| panic!("{name} is not among {from:?}"))]
        })
        .collect()
}

/// Largest errors of one spec, by (function, quantity), and the entries missing from patterns.
#[derive(Default)]
struct Report {
    worst: BTreeMap<(String, &'static str), Worst>,
    missing: BTreeSet<String>,
    /// Index of the point being compared, for the messages.
    point: usize,
}

impl Report {
    /// Compares dense `ours` against dense `theirs` (column-major, `nrows` rows) over the entries
    /// selected by `keep(row, col)`, at the current point.
    fn dense(
        &mut self,
        t: &Twin,
        what: &'static str,
        ours: &[f64],
        theirs: &[f64],
        nrows: usize,
        keep: fn(usize, usize) -> bool,
    ) {
        let point = self.point;
        assert_eq!(ours.len(), theirs.len(), "{}: {what} size", t.name);
        let w = self.worst.entry((t.name.clone(), what)).or_default();
        for (k, (&a, &b)) in ours.iter().zip(theirs).enumerate() {
            let (r, c) = (k % nrows, k / nrows);
            if keep(r, c) {
                w.record(rel_err(a, b), || {
                    format!("point {point}, entry ({r}, {c}): {a:e} vs {b:e}")
                });
            }
        }
    }

    /// Records twin entries that are nonzero but outside our pattern.
    fn missing(
        &mut self,
        t: &Twin,
        what: &str,
        p: &ocp_runtime::model::Pattern,
        theirs: &[f64],
        keep: fn(usize, usize) -> bool,
    ) {
        for (k, &b) in theirs.iter().enumerate() {
            let (r, c) = (k % p.nrows, k / p.nrows);
            if b != 0.0 && keep(r, c) && !contains(p, r, c) {
                self.missing.insert(format!("{} {what} ({r}, {c})", t.name));
            }
        }
    }
}

fn all(_: usize, _: usize) -> bool {
    true
}

fn lower(r: usize, c: usize) -> bool {
    r >= c
}

/// Evaluates both sides of one twin at one point and records the errors.
fn compare(
    model: &dyn OcpModel,
    t: &mut Twin,
    a: &StageArgs<'_>,
    c_args: [&[f64]; 4],
    w: &[f64],
    point: usize,
    rep: &mut Report,
) {
    let info = model.info(t.f);
    let (no, n) = (info.outputs, info.jacobian.ncols);
    let (mut val, mut jac, mut hes) = (
        vec![0.0; no],
        vec![0.0; info.jacobian.nnz()],
        vec![0.0; info.hessian.nnz()],
    );
    let (mut cval, mut cjac, mut ches) = (vec![0.0; no], vec![0.0; no * n], vec![0.0; n * n]);
    model.value(t.f, a, &mut val);
    model.jacobian(t.f, a, &mut jac);
    model.hessian(t.f, a, &w[..no], &mut hes);
    t.value.eval(&c_args, &mut [&mut cval]);
    t.jac.eval(&c_args, &mut [&mut cjac]);
    let [x, u, p, o] = c_args;
    t.hess.eval(&[x, u, p, o, &w[..no]], &mut [&mut ches]);
    rep.point = point;
    rep.dense(t, "value", &val, &cval, no, all);
    rep.dense(
        t,
        "jacobian",
        &scatter(&info.jacobian, &jac),
        &cjac,
        no,
        all,
    );
    rep.dense(t, "hessian", &scatter(&info.hessian, &hes), &ches, n, lower);
    rep.missing(t, "jacobian", &info.jacobian, &cjac, all);
    rep.missing(t, "hessian", &info.hessian, &ches, lower);
    let (mut v2, mut j2) = (vec![0.0; no], vec![0.0; info.jacobian.nnz()]);
    model.value_jacobian(t.f, a, &mut v2, &mut j2);
    rep.dense(t, "value (value_jacobian)", &v2, &cval, no, all);
    rep.dense(
        t,
        "jacobian (value_jacobian)",
        &scatter(&info.jacobian, &j2),
        &cjac,
        no,
        all,
    );
}

/// Checks every stage function of one spec at [`POINTS`] random points.
fn check(spec: &str, seed: u64) {
    let model = specs::model(spec);
    let m = manifest::spec(spec);
    let l = model.layout();
    assert_eq!(
        l.params,
        m.param_names.as_slice(),
        "{spec}: parameter names and order"
    );
    assert_eq!(
        l.obstacle_fields,
        m.obstacle_fields.as_slice(),
        "{spec}: obstacle fields"
    );
    assert_eq!(
        (l.nx(), l.nu(), l.np()),
        (m.nx, m.nu, m.np),
        "{spec}: dimensions"
    );
    assert_eq!(
        (l.horizon, l.obstacles),
        (m.horizon, m.obstacles),
        "{spec}: horizon, M"
    );
    assert_eq!(l.ns(), 0, "{spec}: no stage parameters");
    let mut twins = twins(spec, model);
    let px = l.states.iter().position(|s| *s == "px").expect("state px");
    let py = l.states.iter().position(|s| *s == "py").expect("state py");
    let nw = twins
        .iter()
        .map(|t| model.info(t.f).outputs)
        .max()
        .unwrap_or(0);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut rep = Report::default();
    for point in 0..POINTS {
        let x = sample::draw(&mut rng, l.states, sample::variable_range);
        let u = sample::draw(&mut rng, l.inputs, sample::variable_range);
        let p = sample::draw(&mut rng, l.params, sample::param_range);
        let o = sample::obstacle(&mut rng, l.obstacle_fields, x[px], x[py]);
        let w: Vec<f64> = (0..nw).map(|_| rng.random_range(-10.0..=10.0)).collect();
        let cp = by_name(&p, l.params, &m.param_names);
        let co = by_name(&o, l.obstacle_fields, &m.obstacle_fields);
        for t in &mut twins {
            let ours_o: &[f64] = if t.barrier { &o } else { &[] };
            let a = StageArgs {
                x: &x,
                u: &u,
                p: &p,
                s: &[],
                o: ours_o,
            };
            compare(model, t, &a, [&x, &u, &cp, &co], &w, point, &mut rep);
        }
    }
    let mut bad = Vec::new();
    let mut lines: BTreeMap<&str, String> = BTreeMap::new();
    for ((name, what), w) in &rep.worst {
        let line = lines.entry(name).or_default();
        line.push_str(&format!("  {what} {:.2e}", w.err));
        if !(w.err <= TOL) {
            bad.push(format!("{name} {what}: {:.3e} at {}", w.err, w.at));
        }
    }
    let text: Vec<String> = lines
        .iter()
        .map(|(n, l)| format!("{spec} {n}:{l}"))
        .collect();
    println!(
        "max relative errors over {POINTS} points\n{}",
        text.join("\n")
    );
    bad.extend(
        rep.missing
            .iter()
            .map(|s| format!("nonzero outside the pattern: {s}")),
    );
    assert!(bad.is_empty(), "{spec}:\n  {}", bad.join("\n  "));
}

macro_rules! spec_tests {
    ($($test:ident => $spec:literal, $seed:literal;)*) => {
        $(#[test] fn $test() { check($spec, $seed); })*

        #[test]
        fn every_spec_of_the_manifest_is_checked() {
            let checked: BTreeSet<&str> = [$($spec),*].into_iter().collect();
            let listed: BTreeSet<&str> = manifest::get().specs.keys().map(|s| s.as_str()).collect();
            assert_eq!(checked, listed);
            let registered: BTreeSet<&str> = specs::ALL.iter().map(|(n, _)| *n).collect();
            assert_eq!(checked, registered);
        }
    };
}

spec_tests! {
    di_dc => "di_dc", 11;
    di_dcbf => "di_dcbf", 12;
    di_scmpc => "di_scmpc", 13;
    di_ours => "di_ours", 14;
    uni_dc => "uni_dc", 21;
    uni_dcbf => "uni_dcbf", 22;
    uni_scmpc => "uni_scmpc", 23;
    uni_ours => "uni_ours", 24;
}
