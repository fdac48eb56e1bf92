ocp::ocp! {
    pub struct M;
    horizon = 0;
    states { px, vx }
    inputs { ax }
    params { dt }
    dynamics {
        px = px + dt * vx;
        vx = vx + dt * ax;
    }
    stage_cost { px * px + ax * ax }
}

fn main() {}
