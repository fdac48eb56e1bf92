//! Closed-loop timing of the macro-generated double-integrator "Ours" controller
//! (`problems::double_integrator::DiOurs`, N = 10, 5 walkers), driven through `OcpSolver` the way
//! `mpc::MpcController` drives it: shift the warm start, write state, goal and predicted
//! walkers (with the prediction spread, `problems::prediction`), solve, apply the first input;
//! on a failed solve brake and start the next solve cold (without the controller's stall
//! escape, `problems::escape`: every step is one solve).
//!
//! Scenario (deterministic): CrowdNav-like circle crossing. The robot goes from (0, -4) to
//! (0, 4); five walkers start on the circle of radius 4 (with noise) and walk at constant
//! velocity towards the diametrically opposite point. Time step 0.2 s (the paper's), tuning of
//! `registry::tuning(DoubleIntegrator, Ours, gamma)`.
//!
//! ```text
//! CARGO_TARGET_DIR=target-perf cargo bench -p problems --bench closed_loop
//! ```
//!
//! Every variant of the settings runs the same episodes; variants are interleaved within each
//! repetition so that they see the same machine load, and since identical runs give identical
//! iterates the per-step minimum over the repetitions filters out scheduling noise.
//! Environment: `REPEATS` (default 5), `EPISODES` (default 10), `STEPS` (default 80),
//! `GAMMA` (default 0.1), `VARIANTS` (comma-separated names, default all).

use ocp_runtime::{OcpModel, OcpSolver, SolveStatus, SqpSettings};
use problems::controller::Human;
use problems::double_integrator::DiOurs;
use problems::prediction::predict;
use problems::registry::{self, Kind, Robot};
use std::collections::BTreeMap;
use std::time::Duration;

const DT: f64 = 0.2;
const RADIUS: f64 = 4.0;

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

#[derive(Clone, Copy)]
struct Walker {
    pos: [f64; 2],
    vel: [f64; 2],
    radius: f64,
}

/// Five walkers on the circle, heading for the opposite point at 0.5-1 m/s, not overlapping
/// each other or the robot's start and goal at the start.
fn episode_crowd(rng: &mut Lcg) -> Vec<Walker> {
    let mut crowd: Vec<Walker> = Vec::new();
    while crowd.len() < 5 {
        let a = 2.0 * std::f64::consts::PI * rng.next();
        let px = RADIUS * a.cos() + rng.next() - 0.5;
        let py = RADIUS * a.sin() + rng.next() - 0.5;
        let clear = |q: [f64; 2]| (px - q[0]).hypot(py - q[1]) > 1.0;
        if !clear([0.0, -RADIUS]) || !clear([0.0, RADIUS]) || !crowd.iter().all(|w| clear(w.pos)) {
            continue;
        }
        let speed = 0.5 + 0.5 * rng.next();
        let (dx, dy) = (-2.0 * px, -2.0 * py);
        let d = dx.hypot(dy);
        crowd.push(Walker {
            pos: [px, py],
            vel: [speed * dx / d, speed * dy / d],
            radius: 0.3,
        });
    }
    crowd
}

/// Writes the state and the walkers' predictions over the horizon, as the controller predicts
/// them (constant velocity, discs spreading at the registry's spread).
fn load_step(s: &mut OcpSolver<DiOurs>, x: &[f64; 4], crowd: &[Walker], now: f64) {
    s.set_initial_state(x).expect("state");
    for k in 0..=s.layout().horizon {
        for (i, w) in crowd.iter().enumerate() {
            let h = Human {
                position: [w.pos[0] + now * w.vel[0], w.pos[1] + now * w.vel[1]],
                velocity: w.vel,
                radius: w.radius,
            };
            let o = predict(&h, k, DT, registry::PREDICTION_SPREAD);
            s.set_obstacle(k, i, &o).expect("obstacle");
        }
    }
}

