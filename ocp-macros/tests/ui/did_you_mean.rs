ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt, a_max, gamma, w_pos }
    obstacles[1] { ox }
    dynamics {
        px = px + dt * vx;
        vxx = vx + dt * ax;
    }
    stage_cost { w_poss * px * px + ax * ax + speed }
    terminal_cost { PII * px }
    bounds { axx: -a_mx..=a_max, vx: ..=Vx }
    barrier h { px - ox }
    dcbf(hh, gamma);
}

fn main() {}
