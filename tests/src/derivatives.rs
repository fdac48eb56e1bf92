//! The model's derivatives against its C twin: every stage function, and the whole NLP of the
//! runtime's transcription, at random points.

use crate::error::CheckError;
use crate::manifest::{CheckRanges, Desc, Manifest};
use crate::twin::{Function, Twin};
use crate::util::{self, pattern_problem, rel_err, scatter, vector, ByRef, Worst};
use ocp_runtime::model::{FnInfo, OcpModel, StageArgs, StageFn};
use ocp_runtime::{Nlp, OcpNlp};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::fmt;

/// What [`check_derivatives`] compares, where, and how closely.
#[derive(Clone, Debug)]
pub struct DerivativeCheck {
    /// Random points of the stage functions (each function at every point).
    pub points: usize,
    /// Random points of the whole NLP.
    pub nlp_points: usize,
    /// Seed of the points.
    pub seed: u64,
    /// Largest relative error `|ours - twin| / max(1, |twin|)`.
    pub tol: f64,
}

impl Default for DerivativeCheck {
    /// 1000 stage points, 20 NLP points, seed 0, tolerance 1e-10.
    fn default() -> Self {
        DerivativeCheck {
            points: 1000,
            nlp_points: 20,
            seed: 0,
            tol: 1e-10,
        }
    }
}

/// One compared quantity (`dynamics` `jacobian`, `nlp` `hess_l`, ...): how often, the largest
/// relative error and where it was.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Comparison {
    /// The function: a stage function key (`dynamics`, `barrier:h`) or `nlp`.
    pub function: String,
    /// The quantity: `value`, `jacobian`, `hessian`, `value_jacobian value`,
    /// `value_jacobian jacobian`, `jacobian pattern`, `hessian pattern` for a stage function;
    /// `f`, `grad_f`, `g`, `jac_g`, `hess_l`, `jac_g pattern`, `hess_l pattern`, `bounds`
    /// for the NLP.
    pub part: String,
    /// Points compared.
    pub evaluations: usize,
    /// Largest relative error (infinite for a twin nonzero outside our pattern).
    pub max_error: f64,
    /// Entries beyond the tolerance, over all points.
    pub over: usize,
    /// The point, entry and values of the largest error (of the first pattern miss).
    pub worst: String,
}

/// The outcome of [`check_derivatives`]: every comparison with its largest error.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct DerivativeReport {
    /// The model's type name.
    pub model: String,
    /// The twin's name.
    pub twin: String,
    /// The settings of the check.
    pub check: DerivativeCheck,
    /// Every comparison, stage functions (sorted by key) then the NLP.
    pub comparisons: Vec<Comparison>,
}

impl DerivativeReport {
    /// The largest relative error of every comparison.
    pub fn max_error(&self) -> f64 {
        self.comparisons
            .iter()
            .map(|c| c.max_error)
            .fold(0.0, f64::max)
    }

    /// The comparisons with an entry beyond the tolerance.
    pub fn mismatches(&self) -> impl Iterator<Item = &Comparison> {
        self.comparisons.iter().filter(|c| c.over > 0)
    }
}

impl fmt::Display for DerivativeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} against twin {}: largest relative errors over {} stage points and {} NLP points (tolerance {:.0e})",
            self.model, self.twin, self.check.points, self.check.nlp_points, self.check.tol
        )?;
        let mut lines: BTreeMap<&str, String> = BTreeMap::new();
        let mut order = Vec::new();
        for c in &self.comparisons {
            if !lines.contains_key(c.function.as_str()) {
                order.push(c.function.as_str());
            }
            let line = lines.entry(&c.function).or_default();
            if c.part.ends_with("pattern") {
                match c.over {
                    0 => line.push_str(&format!("  {} complete", c.part)),
                    k => line.push_str(&format!("  {} misses {k}", c.part)),
                }
            } else {
                line.push_str(&format!("  {} {:.1e}", c.part, c.max_error));
            }
        }
        for name in order {
            writeln!(f, "  {name}:{}", lines[name])?;
        }
        Ok(())
    }
}

