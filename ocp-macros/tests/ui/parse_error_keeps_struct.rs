ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt, r, gamma, goal[2] }
    obstacles[2] { ox, orad }
    dynamics {
        px = px + dt * vx;
        vx = vx + dt * ax;
    }
    stage_cost { px * px + ax * ax }
    limits { px }
}

fn main() {
    let _m = M;
}
