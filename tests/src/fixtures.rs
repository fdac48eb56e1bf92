//! The SQP against the IPOPT fixtures of a twin (`fixtures.json`): every instance solved from
//! IPOPT's initial guess and judged against IPOPT's outcome.

use crate::derivatives::{check_shape, TwinNlp};
use crate::error::{CheckError, TwinError};
use crate::manifest::Manifest;
use crate::twin::Twin;
use crate::util::{self, rel_err, ByRef};
use ocp_runtime::{
    ClarabelQp, Multistart, OcpModel, OcpSolver, QpBackend, SolveResult, SolveStatus, SqpSettings,
    StructuredQp,
};
use serde::Deserialize;
use std::fmt;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// IPOPT's status for a problem it found infeasible.
const INFEASIBLE: &str = "Infeasible_Problem_Detected";
/// IPOPT's status for a solved problem.
const SOLVED: &str = "Solve_Succeeded";

/// What [`check_fixtures`] solves with and how it judges.
#[derive(Clone, Debug)]
pub struct FixtureCheck {
    /// The settings of every solve.
    pub settings: SqpSettings,
    /// Largest difference of any input from IPOPT's for the same solution.
    pub u_tol: f64,
    /// Largest KKT residual (with the twin's functions, CasADi's convention) of a solution that
    /// is not IPOPT's, and of IPOPT's own solutions: feasibility unscaled, stationarity and
    /// complementarity divided by `max(1, ||grad f||_inf / 100)` (IPOPT's gradient-based
    /// objective scaling, which the runtime's own tests use too).
    pub kkt_tol: f64,
    /// Largest relative difference of our objective and constraints from the twin's at the
    /// initial guess and at IPOPT's solution.
    pub eval_tol: f64,
    /// Instances (ids) on which the SQP is known not to reach IPOPT's outcome: their failure
    /// is reported but does not fail the check, and a listed instance that agrees fails it
    /// (so that the list can only shrink).
    pub known_gaps: Vec<usize>,
    /// Threads solving instances side by side; 0 for one per available core.
    pub threads: usize,
    /// The QP backend of every solve.
    pub backend: SolverBackend,
}

/// The QP backend of a [`FixtureCheck`]'s solves, at its default settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SolverBackend {
    /// [`ClarabelQp`] alone.
    Clarabel,
    /// [`StructuredQp`], the Riccati interior point with Clarabel behind it, the runtime's
    /// default.
    #[default]
    Structured,
}

impl Default for FixtureCheck {
    /// [`FixtureCheck::settings`]: stationarity tolerance 1e-7, at most 200 iterations per start,
    /// [`Multistart::Failure`]; tolerances `u_tol` 1e-4, `kkt_tol` 1e-6, `eval_tol` 1e-10; no
    /// known gaps; one thread per core; the runtime's default QP backend.
    fn default() -> Self {
        FixtureCheck {
            settings: FixtureCheck::settings(),
            u_tol: 1e-4,
            kkt_tol: 1e-6,
            eval_tol: 1e-10,
            known_gaps: Vec::new(),
            threads: 0,
            backend: SolverBackend::default(),
        }
    }
}

impl FixtureCheck {
    /// The default SQP settings of the check.
    ///
    /// The runtime's stationarity test is scaled, `||grad L||_inf / max(1, ||grad f||_inf /
    /// 100)`; the tolerance 1e-7 lets a converged point meet the unscaled 1e-6 of the KKT
    /// check for gradients up to 1000. A failed solve is repeated from the transcription's
    /// other starting points ([`Multistart::Failure`]), as a user who needs an answer would.
    pub fn settings() -> SqpSettings {
        SqpSettings {
            tol_stationarity: 1e-7,
            max_iter: 200,
            multistart: Multistart::Failure,
            ..SqpSettings::default()
        }
    }
}

/// One instance the check could not pass (or a known gap): which, and what happened.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct InstanceFailure {
    /// The instance's id in `fixtures.json`.
    pub id: usize,
    /// What differs, with the amounts.
    pub what: String,
}

