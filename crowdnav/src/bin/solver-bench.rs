//! Solver benchmark on closed-loop CrowdNav instances.
//!
//!     solver-bench [--cases K] [--repeat R] [--instances PATH] [--timings PATH]
//!
//! 1. Runs closed-loop CrowdNav episodes (test cases `0..K`, 5 humans) for both robots and every
//!    MPC controller (MPC-DC; MPC-D-CBF, SCMPC-CBF and Ours at gamma = 0.10), driving
//!    `OcpSolver` like `problems::mpc::MpcController`: warm start shifted by one stage
//!    between steps, constant-velocity human prediction with the registry's spread
//!    (`problems::prediction`), brake and cold restart after a failed
//!    solve; without the controller's stall escapes (more solves from other rollouts when a
//!    solve plans to stand still, `problems::escape`), so that every step is one solve, and
//!    without its check of MPC-DC's distance constraint at the current state (a step that
//!    brakes without a solve), so that every step has an instance. Every MPC
//!    instance met is recorded with the starting point the solver used.
//! 2. Replays every recorded instance `R` times with full SQP and with one real-time iteration
//!    (RTI), each from the recorded starting point, and keeps the per-instance minimum and median
//!    wall time of `solve()`.
//! 3. Writes the instances in the input format of `codegen/bench_ipopt.py` (warm start in CasADi's
//!    sign convention: `lam_g = -lambda`, `lam_x = mu_upper - mu_lower`) and our timings, and
//!    prints a summary.
//!
//! The replay restores the primal point and every multiplier of the closed loop (the bound
//! multipliers from `mu_upper - mu_lower`, exact since at most one of the two is non-zero;
//! they enter the convergence test before the first QP, the active set guessed for it and the
//! blend of a shortened first step). The summary reports how often the replay reproduces the
//! closed-loop status and first input.

use clap::Parser;
use crowdnav::env::{Env, EnvConfig};
use crowdnav::scenario::Phase;
use ocp_runtime::{Nlp, OcpModel, OcpNlp, OcpSolver, SolveStatus, SqpMode, SqpSettings};
use problems::controller::{Action, Observation};
use problems::prediction;
use problems::registry::{self, Kind, ModelOp, Robot};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(about = "Times our SQP and RTI on recorded closed-loop CrowdNav MPC instances")]
struct Args {
    /// Test cases 0..K per robot and controller.
    #[arg(long, default_value_t = 10)]
    cases: u32,
    /// Timed replays per instance and solver mode.
    #[arg(long, default_value_t = 5)]
    repeat: usize,
    /// CBF decay rate of MPC-D-CBF, SCMPC-CBF and Ours.
    #[arg(long, default_value_t = 0.10)]
    gamma: f64,
    /// Output: the instances, in the input format of codegen/bench_ipopt.py.
    #[arg(long, default_value = "bench/out/instances.json")]
    instances: PathBuf,
    /// Output: our timings per instance.
    #[arg(long, default_value = "bench/out/ours.json")]
    timings: PathBuf,
}

/// One MPC instance met in closed loop, with the starting point of our solver.
struct Instance {
    spec: &'static str,
    robot: Robot,
    kind: Kind,
    case: u32,
    step: usize,
    x_init: Vec<f64>,
    p: Vec<f64>,
    param_names: &'static [&'static str],
    /// `(N+1) x M x [ox, oy, orad]`.
    obstacles: Vec<Vec<[f64; 3]>>,
    /// True when the solver started cold (first step of an episode, or after a failure).
    cold: bool,
    /// Primal starting point (after the shift, with `x_0 = x_init`, projected on the bounds; the
    /// solver's own initial guess when cold).
    z: Vec<f64>,
    /// Constraint multipliers of the starting point, our sign (`lambda >= 0` on `c >= 0`).
    lam: Vec<f64>,
    /// `mu_upper - mu_lower` per variable at the starting point.
    lam_x: Vec<f64>,
    status: SolveStatus,
    u0: Vec<f64>,
    closed_loop_time: f64,
}

/// Replay result of one mode for one instance.
#[derive(Default, Clone)]
struct Timing {
    times: Vec<f64>,
    status: Option<SolveStatus>,
    sqp_iterations: usize,
    qp_iterations: usize,
    u0: Vec<f64>,
}

