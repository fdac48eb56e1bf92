//! The SQP runtime against the IPOPT fixtures of `codegen/fixtures/`, for every instance of
//! every spec, started from IPOPT's initial guess (`x_k = x_init`, `u = 0`, `zeta = 0`).
//!
//! - IPOPT solved: ours must be `Solved` with every input within [`U_TOL`] of IPOPT's; a
//!   farther solution (another local minimum) must satisfy the KKT conditions of the CasADi
//!   NLP within [`KKT_TOL`], and is counted.
//! - IPOPT reported `Infeasible_Problem_Detected` on a spec with hard constraints: ours must
//!   report `Infeasible`.
//! - Any other IPOPT status is skipped and counted.
//!
//! Also, at the initial guess and at IPOPT's solution, the runtime's transcription must give
//! the objective and constraints of the CasADi NLP (relative error [`EVAL_TOL`]).
//!
//! Runs without the test harness so that the per-spec summary is always printed.

use cross_validation::compare::rel_err;
use cross_validation::fixtures::{self, Instance};
use cross_validation::kkt::{CasadiNlp, Kkt};
use cross_validation::{manifest, specs};
use ocp_runtime::{Multistart, OcpModel, OcpSolver, SolveResult, SolveStatus, SqpSettings};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Largest difference of any input from IPOPT's to count as the same solution.
const U_TOL: f64 = 1e-4;
/// Largest KKT residual of a solution that differs from IPOPT's.
const KKT_TOL: f64 = 1e-6;
/// Relative tolerance of the objective and constraints against the CasADi NLP.
const EVAL_TOL: f64 = 1e-10;

/// What happened on one spec.
#[derive(Default)]
struct Summary {
    spec: String,
    instances: usize,
    agreed: usize,
    other_minimum: usize,
    other_lower: usize,
    infeasible_agreed: usize,
    feasible_after_all: usize,
    /// Instances whose outcome came from a restart ([`Multistart::Failure`]).
    restarted: usize,
    skipped: usize,
    failures: Vec<String>,
    /// Failures of instances listed in `KNOWN_GAPS` (ids), reported but not failing the test.
    known: Vec<(usize, String)>,
    notes: Vec<String>,
    max_du_agreed: f64,
    max_kkt_other: f64,
    max_kkt_ipopt: f64,
    max_eval_err: f64,
    time: Duration,
}

/// Instances on which the SQP is known not to reach IPOPT's outcome yet, as `spec id` lines.
///
/// Every other instance must agree; a listed instance that now agrees fails the test too, so the
/// list can only shrink and always says exactly where the solver falls short.
const KNOWN_GAPS: &str = include_str!("data/known_sqp_gaps.txt");

fn known_gap(spec: &str, id: usize) -> bool {
    KNOWN_GAPS.lines().any(|l| {
        let mut w = l.split_whitespace();
        w.next() == Some(spec) && w.next().and_then(|i| i.parse().ok()) == Some(id)
    })
}

impl Summary {
    /// Records a solver outcome that differs from IPOPT's.
    fn fail_solve(&mut self, id: usize, text: String) {
        if known_gap(&self.spec, id) {
            self.known.push((id, text));
        } else {
            self.failures.push(text);
        }
    }

    fn line(&self) -> String {
        format!(
            "{:10} instances {:3}  agreed {:3}  other-minimum (KKT ok) {:2} (lower objective {:2})  infeasible agreed {:3}  \
             (IPOPT infeasible, KKT point found {:2})  from a restart {:2}  skipped {:2}  failed {:2}  | max |du| agreed {:.1e}, max KKT other {:.1e}, \
             max KKT of IPOPT's solutions {:.1e}, \
             max NLP eval err {:.1e}, {:.1} s",
            self.spec,
            self.instances,
            self.agreed,
            self.other_minimum,
            self.other_lower,
            self.infeasible_agreed,
            self.feasible_after_all,
            self.restarted,
            self.skipped,
            self.failures.len(),
            self.max_du_agreed,
            self.max_kkt_other,
            self.max_kkt_ipopt,
            self.max_eval_err,
            self.time.as_secs_f64()
        )
    }
}