/// Derivatives that differ: the report and its mismatches.
#[derive(Clone, Debug)]
pub struct DerivativeFailure {
    /// The whole report.
    pub report: DerivativeReport,
}

impl fmt::Display for DerivativeFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = &self.report;
        let n = r.mismatches().count();
        writeln!(
            f,
            "model {} differs from its twin {} in {n} comparison{} (tolerance {:.0e}):",
            r.model,
            r.twin,
            if n == 1 { "" } else { "s" },
            r.check.tol
        )?;
        for c in r.mismatches() {
            if c.part.ends_with("pattern") {
                writeln!(
                    f,
                    "  function {} {}: {} twin nonzero{} outside our pattern over {} points; first {}",
                    c.function,
                    c.part,
                    c.over,
                    if c.over == 1 { "" } else { "s" },
                    c.evaluations,
                    c.worst
                )?;
                continue;
            }
            writeln!(
                f,
                "  function {} {}: {} entr{} beyond the tolerance over {} points; largest {}",
                c.function,
                c.part,
                c.over,
                if c.over == 1 { "y" } else { "ies" },
                c.evaluations,
                c.worst
            )?;
        }
        write!(f, "{r}")
    }
}

/// The stage function a manifest key names (`dynamics`, ..., `barrier:<name>`).
fn stage_fn(key: &str, barriers: &[&str]) -> Option<StageFn> {
    Some(match key {
        "dynamics" => StageFn::Dynamics,
        "stage_cost" => StageFn::StageCost,
        "terminal_cost" => StageFn::TerminalCost,
        "path" => StageFn::Path,
        "state_path" => StageFn::StatePath,
        _ => {
            let name = key.strip_prefix("barrier:")?;
            StageFn::Barrier(barriers.iter().position(|b| *b == name)?)
        }
    })
}

/// The manifest key of a stage function.
fn stage_key(f: StageFn, barriers: &[&str]) -> String {
    match f {
        StageFn::Dynamics => "dynamics".into(),
        StageFn::StageCost => "stage_cost".into(),
        StageFn::TerminalCost => "terminal_cost".into(),
        StageFn::Path => "path".into(),
        StageFn::StatePath => "state_path".into(),
        StageFn::Barrier(b) => format!("barrier:{}", barriers.get(b).unwrap_or(&"?")),
    }
}

/// Loads C function `d`, checking its inputs and output against the manifest and `want`.
fn load(
    twin: &Twin,
    d: &Desc,
    inputs: &[usize],
    shape: (usize, usize),
    structure: &dyn Fn(String) -> CheckError,
) -> Result<Function, CheckError> {
    let f = twin.function(&d.name)?;
    let listed: Vec<usize> = d.inputs.iter().map(|i| i.size).collect();
    if f.input_sizes() != listed || listed != inputs {
        return Err(structure(format!(
            "{}: inputs of sizes {:?} in C, {listed:?} in the manifest, {inputs:?} expected",
            d.name,
            f.input_sizes()
        )));
    }
    let listed = (d.output.shape[0], d.output.shape[1]);
    if f.output_shape() != listed || listed != shape {
        return Err(structure(format!(
            "{}: output of {:?} in C, {listed:?} in the manifest, {shape:?} expected",
            d.name,
            f.output_shape()
        )));
    }
    Ok(f)
}

/// One stage function of the model with its three C twins.
struct StagePair {
    key: String,
    f: StageFn,
    info: &'static FnInfo,
    value: Function,
    jac: Function,
    hess: Function,
    /// Dense masks of our Jacobian and (lower) Hessian patterns.
    jac_mask: Vec<bool>,
    hess_mask: Vec<bool>,
}