fn spec_name(robot: Robot, kind: Kind) -> &'static str {
    match (robot, kind) {
        (Robot::DoubleIntegrator, Kind::MpcDc) => "di_dc",
        (Robot::DoubleIntegrator, Kind::MpcDcbf) => "di_dcbf",
        (Robot::DoubleIntegrator, Kind::ScmpcCbf) => "di_scmpc",
        (Robot::DoubleIntegrator, Kind::Ours) => "di_ours",
        (Robot::Unicycle, Kind::MpcDc) => "uni_dc",
        (Robot::Unicycle, Kind::MpcDcbf) => "uni_dcbf",
        (Robot::Unicycle, Kind::ScmpcCbf) => "uni_scmpc",
        (Robot::Unicycle, Kind::Ours) => "uni_ours",
    }
}

fn robot_name(robot: Robot) -> &'static str {
    match robot {
        Robot::DoubleIntegrator => "double integrator",
        Robot::Unicycle => "unicycle",
    }
}

fn write_state(robot: Robot, obs: &Observation<'_>, x: &mut [f64]) {
    let r = &obs.robot;
    match robot {
        Robot::DoubleIntegrator => {
            x.copy_from_slice(&[r.position[0], r.position[1], r.velocity[0], r.velocity[1]])
        }
        Robot::Unicycle => x.copy_from_slice(&[r.position[0], r.position[1], r.heading]),
    }
}

fn action(robot: Robot, u: &[f64]) -> Action {
    match robot {
        Robot::DoubleIntegrator => Action::Acceleration([u[0], u[1]]),
        Robot::Unicycle => Action::Unicycle {
            v: u[0],
            omega: u[1],
        },
    }
}

/// The predicted obstacles of one observation, as the controller predicts them (constant
/// velocity, discs spreading at the registry's spread), unobserved slots parked far away.
fn predict(obs: &Observation<'_>, horizon: usize, m: usize) -> Vec<Vec<[f64; 3]>> {
    (0..=horizon)
        .map(|k| {
            (0..m)
                .map(|i| match obs.humans.get(i) {
                    Some(h) => {
                        prediction::predict(h, k, obs.time_step, registry::PREDICTION_SPREAD)
                    }
                    None => [1e3, 1e3, 0.0],
                })
                .collect()
        })
        .collect()
}

fn load_solver<M: OcpModel>(s: &mut OcpSolver<M>, x: &[f64], p: &[f64], obs: &[Vec<[f64; 3]>]) {
    s.set_initial_state(x).expect("initial state");
    s.set_params(p).expect("parameters");
    for (k, stage) in obs.iter().enumerate() {
        for (i, o) in stage.iter().enumerate() {
            s.set_obstacle(k, i, o).expect("obstacle");
        }
    }
}

fn load_nlp<M: OcpModel>(s: &mut OcpNlp<M>, x: &[f64], p: &[f64], obs: &[Vec<[f64; 3]>]) {
    s.set_initial_state(x).expect("initial state");
    s.set_params(p).expect("parameters");
    for (k, stage) in obs.iter().enumerate() {
        for (i, o) in stage.iter().enumerate() {
            s.set_obstacle(k, i, o).expect("obstacle");
        }
    }
}

/// Clips `z` onto the variable bounds of `nlp`, as the solver does before its first iteration.
fn project<M: OcpModel>(nlp: &OcpNlp<M>, z: &mut [f64]) {
    let sh = nlp.shape();
    let mut lo = vec![0.0; sh.lower_bounded.len()];
    let mut up = vec![0.0; sh.upper_bounded.len()];
    nlp.bounds(&mut lo, &mut up);
    for (&i, &l) in sh.lower_bounded.iter().zip(&lo) {
        z[i] = z[i].max(l);
    }
    for (&i, &u) in sh.upper_bounded.iter().zip(&up) {
        z[i] = z[i].min(u);
    }
}