/// The SQP settings of every solve.
///
/// The runtime's stationarity test is scaled, `||grad L||_inf / max(1, ||grad f||_inf / 100)`,
/// and `||grad f||_inf` reaches a few hundred on these problems (`alpha = 100`, `w_term = 10`),
/// a scale of at most about 5, so the tolerance is set to `1e-7` for a converged point to meet
/// the unscaled [`KKT_TOL`] that IPOPT's solutions (solved to `1e-10`) are held to.
/// Iterations: up to 200 per start. A failed solve is repeated from the other starting points
/// of the transcription ([`Multistart::Failure`]: a rollout with zero inputs, then one per
/// input bound), as a user who needs an answer would; `docs/validation.md` gives the outcome
/// with the runtime's default (restarts before an `Infeasible` verdict only) and without.
fn settings() -> SqpSettings {
    SqpSettings::builder()
        .tol_stationarity(1e-7)
        .max_iter(200)
        .multistart(Multistart::Failure)
        .build()
        .expect("settings")
}

/// Maps values in the order `from` to the order `to`, by name.
fn by_name(values: &[f64], from: &[String], to: &[&str]) -> Vec<f64> {
    to.iter()
        .map(|name| {
            let i = from.iter().position(|f| f == name);
            values[i.unwrap_or_else(|| panic!("{name} is not among {from:?}"))]
        })
        .collect()
}

/// IPOPT's initial guess: `x_k = x_init` for k = 0..N, inputs and slacks zero.
fn initial_guess(inst: &Instance, n: usize, nu: usize, horizon: usize) -> Vec<f64> {
    let nx = inst.x_init.len();
    let mut z = vec![0.0; n];
    for k in 0..=horizon {
        z[k * (nx + nu)..k * (nx + nu) + nx].copy_from_slice(&inst.x_init);
    }
    z
}

/// Largest relative error of the runtime's objective and constraints at `z` against CasADi's.
fn eval_error<M: OcpModel>(
    s: &mut OcpSolver<M>,
    nlp: &mut CasadiNlp,
    z: &[f64],
    pp: &[f64],
) -> f64 {
    let mut c = vec![0.0; s.num_constraints()];
    let f = s.evaluate(z, &mut c).expect("evaluate");
    let mut err = rel_err(f, nlp.objective(z, pp));
    for (a, b) in c.iter().zip(nlp.constraints(z, pp)) {
        err = err.max(rel_err(*a, *b));
    }
    err
}

/// Our KKT residuals in CasADi's convention: `lam_g = -lambda`, `lam_x = mu_upper - mu_lower`.
fn our_kkt<M: OcpModel>(s: &OcpSolver<M>, nlp: &mut CasadiNlp, pp: &[f64], p: &[f64]) -> Kkt {
    let lam_g: Vec<f64> = s.multipliers().iter().map(|l| -l).collect();
    let lam_x: Vec<f64> = (s.upper_bound_multipliers().iter())
        .zip(s.lower_bound_multipliers())
        .map(|(u, l)| u - l)
        .collect();
    nlp.kkt(s.primal(), pp, p, &lam_g, &lam_x)
}

/// Largest difference between our inputs and IPOPT's.
fn input_difference<M: OcpModel>(s: &OcpSolver<M>, u: &[Vec<f64>]) -> f64 {
    let mut d = 0.0f64;
    for (k, uk) in u.iter().enumerate() {
        assert_eq!(s.input(k).len(), uk.len(), "input {k} length");
        for (a, b) in s.input(k).iter().zip(uk) {
            d = d.max((a - b).abs());
        }
    }
    d
}

fn describe(inst: &Instance, r: &SolveResult) -> String {
    format!(
        "instance {} ({}): IPOPT {}, ours {:?} after {} SQP iterations ({} elastic), objective {:e} \
         (IPOPT {:?}), our residuals {:?}",
        inst.id,
        inst.category,
        inst.status,
        r.status,
        r.sqp_iterations,
        r.elastic_iterations,
        r.objective,
        inst.objective,
        r.kkt
    )
}