/// Pairs every stage function of the model that has outputs with its twin; neither side may
/// have one the other lacks.
fn stage_pairs<M: OcpModel + ?Sized>(model: &M, twin: &Twin) -> Result<Vec<StagePair>, CheckError> {
    let l = model.layout();
    let man = twin.manifest();
    let structure = util::structure_error(model, twin);
    let n = l.nx() + l.nu();
    for f in StageFn::all(l.barriers.len()) {
        let outputs = model.info(f).outputs;
        let key = stage_key(f, l.barriers);
        if outputs > 0 && !man.functions.stage.contains_key(&key) {
            return Err(structure(format!(
                "our {key} has {outputs} outputs and no twin"
            )));
        }
    }
    let base = [l.nx(), l.nu(), l.np(), l.ns(), l.no()];
    let mut out = Vec::new();
    for (key, fns) in &man.functions.stage {
        let f = stage_fn(key, l.barriers)
            .ok_or_else(|| structure(format!("the twin's stage function {key} is not ours")))?;
        let info = model.info(f);
        let no = info.outputs;
        if no == 0 || fns.value.output.shape[0] != no {
            return Err(structure(format!(
                "{key}: {no} outputs, the twin's has {}",
                fns.value.output.shape[0]
            )));
        }
        let (j, h) = (&info.jacobian, &info.hessian);
        if (j.nrows, j.ncols, h.nrows, h.ncols) != (no, n, n, n) {
            return Err(structure(format!(
                "{key}: our derivative patterns have the wrong sizes"
            )));
        }
        for (what, p, lower) in [("Jacobian", j, false), ("Hessian", h, true)] {
            if let Some(problem) = pattern_problem(p, lower) {
                return Err(structure(format!("{key}: our {what} pattern: {problem}")));
            }
        }
        let mut with_w = base.to_vec();
        with_w.push(no);
        let mask = |p: &ocp_runtime::model::Pattern| {
            let mut m = vec![false; p.nrows * p.ncols];
            for (&r, &c) in p.rows.iter().zip(p.cols) {
                m[c * p.nrows + r] = true;
            }
            m
        };
        out.push(StagePair {
            key: key.clone(),
            f,
            info,
            value: load(twin, &fns.value, &base, (no, 1), &structure)?,
            jac: load(twin, &fns.jac, &base, (no, n), &structure)?,
            hess: load(twin, &fns.hess, &with_w, (n, n), &structure)?,
            jac_mask: mask(j),
            hess_mask: mask(h),
        });
    }
    Ok(out)
}

fn draw(rng: &mut StdRng, ranges: &[[f64; 2]]) -> Vec<f64> {
    ranges
        .iter()
        .map(|&[lo, hi]| rng.random_range(lo..=hi))
        .collect()
}

/// Every comparison by (function, part), in the order first seen.
#[derive(Default)]
struct Table {
    order: Vec<(String, String)>,
    worst: BTreeMap<(String, String), Worst>,
}

impl Table {
    fn get(&mut self, function: &str, part: &str) -> &mut Worst {
        let key = (function.to_string(), part.to_string());
        if !self.worst.contains_key(&key) {
            self.order.push(key.clone());
        }
        let w = self.worst.entry(key).or_default();
        w
    }

    /// Compares dense `ours` and `theirs` (column-major, `nrows` rows) over the entries that
    /// `keep(row, col)` selects.
    #[allow(clippy::too_many_arguments)]
    fn dense(
        &mut self,
        function: &str,
        part: &str,
        ours: &[f64],
        theirs: &[f64],
        nrows: usize,
        tol: f64,
        keep: &dyn Fn(usize, usize) -> bool,
        at: &dyn Fn(usize, usize) -> String,
    ) {
        let w = self.get(function, part);
        w.evaluations += 1;
        for (k, (&a, &b)) in ours.iter().zip(theirs).enumerate() {
            let (r, c) = (k % nrows, k / nrows);
            if keep(r, c) {
                let e = rel_err(a, b);
                w.record(e, tol, || {
                    format!(
                        "{}: ours {a:?}, twin {b:?}, relative error {e:.3e}",
                        at(r, c)
                    )
                });
            }
        }
    }

