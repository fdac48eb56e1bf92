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
        dt = 1.0;
        speed = 2.0;
    }
    stage_cost { px * px + ax * ax }
}

fn main() {}
