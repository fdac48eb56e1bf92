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
    ode {
        px = vx;
        vx = ax;
    }
    integrator = rk4(dt);
    stage_cost { px * px + ax * ax }
}

fn main() {}