    /// Records every entry where the twin is nonzero and our pattern (`mask`) has none.
    #[allow(clippy::too_many_arguments)]
    fn pattern(
        &mut self,
        function: &str,
        part: &str,
        mask: &[bool],
        theirs: &[f64],
        nrows: usize,
        tol: f64,
        keep: &dyn Fn(usize, usize) -> bool,
        at: &dyn Fn(usize, usize) -> String,
    ) {
        let w = self.get(function, part);
        w.evaluations += 1;
        for (k, (&inside, &b)) in mask.iter().zip(theirs).enumerate() {
            let (r, c) = (k % nrows, k / nrows);
            if b != 0.0 && !inside && keep(r, c) {
                w.record(f64::INFINITY, tol, || {
                    format!("{}: twin {b:?} outside our pattern", at(r, c))
                });
            }
        }
    }

    fn into_comparisons(mut self) -> Vec<Comparison> {
        self.order
            .iter()
            .map(|key| {
                let w = self.worst.remove(key).unwrap_or_default();
                Comparison {
                    function: key.0.clone(),
                    part: key.1.clone(),
                    evaluations: w.evaluations,
                    max_error: w.err,
                    over: w.over,
                    worst: w.at,
                }
            })
            .collect()
    }
}

fn all(_: usize, _: usize) -> bool {
    true
}

fn lower(r: usize, c: usize) -> bool {
    r >= c
}

/// Checks the model's derivatives against its twin's C code.
///
/// First [`check_export`](crate::check_export): the twin must have been built from the
/// model's current export. Then, at `check.points` random points within the twin's check
/// ranges, every stage function (dynamics, costs, path rows, each barrier): value, Jacobian,
/// weighted Hessian (random weights) and `value_jacobian`, and that every nonzero of the
/// twin's Jacobian and Hessian lies in the model's declared pattern. Then, at
/// `check.nlp_points` random points (and random parameters, stage parameters and obstacles),
/// the whole NLP of [`OcpNlp`]: objective, gradient, constraints, Jacobian, the Lagrangian
/// Hessian (ours of `sigma f - lambda' c`, the twin's of `sigma f + lam' g` with
/// `lam = -lambda`), the variable bounds and the kinds of the rows.
///
/// Returns the report, or [`CheckError::Derivatives`] listing every comparison with an entry
/// beyond `check.tol`: which function, at which point, which entry, by how much.
pub fn check_derivatives<M: OcpModel + ?Sized>(
    model: &M,
    twin: &Twin,
    check: &DerivativeCheck,
) -> Result<DerivativeReport, CheckError> {
    crate::check_export(model, twin)?;
    let mut table = Table::default();
    let mut rng = StdRng::seed_from_u64(check.seed);
    stage_check(model, twin, check, &mut rng, &mut table)?;
    nlp_check(model, twin, check, &mut rng, &mut table)?;
    let report = DerivativeReport {
        model: util::model_name(model),
        twin: twin.name().to_string(),
        check: check.clone(),
        comparisons: table.into_comparisons(),
    };
    if report.mismatches().next().is_some() {
        return Err(CheckError::Derivatives(Box::new(DerivativeFailure {
            report,
        })));
    }
    Ok(report)
}