/// The outcome of [`check_fixtures`] on one model.
#[derive(Clone, Debug, Default)]
#[non_exhaustive]
pub struct FixtureReport {
    /// The twin's name.
    pub model: String,
    /// Instances in the fixtures.
    pub instances: usize,
    /// IPOPT solved, ours solved with every input within `u_tol`.
    pub agreed: usize,
    /// IPOPT solved, ours solved elsewhere at a certified KKT point.
    pub other_minimum: usize,
    /// Of those, with a lower objective than IPOPT's.
    pub other_lower: usize,
    /// IPOPT and ours found the problem infeasible.
    pub infeasible_agreed: usize,
    /// IPOPT found the problem infeasible, ours solved at a certified KKT point (IPOPT's
    /// verdict is local).
    pub feasible_after_all: usize,
    /// Outcomes reached by a restart of the multistart.
    pub restarted: usize,
    /// IPOPT ended otherwise (iteration limit, ...): not judged.
    pub skipped: usize,
    /// Instances that fail the check.
    pub failures: Vec<InstanceFailure>,
    /// Failures of the instances listed as known gaps.
    pub known_gaps: Vec<InstanceFailure>,
    /// Instances listed as known gaps that now pass, or are not instances at all.
    pub stale_gaps: Vec<usize>,
    /// Other minima and feasible-after-all instances, described.
    pub notes: Vec<String>,
    /// Largest input difference among agreed instances.
    pub max_du_agreed: f64,
    /// Largest KKT residual of our solutions at other minima.
    pub max_kkt_other: f64,
    /// Largest KKT residual of IPOPT's own solutions.
    pub max_kkt_ipopt: f64,
    /// Largest relative difference of our objective and constraints from the twin's.
    pub max_eval_err: f64,
    /// Wall time of the check.
    pub time: Duration,
}

impl FixtureReport {
    /// The report of the outcomes of a model's `instances` fixtures, in instance order, with
    /// the failures of the `known_gaps` set apart and the gaps that passed listed as stale.
    fn tally(
        model: &str,
        instances: usize,
        mut outcomes: Vec<Outcome>,
        known_gaps: &[usize],
    ) -> Self {
        outcomes.sort_by_key(|o| o.id);
        let mut rep = FixtureReport {
            model: model.to_string(),
            instances,
            ..Default::default()
        };
        for o in outcomes {
            rep.max_eval_err = rep.max_eval_err.max(o.eval_err);
            if let Some(k) = o.kkt_ipopt {
                rep.max_kkt_ipopt = rep.max_kkt_ipopt.max(k);
            }
            if o.restarted {
                rep.restarted += 1;
            }
            rep.failures.extend(
                o.other_failures
                    .into_iter()
                    .map(|what| InstanceFailure { id: o.id, what }),
            );
            let known = known_gaps.contains(&o.id);
            match o.verdict {
                Verdict::Agreed(du) => {
                    rep.agreed += 1;
                    rep.max_du_agreed = rep.max_du_agreed.max(du);
                }
                Verdict::OtherMinimum { kkt, lower, text } => {
                    rep.other_minimum += 1;
                    rep.other_lower += usize::from(lower);
                    rep.max_kkt_other = rep.max_kkt_other.max(kkt);
                    rep.notes.push(format!("other minimum: {text}"));
                }
                Verdict::InfeasibleAgreed => rep.infeasible_agreed += 1,
                Verdict::FeasibleAfterAll(text) => {
                    rep.feasible_after_all += 1;
                    rep.notes.push(format!("feasible after all: {text}"));
                }
                Verdict::Skipped => rep.skipped += 1,
                Verdict::Failed(what) => {
                    let f = InstanceFailure { id: o.id, what };
                    if known {
                        rep.known_gaps.push(f);
                    } else {
                        rep.failures.push(f);
                    }
                }
            }
        }
        let mut listed = known_gaps.to_vec();
        listed.sort_unstable();
        listed.dedup();
        rep.stale_gaps = listed
            .into_iter()
            .filter(|id| !rep.known_gaps.iter().any(|k| k.id == *id))
            .collect();
        rep
    }

    /// Whether every instance passed and no known gap closed.
    pub fn passed(&self) -> bool {
        self.failures.is_empty() && self.stale_gaps.is_empty()
    }

