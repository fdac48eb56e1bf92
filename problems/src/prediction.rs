//! The humans' predicted motion over the horizon: the paper's linear model, with a disc that
//! spreads as the prediction ages.
//!
//! The centre of human `i` at stage `k` is the constant-velocity prediction
//! `o_k = o_0 + k dt v` (paper, Section IV: the obstacles' motion "approximated by a linear
//! model"). Its radius is the human's own radius plus a spread that grows with the human's
//! speed and the prediction's age beyond the first stage:
//!
//! ```text
//! r_k = r + spread * |v| * max(k - 1, 0) * dt
//! ```
//!
//! A human driven by ORCA turns and slows to avoid the others, so the constant-velocity
//! prediction errs by an amount that grows with the time ahead and, for a human that walks,
//! with its speed; a human who stands is predicted exactly. Stage 1 keeps the human's own
//! radius: it is the stage of the single-step rows (the D-GCBF of "Ours", the first D-CBF
//! row), and the one-step error is small (median 1 mm, 95th percentile 0.03 m on the
//! humans of 40 training episodes) and inside the barrier's inter-sample margin
//! ([`crate::registry::SAMPLING_MARGIN`]). The choice of [`crate::registry::PREDICTION_SPREAD`]
//! is measured in `docs/controllers.md`.

use crate::controller::Human;

/// The predicted obstacle `[ox, oy, orad]` of `human` at stage `k` of a horizon with step
/// `dt`, with the disc spreading at `spread` times the human's speed per second of prediction
/// beyond the first stage (module docs).
pub fn predict(human: &Human, k: usize, dt: f64, spread: f64) -> [f64; 3] {
    let t = k as f64 * dt;
    let age = k.saturating_sub(1) as f64 * dt;
    let speed = human.velocity[0].hypot(human.velocity[1]);
    [
        human.position[0] + t * human.velocity[0],
        human.position[1] + t * human.velocity[1],
        human.radius + spread * speed * age,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walking(velocity: [f64; 2]) -> Human {
        Human {
            position: [1.0, -2.0],
            velocity,
            radius: 0.3,
        }
    }

    #[test]
    fn the_centre_moves_at_constant_velocity() {
        let h = walking([0.6, -0.8]);
        for k in 0..=10 {
            let o = predict(&h, k, 0.2, 0.2);
            let t = 0.2 * k as f64;
            assert!((o[0] - (1.0 + 0.6 * t)).abs() < 1e-12);
            assert!((o[1] - (-2.0 - 0.8 * t)).abs() < 1e-12);
        }
    }

    #[test]
    fn the_disc_spreads_with_speed_after_the_first_stage() {
        // Speed 1 m/s, spread 0.2: +0.2 m per second of prediction beyond stage 1.
        let h = walking([0.6, -0.8]);
        assert_eq!(predict(&h, 0, 0.2, 0.2)[2], 0.3);
        assert_eq!(predict(&h, 1, 0.2, 0.2)[2], 0.3);
        assert!((predict(&h, 2, 0.2, 0.2)[2] - 0.34).abs() < 1e-12);
        assert!((predict(&h, 10, 0.2, 0.2)[2] - (0.3 + 0.2 * 1.8)).abs() < 1e-12);
        // Half the speed, half the spread.
        let slow = walking([0.3, -0.4]);
        assert!((predict(&slow, 10, 0.2, 0.2)[2] - (0.3 + 0.1 * 1.8)).abs() < 1e-12);
    }

    #[test]
    fn a_standing_human_and_a_zero_spread_keep_the_radius() {
        for k in 0..=10 {
            assert_eq!(predict(&walking([0.0, 0.0]), k, 0.2, 0.2)[2], 0.3);
            assert_eq!(predict(&walking([0.6, -0.8]), k, 0.2, 0.0)[2], 0.3);
        }
    }
}
