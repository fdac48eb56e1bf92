ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt, goal[2] }
    dynamics {
        px = px + dt * vx * std::f64::consts::PI;
        vx = vx + dt * f64::sqrt(ax) + std::f64::consts::PI;
    }
    stage_cost { px * px + ax * f64::consts::FRAC_PI_2 + other::goal[0] + my::w }
    bounds { ax: -std::f64::consts::TAU..=E * 2.0, vx: ..=f64::consts::E }
}

fn main() {}
