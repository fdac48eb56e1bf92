//! A controller outside the paper: a 3-D point mass (e.g. a quadrotor's translational dynamics)
//! that flies to a goal past moving ellipsoidal keep-out zones, with softened D-CBFs and a
//! single-step D-GCBF. Forward-Euler position updates make the barrier relative degree 2.
//! In closed loop it flies from the origin to a goal 8 m away while three zones cross its
//! path at constant velocity (their predictions exact).
//!
//! Run: `cargo run --release -p problems --example point_mass_3d`

use ocp::{OcpModel, OcpSolver, SolveStatus, SqpSettings};
use problems::examples::point_mass_3d::{PointMass3d, PointMass3dObstacle, PointMass3dParams};
use std::time::{Duration, Instant};

/// Control steps of the closed loop (12 s at 0.1 s).
const STEPS: usize = 120;

/// A keep-out zone's centre moving at constant velocity.
struct Zone {
    start: [f64; 3],
    velocity: [f64; 3],
}

impl Zone {
    fn at(&self, t: f64) -> PointMass3dObstacle {
        let c = |j: usize| self.start[j] + self.velocity[j] * t;
        PointMass3dObstacle {
            cx: c(0),
            cy: c(1),
            cz: c(2),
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
    min_barrier: f64,
    solve_times: Vec<Duration>,
}

/// One step of the model's forward-Euler dynamics (the plant).
fn step(x: [f64; 6], u: [f64; 3], dt: f64) -> [f64; 6] {
    let [px, py, pz, vx, vy, vz] = x;
    let a = [u[0], u[1], u[2] - 9.81];
    [
        px + dt * vx,
        py + dt * vy,
        pz + dt * vz,
        vx + dt * a[0],
        vy + dt * a[1],
        vz + dt * a[2],
    ]
}

/// The barrier `keep_out` of the spec at position `x[..3]` for the zone centred at `o`.
fn keep_out(x: &[f64; 6], o: &PointMass3dObstacle, axes: [f64; 3]) -> f64 {
    let d = [
        (x[0] - o.cx) / axes[0],
        (x[1] - o.cy) / axes[1],
        (x[2] - o.cz) / axes[2],
    ];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - 1.0
}

fn run(steps: usize) -> Outcome {
    let params = PointMass3dParams {
        dt: 0.1,
        goal: [8.0, 0.0, 2.0],
        w_pos: 1.0,
        w_u: 0.2,
        a_max: 4.0,
        axes: [0.8, 0.8, 1.2],
        gamma: 0.2,
        eta: 0.5,
        alpha: 1e4,
    };
    let zones = [
        Zone {
            start: [3.0, -4.0, 1.0],
            velocity: [0.0, 1.0, 0.0],
        },
        Zone {
            start: [5.0, 3.0, 2.0],
            velocity: [0.0, -0.8, 0.0],
        },
        Zone {
            start: [10.0, 0.2, 2.0],
            velocity: [-0.5, 0.0, 0.0],
        },
    ];
    let mut solver = OcpSolver::new(PointMass3d, SqpSettings::closed_loop()).expect("solver");
    params.apply(&mut solver).expect("params");
    let lay = PointMass3d.layout();
    let mut x = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    let mut out = Outcome {
        reached: false,
        limited: 0,
        failures: 0,
        min_barrier: f64::INFINITY,
        solve_times: Vec::new(),
    };
    for n in 0..steps {
        solver.set_initial_state(&x).expect("state");
        for k in 0..=lay.horizon {
            let t = (n + k) as f64 * params.dt;
            for (i, zone) in zones.iter().enumerate() {
                zone.at(t).apply(&mut solver, k, i).expect("obstacle");
            }
        }
        let start = Instant::now();
        let r = solver.solve();
        out.solve_times.push(start.elapsed());
        // A solve stopped by its iteration limit at a feasible plan still applies it; a
        // failed one hovers and starts the next one cold.
        let u = if r.status.is_ok() || (r.status == SolveStatus::MaxIterations && r.feasible) {
            out.limited += usize::from(!r.status.is_ok());
            [solver.input(0)[0], solver.input(0)[1], solver.input(0)[2]]
        } else {
            out.failures += 1;
            solver.reset_warm_start();
            [0.0, 0.0, 9.81]
        };
        solver.shift_warm_start();
        x = step(x, u, params.dt);
        let t = (n + 1) as f64 * params.dt;
        for zone in &zones {
            out.min_barrier = out.min_barrier.min(keep_out(&x, &zone.at(t), params.axes));
        }
    }
    let g = params.goal;
    out.reached =
        ((x[0] - g[0]).powi(2) + (x[1] - g[1]).powi(2) + (x[2] - g[2]).powi(2)).sqrt() < 0.2;
    out
}

/// The median and the largest of `times`.
fn median_max(times: &[Duration]) -> (Duration, Duration) {
    let mut t = times.to_vec();
    t.sort();
    (t[t.len() / 2], t[t.len() - 1])
}

fn main() {
    let layout = PointMass3d.layout();
    println!(
        "{}: nx {} nu {} horizon {}, relative degree of keep_out: {}",
        layout.name,
        layout.nx(),
        layout.nu(),
        layout.horizon,
        layout.barrier_degrees[0]
    );
    let o = run(STEPS);
    let (median, max) = median_max(&o.solve_times);
    println!("reached goal: {}", if o.reached { "yes" } else { "no" });
    println!(
        "solves: {}, stopped at the iteration limit with a feasible plan: {}, failed: {}",
        o.solve_times.len(),
        o.limited,
        o.failures
    );
    println!("smallest barrier value (keep_out): {:.3}", o.min_barrier);
    println!(
        "solve time: median {:.3} ms, max {:.3} ms",
        median.as_secs_f64() * 1e3,
        max.as_secs_f64() * 1e3
    );
    if !o.reached || o.min_barrier < 0.0 {
        std::process::exit(1);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn closed_loop_reaches_the_goal_outside_every_zone() {
        let o = super::run(super::STEPS);
        assert!(o.reached);
        assert_eq!(o.failures, 0);
        assert!(o.min_barrier > 0.0, "barrier {}", o.min_barrier);
    }
}