/// Closed-loop episodes of one controller; returns every instance met.
fn closed_loop<M: OcpModel + Default>(
    robot: Robot,
    kind: Kind,
    gamma: f64,
    cases: u32,
) -> Vec<Instance> {
    let gamma = kind.uses_gamma().then_some(gamma);
    let tuning = registry::tuning(robot, kind, gamma).expect("tuning");
    let settings = registry::settings_for_kind(kind, registry::settings());
    let mut solver = OcpSolver::new(M::default(), settings).expect("solver");
    // As `MpcController::with_prediction_spread` sets it.
    solver.set_cold_first_barrier_rows(registry::PREDICTION_SPREAD > 0.0);
    let mut helper = OcpNlp::new(M::default()).expect("model");
    let lay = solver.layout();
    let index = |n: &str| lay.params.iter().position(|p| *p == n).expect("parameter");
    let mut p = vec![0.0; lay.np()];
    for (n, v) in &tuning {
        p[index(n)] = *v;
    }
    let (igx, igy, idt) = (index("gx"), index("gy"), index("dt"));
    let (nx, n) = (lay.nx(), solver.num_variables());
    let sh = solver.sqp().shape().clone();
    let mut out = Vec::new();
    for case in 0..cases {
        // The paper's time step (CrowdNav's own default file says 0.25 s).
        let config = EnvConfig {
            time_step: 0.2,
            ..EnvConfig::default()
        };
        let mut env = Env::new(config, Phase::Test, case).expect("test case");
        solver.reset_warm_start();
        let mut warm = false;
        let mut x = vec![0.0; nx];
        for step in 0.. {
            let humans = env.human_observations();
            let obs = env.observation(&humans);
            if warm {
                solver.shift_warm_start();
            }
            write_state(robot, &obs, &mut x);
            p[igx] = obs.goal[0];
            p[igy] = obs.goal[1];
            p[idt] = obs.time_step;
            let obstacles = predict(&obs, lay.horizon, lay.obstacles);
            load_solver(&mut solver, &x, &p, &obstacles);
            load_nlp(&mut helper, &x, &p, &obstacles);
            let mut z = vec![0.0; n];
            let mut lam = vec![0.0; solver.num_constraints()];
            let mut lam_x = vec![0.0; n];
            if warm {
                z.copy_from_slice(solver.primal());
                z[..nx].copy_from_slice(&x);
                lam.copy_from_slice(solver.multipliers());
                let sqp = solver.sqp();
                for (&i, &v) in sh.lower_bounded.iter().zip(sqp.lower_bound_multipliers()) {
                    lam_x[i] -= v;
                }
                for (&i, &v) in sh.upper_bounded.iter().zip(sqp.upper_bound_multipliers()) {
                    lam_x[i] += v;
                }
            } else {
                helper.initial_guess(&mut z);
            }
            project(&helper, &mut z);
            let t0 = Instant::now();
            let r = solver.solve();
            let closed_loop_time = t0.elapsed().as_secs_f64();
            let ok = r.status.is_ok();
            let u0 = solver.input(0).to_vec();
            out.push(Instance {
                spec: spec_name(robot, kind),
                robot,
                kind,
                case,
                step,
                x_init: x.clone(),
                p: p.clone(),
                param_names: lay.params,
                obstacles,
                cold: !warm,
                z,
                lam,
                lam_x,
                status: r.status,
                u0: u0.clone(),
                closed_loop_time,
            });
            let a = if ok {
                warm = true;
                action(robot, &u0)
            } else {
                solver.reset_warm_start();
                warm = false;
                Action::Brake
            };
            if env.step(&a).outcome.is_terminal() {
                break;
            }
        }
    }
    out
}

/// The closed-loop episodes of one controller ([`closed_loop`]), run on its model.
struct ClosedLoop {
    robot: Robot,
    kind: Kind,
    gamma: f64,
    cases: u32,
}

impl ModelOp for ClosedLoop {
    type Output = Vec<Instance>;

    fn apply<M: OcpModel + Default + Send + 'static>(self, _: M) -> Vec<Instance> {
        closed_loop::<M>(self.robot, self.kind, self.gamma, self.cases)
    }
}

/// The two timed solvers of one model (full SQP and RTI, closed-loop settings otherwise).
struct Timed<M: OcpModel> {
    sqp: OcpSolver<M>,
    rti: OcpSolver<M>,
}

impl<M: OcpModel + Default> Timed<M> {
    fn new(kind: Kind) -> Self {
        let full = registry::settings_for_kind(kind, registry::settings());
        let rti = SqpSettings {
            mode: SqpMode::Rti,
            ..full
        };
        rti.validate().expect("RTI settings");
        Timed {
            sqp: OcpSolver::new(M::default(), full).expect("solver"),
            rti: OcpSolver::new(M::default(), rti).expect("solver"),
        }
    }
}

/// Timed replays of the instances of one model, whichever it is.
trait Replay {
    /// Replays the instances `idx` of `all` once in both modes ([`replay`]).
    fn replay(&mut self, all: &[Instance], idx: &[usize], sqp: &mut [Timing], rti: &mut [Timing]);
}

impl<M: OcpModel + Default> Replay for Timed<M> {
    fn replay(&mut self, all: &[Instance], idx: &[usize], sqp: &mut [Timing], rti: &mut [Timing]) {
        replay(self, all, idx, sqp, rti);
    }
}

/// The timed solvers of controller `kind` ([`Timed::new`]), on its model.
struct NewTimed(Kind);

impl ModelOp for NewTimed {
    type Output = Box<dyn Replay>;