/// Solves every instance of one spec.
fn run<M: OcpModel + Default>(spec: &str) -> Summary {
    let start = Instant::now();
    let fx = fixtures::load(spec);
    let man = manifest::spec(spec);
    assert_eq!(
        fx.param_names, man.param_names,
        "{spec}: fixture parameter names"
    );
    assert_eq!(
        (fx.n, fx.m, fx.horizon),
        (man.n, man.m, man.horizon),
        "{spec}: sizes"
    );
    assert!(
        fx.initial_guess.starts_with("x_k = x_init"),
        "{spec}: {}",
        fx.initial_guess
    );
    let hard = matches!(man.kind.as_str(), "dc" | "dcbf" | "ours");
    let mut nlp = CasadiNlp::new(spec);
    let mut sum = Summary {
        spec: spec.into(),
        instances: fx.instances.len(),
        ..Default::default()
    };
    for inst in &fx.instances {
        let mut s = OcpSolver::new(M::default(), settings()).expect("solver setup");
        let lay = s.layout();
        assert_eq!(
            (s.num_variables(), s.num_constraints()),
            (man.n, man.m),
            "{spec}: NLP size"
        );
        let fields: Vec<String> = man.obstacle_fields.clone();
        s.set_initial_state(&inst.x_init).expect("initial state");
        s.set_params(&by_name(&inst.p, &fx.param_names, lay.params))
            .expect("params");
        for (k, stage) in inst.obstacles.iter().enumerate() {
            for (i, o) in stage.iter().enumerate() {
                s.set_obstacle(k, i, &by_name(o, &fields, lay.obstacle_fields))
                    .expect("obstacle");
            }
        }
        let pp = inst.nlp_params();
        let z0 = initial_guess(inst, man.n, man.nu, man.horizon);
        check_evaluation(&mut sum, &mut s, &mut nlp, inst, &z0, &pp);
        s.set_warm_start(&z0, None).expect("initial guess");
        let r = s.solve();
        if r.restarts > 0 && r.status == SolveStatus::Solved {
            sum.restarted += 1;
        }
        judge(&mut sum, &s, &mut nlp, inst, &pp, &r, hard);
    }
    sum.time = start.elapsed();
    sum
}

/// Checks the runtime's NLP against CasADi's at the initial guess and IPOPT's solution, and
/// the KKT checker itself on IPOPT's solution.
fn check_evaluation<M: OcpModel>(
    sum: &mut Summary,
    s: &mut OcpSolver<M>,
    nlp: &mut CasadiNlp,
    inst: &Instance,
    z0: &[f64],
    pp: &[f64],
) {
    let mut err = eval_error(s, nlp, z0, pp);
    if let Some(z) = &inst.z {
        err = err.max(eval_error(s, nlp, z, pp));
    }
    sum.max_eval_err = sum.max_eval_err.max(err);
    if let (Some(z), Some(lg), Some(lx)) = (&inst.z, &inst.lam_g, &inst.lam_x) {
        // The checker itself, on IPOPT's solution and multipliers.
        let k = nlp.kkt(z, pp, &inst.p, lg, lx);
        sum.max_kkt_ipopt = sum.max_kkt_ipopt.max(k.max());
        if !(k.max() <= KKT_TOL) {
            sum.failures
                .push(format!("instance {}: IPOPT's own KKT {k:?}", inst.id));
        }
    }
    if !(err <= EVAL_TOL) {
        sum.failures.push(format!(
            "instance {}: NLP evaluation differs by {err:e}",
            inst.id
        ));
    }
}

