ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    dynamics {
        px = px + dt * vx;
        vx = vx + dt * ax;
    }
    stage_cots { px * px + ax * ax }
}

fn main() {
    let _m = M;
}
