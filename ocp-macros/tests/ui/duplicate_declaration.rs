ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, vx, px }
    inputs { ax }
    params { dt, ax }
    dynamics {
        px = px + dt * vx;
        vx = vx + dt * ax;
    }
    stage_cost { px * px + ax * ax }
}

fn main() {}
