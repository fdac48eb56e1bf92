//! Observations and actions between Python's flat lists and the controller interface.
//!
//! The robot is CrowdNav's full state `[px, py, vx, vy, radius, gx, gy, v_pref, theta]`, each
//! human its observable state `[px, py, vx, vy, radius]`.

use crate::invalid;
use problems::controller::{Action, Human, RobotState};
use pyo3::PyResult;

/// The length of the robot's full state.
pub const ROBOT_FIELDS: usize = 9;
/// The length of a human's observable state.
pub const HUMAN_FIELDS: usize = 5;

/// An action as Python sees it: its kind and two numbers (zeros for a brake).
pub type ActionTuple = (&'static str, f64, f64);

/// The robot's state and goal of a full state `[px, py, vx, vy, radius, gx, gy, v_pref, theta]`.
/// The forward speed, which CrowdNav's state does not hold, is the norm of the velocity.
pub fn robot_state(full: &[f64]) -> PyResult<(RobotState, [f64; 2])> {
    let &[px, py, vx, vy, radius, gx, gy, v_pref, theta] = full else {
        return Err(invalid(format!(
            "the robot's state must have {ROBOT_FIELDS} fields (px, py, vx, vy, radius, gx, gy, \
             v_pref, theta), got {}",
            full.len()
        )));
    };
    let state = RobotState {
        position: [px, py],
        velocity: [vx, vy],
        heading: theta,
        speed: (vx * vx + vy * vy).sqrt(),
        radius,
        v_pref,
    };
    Ok((state, [gx, gy]))
}

/// The full state of `robot` with goal `goal`.
pub fn full_state(robot: &RobotState, goal: [f64; 2]) -> Vec<f64> {
    vec![
        robot.position[0],
        robot.position[1],
        robot.velocity[0],
        robot.velocity[1],
        robot.radius,
        goal[0],
        goal[1],
        robot.v_pref,
        robot.heading,
    ]
}

/// The humans of rows `[px, py, vx, vy, radius]`.
pub fn humans(rows: &[Vec<f64>]) -> PyResult<Vec<Human>> {
    rows.iter()
        .enumerate()
        .map(|(i, row)| match row[..] {
            [px, py, vx, vy, radius] => Ok(Human {
                position: [px, py],
                velocity: [vx, vy],
                radius,
            }),
            _ => Err(invalid(format!(
                "human {i}'s state must have {HUMAN_FIELDS} fields (px, py, vx, vy, radius), got {}",
                row.len()
            ))),
        })
        .collect()
}

/// The rows `[px, py, vx, vy, radius]` of `humans`.
pub fn human_rows(humans: &[Human]) -> Vec<Vec<f64>> {
    humans
        .iter()
        .map(|h| {
            vec![
                h.position[0],
                h.position[1],
                h.velocity[0],
                h.velocity[1],
                h.radius,
            ]
        })
        .collect()
}

/// `action` as its kind and two numbers.
pub fn action_tuple(action: Action) -> ActionTuple {
    match action {
        Action::Velocity([vx, vy]) => ("velocity", vx, vy),
        Action::Acceleration([ax, ay]) => ("acceleration", ax, ay),
        Action::Unicycle { v, omega } => ("unicycle", v, omega),
        Action::Brake => ("brake", 0.0, 0.0),
    }
}

/// The action of kind `kind` with the numbers `a` and `b` (ignored for a brake), which must be
/// finite.
pub fn action(kind: &str, a: f64, b: f64) -> PyResult<Action> {
    if kind == "brake" {
        return Ok(Action::Brake);
    }
    if !(a.is_finite() && b.is_finite()) {
        return Err(invalid(format!(
            "a {kind} action must be finite, got ({a}, {b})"
        )));
    }
    match kind {
        "velocity" => Ok(Action::Velocity([a, b])),
        "acceleration" => Ok(Action::Acceleration([a, b])),
        "unicycle" => Ok(Action::Unicycle { v: a, omega: b }),
        _ => Err(invalid(format!(
            "unknown action kind '{kind}' (known: velocity, acceleration, unicycle, brake)"
        ))),
    }
}
