//! The robot's body: state and how each [`Action`] moves it over one step of length `dt`.
//!
//! - [`Action::Velocity`] (holonomic, the ORCA robot): `p += v dt`, the velocity becomes `v`.
//! - [`Action::Acceleration`] (double integrator, exact zero-order hold):
//!   `p += v dt + 0.5 a dt^2`, then `v += a dt`.
//! - [`Action::Unicycle`] (forward Euler): `p += dt v (cos th, sin th)` with the pre-step
//!   heading `th`, then `th += dt omega`; the stored velocity is `v (cos th, sin th)` of the
//!   pre-step heading (the direction actually travelled) and the speed is `v`.
//! - [`Action::Brake`]: the velocity (and speed) become zero and the position is unchanged.
//!
//! Headings change only under the unicycle action. Every step also yields the robot's *step
//! velocity*, its displacement over the step divided by `dt` (written analytically: `v`,
//! `v + 0.5 a dt`, `v (cos th, sin th)`, zero), which the environment uses for the collision
//! check on the relative-motion segment.

use problems::controller::{Action, RobotState};

/// The robot model a benchmark run uses; it fixes which actions a controller is expected to
/// issue, while [`RobotBody::apply`] integrates any action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RobotModel {
    /// Velocity-controlled point (CrowdNav's holonomic robot).
    Holonomic,
    /// Point mass with acceleration input.
    DoubleIntegrator,
    /// Unicycle with speed and turn-rate input.
    Unicycle,
}

/// The robot's physical state: exactly what a controller observes ([`RobotState`]), moved by
/// the integration rules of this module.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotBody {
    /// Position, velocity, heading, speed, radius and preferred speed.
    pub state: RobotState,
}

impl RobotBody {
    /// A robot at rest at `position` facing `heading`.
    pub fn at_rest(position: [f64; 2], heading: f64, radius: f64, v_pref: f64) -> Self {
        RobotBody {
            state: RobotState {
                position,
                velocity: [0.0, 0.0],
                heading,
                speed: 0.0,
                radius,
                v_pref,
            },
        }
    }

    /// The state as a controller sees it.
    pub fn state(&self) -> RobotState {
        self.state
    }

    /// The step velocity (displacement over `dt`, divided by `dt`) that `action` produces.
    pub fn step_velocity(&self, action: &Action, dt: f64) -> [f64; 2] {
        match *action {
            Action::Velocity(v) => v,
            Action::Acceleration(a) => [
                self.state.velocity[0] + 0.5 * a[0] * dt,
                self.state.velocity[1] + 0.5 * a[1] * dt,
            ],
            Action::Unicycle { v, .. } => {
                [v * self.state.heading.cos(), v * self.state.heading.sin()]
            }
            Action::Brake => [0.0, 0.0],
        }
    }

    /// The end-of-step position `action` leads to.
    pub fn next_position(&self, action: &Action, dt: f64) -> [f64; 2] {
        let p = self.state.position;
        match *action {
            Action::Velocity(v) => [p[0] + v[0] * dt, p[1] + v[1] * dt],
            Action::Acceleration(a) => [
                p[0] + self.state.velocity[0] * dt + 0.5 * a[0] * dt * dt,
                p[1] + self.state.velocity[1] * dt + 0.5 * a[1] * dt * dt,
            ],
            Action::Unicycle { v, .. } => [
                p[0] + dt * v * self.state.heading.cos(),
                p[1] + dt * v * self.state.heading.sin(),
            ],
            Action::Brake => p,
        }
    }

    /// Moves the robot by one step of `action`.
    pub fn apply(&mut self, action: &Action, dt: f64) {
        let next = self.next_position(action, dt);
        match *action {
            Action::Velocity(v) => {
                self.state.velocity = v;
                self.state.speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
            }
            Action::Acceleration(a) => {
                self.state.velocity = [
                    self.state.velocity[0] + a[0] * dt,
                    self.state.velocity[1] + a[1] * dt,
                ];
                let v = self.state.velocity;
                self.state.speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
            }
            Action::Unicycle { v, omega } => {
                self.state.velocity = [v * self.state.heading.cos(), v * self.state.heading.sin()];
                self.state.speed = v;
                self.state.heading += dt * omega;
            }
            Action::Brake => {
                self.state.velocity = [0.0, 0.0];
                self.state.speed = 0.0;
            }
        }
        self.state.position = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body() -> RobotBody {
        RobotBody::at_rest([1.0, 2.0], 0.0, 0.3, 1.0)
    }

    #[test]
    fn double_integrator_is_exact_for_constant_acceleration() {
        let mut b = body();
        b.state.velocity = [0.5, 0.0];
        let a = Action::Acceleration([1.0, -2.0]);
        b.apply(&a, 0.2);
        assert!((b.state.position[0] - (1.0 + 0.1 + 0.02)).abs() < 1e-15);
        assert!((b.state.position[1] - (2.0 - 0.04)).abs() < 1e-15);
        assert!(
            (b.state.velocity[0] - 0.7).abs() < 1e-15 && (b.state.velocity[1] + 0.4).abs() < 1e-15
        );
    }

    #[test]
    fn unicycle_moves_along_pre_step_heading() {
        let mut b = body();
        b.apply(&Action::Unicycle { v: 1.0, omega: 1.0 }, 0.5);
        assert_eq!(b.state.position, [1.5, 2.0]);
        assert_eq!(b.state.heading, 0.5);
        assert_eq!(b.state.velocity, [1.0, 0.0]);
    }

    #[test]
    fn brake_stops_in_place() {
        let mut b = body();
        b.state.velocity = [0.3, 0.4];
        let sv = b.step_velocity(&Action::Brake, 0.2);
        b.apply(&Action::Brake, 0.2);
        assert_eq!(b.state.position, [1.0, 2.0]);
        assert_eq!(b.state.velocity, [0.0, 0.0]);
        assert_eq!(sv, [0.0, 0.0]);
    }

    #[test]
    fn step_velocity_is_displacement_over_dt() {
        let mut b = body();
        b.state.velocity = [0.2, -0.1];
        b.state.heading = 0.7;
        let dt = 0.25;
        for a in [
            Action::Velocity([0.3, 0.1]),
            Action::Acceleration([0.5, 1.0]),
            Action::Unicycle {
                v: 0.8,
                omega: -0.4,
            },
        ] {
            let sv = b.step_velocity(&a, dt);
            let p = b.next_position(&a, dt);
            for i in 0..2 {
                assert!((sv[i] - (p[i] - b.state.position[i]) / dt).abs() < 1e-12);
            }
        }
    }
}