#[derive(Default)]
struct Stats {
    times: Vec<Duration>,
    sqp: usize,
    qp: usize,
    soc: usize,
    /// Second-order corrections skipped (their QP not answered by the guess).
    skipped: usize,
    elastic: usize,
    guessed: usize,
    statuses: BTreeMap<String, usize>,
    min_clearance: f64,
    reached: usize,
    /// (warm start, SQP iterations) -> (solves, QP iterations, elastic QPs, SOC QPs).
    hist: BTreeMap<(bool, usize), [usize; 4]>,
    /// `max |u_0 - u_0*|` per step where both solves succeeded (accuracy pass only).
    du: Vec<f64>,
    /// (time, warm start, status, SQP iterations, IPM iterations, elastic QPs, SOC QPs).
    solves: Vec<(Duration, bool, SolveStatus, usize, usize, usize, usize)>,
}

/// Runs the closed loop. With `reference`, every step is also solved by that solver from the
/// same warm start (to its own tolerances) and the first inputs are compared. One loop over
/// the steps of a simulation, kept whole so that each step reads in order.
fn run(
    settings: SqpSettings,
    episodes: usize,
    steps: usize,
    gamma: f64,
    mut reference: Option<&mut OcpSolver<DiOurs>>,
) -> Stats {
    let tuning =
        registry::tuning(Robot::DoubleIntegrator, Kind::Ours, Some(gamma)).expect("tuning");
    let layout = DiOurs.layout();
    let index = |n: &str| layout.params.iter().position(|p| *p == n).expect("param");
    let mut params = vec![0.0; layout.np()];
    for (n, v) in &tuning {
        params[index(n)] = *v;
    }
    params[index("dt")] = DT;
    params[index("gx")] = 0.0;
    params[index("gy")] = RADIUS;
    let (a_max, r_robot) = (params[index("a_max")], params[index("r_robot")]);
    let mut s = OcpSolver::new(DiOurs, settings).expect("solver");
    s.set_params(&params).expect("params");
    if let Some(r) = reference.as_deref_mut() {
        r.set_params(&params).expect("params");
    }
    let mut rng = Lcg(2024);
    let mut st = Stats {
        min_clearance: f64::INFINITY,
        ..Stats::default()
    };
    for _ in 0..episodes {
        let crowd = episode_crowd(&mut rng);
        let mut x = [0.0, -RADIUS, 0.0, 0.0];
        let mut warm = false;
        s.reset_warm_start();
        for t in 0..steps {
            if (x[0]).hypot(x[1] - RADIUS) < 0.1 && x[2].hypot(x[3]) < 0.05 {
                st.reached += 1;
                break;
            }
            let now = t as f64 * DT;
            for w in &crowd {
                let c = (x[0] - w.pos[0] - now * w.vel[0]).hypot(x[1] - w.pos[1] - now * w.vel[1]);
                st.min_clearance = st.min_clearance.min(c - w.radius - r_robot);
            }
            if warm {
                s.shift_warm_start();
                // As `MpcController` does with a prediction spread.
                if registry::PREDICTION_SPREAD > 0.0 {
                    s.zero_first_barrier_multipliers();
                }
            }
            load_step(&mut s, &x, &crowd, now);
            let mut u_ref = None;
            if let Some(rs) = reference.as_deref_mut() {
                load_step(rs, &x, &crowd, now);
                if warm {
                    rs.set_warm_start(s.primal(), Some(s.multipliers()))
                        .expect("warm start");
                } else {
                    rs.reset_warm_start();
                }
                if rs.solve().status == SolveStatus::Solved {
                    u_ref = Some([rs.input(0)[0], rs.input(0)[1]]);
                }
            }
            let r = s.solve();
            st.times.push(r.solve_time);
            if let (Some(ur), SolveStatus::Solved) = (u_ref, r.status) {
                let u = s.input(0);
                st.du.push((u[0] - ur[0]).abs().max((u[1] - ur[1]).abs()));
            }
            st.sqp += r.sqp_iterations;
            st.qp += r.qp_iterations;
            st.soc += r.soc_iterations;
            st.skipped += r.skipped_corrections;
            st.elastic += r.elastic_iterations;
            st.guessed += r.guessed_qps;
            *st.statuses.entry(format!("{:?}", r.status)).or_insert(0) += 1;
            let h = st.hist.entry((warm, r.sqp_iterations)).or_insert([0; 4]);
            h[0] += 1;
            h[1] += r.qp_iterations;
            h[2] += r.elastic_iterations;
            h[3] += r.soc_iterations;
            st.solves.push((
                r.solve_time,
                warm,
                r.status,
                r.sqp_iterations,
                r.qp_iterations,
                r.elastic_iterations,
                r.soc_iterations,
            ));
            // Applied as `mpc::MpcController` applies it: converged, or a feasible iterate
            // stopped by the iteration or time limit.
            let u = if problems::mpc::usable(r.status, r.kkt.feasibility, settings.tol_feasibility)
            {
                warm = true;
                [s.input(0)[0], s.input(0)[1]]
            } else {
                warm = false;
                s.reset_warm_start();
                // Brake: the largest deceleration the bounds allow, towards zero velocity.
                let v = x[2].hypot(x[3]);
                if v > 1e-12 {
                    let a = (v / DT).min(a_max);
                    [-a * x[2] / v, -a * x[3] / v]
                } else {
                    [0.0, 0.0]
                }
            };
            let h2 = 0.5 * DT * DT;
            x = [
                x[0] + DT * x[2] + h2 * u[0],
                x[1] + DT * x[3] + h2 * u[1],
                x[2] + DT * u[0],
                x[3] + DT * u[1],
            ];
        }
    }
    st
}