    /// The one-line summary of the counts.
    pub fn summary_line(&self) -> String {
        format!(
            "{:13} instances {:3}  agreed {:3}  other-minimum (KKT ok) {:2} (lower objective {:2})  \
             infeasible agreed {:3}  (IPOPT infeasible, KKT point found {:2})  from a restart {:2}  \
             skipped {:2}  failed {:2}  known gaps {:2}  | max |du| agreed {:.1e}, max KKT other {:.1e}, \
             max KKT of IPOPT's solutions {:.1e}, max NLP eval err {:.1e}, {:.1} s",
            self.model,
            self.instances,
            self.agreed,
            self.other_minimum,
            self.other_lower,
            self.infeasible_agreed,
            self.feasible_after_all,
            self.restarted,
            self.skipped,
            self.failures.len() + self.stale_gaps.len(),
            self.known_gaps.len(),
            self.max_du_agreed,
            self.max_kkt_other,
            self.max_kkt_ipopt,
            self.max_eval_err,
            self.time.as_secs_f64()
        )
    }
}

impl fmt::Display for FixtureReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.summary_line())?;
        for n in &self.notes {
            writeln!(f, "    {n}")?;
        }
        for x in &self.failures {
            writeln!(f, "    FAILED: {}", x.what)?;
        }
        for x in &self.known_gaps {
            writeln!(f, "    known gap: {}", x.what)?;
        }
        for id in &self.stale_gaps {
            writeln!(
                f,
                "    FAILED: {} instance {id} is listed as a known gap but passes (or is no instance): remove it",
                self.model
            )?;
        }
        Ok(())
    }
}

/// The fixture file of a twin.
#[derive(Debug, Deserialize)]
struct FixtureFile {
    model: String,
    #[serde(rename = "N")]
    horizon: usize,
    #[serde(rename = "M")]
    obstacles: usize,
    n: usize,
    m: usize,
    param_names: Vec<String>,
    initial_guess: String,
    instances: Vec<Instance>,
}

/// One sampled problem and IPOPT's answer.
#[derive(Debug, Deserialize)]
struct Instance {
    id: usize,
    category: String,
    x_init: Vec<f64>,
    p: Vec<f64>,
    s: Vec<Vec<f64>>,
    obstacles: Vec<Vec<Vec<f64>>>,
    status: String,
    success: bool,
    objective: Option<f64>,
    z: Option<Vec<f64>>,
    u: Option<Vec<Vec<f64>>>,
    lam_g: Option<Vec<f64>>,
    lam_x: Option<Vec<f64>>,
}

impl Instance {
    /// `P = [x_init, p, s_0..s_N, o_0^0..o_N^{M-1}]`.
    fn nlp_params(&self) -> Vec<f64> {
        let mut v = self.x_init.clone();
        v.extend_from_slice(&self.p);
        v.extend(self.s.iter().flatten());
        v.extend(self.obstacles.iter().flatten().flatten());
        v
    }
}

