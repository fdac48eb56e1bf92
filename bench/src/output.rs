//! The two outputs (the instances for `codegen/bench_ipopt.py`, our timings) and the printed
//! summary.

use crate::bicycle::Step;
use crate::open::{self, OpenTiming, Settings};
use crate::record::Instance;
use crate::replay::{median, percentile, Profile, Timing};
use problems::registry::{self, Kind, Robot};
use serde_json::{json, Map, Value};
use std::path::Path;

fn robot_name(robot: Robot) -> &'static str {
    match robot {
        Robot::DoubleIntegrator => "double integrator",
        Robot::Unicycle => "unicycle",
    }
}

fn status_name(s: ocp_runtime::SolveStatus) -> String {
    format!("{s:?}")
}

/// The fields every record of both outputs carries, merged into `rest`.
fn with_header(id: usize, inst: &Instance, mut rest: Value) -> Value {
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
}

/// The instances in the input format of `codegen/bench_ipopt.py`: the warm start in CasADi's
/// sign convention (`lam_g = -lambda`, `lam_x = mu_upper - mu_lower`).
pub fn instances_json(all: &[Instance]) -> Value {
    let records = all.iter().enumerate().map(|(id, inst)| {
        let p_named: Map<String, Value> = inst
            .param_names
            .iter()
            .zip(&inst.p)
            .map(|(n, v)| (n.to_string(), json!(v)))
            .collect();
        let body = json!({
            "x_init": inst.x_init,
            "p": inst.p,
            "p_named": p_named,
            "obstacles": inst.obstacles,
            "z_warm": inst.z,
            "lam_g_warm": inst.lam.iter().map(|l| -l).collect::<Vec<f64>>(),
            "lam_x_warm": inst.lam_x,
            "ours_status": status_name(inst.status),
            "ours_u0": inst.u0,
        });
        with_header(id, inst, body)
    });
    Value::Array(records.collect())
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

/// OpEn's replays of one instance: the last one's verdict, every wall time.
fn open_json(t: &OpenTiming) -> Value {
    let o = &t.last;
    json!({
        "t_min": t.times.iter().copied().fold(f64::INFINITY, f64::min),
        "t_median": median(&t.times),
        "t_all": t.times,
        "status": o.status,
        "converged": o.converged,
        "violation": if o.violation.is_finite() { json!(o.violation) } else { Value::Null },
        "success": o.success,
        "outer_iterations": o.outer_iterations,
        "inner_iterations": o.inner_iterations,
        "u0": o.u0,
    })
}

/// OpEn's version and the settings of its replays.
fn open_settings_json(s: &Settings) -> Value {
    json!({
        "crate": "optimization_engine",
        "version": open::VERSION,
        "method": "PANOC inside the augmented Lagrangian method (AlmOptimizer)",
        "epsilon_tolerance": s.epsilon,
        "delta_tolerance": s.delta,
        "max_violation": s.max_violation,
        "max_outer_iterations": s.max_outer_iterations,
        "max_inner_iterations": s.max_inner_iterations,
        "max_time_s": s.max_time.as_secs_f64(),
        "lbfgs_memory": s.lbfgs_memory,
        "initial_penalty": s.initial_penalty,
        "penalty_update_factor": s.penalty_update_factor,
        "initial_inner_tolerance": s.initial_inner_tolerance,
        "inner_tolerance_update_factor": s.inner_tolerance_update_factor,
        "sufficient_decrease_coefficient": s.sufficient_decrease,
        "y_max": s.y_max,
    })
}

/// The replay with the timers on: its solve time, SQP iterations and, per phase, the time
/// in seconds and the number of entries (`[t, n]`).
fn profile_json(p: &Option<Profile>) -> Value {
    let Some(p) = p else {
        return Value::Null;
    };
    let phases: Map<String, Value> = p
        .phases
        .iter()
        .map(|(ph, t, n)| (ph.name().to_string(), json!([t.as_secs_f64(), n])))
        .collect();
    json!({
        "solve_time": p.solve_time,
        "wall_on": p.wall_on,
        "wall_off": p.wall_off,
        "sqp_iterations": p.sqp_iterations,
        "phases": phases,
    })
}

/// Our timings: the run's settings and, per instance, the closed-loop solve, both timed
/// replays, the replay with the timers on and, when run, OpEn's replays.
pub fn timings_json(
    all: &[Instance],
    sqp: &[Timing],
    rti: &[Timing],
    clarabel: (&[Timing], &[Option<Profile>]),
    profiles: &[Option<Profile>],
    open: Option<(&Settings, &[OpenTiming])>,
    run: Value,
) -> Value {
    let records = all.iter().enumerate().map(|(id, inst)| {
        let mut body = json!({
            "closed_loop": {
                "t": inst.closed_loop_time,
                "status": status_name(inst.status),
                "u0": inst.u0,
            },
            "sqp": timing_json(&sqp[id]),
            "rti": timing_json(&rti[id]),
            "profile": profile_json(&profiles[id]),
            "clarabel": timing_json(&clarabel.0[id]),
            "profile_clarabel": profile_json(&clarabel.1[id]),
        });
        if let (Some((_, open)), Value::Object(m)) = (open, &mut body) {
            m.insert("open".to_string(), open_json(&open[id]));
        }
        with_header(id, inst, body)
    });
    let mut out = run;
    if let Value::Object(m) = &mut out {
        m.insert(
            "settings".to_string(),
            json!(format!("{:?}", registry::settings())),
        );
        m.insert(
            "soft_iteration_limit".to_string(),
            json!(registry::SOFT_ITERATION_LIMIT),
        );
        m.insert(
            "timer".to_string(),
            json!("std::time::Instant around OcpSolver::solve()"),
        );
        if let Some((s, _)) = open {
            m.insert("open_settings".to_string(), open_settings_json(s));
        }
        m.insert("instances".to_string(), Value::Array(records.collect()));
    }
    out
}

/// Writes `v` to `path`, creating its directory.
pub fn write(path: &Path, v: &Value) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    let text = serde_json::to_string(v).map_err(|e| e.to_string())?;
    std::fs::write(path, text + "\n").map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Prints how often the replay reproduces the closed loop, and the median and p99 of the
/// per-instance median times per robot and controller.
pub fn print_summary(all: &[Instance], sqp: &[Timing], rti: &[Timing], cases: u32, repeat: usize) {
    let replay_same = all
        .iter()
        .zip(sqp)
        .filter(|(i, t)| t.status == Some(i.status) && max_abs_diff(&t.u0, &i.u0) <= 1e-9)
        .count();
    let cold = all.iter().filter(|i| i.cold).count();
    println!(
        "{} instances ({cold} cold starts) from {cases} cases x 2 robots x 4 controllers; {repeat} repeats",
        all.len()
    );
    println!(
        "replay reproduces the closed-loop status and u0 (|du0| <= 1e-9) on {replay_same} of {}",
        all.len()
    );
    println!(
        "{:<18} {:<10} {:>6} {:>8} {:>11} {:>11} {:>11} {:>11}",
        "robot", "controller", "inst", "solved", "SQP med", "SQP p99", "RTI med", "RTI p99"
    );
    for (label, idx) in groups(all) {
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
}

/// Prints the full SQP with Clarabel alone against the same SQP with the default (structured)
/// backend: statuses and first inputs that agree, and the median and p99 of the per-instance
/// median times with their ratios.
pub fn print_clarabel(sqp: &[Timing], clarabel: &[Timing]) {
    let same_status = sqp
        .iter()
        .zip(clarabel)
        .filter(|(a, b)| a.status == b.status)
        .count();
    let du0: Vec<f64> = sqp
        .iter()
        .zip(clarabel)
        .filter(|(a, b)| a.status == b.status)
        .map(|(a, b)| max_abs_diff(&a.u0, &b.u0))
        .collect();
    let close = du0.iter().filter(|&&d| d <= 1e-6).count();
    let ts: Vec<f64> = sqp.iter().map(|t| median(&t.times)).collect();
    let tc: Vec<f64> = clarabel.iter().map(|t| median(&t.times)).collect();
    let (ms, ps) = (median(&ts), percentile(&ts, 99.0));
    let (mc, pc) = (median(&tc), percentile(&tc, 99.0));
    println!(
        "Clarabel alone: same status on {same_status} of {}, |du0| <= 1e-6 on {close} of them",
        sqp.len()
    );
    println!(
        "  SQP with the structured backend {:.3} ms median, {:.3} ms p99; with Clarabel alone {:.3} ms, {:.3} ms (structured {:.2}x, {:.2}x faster)",
        ms * 1e3,
        ps * 1e3,
        mc * 1e3,
        pc * 1e3,
        mc / ms,
        pc / ps,
    );
}

/// Prints OpEn's solved count against our SQP's, its median and p99 of the per-instance
/// median times, the ratios to our SQP's, and the first-input agreement where both solved.
pub fn print_open(s: &Settings, sqp: &[Timing], open: &[OpenTiming]) {
    let ok = |t: &Timing| t.status.is_some_and(|s| s.is_ok());
    let solved = open.iter().filter(|t| t.last.success).count();
    let sqp_solved = sqp.iter().filter(|t| ok(t)).count();
    let to: Vec<f64> = open.iter().map(|t| median(&t.times)).collect();
    let ts: Vec<f64> = sqp.iter().map(|t| median(&t.times)).collect();
    let du0: Vec<f64> = sqp
        .iter()
        .zip(open)
        .filter(|(s, o)| ok(s) && o.last.success)
        .map(|(s, o)| max_abs_diff(&s.u0, &o.last.u0))
        .collect();
    let du0 = match du0.iter().copied().reduce(f64::max) {
        Some(d) => format!("{d:.1e} on {} instances", du0.len()),
        None => "- (none)".to_string(),
    };
    let (m, p) = (median(&to), percentile(&to, 99.0));
    println!(
        "OpEn {} (PANOC + ALM, epsilon {:e}, delta {:e}, limit {} s): solved {solved} of {} \
         (SQP {sqp_solved}); median {:.3} ms, p99 {:.3} ms; OpEn/SQP {:.1} at the median, \
         {:.1} at p99; max |du0| vs SQP where both solved {du0}",
        open::VERSION,
        s.epsilon,
        s.delta,
        s.max_time.as_secs_f64(),
        open.len(),
        m * 1e3,
        p * 1e3,
        m / median(&ts),
        p / percentile(&ts, 99.0),
    );
}

/// The summary's rows: each robot and controller, then all instances.
fn groups(all: &[Instance]) -> Vec<(String, Vec<usize>)> {
    let mut groups = Vec::new();
    for robot in [Robot::DoubleIntegrator, Robot::Unicycle] {
        for kind in Kind::ALL {
            let idx = (0..all.len())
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
    groups
}

/// The bicycle example's steps: cold or warm, the median time of the timed runs, the status
/// and the run with the timers on.
pub fn bicycle_json(steps: &[Step]) -> Value {
    let records = steps.iter().enumerate().map(|(n, s)| {
        json!({
            "step": n,
            "cold_start": s.cold,
            "t_median": s.t_median(),
            "t_all": s.times,
            "status": s.status.map(status_name),
            "profile": profile_json(&s.profile),
        })
    });
    json!({ "model": "problems::examples::bicycle::Bicycle", "steps": records.collect::<Vec<_>>() })
}

/// Prints the bicycle's cold and warm medians.
pub fn print_bicycle(steps: &[Step]) {
    let pick = |cold: bool| -> Vec<f64> {
        steps
            .iter()
            .filter(|s| s.cold == cold)
            .map(Step::t_median)
            .collect()
    };
    let (cold, warm) = (pick(true), pick(false));
    let first: Vec<f64> = steps.iter().take(8).map(Step::t_median).collect();
    println!(
        "bicycle (N 20, {} steps): {} cold, median {:.3} ms; warm median {:.3} ms; first 8 steps median {:.3} ms",
        steps.len(),
        cold.len(),
        median(&cold) * 1e3,
        median(&warm) * 1e3,
        median(&first) * 1e3,
    );
}
