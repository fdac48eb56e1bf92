ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, py, vx }
    inputs { ax }
    params { dt, k }
    ode {
        let drag = k * vx;
        px = vx;
        vx = ax - drag;
        vx = ax;
        dt = 1.0;
    }
    integrator = rk4(dt);
    stage_cost { px * px + ax * ax }
}

fn main() {}