    fn apply<M: OcpModel + Default + Send + 'static>(self, _: M) -> Box<dyn Replay> {
        Box::new(Timed::<M>::new(self.0))
    }
}

fn replay_one<M: OcpModel>(s: &mut OcpSolver<M>, inst: &Instance, t: &mut Timing) {
    load_solver(s, &inst.x_init, &inst.p, &inst.obstacles);
    if inst.cold {
        s.reset_warm_start();
    } else {
        s.set_warm_start(&inst.z, Some(&inst.lam))
            .expect("warm start");
        let lower: Vec<f64> = inst.lam_x.iter().map(|&l| (-l).max(0.0)).collect();
        let upper: Vec<f64> = inst.lam_x.iter().map(|&l| l.max(0.0)).collect();
        s.set_bound_multipliers(&lower, &upper)
            .expect("bound multipliers");
    }
    let t0 = Instant::now();
    let r = s.solve();
    t.times.push(t0.elapsed().as_secs_f64());
    t.status = Some(r.status);
    t.sqp_iterations = r.sqp_iterations;
    t.qp_iterations = r.qp_iterations;
    t.u0 = s.input(0).to_vec();
}

/// Replays the instances of one spec (given by their indices) once in both modes.
fn replay<M: OcpModel + Default>(
    timed: &mut Timed<M>,
    all: &[Instance],
    idx: &[usize],
    sqp: &mut [Timing],
    rti: &mut [Timing],
) {
    for &i in idx {
        replay_one(&mut timed.sqp, &all[i], &mut sqp[i]);
        replay_one(&mut timed.rti, &all[i], &mut rti[i]);
    }
}

fn median(v: &[f64]) -> f64 {
    percentile(v, 50.0)
}

/// Percentile by linear interpolation between order statistics (numpy's default).
fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let pos = q / 100.0 * (s.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    s[lo] + (s[hi] - s[lo]) * (pos - lo as f64)
}

