//! Closed-loop timing of the hand-written `di_ours` model (N = 10, 5 walkers at constant
//! velocity, defaults of docs/controllers.md, alpha = 100, gamma = 0.1, eta = 0.3).
//!
//! `cargo bench -p ocp-runtime --bench closed_loop` prints median / p99 solve time and the mean
//! SQP iterations over all steps of several deterministic episodes. Default `SqpSettings`,
//! changed by the environment: `TOL`, `QP_TOL`, `MIN_EIG` (values), `NO_SOC`, `NO_GUESS` (no
//! active-set guess), `SINGLE_START` (`Multistart::Off`), `REPEATS`.

#[path = "../tests/common/mod.rs"]
mod common;

use common::{set_crowd, step, Di, Kind, Walker, N};
use ocp_runtime::{OcpSolver, SolveStatus, SqpSettings};
use std::time::Duration;

/// Deterministic pseudo-random numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn episode_crowd(rng: &mut Lcg) -> Vec<Walker> {
    (0..5)
        .map(|_| {
            let x = 1.5 + 5.0 * rng.next();
            let side = if rng.next() < 0.5 { -1.0 } else { 1.0 };
            let y = side * (1.0 + 2.0 * rng.next());
            let speed = 0.3 + 0.5 * rng.next();
            Walker {
                pos: [x, y],
                vel: [0.3 * (rng.next() - 0.5), -side * speed],
                radius: 0.3,
            }
        })
        .collect()
}

/// The bench's driver: settings from the environment, the timed loop, the printed table, in
/// that order; a script read top to bottom rather than a function to reuse.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut b = SqpSettings::builder();
    if let Some(v) = std::env::var("MIN_EIG").ok().and_then(|v| v.parse().ok()) {
        b = b.min_eigenvalue(v);
    }
    let env = |k: &str| std::env::var(k).ok();
    if let Some(v) = env("QP_TOL").and_then(|v| v.parse().ok()) {
        b = b.qp_tol(v);
    }
    if let Some(v) = env("TOL").and_then(|v| v.parse().ok()) {
        b = b.tol(v);
    }
    if env("NO_SOC").is_some() {
        b = b.second_order_correction(false);
    }
    if env("NO_GUESS").is_some() {
        b = b.qp_active_set_guess(None);
    }
    if env("SINGLE_START").is_some() {
        b = b.multistart(ocp_runtime::Multistart::Off);
    }
    let settings = b.build().expect("settings");
    let repeats: usize = env("REPEATS").and_then(|v| v.parse().ok()).unwrap_or(5);
    let mut best: Vec<Duration> = Vec::new();
    for rep in 0..repeats {
        let verbose = args.iter().any(|a| a == "--verbose");
        let episodes = 6;
        let steps = 60;
        let mut s = OcpSolver::new(Di(Kind::Ours), settings).expect("model");
        let p = Di(Kind::Ours).params([8.0, 0.0], 0.1);
        s.set_params(&p).expect("params");
        let mut rng = Lcg(12345);
        let mut times: Vec<Duration> = Vec::new();
        let (mut sqp, mut qp, mut failures, mut soc) = (0usize, 0usize, 0usize, 0usize);
        let mut statuses = std::collections::BTreeMap::new();
        for ep in 0..episodes {
            let crowd = episode_crowd(&mut rng);
            let mut x = [0.0, 0.0, 0.0, 0.0];
            s.reset_warm_start();
            for t in 0..steps {
                s.set_initial_state(&x).expect("state");
                set_crowd(&mut s, &crowd, t as f64 * 0.2, 0.2);
                let r = s.solve();
                times.push(r.solve_time);
                if verbose && r.sqp_iterations + r.soc_iterations > 6 {
                    println!(
                        "ep {ep} t {t}: {:?} sqp {} soc {} el {} qp {} time {:?} kkt {:?}",
                        r.status,
                        r.sqp_iterations,
                        r.soc_iterations,
                        r.elastic_iterations,
                        r.qp_iterations,
                        r.solve_time,
                        r.kkt
                    );
                }
                sqp += r.sqp_iterations;
                qp += r.qp_iterations;
                soc += r.soc_iterations;
                *statuses.entry(format!("{:?}", r.status)).or_insert(0) += 1;
                if r.status == SolveStatus::Solved {
                    x = step(&x, s.input(0), 0.2);
                    s.shift_warm_start();
                } else {
                    if verbose {
                        println!("episode {ep} step {t}: {r:?}");
                    }
                    // Brake: velocity to zero, stay in place; start the next solve cold.
                    failures += 1;
                    x[2] = 0.0;
                    x[3] = 0.0;
                    s.reset_warm_start();
                }
            }
        }
        if rep == 0 {
            best = times.clone();
        } else {
            for (b, t) in best.iter_mut().zip(&times) {
                *b = (*b).min(*t);
            }
        }
        if rep + 1 < repeats {
            continue;
        }
        let _ = N;
        times.sort();
        let n = times.len();
        let pct = |q: f64| times[((n as f64 - 1.0) * q).round() as usize];
        let us = |d: Duration| d.as_secs_f64() * 1e6;
        println!("di_ours closed loop: {episodes} episodes x {steps} steps = {n} solves");
        println!(
            "solve time  median {:.1} us  p90 {:.1} us  p99 {:.1} us  max {:.1} us",
            us(pct(0.5)),
            us(pct(0.9)),
            us(pct(0.99)),
            us(times[n - 1])
        );
        println!(
            "mean SQP iterations {:.2}  mean QP (interior-point) iterations {:.1}  SOC QPs {soc}",
            sqp as f64 / n as f64,
            qp as f64 / n as f64
        );
        println!("statuses {statuses:?}  failures (braked) {failures}");
        best.sort();
        let bp = |q: f64| us(best[((n as f64 - 1.0) * q).round() as usize]);
        println!(
        "per-step minimum over {repeats} identical runs: median {:.1} us  p99 {:.1} us  max {:.1} us",
        bp(0.5),
        bp(0.99),
        us(best[n - 1])
    );
    }
}