fn stage_check<M: OcpModel + ?Sized>(
    model: &M,
    twin: &Twin,
    check: &DerivativeCheck,
    rng: &mut StdRng,
    table: &mut Table,
) -> Result<(), CheckError> {
    let mut pairs = stage_pairs(model, twin)?;
    let r: &CheckRanges = twin.check_ranges();
    let n = model.layout().nx() + model.layout().nu();
    let nw = pairs.iter().map(|p| p.info.outputs).max().unwrap_or(0);
    let tol = check.tol;
    let fail = |e| CheckError::Twin(e);
    for point in 0..check.points {
        let (x, u, p, s, o) = (
            draw(rng, &r.x),
            draw(rng, &r.u),
            draw(rng, &r.p),
            draw(rng, &r.s),
            draw(rng, &r.o),
        );
        let w: Vec<f64> = (0..nw).map(|_| rng.random_range(-1.0..=1.0)).collect();
        let args = [&x[..], &u, &p, &s, &o];
        for t in &mut pairs {
            let info = t.info;
            let no = info.outputs;
            let w = &w[..no];
            let barrier = matches!(t.f, StageFn::Barrier(_));
            let a = StageArgs {
                x: &x,
                u: &u,
                p: &p,
                s: &s,
                o: if barrier { &o } else { &[] },
            };
            let (j, h) = (&info.jacobian, &info.hessian);
            let (mut val, mut jac, mut hes) =
                (vec![0.0; no], vec![0.0; j.nnz()], vec![0.0; h.nnz()]);
            model.value(t.f, &a, &mut val);
            model.jacobian(t.f, &a, &mut jac);
            model.hessian(t.f, &a, w, &mut hes);
            let (mut v2, mut j2) = (vec![0.0; no], vec![0.0; j.nnz()]);
            model.value_jacobian(t.f, &a, &mut v2, &mut j2);
            let (mut cv, mut cj, mut ch) = (vec![0.0; no], vec![0.0; no * n], vec![0.0; n * n]);
            t.value.eval(&args, &mut cv).map_err(fail)?;
            t.jac.eval(&args, &mut cj).map_err(fail)?;
            t.hess
                .eval(&[&x, &u, &p, &s, &o, w], &mut ch)
                .map_err(fail)?;
            let (mut dj, mut dh, mut dj2) =
                (vec![0.0; no * n], vec![0.0; n * n], vec![0.0; no * n]);
            scatter(j.rows, j.cols, no, &jac, &mut dj);
            scatter(h.rows, h.cols, n, &hes, &mut dh);
            scatter(j.rows, j.cols, no, &j2, &mut dj2);
            let here = |weights: bool| {
                let base = format!(
                    "at point {point} (x={}, u={}, p={}, s={}, o={}",
                    vector(&x),
                    vector(&u),
                    vector(&p),
                    vector(&s),
                    vector(&o)
                );
                if weights {
                    format!("{base}, w={})", vector(w))
                } else {
                    format!("{base})")
                }
            };
            let at = |r: usize, c: usize| format!("{} entry ({r}, {c})", here(false));
            let at_w = |r: usize, c: usize| format!("{} entry ({r}, {c})", here(true));
            let k = t.key.as_str();
            table.dense(k, "value", &val, &cv, no, tol, &all, &at);
            table.dense(k, "jacobian", &dj, &cj, no, tol, &all, &at);
            table.dense(k, "hessian", &dh, &ch, n, tol, &lower, &at_w);
            table.dense(k, "value_jacobian value", &v2, &cv, no, tol, &all, &at);
            table.dense(k, "value_jacobian jacobian", &dj2, &cj, no, tol, &all, &at);
            table.pattern(k, "jacobian pattern", &t.jac_mask, &cj, no, tol, &all, &at);
            table.pattern(
                k,
                "hessian pattern",
                &t.hess_mask,
                &ch,
                n,
                tol,
                &lower,
                &at_w,
            );
        }
    }
    Ok(())
}

/// The C functions of the whole NLP.
pub(crate) struct TwinNlp {
    pub f: Function,
    pub grad_f: Function,
    pub g: Function,
    pub jac_g: Function,
    pub hess_l: Function,
}

impl TwinNlp {
    pub fn load(
        twin: &Twin,
        structure: &dyn Fn(String) -> CheckError,
    ) -> Result<TwinNlp, CheckError> {
        let m: &Manifest = twin.manifest();
        let fns = &m.functions.nlp;
        let (n, rows, np) = (m.n, m.m, m.n_params);
        Ok(TwinNlp {
            f: load(twin, &fns.f, &[n, np], (1, 1), structure)?,
            grad_f: load(twin, &fns.grad_f, &[n, np], (n, 1), structure)?,
            g: load(twin, &fns.g, &[n, np], (rows, 1), structure)?,
            jac_g: load(twin, &fns.jac_g, &[n, np], (rows, n), structure)?,
            hess_l: load(twin, &fns.hess_l, &[n, np, 1, rows], (n, n), structure)?,
        })
    }
}

