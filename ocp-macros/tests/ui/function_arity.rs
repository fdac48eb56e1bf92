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
    stage_cost { px.sqrt(2.0) + atan2(vx) + px.powi(dt) + hypot(px, vx, ax) }
}

fn main() {}
