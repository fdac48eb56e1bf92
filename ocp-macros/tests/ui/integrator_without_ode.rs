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
    integrator = euler(dt);
    stage_cost { px * px + ax * ax }
}

fn main() {}