fn status_name(s: SolveStatus) -> String {
    format!("{s:?}")
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn timing_json(t: &Timing) -> Value {
    json!({
        "t_min": t.times.iter().copied().fold(f64::INFINITY, f64::min),
        "t_median": median(&t.times),
        "t_all": t.times,
        "status": t.status.map(status_name),
        "success": t.status.is_some_and(|s| s.is_ok()),
        "sqp_iterations": t.sqp_iterations,
        "qp_iterations": t.qp_iterations,
        "u0": t.u0,
    })
}

fn main() {
    let args = Args::parse();
    assert!(args.repeat >= 1, "--repeat must be at least 1");
    let robots = [Robot::DoubleIntegrator, Robot::Unicycle];
    let t_start = Instant::now();

    let mut all: Vec<Instance> = Vec::new();
    for robot in robots {
        for kind in Kind::ALL {
            let run = ClosedLoop {
                robot,
                kind,
                gamma: args.gamma,
                cases: args.cases,
            };
            let v = registry::with_model(robot, kind, run);
            eprintln!(
                "closed loop {} {}: {} instances",
                robot_name(robot),
                kind.name(),
                v.len()
            );
            all.extend(v);
        }
    }

    // Timed replays: the repetitions are the outer loop, so that a burst of load on the shared
    // machine hits one repetition of many instances rather than every repetition of a few.
    let mut sqp = vec![Timing::default(); all.len()];
    let mut rti = vec![Timing::default(); all.len()];
    let specs: Vec<&str> = {
        let mut s: Vec<&str> = all.iter().map(|i| i.spec).collect();
        s.dedup();
        s
    };
    let by_spec: Vec<Vec<usize>> = specs
        .iter()
        .map(|s| (0..all.len()).filter(|&i| all[i].spec == *s).collect())
        .collect();
    // One pair of timed solvers per spec met, on the model of its first instance.
    let mut timed: Vec<Box<dyn Replay>> = by_spec
        .iter()
        .map(|idx| {
            let first = &all[idx[0]];
            registry::with_model(first.robot, first.kind, NewTimed(first.kind))
        })
        .collect();
    for rep in 0..args.repeat {
        for (t, idx) in timed.iter_mut().zip(&by_spec) {
            t.replay(&all, idx, &mut sqp, &mut rti);
        }
        eprintln!("replay {}/{} done", rep + 1, args.repeat);
    }

    // The fields every record of both outputs carries, merged into `rest`.
    let with_header = |id: usize, inst: &Instance, mut rest: Value| {
        if let Value::Object(m) = &mut rest {
            m.extend([
                ("id".to_string(), json!(id)),
                ("spec".to_string(), json!(inst.spec)),
                ("robot".to_string(), json!(robot_name(inst.robot))),
                ("controller".to_string(), json!(inst.kind.name())),
                ("case".to_string(), json!(inst.case)),
                ("step".to_string(), json!(inst.step)),
                ("cold_start".to_string(), json!(inst.cold)),
            ]);
        }
        rest
    };
    // Instances for bench_ipopt.py.
    let instances: Vec<Value> = all
        .iter()
        .enumerate()
        .map(|(id, inst)| {
            let p_named: serde_json::Map<String, Value> = inst
                .param_names
                .iter()
                .zip(&inst.p)
                .map(|(n, v)| (n.to_string(), json!(v)))
                .collect();
            with_header(
                id,
                inst,
                json!({
                    "x_init": inst.x_init,
                    "p": inst.p,
                    "p_named": p_named,
                    "obstacles": inst.obstacles,
                    "z_warm": inst.z,
                    "lam_g_warm": inst.lam.iter().map(|l| -l).collect::<Vec<f64>>(),
                    "lam_x_warm": inst.lam_x,
                    "ours_status": status_name(inst.status),
                    "ours_u0": inst.u0,
                }),
            )
        })
        .collect();
    let timings: Vec<Value> = all
        .iter()
        .enumerate()
        .map(|(id, inst)| {
            with_header(
                id,
                inst,
                json!({
                    "closed_loop": {
                        "t": inst.closed_loop_time,
                        "status": status_name(inst.status),
                        "u0": inst.u0,
                    },
                    "sqp": timing_json(&sqp[id]),
                    "rti": timing_json(&rti[id]),
                }),
            )
        })
        .collect();
    for path in [&args.instances, &args.timings] {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).expect("output directory");
        }
    }
    let write = |path: &PathBuf, v: &Value| {
        let text = serde_json::to_string(v).expect("JSON");
        std::fs::write(path, text + "\n")
            .unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    };
    write(&args.instances, &Value::Array(instances));
    let settings = registry::settings();
    write(
        &args.timings,
        &json!({
            "cases": args.cases,
            "repeat": args.repeat,
            "gamma": args.gamma,
            "settings": format!("{settings:?}"),
            "soft_iteration_limit": registry::SOFT_ITERATION_LIMIT,
            "timer": "std::time::Instant around OcpSolver::solve()",
            "instances": timings,
        }),
    );

    // Summary.
    let replay_same = all
        .iter()
        .zip(&sqp)
        .filter(|(i, t)| t.status == Some(i.status) && max_abs_diff(&t.u0, &i.u0) <= 1e-9)
        .count();
    println!(
        "{} instances ({} cold starts) from {} cases x 2 robots x 4 controllers; {} repeats",
        all.len(),
        all.iter().filter(|i| i.cold).count(),
        args.cases,
        args.repeat
    );
    println!(
        "replay reproduces the closed-loop status and u0 (|du0| <= 1e-9) on {replay_same} of {}",
        all.len()
    );
    println!(
        "{:<18} {:<10} {:>6} {:>8} {:>11} {:>11} {:>11} {:>11}",
        "robot", "controller", "inst", "solved", "SQP med", "SQP p99", "RTI med", "RTI p99"
    );
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for robot in robots {
        for kind in Kind::ALL {
            let idx: Vec<usize> = (0..all.len())
                .filter(|&i| all[i].robot == robot && all[i].kind == kind)
                .collect();
            groups.push((
                format!("{:<18} {:<10}", robot_name(robot), kind.name()),
                idx,
            ));
        }
    }
    groups.push((
        format!("{:<18} {:<10}", "all", ""),
        (0..all.len()).collect(),
    ));
    for (label, idx) in &groups {
        let ts: Vec<f64> = idx.iter().map(|&i| median(&sqp[i].times)).collect();
        let tr: Vec<f64> = idx.iter().map(|&i| median(&rti[i].times)).collect();
        let solved = idx
            .iter()
            .filter(|&&i| sqp[i].status.is_some_and(|s| s.is_ok()))
            .count();
        println!(
            "{label} {:>6} {:>8} {:>8.3} ms {:>8.3} ms {:>8.3} ms {:>8.3} ms",
            idx.len(),
            solved,
            median(&ts) * 1e3,
            percentile(&ts, 99.0) * 1e3,
            median(&tr) * 1e3,
            percentile(&tr, 99.0) * 1e3,
        );
    }
    println!(
        "wrote {} and {} ({:.1} s)",
        args.instances.display(),
        args.timings.display(),
        t_start.elapsed().as_secs_f64()
    );
}
