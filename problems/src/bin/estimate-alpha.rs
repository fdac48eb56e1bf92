//! Estimates the exact-penalty weight `alpha` of the softened D-CBF (paper, Remark after Thm. 1).
//!
//! For sampled initial states it solves the hard-constrained MPC-D-CBF problem, with the humans
//! predicted as the controllers predict them (constant velocity, discs spreading at
//! `registry::PREDICTION_SPREAD`), and records the multipliers of its CBF rows. With the l1
//! penalty `alpha * sum ||zeta_k||_1`, the dual norm is the largest absolute multiplier, so the
//! softened problem has the hard problem's solution wherever that one is feasible if
//! `alpha > max |lambda|`. The largest value over the samples
//! is printed, per robot and gamma, with the quantiles that show how heavy the tail is.
//!
//! Run: `cargo run --release -p problems --bin estimate-alpha [-- SAMPLES]`

use ocp_runtime::{OcpModel, OcpSolver, SolveStatus};
use problems::controller::Human;
use problems::double_integrator::DiMpcDcbf;
use problems::prediction::predict;
use problems::registry::{self, Kind, Robot};
use problems::unicycle::UniMpcDcbf;

/// A small deterministic generator (xorshift64*), enough for sampling states.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * r
    }
}

/// One sampled instance: initial state and five humans (position, velocity).
struct Instance {
    x0: Vec<f64>,
    humans: Vec<[f64; 4]>,
}

fn sample(rng: &mut Rng, robot: Robot) -> Instance {
    let (px, py) = (rng.uniform(-1.0, 1.0), rng.uniform(-4.0, 3.0));
    let heading = std::f64::consts::FRAC_PI_2 + rng.uniform(-0.6, 0.6);
    let speed = rng.uniform(0.0, 1.0);
    let x0 = match robot {
        Robot::DoubleIntegrator => vec![px, py, speed * heading.cos(), speed * heading.sin()],
        Robot::Unicycle => vec![px, py, heading],
    };
    let mut humans = Vec::new();
    while humans.len() < 5 {
        let (a, d) = (
            rng.uniform(0.0, std::f64::consts::TAU),
            rng.uniform(0.7, 3.5),
        );
        let (hx, hy) = (px + d * a.cos(), py + d * a.sin());
        // Walk roughly towards the robot's neighbourhood, as crossing humans do.
        let b = (py - hy).atan2(px - hx) + rng.uniform(-1.0, 1.0);
        let v = rng.uniform(0.3, 1.0);
        humans.push([hx, hy, v * b.cos(), v * b.sin()]);
    }
    Instance { x0, humans }
}

/// Solves `n` instances of the hard D-CBF problem and returns every CBF multiplier magnitude.
fn multipliers<M: OcpModel>(model: M, robot: Robot, gamma: f64, n: usize) -> (Vec<f64>, usize) {
    let layout = model.layout();
    let tuning = registry::tuning(robot, Kind::MpcDcbf, Some(gamma)).expect("paper gamma");
    let mut p = vec![0.0; layout.np()];
    for (name, v) in tuning {
        if let Some(i) = layout.params.iter().position(|q| *q == name) {
            p[i] = v;
        }
    }
    let gy = layout
        .params
        .iter()
        .position(|q| *q == "gy")
        .expect("goal param");
    p[gy] = 4.0;
    let dt = p[layout.params.iter().position(|q| *q == "dt").expect("dt")];
    let mut solver = OcpSolver::new(model, registry::settings()).expect("model sets up");
    let cbf_rows = layout.horizon * layout.obstacles;
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ (gamma.to_bits()));
    let (mut out, mut solved) = (Vec::new(), 0);
    for _ in 0..n {
        let inst = sample(&mut rng, robot);
        solver.reset_warm_start();
        solver.set_initial_state(&inst.x0).expect("finite state");
        solver.set_params(&p).expect("finite params");
        // Predicted as the controllers predict (constant velocity, spreading discs).
        for k in 0..=layout.horizon {
            for (i, h) in inst.humans.iter().enumerate() {
                let human = Human {
                    position: [h[0], h[1]],
                    velocity: [h[2], h[3]],
                    radius: 0.3,
                };
                let o = predict(&human, k, dt, registry::PREDICTION_SPREAD);
                solver.set_obstacle(k, i, &o).expect("finite obstacle");
            }
        }
        if solver.solve().status == SolveStatus::Solved {
            solved += 1;
            let lam = solver.multipliers();
            out.extend(lam[lam.len() - cbf_rows..].iter().map(|l| l.abs()));
        }
    }
    (out, solved)
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let n: usize = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 300,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("error: SAMPLES must be a positive integer");
            std::process::exit(2);
        }
    };
    println!("robot              gamma  solved   max|lambda|   p99     p90     median(nonzero)");
    let mut overall: f64 = 0.0;
    for robot in [Robot::DoubleIntegrator, Robot::Unicycle] {
        for gamma in [0.08, 0.10, 0.12] {
            let (mut lam, solved) = match robot {
                Robot::DoubleIntegrator => multipliers(DiMpcDcbf, robot, gamma, n),
                Robot::Unicycle => multipliers(UniMpcDcbf, robot, gamma, n),
            };
            lam.sort_by(f64::total_cmp);
            let nonzero: Vec<f64> = lam.iter().copied().filter(|l| *l > 1e-9).collect();
            if nonzero.is_empty() {
                println!("{robot:<18?} {gamma:.2}  {solved:>4}/{n}  no active CBF row");
                continue;
            }
            let max = *lam.last().unwrap_or(&0.0);
            overall = overall.max(max);
            println!(
                "{robot:<18?} {gamma:.2}  {solved:>4}/{n}  {max:>11.2}  {:>7.2} {:>7.2} {:>7.2}",
                quantile(&lam, 0.99),
                quantile(&lam, 0.90),
                quantile(&nonzero, 0.5),
            );
        }
    }
    println!("estimate: alpha > {overall:.1} (largest CBF multiplier over all samples)");
}
