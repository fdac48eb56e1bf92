ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px = 1.0, vx }
    inputs { ax }
    params { dt = 0.1, a_max = 2.0 * dt, goal[2] = 1.0, w = "heavy", r = 1.0 / 0.0, k = PI / 4.0 }
    stage_params { ref_x = 0.0 }
    dynamics {
        px = px + dt * vx;
        vx = vx + dt * ax;
    }
    stage_cost { (px - ref_x).powi(2) + w * ax * ax + k * r + a_max + goal[0] }
}

fn main() {
    let _m = M;
}