/// Checks the transcription's shape (sizes, row kinds) against the manifest.
pub(crate) fn check_shape<M: OcpModel>(
    nlp: &OcpNlp<M>,
    man: &Manifest,
    structure: &dyn Fn(String) -> CheckError,
) -> Result<(), CheckError> {
    let sh = nlp.shape();
    if (sh.n, sh.m()) != (man.n, man.m) {
        return Err(structure(format!(
            "ours has {} variables and {} rows, the twin {} and {}",
            sh.n,
            sh.m(),
            man.n,
            man.m
        )));
    }
    if let Some(r) = (0..sh.m()).find(|&r| (r < sh.m_eq) != (man.constraints.kinds[r] == "eq")) {
        return Err(structure(format!(
            "row {r} ({}) is {} in ours, {} in the twin",
            man.row_name(r),
            if r < sh.m_eq {
                "an equality"
            } else {
                "an inequality"
            },
            man.constraints.kinds[r]
        )));
    }
    if man.n_slack > 0 && nlp.slack_offset() != man.slack_offset.unwrap_or(usize::MAX) {
        return Err(structure(format!(
            "slacks start at {} in ours, {:?} in the twin",
            nlp.slack_offset(),
            man.slack_offset
        )));
    }
    Ok(())
}

fn nlp_check<M: OcpModel + ?Sized>(
    model: &M,
    twin: &Twin,
    check: &DerivativeCheck,
    rng: &mut StdRng,
    table: &mut Table,
) -> Result<(), CheckError> {
    let l = model.layout();
    let man = twin.manifest();
    let structure = util::structure_error(model, twin);
    let setup = |reason: String| util::setup_error(model, reason);
    let mut nlp = OcpNlp::new(ByRef(model)).map_err(|e| setup(e.to_string()))?;
    check_shape(&nlp, man, &structure)?;
    let mut c = TwinNlp::load(twin, &structure)?;
    let sh = nlp.shape().clone();
    let (n, m) = (sh.n, sh.m());
    let (nx, nu, big_n, mo) = (l.nx(), l.nu(), l.horizon, l.obstacles);
    let r = twin.check_ranges();
    let tol = check.tol;
    let fail = |e| CheckError::Twin(e);
    let input = |e: ocp_runtime::InputError| setup(e.to_string());
    let (mut g, mut cg) = (vec![0.0; n], vec![0.0; n]);
    let (mut cons, mut ccons) = (vec![0.0; m], vec![0.0; m]);
    let (mut jac, mut djac, mut cjac) = (
        vec![0.0; sh.jacobian.nnz()],
        vec![0.0; m * n],
        vec![0.0; m * n],
    );
    let (mut hes, mut dhes, mut ches) = (
        vec![0.0; sh.hessian.nnz()],
        vec![0.0; n * n],
        vec![0.0; n * n],
    );
    let mask = |rows: &[usize], cols: &[usize], nrows: usize, ncols: usize| {
        let mut mk = vec![false; nrows * ncols];
        for (&r, &c) in rows.iter().zip(cols) {
            mk[c * nrows + r] = true;
        }
        mk
    };
    let jac_mask = mask(&sh.jacobian.rows, &sh.jacobian.cols, m, n);
    let hess_mask = mask(&sh.hessian.rows, &sh.hessian.cols, n, n);
    let (mut lo, mut up) = (
        vec![0.0; sh.lower_bounded.len()],
        vec![0.0; sh.upper_bounded.len()],
    );
    for point in 0..check.nlp_points {
        let x_init = draw(rng, &r.x);
        let p = draw(rng, &r.p);
        let mut pp = x_init.clone();
        pp.extend_from_slice(&p);
        nlp.set_initial_state(&x_init).map_err(input)?;
        nlp.set_params(&p).map_err(input)?;
        for k in 0..=big_n {
            let s = draw(rng, &r.s);
            nlp.set_stage_params(k, &s).map_err(input)?;
            pp.extend_from_slice(&s);
        }
        for k in 0..=big_n {
            for i in 0..mo {
                let o = draw(rng, &r.o);
                nlp.set_obstacle(k, i, &o).map_err(input)?;
                pp.extend_from_slice(&o);
            }
        }
        let mut z = Vec::with_capacity(n);
        for k in 0..=big_n {
            z.extend(draw(rng, &r.x));
            if k < big_n {
                z.extend(draw(rng, &r.u));
            }
        }
        debug_assert_eq!(z.len(), big_n * (nx + nu) + nx);
        while z.len() < n {
            z.push(rng.random_range(0.0..=1.0));
        }
        let sigma = rng.random_range(0.5..=2.0);
        let lambda: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..=1.0)).collect();
        let lam: Vec<f64> = lambda.iter().map(|v| -v).collect();
        let here = |mult: bool| {
            let base = format!("at NLP point {point} (z={}, P={}", vector(&z), vector(&pp));
            if mult {
                format!("{base}, sigma={sigma:?}, lambda={})", vector(&lambda))
            } else {
                format!("{base})")
            }
        };
        // Ours.
        let f = nlp.objective(&z);
        nlp.gradient(&z, &mut g);
        nlp.constraints(&z, &mut cons);
        nlp.jacobian(&z, &mut jac);
        nlp.hessian(&z, sigma, &lambda, &mut hes);
        scatter(&sh.jacobian.rows, &sh.jacobian.cols, m, &jac, &mut djac);
        scatter(&sh.hessian.rows, &sh.hessian.cols, n, &hes, &mut dhes);
        // The twin's.
        let mut cf = [0.0];
        c.f.eval(&[&z, &pp], &mut cf).map_err(fail)?;
        c.grad_f.eval(&[&z, &pp], &mut cg).map_err(fail)?;
        c.g.eval(&[&z, &pp], &mut ccons).map_err(fail)?;
        c.jac_g.eval(&[&z, &pp], &mut cjac).map_err(fail)?;
        c.hess_l
            .eval(&[&z, &pp, &[sigma], &lam], &mut ches)
            .map_err(fail)?;
        let var = |j: usize| man.variable_name(j);
        let row = |i: usize| man.row_name(i);
        let at_f = |_: usize, _: usize| here(false);
        let at_grad = |j: usize, _: usize| format!("{} entry {}", here(false), var(j));
        let at_g = |i: usize, _: usize| format!("{} row {}", here(false), row(i));
        let at_jac = |i: usize, j: usize| format!("{} entry ({}, {})", here(false), row(i), var(j));
        let at_hes = |i: usize, j: usize| format!("{} entry ({}, {})", here(true), var(i), var(j));
        table.dense("nlp", "f", &[f], &cf, 1, tol, &all, &at_f);
        table.dense("nlp", "grad_f", &g, &cg, n, tol, &all, &at_grad);
        table.dense("nlp", "g", &cons, &ccons, m, tol, &all, &at_g);
        table.dense("nlp", "jac_g", &djac, &cjac, m, tol, &all, &at_jac);
        table.dense("nlp", "hess_l", &dhes, &ches, n, tol, &lower, &at_hes);
        table.pattern(
            "nlp",
            "jac_g pattern",
            &jac_mask,
            &cjac,
            m,
            tol,
            &all,
            &at_jac,
        );
        table.pattern(
            "nlp",
            "hess_l pattern",
            &hess_mask,
            &ches,
            n,
            tol,
            &lower,
            &at_hes,
        );
        // Bounds.
        nlp.bounds(&mut lo, &mut up);
        let w = table.get("nlp", "bounds");
        w.evaluations += 1;
        let b = &man.variable_bounds;
        for (side, list, vals, twins) in [
            ("lower", &sh.lower_bounded, &lo, &b.lower),
            ("upper", &sh.upper_bounded, &up, &b.upper),
        ] {
            for j in 0..n {
                let ours = list.iter().position(|&v| v == j).map(|t| vals[t]);
                let theirs = twins[j].as_ref().map(|t| t.value(&p));
                let e = match (ours, theirs) {
                    (Some(a), Some(t)) => rel_err(a, t),
                    (None, None) => 0.0,
                    _ => f64::INFINITY,
                };
                w.record(e, tol, || {
                    format!(
                        "at parameters p={} the {side} bound of {}: ours {ours:?}, twin {theirs:?}",
                        vector(&p),
                        var(j)
                    )
                });
            }
        }
    }
    Ok(())
}
