//! Solver benchmark on closed-loop CrowdNav instances.
//!
//!     solver-bench [--cases K] [--repeat R] [--gamma G] [--instances PATH] [--timings PATH]
//!                  [--bicycle PATH] [--no-open] [--open-epsilon E]
//!
//! 1. Runs closed-loop CrowdNav episodes (test cases `0..K`, 5 humans, time step 0.2 s) for
//!    both robots and every MPC controller (MPC-DC; MPC-D-CBF, SCMPC-CBF and Ours at
//!    `gamma = G`), each the registry's own `MpcController` with its closed-loop settings.
//!    A [`SolveHook`](problems::mpc::SolveHook) records every solve the controller makes (the
//!    stall escape's included) as an instance, with the data and the starting point it had.
//! 2. Replays every instance `R` times with full SQP and with one real-time iteration (RTI),
//!    each from the recorded starting point, and keeps the per-instance wall times of
//!    `solve()`.
//!    In the same loop, replays every instance `R` times with OpEn (`open.rs`: PANOC inside an
//!    augmented Lagrangian method, on the same NLP from the same starting point), unless
//!    `--no-open`.
//! 3. Replays every instance once more with full SQP and the solver's per-phase timers on
//!    (`SqpSettings::timers`), apart from the timed replays, whose times stay free of the
//!    timers' clock readings.
//! 4. Runs the bicycle example's closed loop (N 20) `R` times and once with the timers on
//!    (`bicycle`): its first step starts cold.
//! 5. Writes the instances in the input format of `codegen/bench_ipopt.py` and our timings,
//!    and prints a summary.
//!
//! The replay restores the primal point and every multiplier (the bound multipliers from
//! `mu_upper - mu_lower`, exact since at most one of the two is non-zero; they enter the
//! convergence test before the first QP, the active set guessed for it and the blend of a
//! shortened first step). The summary reports how often the replay reproduces the
//! closed-loop status and first input.

mod bicycle;
mod open;
mod output;
mod record;
mod replay;

use clap::Parser;
use open::{NewOpen, OpenReplay, OpenTiming};
use problems::registry::{self, Kind, Robot};
use record::{ClosedLoop, Instance};
use replay::{NewTimed, Profile, Replay, Timing, Timings};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(about = "Times our SQP and RTI on recorded closed-loop CrowdNav MPC instances")]
struct Args {
    /// Test cases 0..K per robot and controller.
    #[arg(long, default_value_t = 10)]
    cases: u32,
    /// Timed replays per instance and solver mode.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    repeat: u32,
    /// CBF decay rate of MPC-D-CBF, SCMPC-CBF and Ours.
    #[arg(long, default_value_t = 0.10, value_parser = gamma)]
    gamma: f64,
    /// Output: the instances, in the input format of codegen/bench_ipopt.py.
    #[arg(long, default_value = "bench/out/instances.json")]
    instances: PathBuf,
    /// Output: our timings per instance.
    #[arg(long, default_value = "bench/out/ours.json")]
    timings: PathBuf,
    /// Output: the bicycle example's steps, timed and with the timers on.
    #[arg(long, default_value = "bench/out/bicycle.json")]
    bicycle: PathBuf,
    /// Skip the OpEn replays.
    #[arg(long)]
    no_open: bool,
    /// OpEn's inner tolerance `epsilon_tolerance`, in (0, 0.1] (default: `open::SETTINGS`).
    #[arg(long, default_value_t = open::SETTINGS.epsilon, value_parser = open_epsilon)]
    open_epsilon: f64,
}

fn open_epsilon(s: &str) -> Result<f64, String> {
    let e: f64 = s.parse().map_err(|e| format!("{e}"))?;
    let first = open::SETTINGS.initial_inner_tolerance;
    if e > 0.0 && e <= first {
        Ok(e)
    } else {
        Err(format!(
            "must be in (0, {first}], OpEn's first inner tolerance"
        ))
    }
}

fn gamma(s: &str) -> Result<f64, String> {
    let g: f64 = s.parse().map_err(|e| format!("{e}"))?;
    registry::check_gamma(g).map_err(|e| e.to_string())
}

/// Every instance met in closed loop, robot by robot and controller by controller.
fn record(args: &Args) -> Result<Vec<Instance>, String> {
    let mut all = Vec::new();
    for robot in [Robot::DoubleIntegrator, Robot::Unicycle] {
        for kind in Kind::ALL {
            let run = ClosedLoop {
                robot,
                kind,
                gamma: args.gamma,
                cases: args.cases,
            };
            let v = registry::with_model(robot, kind, run)?;
            eprintln!(
                "closed loop {robot:?} {}: {} instances",
                kind.name(),
                v.len()
            );
            all.extend(v);
        }
    }
    Ok(all)
}

