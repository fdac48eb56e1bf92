//! Scenes shared by the controller tests: humans, a solver loaded as `MpcController` loads it,
//! and scenes recorded by the closed-loop benchmark.
// Each test crate that includes this module uses part of it.
#![allow(dead_code)]

use ocp_runtime::{OcpModel, OcpSolver, SqpSettings};
use problems::controller::Human;
use problems::registry::{self, Kind, Robot};

/// The simulation and control time step (s).
pub const DT: f64 = 0.2;

/// A human of CrowdNav's radius standing at `position`.
pub fn standing(position: [f64; 2]) -> Human {
    Human {
        position,
        velocity: [0.0, 0.0],
        radius: 0.3,
    }
}

/// `n` humans parked far away, where no barrier binds.
pub fn far_humans(n: usize) -> impl Iterator<Item = Human> {
    (0..n).map(|i| standing([50.0 + 2.0 * i as f64, 50.0]))
}

/// The solver of `model` with the registry's tuning of `robot`, `kind` and `gamma`, the goal
/// `goal`, the time step [`DT`], the initial state `x0` and each of `humans` standing where it
/// is at every stage.
#[allow(clippy::too_many_arguments)]
pub fn loaded_solver<M: OcpModel>(
    model: M,
    settings: SqpSettings,
    robot: Robot,
    kind: Kind,
    gamma: Option<f64>,
    goal: [f64; 2],
    x0: &[f64],
    humans: &[Human],
) -> OcpSolver<M> {
    let tuning = registry::tuning(robot, kind, gamma).expect("tuning");
    let mut s = OcpSolver::new(model, settings).expect("solver");
    let lay = s.layout();
    let p: Vec<f64> = lay
        .params
        .iter()
        .map(|n| match *n {
            "gx" => goal[0],
            "gy" => goal[1],
            "dt" => DT,
            _ => tuning.iter().find(|(t, _)| t == n).expect("tuned").1,
        })
        .collect();
    s.set_params(&p).expect("params");
    s.set_initial_state(x0).expect("state");
    for k in 0..=lay.horizon {
        for (i, h) in humans.iter().enumerate() {
            s.set_obstacle(k, i, &[h.position[0], h.position[1], h.radius])
                .expect("obstacle");
        }
    }
    s
}

/// Loads a scene recorded by the closed-loop benchmark into `s`: the initial state `x0`, the
/// parameters `params` and obstacle `i` of stage `k` at `humans[k][i]` (`[x, y, radius]`).
pub fn set_recorded_scene<M: OcpModel>(
    s: &mut OcpSolver<M>,
    x0: &[f64],
    params: &[f64],
    humans: &[[[f64; 3]; 5]],
) {
    s.set_initial_state(x0).expect("state");
    s.set_params(params).expect("params");
    for (k, stage) in humans.iter().enumerate() {
        for (i, human) in stage.iter().enumerate() {
            s.set_obstacle(k, i, human).expect("human");
        }
    }
}
