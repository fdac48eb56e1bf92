//! A kinematic bicycle (a car at low speed, rear-axle reference point) driving to a goal 30 m
//! ahead past two pedestrians crossing its lane, with softened D-CBFs over the horizon. The
//! barrier reads the position, which the inputs (acceleration and steering angle) reach
//! through speed and heading: relative degree 2.
//!
//! Run: `cargo run --release -p problems --example bicycle`

use ocp::{OcpSolver, SolveStatus, SqpSettings};
use problems::examples::bicycle::{Bicycle, BicycleObstacle, BicycleParams};
use std::time::{Duration, Instant};

/// Control steps of the closed loop (20 s at 0.1 s).
const STEPS: usize = 200;

/// A pedestrian walking at constant velocity: position at time `t`.
struct Pedestrian {
    start: [f64; 2],
    velocity: [f64; 2],
    radius: f64,
}

impl Pedestrian {
    fn at(&self, t: f64) -> BicycleObstacle {
        BicycleObstacle {
            ox: self.start[0] + self.velocity[0] * t,
            oy: self.start[1] + self.velocity[1] * t,
            orad: self.radius,
        }
    }
}

/// What one closed-loop run achieved.
struct Outcome {
    reached: bool,
    /// Solves stopped by their iteration limit at a feasible plan (applied).
    limited: usize,
    /// Solves without a feasible plan.
    failures: usize,
    min_clearance: f64,
    solve_times: Vec<Duration>,
}

/// One step of the bicycle's exact discrete dynamics (the model's own, as the plant).
fn step(x: [f64; 4], u: [f64; 2], p: &BicycleParams) -> [f64; 4] {
    let [px, py, psi, v] = x;
    [
        px + p.dt * v * psi.cos(),
        py + p.dt * v * psi.sin(),
        psi + p.dt * v / p.wheelbase * u[1].tan(),
        v + p.dt * u[0],
    ]
}

fn run(steps: usize) -> Outcome {
    let params = BicycleParams::default();
    let pedestrians = [
        Pedestrian {
            start: [10.0, -5.0],
            velocity: [0.0, 1.0],
            radius: 0.4,
        },
        Pedestrian {
            start: [20.0, 6.0],
            velocity: [-0.3, -1.2],
            radius: 0.4,
        },
    ];
    let mut solver = OcpSolver::new(Bicycle, SqpSettings::closed_loop()).expect("solver");
    params.apply(&mut solver).expect("params");
    let mut x = [0.0; 4];
    let mut out = Outcome {
        reached: false,
        limited: 0,
        failures: 0,
        min_clearance: f64::INFINITY,
        solve_times: Vec::new(),
    };
    for n in 0..steps {
        solver.set_initial_state(&x).expect("state");
        for k in 0..=Bicycle::HORIZON {
            let t = (n + k) as f64 * params.dt;
            for (i, ped) in pedestrians.iter().enumerate() {
                ped.at(t).apply(&mut solver, k, i).expect("obstacle");
            }
        }
        let start = Instant::now();
        let r = solver.solve();
        out.solve_times.push(start.elapsed());
        // A solve stopped by its iteration limit at a feasible plan still applies it; a
        // failed one brakes with the wheels straight and starts the next one cold.
        let u = if r.status.is_ok() || (r.status == SolveStatus::MaxIterations && r.feasible) {
            out.limited += usize::from(!r.status.is_ok());
            [solver.input(0)[0], solver.input(0)[1]]
        } else {
            out.failures += 1;
            solver.reset_warm_start();
            [-params.a_max.min(x[3] / params.dt), 0.0]
        };
        solver.shift_warm_start();
        x = step(x, u, &params);
        let t = (n + 1) as f64 * params.dt;
        for ped in &pedestrians {
            let o = ped.at(t);
            let clearance = (x[0] - o.ox).hypot(x[1] - o.oy) - (params.r_car + o.orad);
            out.min_clearance = out.min_clearance.min(clearance);
        }
    }
    out.reached = (x[0] - params.gx).hypot(x[1] - params.gy) < 0.5 && x[3] < 0.5;
    out
}

/// The median and the largest of `times`.
fn median_max(times: &[Duration]) -> (Duration, Duration) {
    let mut t = times.to_vec();
    t.sort();
    (t[t.len() / 2], t[t.len() - 1])
}

fn main() {
    let o = run(STEPS);
    let (median, max) = median_max(&o.solve_times);
    println!(
        "bicycle: reached goal: {}",
        if o.reached { "yes" } else { "no" }
    );
    println!(
        "solves: {}, stopped at the iteration limit with a feasible plan: {}, failed: {}",
        o.solve_times.len(),
        o.limited,
        o.failures
    );
    println!(
        "smallest barrier value (clearance, m): {:.3}",
        o.min_clearance
    );
    println!(
        "solve time: median {:.3} ms, max {:.3} ms",
        median.as_secs_f64() * 1e3,
        max.as_secs_f64() * 1e3
    );
    if !o.reached || o.min_clearance < 0.0 {
        std::process::exit(1);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn closed_loop_reaches_the_goal_without_contact() {
        let o = super::run(super::STEPS);
        assert!(o.reached);
        assert_eq!(o.failures, 0);
        assert!(o.min_clearance > 0.0, "clearance {}", o.min_clearance);
    }
}
