ocp::ocp! {
    pub struct M;
    horizon = 1;
    states { px, vx }
    inputs { ax }
    params { dt, eta }
    obstacles[1] { ox }
    dynamics {
        px = px + dt * vx;
        vx = vx + dt * ax;
    }
    stage_cost { px * px + ax * ax }
    barrier h { px - ox }
    gcbf(h, eta);
    gcbf(h, eta, degree = 3);
}

fn main() {}
