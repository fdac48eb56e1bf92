ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, vx, z }
    inputs { ax }
    params { dt }
    obstacles[1] { ox }
    dynamics {
        px = px + dt * vx;
        vx = vx + dt * ax;
        z = 0.9 * z;
    }
    stage_cost { px * px + ax * ax }
    barrier h { z - ox }
    distance(h);
}

fn main() {}