/// The timed replays of every instance (with OpEn too when `open` has its settings): the
/// repetitions are the outer loop, so that a burst of load on the shared machine hits one
/// repetition of many instances rather than every repetition of a few.
fn replay(all: &[Instance], repeat: u32, open: Option<open::Settings>) -> Result<Replays, String> {
    let mut sqp = vec![Timing::default(); all.len()];
    let mut rti = vec![Timing::default(); all.len()];
    let mut clarabel = vec![Timing::default(); all.len()];
    let mut open_t = vec![OpenTiming::default(); all.len()];
    let mut specs: Vec<&str> = all.iter().map(|i| i.spec).collect();
    specs.dedup();
    let by_spec: Vec<Vec<usize>> = specs
        .iter()
        .map(|s| (0..all.len()).filter(|&i| all[i].spec == *s).collect())
        .collect();
    let mut timed: Vec<Box<dyn Replay>> = Vec::new();
    for idx in &by_spec {
        let first = &all[idx[0]];
        timed.push(registry::with_model(
            first.robot,
            first.kind,
            NewTimed(first.kind),
        )?);
    }
    let mut peers: Vec<Box<dyn OpenReplay>> = Vec::new();
    if let Some(settings) = open {
        for idx in &by_spec {
            let first = &all[idx[0]];
            let op = NewOpen(settings);
            peers.push(registry::with_model(first.robot, first.kind, op)?);
        }
    }
    for rep in 0..repeat {
        let mut out = Timings {
            sqp: &mut sqp,
            rti: &mut rti,
            clarabel: &mut clarabel,
        };
        for (t, idx) in timed.iter_mut().zip(&by_spec) {
            t.replay(all, idx, &mut out);
        }
        for (o, idx) in peers.iter_mut().zip(&by_spec) {
            o.replay(all, idx, &mut open_t);
        }
        eprintln!("replay {}/{repeat} done", rep + 1);
    }
    let mut profiles = vec![None; all.len()];
    let mut profiles_clarabel = vec![None; all.len()];
    for (t, idx) in timed.iter_mut().zip(&by_spec) {
        t.profile(all, idx, [&mut profiles, &mut profiles_clarabel]);
    }
    eprintln!("replay with the per-phase timers done");
    let open = open.map(|s| (s, open_t));
    Ok(Replays {
        sqp,
        rti,
        clarabel,
        profiles,
        profiles_clarabel,
        open,
    })
}

/// Every replay of every instance.
struct Replays {
    sqp: Vec<Timing>,
    rti: Vec<Timing>,
    /// Full SQP with Clarabel alone.
    clarabel: Vec<Timing>,
    /// The replay with the timers on (`None` only for an instance not replayed), with the
    /// default backend and with Clarabel alone.
    profiles: Vec<Option<Profile>>,
    profiles_clarabel: Vec<Option<Profile>>,
    /// OpEn's settings and replays (`None` with `--no-open`).
    open: Option<(open::Settings, Vec<OpenTiming>)>,
}

fn run(args: &Args) -> Result<(), String> {
    let start = Instant::now();
    let all = record(args)?;
    let settings = open::Settings {
        epsilon: args.open_epsilon,
        ..open::SETTINGS
    };
    let r = replay(&all, args.repeat, (!args.no_open).then_some(settings))?;
    output::write(&args.instances, &output::instances_json(&all))?;
    let run = json!({ "cases": args.cases, "repeat": args.repeat, "gamma": args.gamma });
    let open = r.open.as_ref().map(|(s, t)| (s, t.as_slice()));
    let clarabel = (&r.clarabel[..], &r.profiles_clarabel[..]);
    let timings = output::timings_json(&all, &r.sqp, &r.rti, clarabel, &r.profiles, open, run);
    output::write(&args.timings, &timings)?;
    output::print_summary(&all, &r.sqp, &r.rti, args.cases, args.repeat as usize);
    output::print_clarabel(&r.sqp, &r.clarabel);
    if let Some((settings, open)) = open {
        output::print_open(settings, &r.sqp, open);
    }
    let steps = bicycle::measure(args.repeat)?;
    output::write(&args.bicycle, &output::bicycle_json(&steps))?;
    output::print_bicycle(&steps);
    println!(
        "wrote {}, {} and {} ({:.1} s)",
        args.instances.display(),
        args.timings.display(),
        args.bicycle.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("solver-bench: {e}");
            ExitCode::FAILURE
        }
    }
}