/// Holds our solve of `inst` against IPOPT's: the same solution (inputs within [`U_TOL`]) or
/// another certified KKT point, or the same infeasibility verdict on a hard spec.
fn judge<M: OcpModel>(
    sum: &mut Summary,
    s: &OcpSolver<M>,
    nlp: &mut CasadiNlp,
    inst: &Instance,
    pp: &[f64],
    r: &SolveResult,
    hard: bool,
) {
    match inst.status.as_str() {
        "Solve_Succeeded" if inst.success => {
            if r.status != SolveStatus::Solved {
                let k = our_kkt(s, nlp, pp, &inst.p);
                sum.fail_solve(inst.id, format!("{}; CasADi KKT {k:?}", describe(inst, r)));
                return;
            }
            let du = input_difference(s, inst.u.as_ref().expect("IPOPT inputs"));
            if du <= U_TOL {
                sum.agreed += 1;
                sum.max_du_agreed = sum.max_du_agreed.max(du);
                return;
            }
            let k = our_kkt(s, nlp, pp, &inst.p);
            let text = format!("{}; max |du| {du:.3e}, CasADi KKT {k:?}", describe(inst, r));
            if k.max() <= KKT_TOL {
                sum.other_minimum += 1;
                if inst.objective.is_some_and(|f| r.objective < f) {
                    sum.other_lower += 1;
                }
                sum.max_kkt_other = sum.max_kkt_other.max(k.max());
                sum.notes.push(format!("other minimum: {text}"));
            } else {
                sum.fail_solve(inst.id, text);
            }
        }
        "Infeasible_Problem_Detected" if hard => {
            if r.status == SolveStatus::Infeasible {
                sum.infeasible_agreed += 1;
                return;
            }
            let k = our_kkt(s, nlp, pp, &inst.p);
            let text = format!("{}; CasADi KKT {k:?}", describe(inst, r));
            if r.status == SolveStatus::Solved && k.max() <= KKT_TOL {
                // A KKT point of the CasADi NLP: the instance is feasible after all
                // (IPOPT's infeasibility detection is local).
                sum.feasible_after_all += 1;
                sum.notes.push(format!("feasible after all: {text}"));
            } else {
                sum.fail_solve(inst.id, text);
            }
        }
        _ => sum.skipped += 1,
    }
}

struct Run;

impl specs::Visit for Run {
    type Out = Summary;
    fn visit<M: OcpModel + Default + Send + 'static>(self, spec: &str) -> Summary {
        run::<M>(spec)
    }
}

fn main() {
    let names: Vec<&str> = specs::ALL.iter().map(|(n, _)| *n).collect();
    let next = AtomicUsize::new(0);
    let done = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(names.len());
    std::thread::scope(|sc| {
        for _ in 0..workers {
            sc.spawn(|| {
                while let Some(&spec) = names.get(next.fetch_add(1, Ordering::SeqCst)) {
                    let sum = specs::dispatch(spec, Run);
                    println!("{}", sum.line());
                    done.lock().unwrap().push(sum);
                }
            });
        }
    });
    let mut done = done.into_inner().unwrap();
    done.sort_by_key(|s| names.iter().position(|n| *n == s.spec));
    assert_eq!(done.len(), names.len(), "a spec did not finish");
    println!("\nsummary");
    let mut failed = 0;
    let mut known = 0;
    for s in &done {
        println!("{}", s.line());
        for n in &s.notes {
            println!("    {n}");
        }
        for f in &s.failures {
            println!("    FAILED: {f}");
        }
        for (_, k) in &s.known {
            println!("    known gap: {k}");
        }
        failed += s.failures.len();
        known += s.known.len();
        for l in KNOWN_GAPS
            .lines()
            .filter(|l| l.starts_with(&format!("{} ", s.spec)))
        {
            let id: usize = l
                .split_whitespace()
                .nth(1)
                .and_then(|i| i.parse().ok())
                .expect("id");
            if !s.known.iter().any(|(k, _)| *k == id) {
                println!("    FAILED: {} instance {id} is listed as a known gap but now agrees: remove it", s.spec);
                failed += 1;
            }
        }
    }
    println!("known gaps (listed in tests/tests/data/known_sqp_gaps.txt): {known}");
    if failed > 0 {
        eprintln!("{failed} instances failed");
        std::process::exit(1);
    }
}
