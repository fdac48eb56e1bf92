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
    bounds { dt: 0.0..=1.0, ax: -r..r, vx: ..=sin(r), foo: 1.0.., px: 0.0.., px: ..=1.0 }
}

fn main() {}
