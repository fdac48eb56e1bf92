//! Escapes from plans that stall away from the goal: the rollouts the controller solves from
//! when its warm-started solve plans to (nearly) stand still.
//!
//! A warm-started SQP finds the local minimum next to the previous plan. Two such minima keep
//! a robot from its goal:
//! - a unicycle at rest facing away from its goal: with `v = 0` on its bound over the whole
//!   horizon the heading has no first-order effect on the cost, and every nearby plan that
//!   moves goes away from the goal;
//! - a double integrator pressed into the pocket between two humans standing at their goals:
//!   the gap is too narrow, the way around first leads away from the goal.
//!
//! In both the controller solves again from rollouts at [`HEADINGS`] around the goal's
//! direction ([`drive_along`] for the double integrator; for the unicycle [`turn_toward`] the
//! goal first, then [`turn_to_heading`]) and keeps the usable plan with the lowest objective:
//! a multistart of the same problem, so the plan applied is never worse by the controller's
//! own measure.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// A planned speed at most this (m/s) at every stage counts as a stall (the double
/// integrator's states `k = 1..N`, the unicycle's inputs `k = 0..N-1`; chosen by measurement,
/// `docs/controllers.md`).
pub const STALL_SPEED: f64 = 0.1;

/// The escape headings, as offsets from the goal's direction (rad).
pub const HEADINGS: [f64; 6] = [
    FRAC_PI_2 / 2.0,
    -FRAC_PI_2 / 2.0,
    FRAC_PI_2,
    -FRAC_PI_2,
    3.0 * FRAC_PI_2 / 2.0,
    -3.0 * FRAC_PI_2 / 2.0,
];

/// Which escape a controller uses, with the parameter indices its rollouts read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Escape {
    /// Unicycle: [`turn_toward`] the goal, then [`turn_to_heading`] at each of [`HEADINGS`]
    /// (`w_max`, `v_max` parameter indices).
    Turn {
        /// Index of `w_max`.
        w_max: usize,
        /// Index of `v_max`.
        v_max: usize,
    },
    /// Double integrator: one candidate per entry of [`HEADINGS`], [`drive_along`]
    /// (`a_max`, `v_max` parameter indices).
    Headings {
        /// Index of `a_max`.
        a_max: usize,
        /// Index of `v_max`.
        v_max: usize,
    },
}

impl Escape {
    /// How many rollouts the escape tries.
    pub fn candidates(self) -> usize {
        match self {
            Escape::Turn { .. } => 1 + HEADINGS.len(),
            Escape::Headings { .. } => HEADINGS.len(),
        }
    }

    /// Whether the plan stalls: `speed(k)` is the planned speed of state `k = 1..=horizon`
    /// (unicycle: of input `k - 1`).
    pub fn stalls(horizon: usize, speed: impl Fn(usize) -> f64) -> bool {
        (1..=horizon).all(|k| speed(k) <= STALL_SPEED)
    }

    /// Writes the inputs of candidate `i` (`i < candidates()`, panics otherwise) from state
    /// `x` into `u` (stage-major), within the input bounds given by `params` (the solver's
    /// warm start from inputs then moves them strictly inside).
    pub fn rollout(
        self,
        i: usize,
        x: &[f64],
        goal: [f64; 2],
        dt: f64,
        params: &[f64],
        u: &mut [f64],
    ) {
        match self {
            Escape::Turn { w_max, v_max } => {
                let offset = i.checked_sub(1).map_or(0.0, |j| HEADINGS[j]);
                let (w_lim, v_max) = (0.8 * params[w_max], params[v_max]);
                turn_to_heading(x, toward(x, goal) + offset, dt, w_lim, v_max, u)
            }
            Escape::Headings { a_max, v_max } => {
                let heading = toward(x, goal) + HEADINGS[i];
                drive_along(x, heading, dt, 0.8 * params[a_max], 0.9 * params[v_max], u)
            }
        }
    }
}

/// Inputs `[v, omega]` per stage that turn a unicycle at `(px, py, theta)` toward `goal` as
/// fast as `w_lim` allows and then drive at `v_max` toward it (the speed scaled by the cosine
/// of the remaining heading error, zero while it exceeds 90 degrees).
pub fn turn_toward(x: &[f64], goal: [f64; 2], dt: f64, w_lim: f64, v_max: f64, u: &mut [f64]) {
    turn_to_heading(x, toward(x, goal), dt, w_lim, v_max, u)
}

/// The direction (rad) from the position `(x[0], x[1])` to `goal`.
fn toward(x: &[f64], goal: [f64; 2]) -> f64 {
    (goal[1] - x[1]).atan2(goal[0] - x[0])
}

