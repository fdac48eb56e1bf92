//! Random stage arguments drawn from realistic ranges, by name.

use rand::rngs::StdRng;
use rand::Rng;
use std::f64::consts::PI;

/// Least distance between the robot and an obstacle centre (the barrier is not differentiable
/// at the centre).
pub const MIN_CENTRE_DISTANCE: f64 = 0.05;

/// The range of a global parameter, by name.
pub fn param_range(name: &str) -> (f64, f64) {
    match name {
        "dt" => (0.05, 0.3),
        "gx" | "gy" => (-5.0, 5.0),
        "w_pos" | "w_u" | "w_term" | "alpha" => (0.1, 10.0),
        "r_robot" => (0.1, 0.5),
        "v_min" => (-0.5, 0.0),
        "v_max" => (0.5, 1.5),
        "a_max" => (0.5, 2.0),
        "w_max" => (0.5, 3.0),
        "margin" => (0.0, 0.5),
        "gamma" | "eta" => (0.05, 1.0),
        _ => panic!("no sampling range for parameter {name}"),
    }
}

/// The range of a state or input component, by name.
pub fn variable_range(name: &str) -> (f64, f64) {
    match name {
        "px" | "py" => (-5.0, 5.0),
        "vx" | "vy" | "v" => (-1.5, 1.5),
        "theta" => (-PI, PI),
        "ax" | "ay" => (-2.0, 2.0),
        "omega" => (-3.0, 3.0),
        _ => panic!("no sampling range for variable {name}"),
    }
}

/// One value per name, each uniform in its range.
pub fn draw(rng: &mut StdRng, names: &[&str], range: fn(&str) -> (f64, f64)) -> Vec<f64> {
    names
        .iter()
        .map(|n| {
            let (lo, hi) = range(n);
            rng.random_range(lo..=hi)
        })
        .collect()
}

/// One obstacle's values (`ox`, `oy`, `orad` in the order of `fields`), with the centre at
/// least [`MIN_CENTRE_DISTANCE`] away from the robot position `(px, py)`.
pub fn obstacle(rng: &mut StdRng, fields: &[&str], px: f64, py: f64) -> Vec<f64> {
    loop {
        let ox = rng.random_range(-5.0..=5.0);
        let oy = rng.random_range(-5.0..=5.0);
        if (ox - px).hypot(oy - py) < MIN_CENTRE_DISTANCE {
            continue;
        }
        let orad = rng.random_range(0.1..=0.6);
        return fields
            .iter()
            .map(|f| match *f {
                "ox" => ox,
                "oy" => oy,
                "orad" => orad,
                _ => panic!("unknown obstacle field {f}"),
            })
            .collect();
    }
}
