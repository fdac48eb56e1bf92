//! The bicycle example's closed loop (`problems/examples/bicycle.rs`: N 20, two pedestrians
//! crossing its lane, `SqpSettings::closed_loop()`), run as the example runs it: `repeat`
//! timed runs and one more with the per-phase timers on. The loop is deterministic, so every
//! run meets the same solves; each step's time is its median over the timed runs.

use crate::replay::{median, Profile};
use ocp_runtime::{OcpSolver, SolveStatus, SqpSettings};
use problems::examples::bicycle::{Bicycle, BicycleObstacle, BicycleParams};
use std::time::Instant;

/// Control steps of the closed loop (20 s at 0.1 s), as in the example.
const STEPS: usize = 200;

/// One control step over the runs.
pub struct Step {
    /// The solve started cold (the first step, or the one after a failed solve).
    pub cold: bool,
    pub times: Vec<f64>,
    pub status: Option<SolveStatus>,
    pub profile: Option<Profile>,
}

impl Step {
    pub fn t_median(&self) -> f64 {
        median(&self.times)
    }
}

/// A pedestrian walking at constant velocity.
struct Pedestrian {
    start: [f64; 2],
    velocity: [f64; 2],
}

impl Pedestrian {
    fn at(&self, t: f64) -> BicycleObstacle {
        BicycleObstacle {
            ox: self.start[0] + self.velocity[0] * t,
            oy: self.start[1] + self.velocity[1] * t,
            orad: 0.4,
        }
    }
}

const PEDESTRIANS: [Pedestrian; 2] = [
    Pedestrian {
        start: [10.0, -5.0],
        velocity: [0.0, 1.0],
    },
    Pedestrian {
        start: [20.0, 6.0],
        velocity: [-0.3, -1.2],
    },
];

/// The bicycle's exact discrete dynamics (the plant).
fn plant(x: [f64; 4], u: [f64; 2], p: &BicycleParams) -> [f64; 4] {
    let [px, py, psi, v] = x;
    [
        px + p.dt * v * psi.cos(),
        py + p.dt * v * psi.sin(),
        psi + p.dt * v / p.wheelbase * u[1].tan(),
        v + p.dt * u[0],
    ]
}

/// One run of the closed loop with `settings`, adding each step's solve to `steps`.
fn run(settings: SqpSettings, steps: &mut [Step]) -> Result<(), String> {
    let params = BicycleParams::default();
    let mut solver = OcpSolver::new(Bicycle, settings).map_err(|e| e.to_string())?;
    params.apply(&mut solver).map_err(|e| e.to_string())?;
    let mut x = [0.0; 4];
    for (n, step) in steps.iter_mut().enumerate() {
        solver.set_initial_state(&x).map_err(|e| e.to_string())?;
        for k in 0..=Bicycle::HORIZON {
            let t = (n + k) as f64 * params.dt;
            for (i, ped) in PEDESTRIANS.iter().enumerate() {
                ped.at(t)
                    .apply(&mut solver, k, i)
                    .map_err(|e| e.to_string())?;
            }
        }
        step.cold = !solver.is_warm();
        let t0 = Instant::now();
        let r = solver.solve();
        let t = t0.elapsed().as_secs_f64();
        if settings.timers {
            step.profile = Some(Profile {
                wall_on: t,
                wall_off: median(&step.times),
                solve_time: r.solve_time.as_secs_f64(),
                sqp_iterations: r.sqp_iterations,
                phases: r.phases,
            });
        } else {
            step.times.push(t);
        }
        step.status = Some(r.status);
        let u = if r.status.is_ok() || (r.status == SolveStatus::MaxIterations && r.feasible) {
            [solver.input(0)[0], solver.input(0)[1]]
        } else {
            solver.reset_warm_start();
            [-params.a_max.min(x[3] / params.dt), 0.0]
        };
        solver.shift_warm_start();
        x = plant(x, u, &params);
    }
    Ok(())
}

/// `repeat` timed runs and one with the timers on.
pub fn measure(repeat: u32) -> Result<Vec<Step>, String> {
    let mut steps: Vec<Step> = (0..STEPS)
        .map(|_| Step {
            cold: false,
            times: Vec::new(),
            status: None,
            profile: None,
        })
        .collect();
    let settings = SqpSettings::closed_loop();
    for _ in 0..repeat {
        run(settings, &mut steps)?;
    }
    let timed = SqpSettings {
        timers: true,
        ..settings
    };
    run(timed, &mut steps)?;
    Ok(steps)
}