/// Like [`turn_toward`], toward the heading `target` (rad) instead of a goal.
pub fn turn_to_heading(x: &[f64], target: f64, dt: f64, w_lim: f64, v_max: f64, u: &mut [f64]) {
    let mut theta = x[2];
    for uk in u.chunks_exact_mut(2) {
        let err = (target - theta + PI).rem_euclid(TAU) - PI;
        // `max`/`min` rather than `clamp`, which panics for a negative or NaN limit.
        let omega = (err / dt).max(-w_lim).min(w_lim);
        let rest = err - omega * dt;
        uk[0] = if rest.abs() < FRAC_PI_2 {
            v_max * rest.cos()
        } else {
            0.0
        };
        uk[1] = omega;
        theta += omega * dt;
    }
}

/// Accelerations `[ax, ay]` per stage that bring a double integrator at `x = (px, py, vx, vy)` (at
/// least four entries) to
/// the velocity `speed` along `heading` (rad) and hold it there, each acceleration at most
/// `a_lim` in norm (so within `a_lim` in each component).
pub fn drive_along(x: &[f64], heading: f64, dt: f64, a_lim: f64, speed: f64, u: &mut [f64]) {
    let target = [speed * heading.cos(), speed * heading.sin()];
    let mut v = [x[2], x[3]];
    for uk in u.chunks_exact_mut(2) {
        let mut a = [(target[0] - v[0]) / dt, (target[1] - v[1]) / dt];
        let norm = a[0].hypot(a[1]);
        if norm > a_lim {
            a = [a[0] * a_lim / norm, a[1] * a_lim / norm];
        }
        uk.copy_from_slice(&a);
        v = [v[0] + dt * a[0], v[1] + dt * a[1]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drive_along_reaches_the_heading_velocity_within_the_acceleration_limit() {
        let (dt, a_lim, speed) = (0.2, 0.8, 0.72);
        let x = [0.0, 0.0, 0.5, -0.3];
        let heading = 2.0f64;
        let mut u = vec![0.0; 20];
        drive_along(&x, heading, dt, a_lim, speed, &mut u);
        let mut v = [x[2], x[3]];
        for uk in u.chunks_exact(2) {
            assert!(uk[0].hypot(uk[1]) <= a_lim + 1e-12);
            v = [v[0] + dt * uk[0], v[1] + dt * uk[1]];
        }
        assert!((v[0] - speed * heading.cos()).abs() < 1e-12);
        assert!((v[1] - speed * heading.sin()).abs() < 1e-12);
        // The first step is at the limit: the initial velocity is far from the target.
        assert!((u[0].hypot(u[1]) - a_lim).abs() < 1e-12);
    }

    #[test]
    fn headings_are_symmetric_and_never_the_goal_direction() {
        for h in HEADINGS {
            assert!(h.abs() > 0.1 && h.abs() < PI);
            assert!(HEADINGS.iter().any(|&g| (g + h).abs() < 1e-15));
        }
    }

    #[test]
    fn a_stall_is_slow_at_every_stage() {
        assert!(Escape::stalls(10, |_| 0.05));
        assert!(!Escape::stalls(10, |k| if k == 7 { 0.2 } else { 0.0 }));
        // Stage 0, the current state, does not count; the last stage does.
        assert!(Escape::stalls(10, |k| if k == 0 { 0.8 } else { 0.0 }));
        assert!(!Escape::stalls(10, |k| if k == 10 { 0.8 } else { 0.0 }));
    }

    #[test]
    fn the_unicycle_tries_the_goal_direction_first_then_the_headings() {
        let e = Escape::Turn { w_max: 0, v_max: 1 };
        let params = [2.0, 0.8];
        let x = [0.0, 0.0, 0.0];
        let goal = [0.0, 4.0];
        assert_eq!(e.candidates(), 1 + HEADINGS.len());
        let mut u = vec![0.0; 20];
        let total_turn = |u: &[f64]| u.chunks(2).map(|c| c[1] * 0.2).sum::<f64>();
        e.rollout(0, &x, goal, 0.2, &params, &mut u);
        assert!((total_turn(&u) - FRAC_PI_2).abs() < 1e-9);
        for (i, h) in HEADINGS.iter().enumerate() {
            e.rollout(i + 1, &x, goal, 0.2, &params, &mut u);
            // The turn is the shorter way round, within the 3.2 rad the horizon allows.
            let want = (FRAC_PI_2 + h + PI).rem_euclid(TAU) - PI;
            assert!((total_turn(&u) - want).abs() < 1e-9, "heading {h}");
        }
    }
}