fn pct(sorted: &[Duration], q: f64) -> f64 {
    let n = sorted.len();
    sorted[((n as f64 - 1.0) * q).round() as usize].as_secs_f64() * 1e6
}

fn variants() -> Vec<(&'static str, SqpSettings)> {
    let b = SqpSettings::builder;
    // "registry::settings()" below: the closed-loop settings as "Ours" runs them, with the
    // softened controllers' iteration limit (`registry::settings_for_kind`).
    let closed = registry::settings_for_kind(Kind::Ours, registry::settings());
    // The closed-loop settings with another active-set guess (`None`: every QP to Clarabel).
    let guess = |k| SqpSettings {
        qp_active_set_guess: k,
        ..closed
    };
    let mut v = vec![
        ("defaults", SqpSettings::default()),
        ("registry::settings()", closed),
        (
            "registry::settings() soc unguessed",
            SqpSettings {
                second_order_correction_unguessed: true,
                ..closed
            },
        ),
        ("qp_tol 1e-7", b().qp_tol(1e-7).build().unwrap()),
        (
            "registry::settings() max_iter 3",
            SqpSettings {
                max_iter: 3,
                ..closed
            },
        ),
        (
            "registry::settings() max_iter 5",
            SqpSettings {
                max_iter: 5,
                ..closed
            },
        ),
        (
            "registry::settings() rti",
            registry::settings_for(ocp_runtime::SqpMode::Rti),
        ),
        ("registry::settings() no guess", guess(None)),
        ("registry::settings() guess 1", guess(Some(1))),
        ("registry::settings() guess 6", guess(Some(6))),
        ("registry::settings() guess 12", guess(Some(12))),
        (
            "registry::settings() rti no guess",
            SqpSettings {
                qp_active_set_guess: None,
                ..registry::settings_for(ocp_runtime::SqpMode::Rti)
            },
        ),
        (
            "no SOC",
            b().second_order_correction(false).build().unwrap(),
        ),
        ("stat 1e-4", b().tol_stationarity(1e-4).build().unwrap()),
        (
            "tol 1e-4 qp 1e-6",
            b().tol(1e-4).qp_tol(1e-6).build().unwrap(),
        ),
        (
            "stat 1e-3 feas 1e-6 comp 1e-4 qp 1e-7",
            b().tol_stationarity(1e-3)
                .tol_complementarity(1e-4)
                .qp_tol(1e-7)
                .build()
                .unwrap(),
        ),
    ];
    v.push((
        "gauss-newton",
        b().hessian(ocp_runtime::HessianMode::GaussNewton)
            .tol_stationarity(1e-4)
            .tol_complementarity(1e-5)
            .qp_tol(1e-7)
            .build()
            .unwrap(),
    ));
    if let Ok(sel) = std::env::var("VARIANTS") {
        let names: Vec<&str> = sel.split(',').map(str::trim).collect();
        v.retain(|(n, _)| names.contains(n));
    }
    v
}