fn read_fixtures(path: &Path, man: &Manifest) -> Result<FixtureFile, TwinError> {
    let text = std::fs::read_to_string(path).map_err(|source| TwinError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let fx: FixtureFile = serde_json::from_str(&text).map_err(|source| TwinError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |reason: String| TwinError::Format {
        path: path.to_path_buf(),
        reason,
    };
    if fx.model != man.name
        || (fx.horizon, fx.obstacles, fx.n, fx.m) != (man.horizon, man.obstacles, man.n, man.m)
        || fx.param_names != man.param_names
    {
        return Err(bad(format!(
            "fixtures of {} (N {}, M {}, n {}, m {}, parameters {:?}) for twin {} (N {}, M {}, n {}, m {}, parameters {:?})",
            fx.model, fx.horizon, fx.obstacles, fx.n, fx.m, fx.param_names,
            man.name, man.horizon, man.obstacles, man.n, man.m, man.param_names
        )));
    }
    if !fx.initial_guess.starts_with("x_k = x_init") {
        return Err(bad(format!("initial guess {:?}", fx.initial_guess)));
    }
    for i in &fx.instances {
        let stages = man.horizon + 1;
        let ok = i.x_init.len() == man.nx
            && i.p.len() == man.np
            && i.s.len() == stages
            && i.s.iter().all(|s| s.len() == man.ns)
            && i.obstacles.len() == stages
            && i.obstacles
                .iter()
                .all(|k| k.len() == man.obstacles && k.iter().all(|o| o.len() == man.no))
            && i.z.as_ref().is_none_or(|z| z.len() == man.n)
            && i.lam_g.as_ref().is_none_or(|l| l.len() == man.m)
            && i.lam_x.as_ref().is_none_or(|l| l.len() == man.n)
            && i.u
                .as_ref()
                .is_none_or(|u| u.len() == man.horizon && u.iter().all(|uk| uk.len() == man.nu));
        if !ok {
            return Err(bad(format!(
                "instance {}: a field has the wrong size",
                i.id
            )));
        }
        if i.success && (i.z.is_none() || i.u.is_none() || i.lam_g.is_none() || i.lam_x.is_none()) {
            return Err(bad(format!("instance {}: solved without a solution", i.id)));
        }
    }
    Ok(fx)
}

/// KKT residuals at a point, each an infinity norm, in CasADi's convention; the residuals
/// of the multipliers are divided by IPOPT's gradient-based objective scale.
#[derive(Clone, Copy, Debug, Default)]
struct Kkt {
    /// `s = max(1, ||grad f||_inf / 100)`: scaling the objective by `1 / s` (as IPOPT and the
    /// runtime do) scales the gradient and every multiplier alike.
    scale: f64,
    /// `||grad f + J' lam_g + lam_x||_inf / s`.
    stationarity: f64,
    /// Largest `|c_eq|`, `max(0, -c_ineq)` and bound violation (unscaled).
    feasibility: f64,
    /// Largest `|lam_g_i c_i|` over inequality rows and `|lam_x_i (z_i - bound_i)|`, over `s`.
    complementarity: f64,
    /// Largest multiplier of the wrong sign, over `s`.
    dual_sign: f64,
}

impl Kkt {
    fn max(&self) -> f64 {
        self.stationarity
            .max(self.feasibility)
            .max(self.complementarity)
            .max(self.dual_sign)
    }
}

impl fmt::Display for Kkt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "stationarity {:.2e}, feasibility {:.2e}, complementarity {:.2e}, dual sign {:.2e} \
             (multiplier residuals over the objective scale {:.3})",
            self.stationarity, self.feasibility, self.complementarity, self.dual_sign, self.scale
        )
    }
}

/// The twin's NLP with buffers, for evaluations and KKT residuals.
struct Judge<'t> {
    man: &'t Manifest,
    c: TwinNlp,
    grad: Vec<f64>,
    g: Vec<f64>,
    jac: Vec<f64>,
}

impl Judge<'_> {
    fn objective(&mut self, z: &[f64], pp: &[f64]) -> Result<f64, TwinError> {
        let mut f = [0.0];
        self.c.f.eval(&[z, pp], &mut f)?;
        Ok(f[0])
    }

    fn constraints(&mut self, z: &[f64], pp: &[f64]) -> Result<&[f64], TwinError> {
        self.c.g.eval(&[z, pp], &mut self.g)?;
        Ok(&self.g)
    }

    /// KKT residuals at `z` with multipliers `lam_g`, `lam_x` (CasADi's signs: `grad f +
    /// J' lam_g + lam_x = 0`, `lam_g <= 0` on active `c >= 0` rows, `lam_x <= 0` at an active
    /// lower bound and `>= 0` at an active upper one); `p` gives the bounds.
    fn kkt(
        &mut self,
        z: &[f64],
        pp: &[f64],
        p: &[f64],
        lam_g: &[f64],
        lam_x: &[f64],
    ) -> Result<Kkt, TwinError> {
        let (n, m) = (self.man.n, self.man.m);
        self.c.grad_f.eval(&[z, pp], &mut self.grad)?;
        self.c.g.eval(&[z, pp], &mut self.g)?;
        self.c.jac_g.eval(&[z, pp], &mut self.jac)?;
        let mut k = Kkt::default();
        let grad_max = self.grad.iter().fold(0.0f64, |a, g| a.max(g.abs()));
        k.scale = (grad_max / 100.0).max(1.0);
        for j in 0..n {
            let col = &self.jac[j * m..(j + 1) * m];
            let jt: f64 = col.iter().zip(lam_g).map(|(a, l)| a * l).sum();
            k.stationarity = k.stationarity.max((self.grad[j] + jt + lam_x[j]).abs());
        }
        for (i, (&c, &l)) in self.g.iter().zip(lam_g).enumerate() {
            if self.man.constraints.kinds[i] == "eq" {
                k.feasibility = k.feasibility.max(c.abs());
            } else {
                k.feasibility = k.feasibility.max(-c);
                k.complementarity = k.complementarity.max((l * c).abs());
                k.dual_sign = k.dual_sign.max(l);
            }
        }
        let b = &self.man.variable_bounds;
        for j in 0..n {
            let lo = b.lower[j].as_ref().map(|v| v.value(p));
            let up = b.upper[j].as_ref().map(|v| v.value(p));
            let l = lam_x[j];
            if let Some(lo) = lo {
                k.feasibility = k.feasibility.max(lo - z[j]);
            }
            if let Some(up) = up {
                k.feasibility = k.feasibility.max(z[j] - up);
            }
            match (l < 0.0, lo, up) {
                (true, Some(lo), _) => {
                    k.complementarity = k.complementarity.max((l * (z[j] - lo)).abs())
                }
                (false, _, Some(up)) => {
                    k.complementarity = k.complementarity.max((l * (up - z[j])).abs())
                }
                _ => k.dual_sign = k.dual_sign.max(l.abs()),
            }
        }
        k.stationarity /= k.scale;
        k.complementarity /= k.scale;
        k.dual_sign /= k.scale;
        if k.stationarity.is_nan() || k.feasibility.is_nan() || k.scale.is_nan() {
            k.stationarity = f64::INFINITY;
        }
        Ok(k)
    }
}

