//! Cart-pole swing-up: a pole hanging from a cart (`th = 0` down, `th = PI` up) is swung up
//! and balanced by a bounded force on the cart, on a track of bounded length. The dynamics
//! are the frictionless cart-pole with a point mass at the pole's tip, written as time
//! derivatives (`ode`) and discretised by the macro with one explicit Euler step per stage
//! (`integrator = euler(dt)`). With `rk4(dt)` the same closed loop stopped at the iteration
//! limit at every step and did not swing the pole up; the plant below steps the same Euler map.
//!
//! Run: `cargo run --release -p problems --example cart_pole`

use ocp::{OcpSolver, SolveStatus, SqpSettings};
use problems::examples::cart_pole::{CartPole, CartPoleParams};
use std::f64::consts::PI;
use std::time::{Duration, Instant};

/// Control steps of the closed loop (8 s at 0.05 s).
const STEPS: usize = 160;
/// Steps at the end over which the pole must stay upright.
const HOLD: usize = 20;

/// What one closed-loop run achieved.
struct Outcome {
    /// The first step from which the pole stays within 0.1 rad of upright.
    upright_from: Option<usize>,
    /// Solves stopped by their iteration limit at a feasible plan (applied).
    limited: usize,
    /// Solves without a feasible plan.
    failures: usize,
    solve_times: Vec<Duration>,
}

/// One explicit Euler step of the cart-pole (the model's own discretisation, as the plant).
fn step(x: [f64; 4], f: f64, p: &CartPoleParams) -> [f64; 4] {
    let [pos, th, v, w] = x;
    let (s, c) = (th.sin(), th.cos());
    let den = p.m_cart + p.m_pole * s * s;
    let acc = (f + p.m_pole * s * (p.len * w * w + p.g * c)) / den;
    let alpha = -(f * c + p.m_pole * p.len * w * w * c * s + (p.m_cart + p.m_pole) * p.g * s)
        / (p.len * den);
    [
        pos + p.dt * v,
        th + p.dt * w,
        v + p.dt * acc,
        w + p.dt * alpha,
    ]
}

fn run(steps: usize) -> Outcome {
    let params = CartPoleParams::default();
    let settings = SqpSettings {
        max_iter: 100,
        ..SqpSettings::closed_loop()
    };
    let mut solver = OcpSolver::new(CartPole, settings).expect("solver");
    params.apply(&mut solver).expect("params");
    let mut x = [0.0; 4];
    let mut out = Outcome {
        upright_from: None,
        limited: 0,
        failures: 0,
        solve_times: Vec::new(),
    };
    for n in 0..steps {
        solver.set_initial_state(&x).expect("state");
        let start = Instant::now();
        let r = solver.solve();
        out.solve_times.push(start.elapsed());
        // A solve stopped by its iteration limit at a feasible plan still applies it; a
        // failed one pushes nothing and starts the next one cold.
        let f = if r.status.is_ok() || (r.status == SolveStatus::MaxIterations && r.feasible) {
            out.limited += usize::from(!r.status.is_ok());
            solver.input(0)[0]
        } else {
            out.failures += 1;
            solver.reset_warm_start();
            0.0
        };
        solver.shift_warm_start();
        x = step(x, f, &params);
        let upright = (x[1] - PI).abs() < 0.1;
        match (upright, out.upright_from) {
            (true, None) => out.upright_from = Some(n + 1),
            (false, Some(_)) => out.upright_from = None,
            _ => {}
        }
    }
    out
}

/// The median and the largest of `times`.
fn median_max(times: &[Duration]) -> (Duration, Duration) {
    let mut t = times.to_vec();
    t.sort();
    (t[t.len() / 2], t[t.len() - 1])
}

/// Whether the pole ended upright and stayed so for the last [`HOLD`] steps of `steps`.
fn balanced(o: &Outcome, steps: usize) -> bool {
    o.upright_from.is_some_and(|n| n + HOLD <= steps)
}

fn main() {
    let o = run(STEPS);
    let (median, max) = median_max(&o.solve_times);
    let reached = balanced(&o, STEPS);
    println!(
        "cart_pole: reached goal (upright and balanced): {}",
        if reached { "yes" } else { "no" }
    );
    if let Some(n) = o.upright_from {
        println!(
            "upright from t = {:.2} s",
            n as f64 * CartPoleParams::default().dt
        );
    }
    println!(
        "solves: {}, stopped at the iteration limit with a feasible plan: {}, failed: {}",
        o.solve_times.len(),
        o.limited,
        o.failures
    );
    println!(
        "solve time: median {:.3} ms, max {:.3} ms",
        median.as_secs_f64() * 1e3,
        max.as_secs_f64() * 1e3
    );
    if !reached {
        std::process::exit(1);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn closed_loop_swings_up_and_balances() {
        let o = super::run(super::STEPS);
        assert!(
            super::balanced(&o, super::STEPS),
            "upright from {:?}",
            o.upright_from
        );
        assert_eq!(o.failures, 0);
    }
}