/// The bench's driver: settings from the environment, the timed loop, the printed table, in
/// that order; a script read top to bottom rather than a function to reuse.
fn main() {
    let env = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let repeats = env("REPEATS", 5.0) as usize;
    let episodes = env("EPISODES", 10.0) as usize;
    let steps = env("STEPS", 80.0) as usize;
    let gamma = env("GAMMA", 0.1);
    let vars = variants();
    let mut best: Vec<Vec<Duration>> = vec![Vec::new(); vars.len()];
    let mut last: Vec<Stats> = Vec::new();
    for rep in 0..repeats {
        last.clear();
        for (j, (_, st)) in vars.iter().enumerate() {
            let r = run(*st, episodes, steps, gamma, None);
            if rep == 0 {
                best[j] = r.times.clone();
            } else {
                for (b, t) in best[j].iter_mut().zip(&r.times) {
                    *b = (*b).min(*t);
                }
            }
            last.push(r);
        }
    }
    let mut du = Vec::new();
    if env("ACCURACY", 1.0) != 0.0 {
        let tight = SqpSettings::builder()
            .tol(1e-9)
            .max_iter(200)
            .build()
            .expect("settings");
        for (_, st) in &vars {
            let mut rs = OcpSolver::new(DiOurs, tight).expect("solver");
            let mut d = run(*st, episodes, steps, gamma, Some(&mut rs)).du;
            d.sort_by(f64::total_cmp);
            du.push(d);
        }
    }
    println!(
        "DiOurs closed loop, circle crossing: {episodes} episodes x <= {steps} steps, gamma {gamma}, \
         {repeats} repetitions"
    );
    println!(
        "| variant | solves | median raw | p99 raw | median min | p99 min | max min | SQP it. | IPM it. | guessed QPs | SOC (skipped) | elastic | statuses | reached | min clearance |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for ((name, _), (r, b)) in vars.iter().zip(last.iter_mut().zip(best.iter_mut())) {
        r.times.sort();
        b.sort();
        let n = r.times.len() as f64;
        println!(
            "| {name} | {} | {:.0} us | {:.0} us | {:.0} us | {:.0} us | {:.0} us | {:.2} | {:.1} | {:.2} | {} ({}) | {} | {:?} | {} | {:.3} m |",
            r.times.len(),
            pct(&r.times, 0.5),
            pct(&r.times, 0.99),
            pct(b, 0.5),
            pct(b, 0.99),
            pct(b, 1.0),
            r.sqp as f64 / n,
            r.qp as f64 / n,
            r.guessed as f64 / n,
            r.soc,
            r.skipped,
            r.elastic,
            r.statuses,
            r.reached,
            r.min_clearance
        );
    }
    if !du.is_empty() {
        println!(
            "first-input error against a solve to tol 1e-9 from the same warm start \
             (max over components):"
        );
        for ((name, _), d) in vars.iter().zip(&du) {
            let q = |p: f64| d[((d.len() as f64 - 1.0) * p).round() as usize];
            if !d.is_empty() {
                println!(
                    "  {name}: median {:.1e}  p99 {:.1e}  max {:.1e}  ({} steps)",
                    q(0.5),
                    q(0.99),
                    q(1.0),
                    d.len()
                );
            }
        }
    }
    if std::env::var("DETAIL").is_ok() {
        for ((name, _), r) in vars.iter().zip(&last) {
            println!("{name}: (warm, SQP iterations) -> [solves, IPM it., elastic QPs, SOC QPs]");
            for (k, v) in &r.hist {
                println!("  {k:?} -> {v:?}");
            }
            let mut slow = r.solves.clone();
            slow.sort_by_key(|v| std::cmp::Reverse(v.0));
            let cold = r.solves.iter().filter(|v| !v.1).count();
            let t_cold: Duration = r.solves.iter().filter(|v| !v.1).map(|v| v.0).sum();
            let t_all: Duration = r.solves.iter().map(|v| v.0).sum();
            println!(
                "  cold solves {cold}, {:.0} % of the time; slowest (time, warm, status, SQP, IPM, elastic, SOC):",
                100.0 * t_cold.as_secs_f64() / t_all.as_secs_f64()
            );
            for v in slow.iter().take(12) {
                println!("    {v:?}");
            }
        }
    }
}
