//! The controller interface shared by every robot policy: observation in, action out.
//!
//! `crowdnav` drives any [`Controller`]; the MPC controllers of this crate and the ORCA policy of
//! `crowdnav` both implement it, so no crate depends on the simulator.

use std::time::Duration;

/// The robot's own state as the controller sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotState {
    /// Position (m).
    pub position: [f64; 2],
    /// Velocity (m/s). For the unicycle this is `v * (cos theta, sin theta)` of the last step.
    pub velocity: [f64; 2],
    /// Heading (rad).
    pub heading: f64,
    /// Forward speed of the unicycle (m/s); the norm of `velocity` for other models.
    pub speed: f64,
    /// Radius (m).
    pub radius: f64,
    /// Preferred speed (m/s).
    pub v_pref: f64,
}

/// One human as observed: position, velocity and radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Human {
    /// Position (m).
    pub position: [f64; 2],
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Radius (m).
    pub radius: f64,
}

impl Human {
    /// Whether the position, velocity and radius are all finite.
    pub fn is_finite(&self) -> bool {
        self.position
            .iter()
            .chain(&self.velocity)
            .chain(std::iter::once(&self.radius))
            .all(|v| v.is_finite())
    }
}

/// Everything a controller may read at one control step.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// The robot's state.
    pub robot: RobotState,
    /// The robot's goal position (m).
    pub goal: [f64; 2],
    /// The humans, in the environment's order.
    pub humans: &'a [Human],
    /// Control (and simulation) time step (s).
    pub time_step: f64,
}

/// The command a controller issues for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Holonomic velocity command (m/s), applied for the whole step.
    Velocity([f64; 2]),
    /// Double-integrator acceleration (m/s^2), applied for the whole step.
    Acceleration([f64; 2]),
    /// Unicycle forward speed (m/s) and turn rate (rad/s), applied for the whole step.
    Unicycle {
        /// Forward speed.
        v: f64,
        /// Turn rate.
        omega: f64,
    },
    /// Full stop: the robot's velocity becomes zero and it stays where it is for the step
    /// (the braking of the paper's Algorithm 1).
    Brake,
}

/// Why a controller braked instead of applying a planned input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BrakeReason {
    /// The position, velocity or radius of the human at this index of the observation is NaN
    /// or infinite.
    NonFiniteHuman(usize),
    /// The robot's state, the goal or the time step cannot describe the step: a field is not
    /// finite, or the time step is not positive.
    InvalidObservation,
    /// The current state violates a distance constraint (MPC-DC imposes them from `k = 0`).
    DistanceViolated,
    /// The solve gave no plan that may be applied.
    NoUsablePlan,
    /// The solve ran out of the step's time budget
    /// ([`SOLVE_BUDGET`](crate::registry::SOLVE_BUDGET) for the registry's controllers).
    OutOfTime,
}

impl std::fmt::Display for BrakeReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BrakeReason::NonFiniteHuman(i) => {
                write!(f, "human {i} has a non-finite position, velocity or radius")
            }
            BrakeReason::InvalidObservation => f.write_str(
                "the robot's state, goal or time step is not finite, or the time step not positive",
            ),
            BrakeReason::DistanceViolated => {
                f.write_str("the current state violates a distance constraint")
            }
            BrakeReason::NoUsablePlan => f.write_str("the solve gave no usable plan"),
            BrakeReason::OutOfTime => f.write_str("the solve ran out of its time budget"),
        }
    }
}

/// What a controller returns for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// The command to apply.
    pub action: Action,
    /// True when the optimiser failed and the controller fell back to braking.
    pub solver_failed: bool,
    /// Why the controller fell back to braking, `None` when it did not.
    pub brake_reason: Option<BrakeReason>,
    /// Wall time of the solve, `None` for policies that do not solve an optimisation problem.
    pub solve_time: Option<Duration>,
}

/// A robot policy: observation in, action out.
pub trait Controller: Send {
    /// Name used in tables and files (e.g. `"Ours"`, `"MPC-D-CBF"`, `"ORCA"`).
    fn name(&self) -> &str;
    /// Forget all state from a previous episode (warm starts included).
    fn reset(&mut self);
    /// Decide the action for this step.
    fn act(&mut self, obs: &Observation<'_>) -> Decision;
    /// After a step that braked because its solve gave no plan: the worst-violated constraint
    /// at the solver's iterate, named as the spec declared it (``dcbf(h, gamma)` for obstacle
    /// 3 at stage 1, violated by 1.2e-1`). `None` otherwise, and for policies that solve
    /// nothing.
    fn failure(&self) -> Option<String> {
        None
    }
    /// After a step whose plan was applied: whether the exact penalty of its softened safety
    /// lines was exact (no active slack, every soft multiplier below the penalty: the plan is
    /// the hard problem's). `None` for controllers without softened lines and after a brake.
    fn penalty_exact(&self) -> Option<bool> {
        None
    }
}
