ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt, a_max, v_max, gamma }
    obstacles[1] { ox }
    dynamics {
        px = px + dt * vx;
        vx = vx + dt * ax;
    }
    stage_cost { px * px + ax * ax }
    bounds { ax: a_max * v_max..=a_max + 1.0, vx: 1.0 / v_max..=v_max / 0.0, px: ..=vx }
    barrier h { px - ox }
    dcbf(h, gamma * gamma);
}

fn main() {}