/// How one instance ended.
#[derive(Debug)]
enum Verdict {
    Agreed(f64),
    OtherMinimum { kkt: f64, lower: bool, text: String },
    InfeasibleAgreed,
    FeasibleAfterAll(String),
    Skipped,
    Failed(String),
}

/// Everything one instance contributes to the report.
#[derive(Debug)]
struct Outcome {
    id: usize,
    verdict: Verdict,
    restarted: bool,
    eval_err: f64,
    kkt_ipopt: Option<f64>,
    /// Failures that are not of the solve (evaluation, IPOPT's own KKT point).
    other_failures: Vec<String>,
}

/// Solves every instance of the twin's fixtures with the model's SQP and judges it against
/// IPOPT's outcome.
///
/// First [`check_export`](crate::check_export). Each instance is solved from IPOPT's own
/// initial guess (`x_k = x_init`, `u = 0`, slacks 0) with `check.settings`:
///
/// - IPOPT solved: ours must be `Solved` with every input within `u_tol` of IPOPT's, or at
///   another point whose KKT residuals with the twin's functions (in CasADi's sign convention,
///   feasibility included) are within `kkt_tol`;
/// - IPOPT reported `Infeasible_Problem_Detected`: ours must report `Infeasible`, or solve at
///   a certified KKT point (the problem is feasible after all: IPOPT's verdict is local);
/// - any other IPOPT status is skipped and counted.
///
/// Also at every instance: our objective and constraints equal the twin's at the initial guess
/// and at IPOPT's solution (`eval_tol`), and IPOPT's solution passes the KKT check itself.
///
/// Returns the report, or [`CheckError::Fixtures`] with it when an instance fails (outside the
/// known gaps) or a known gap passes.
pub fn check_fixtures<M: OcpModel + Sync + ?Sized>(
    model: &M,
    twin: &Twin,
    check: &FixtureCheck,
) -> Result<FixtureReport, CheckError> {
    let start = Instant::now();
    crate::check_export(model, twin)?;
    let man = twin.manifest();
    let structure = util::structure_error(model, twin);
    // The structure, once: the same transcription as every solve's.
    let probe =
        OcpSolver::new(ByRef(model), check.settings).map_err(|e| util::setup_error(model, e))?;
    check_shape(probe.nlp(), man, &structure)?;
    drop(probe);
    TwinNlp::load(twin, &structure)?;
    let fx = read_fixtures(&twin.dir().join("fixtures.json"), man)?;
    let threads = match check.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        t => t,
    }
    .clamp(1, fx.instances.len().max(1));
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Outcome>> = Mutex::new(Vec::new());
    let first_error: Mutex<Option<CheckError>> = Mutex::new(None);
    std::thread::scope(|sc| {
        for _ in 0..threads {
            sc.spawn(|| {
                let run = || -> Result<(), CheckError> {
                    let mut judge = Judge {
                        man,
                        c: TwinNlp::load(twin, &structure)?,
                        grad: vec![0.0; man.n],
                        g: vec![0.0; man.m],
                        jac: vec![0.0; man.m * man.n],
                    };
                    while let Some(inst) = fx.instances.get(next.fetch_add(1, Ordering::Relaxed)) {
                        let o = solve_one(model, check, &mut judge, inst)?;
                        done.lock().unwrap_or_else(|e| e.into_inner()).push(o);
                    }
                    Ok(())
                };
                if let Err(e) = run() {
                    // Stop the other workers too.
                    next.store(usize::MAX / 2, Ordering::Relaxed);
                    first_error
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .get_or_insert(e);
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    let outcomes = done.into_inner().unwrap_or_else(|e| e.into_inner());
    let mut rep = FixtureReport::tally(&man.name, fx.instances.len(), outcomes, &check.known_gaps);
    rep.time = start.elapsed();
    if rep.passed() {
        Ok(rep)
    } else {
        Err(CheckError::Fixtures(Box::new(rep)))
    }
}

/// IPOPT's initial guess: `x_k = x_init` for k = 0..N, inputs and slacks zero.
fn initial_guess(inst: &Instance, man: &Manifest) -> Vec<f64> {
    let (nx, nxu) = (man.nx, man.nx + man.nu);
    let mut z = vec![0.0; man.n];
    for k in 0..=man.horizon {
        z[k * nxu..k * nxu + nx].copy_from_slice(&inst.x_init);
    }
    z
}

/// Largest relative difference of our objective and constraints at `z` from the twin's.
fn eval_error<M: OcpModel, B: QpBackend>(
    s: &mut OcpSolver<M, B>,
    judge: &mut Judge<'_>,
    z: &[f64],
    pp: &[f64],
) -> Result<f64, CheckError> {
    let mut c = vec![0.0; s.num_constraints()];
    let f = s.evaluate(z, &mut c).map_err(|e| CheckError::Setup {
        model: s.layout().name.to_string(),
        reason: e.to_string(),
    })?;
    let mut err = rel_err(f, judge.objective(z, pp)?);
    for (a, b) in c.iter().zip(judge.constraints(z, pp)?) {
        err = err.max(rel_err(*a, *b));
    }
    Ok(err)
}

/// Our KKT residuals in CasADi's convention: `lam_g = -lambda`, `lam_x = mu_upper - mu_lower`.
fn our_kkt<M: OcpModel, B: QpBackend>(
    s: &OcpSolver<M, B>,
    judge: &mut Judge<'_>,
    pp: &[f64],
    p: &[f64],
) -> Result<Kkt, TwinError> {
    let lam_g: Vec<f64> = s.multipliers().iter().map(|l| -l).collect();
    let lam_x: Vec<f64> = (s.upper_bound_multipliers().iter())
        .zip(s.lower_bound_multipliers())
        .map(|(u, l)| u - l)
        .collect();
    judge.kkt(s.primal(), pp, p, &lam_g, &lam_x)
}

fn describe(inst: &Instance, r: &SolveResult) -> String {
    format!(
        "instance {} ({}): IPOPT {}, ours {:?} after {} SQP iterations ({} elastic, {} restarts), \
         objective {:e} (IPOPT {})",
        inst.id,
        inst.category,
        inst.status,
        r.status,
        r.sqp_iterations,
        r.elastic_iterations,
        r.restarts,
        r.objective,
        inst.objective
            .map_or("none".to_string(), |f| format!("{f:e}")),
    )
}

/// Solves one instance with the check's backend and judges it.
fn solve_one<M: OcpModel + ?Sized>(
    model: &M,
    check: &FixtureCheck,
    judge: &mut Judge<'_>,
    inst: &Instance,
) -> Result<Outcome, CheckError> {
    match check.backend {
        SolverBackend::Clarabel => solve_with::<M, ClarabelQp>(model, check, judge, inst),
        SolverBackend::Structured => solve_with::<M, StructuredQp>(model, check, judge, inst),
    }
}

/// Solves one instance with the backend `B` and judges it.
fn solve_with<M: OcpModel + ?Sized, B: QpBackend>(
    model: &M,
    check: &FixtureCheck,
    judge: &mut Judge<'_>,
    inst: &Instance,
) -> Result<Outcome, CheckError> {
    let man = judge.man;
    let input = |what: &str, e: ocp_runtime::InputError| {
        util::setup_error(model, format!("instance {} {what}: {e}", inst.id))
    };
    let mut s = OcpSolver::<_, B>::with_backend(ByRef(model), check.settings, &Default::default())
        .map_err(|e| util::setup_error(model, e))?;
    s.set_initial_state(&inst.x_init)
        .map_err(|e| input("initial state", e))?;
    s.set_params(&inst.p).map_err(|e| input("parameters", e))?;
    for (k, sk) in inst.s.iter().enumerate() {
        s.set_stage_params(k, sk)
            .map_err(|e| input("stage parameters", e))?;
    }
    for (k, stage) in inst.obstacles.iter().enumerate() {
        for (i, o) in stage.iter().enumerate() {
            s.set_obstacle(k, i, o).map_err(|e| input("obstacle", e))?;
        }
    }
    let pp = inst.nlp_params();
    let z0 = initial_guess(inst, man);
    let mut out = Outcome {
        id: inst.id,
        verdict: Verdict::Skipped,
        restarted: false,
        eval_err: 0.0,
        kkt_ipopt: None,
        other_failures: Vec::new(),
    };
    // Our NLP against the twin's, at the initial guess and IPOPT's solution.
    let mut err = eval_error(&mut s, judge, &z0, &pp)?;
    if let Some(z) = &inst.z {
        err = err.max(eval_error(&mut s, judge, z, &pp)?);
    }
    out.eval_err = err;
    if !(err <= check.eval_tol) {
        out.other_failures.push(format!(
            "instance {} ({}): our objective or constraints differ from the twin's by {err:.3e} (relative; tolerance {:.0e})",
            inst.id, inst.category, check.eval_tol
        ));
    }
    // The KKT check itself, on IPOPT's solution and multipliers.
    if let (Some(z), Some(lg), Some(lx)) = (&inst.z, &inst.lam_g, &inst.lam_x) {
        let k = judge.kkt(z, &pp, &inst.p, lg, lx)?;
        out.kkt_ipopt = Some(k.max());
        if !(k.max() <= check.kkt_tol) {
            out.other_failures.push(format!(
                "instance {} ({}): IPOPT's own solution fails the KKT check: {k} (tolerance {:.0e})",
                inst.id, inst.category, check.kkt_tol
            ));
        }
    }
    s.set_warm_start(&z0, None)
        .map_err(|e| input("initial guess", e))?;
    let r = s.solve();
    out.restarted = r.restarts > 0 && r.status == SolveStatus::Solved;
    let kkt_tol = check.kkt_tol;
    out.verdict = match inst.status.as_str() {
        SOLVED if inst.success => {
            let u = inst.u.as_deref().unwrap_or_default();
            if r.status != SolveStatus::Solved {
                let k = our_kkt(&s, judge, &pp, &inst.p)?;
                Verdict::Failed(format!(
                    "{}; CasADi KKT at our point: {k}",
                    describe(inst, &r)
                ))
            } else {
                let mut du = 0.0f64;
                for (k, uk) in u.iter().enumerate() {
                    for (a, b) in s.input(k).iter().zip(uk) {
                        du = du.max((a - b).abs());
                    }
                }
                if du.is_nan() {
                    du = f64::INFINITY;
                }
                if du <= check.u_tol {
                    Verdict::Agreed(du)
                } else {
                    let k = our_kkt(&s, judge, &pp, &inst.p)?;
                    let text = format!(
                        "{}; max |du| {du:.3e} (tolerance {:.0e}), CasADi KKT at our point: {k} (tolerance {kkt_tol:.0e})",
                        describe(inst, &r),
                        check.u_tol
                    );
                    if k.max() <= kkt_tol {
                        Verdict::OtherMinimum {
                            kkt: k.max(),
                            lower: inst.objective.is_some_and(|f| r.objective < f),
                            text,
                        }
                    } else {
                        Verdict::Failed(text)
                    }
                }
            }
        }
        INFEASIBLE => {
            if r.status == SolveStatus::Infeasible {
                Verdict::InfeasibleAgreed
            } else {
                let k = our_kkt(&s, judge, &pp, &inst.p)?;
                let text = format!(
                    "{}; CasADi KKT at our point: {k} (tolerance {kkt_tol:.0e})",
                    describe(inst, &r)
                );
                if r.status == SolveStatus::Solved && k.max() <= kkt_tol {
                    Verdict::FeasibleAfterAll(text)
                } else {
                    Verdict::Failed(text)
                }
            }
        }
        _ => Verdict::Skipped,
    };
    Ok(out)
}
