ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt, goal[2] }
    obstacles[1] { ox }
    dynamics {
        px = px + dt * vx;
        vx = vx + dt * ax;
    }
    stage_cost {
        let d = spd * 2.0;
        spd * spd + d * d + goal + goal
    }
    terminal_cost { ax * ax + px * ax }
    bounds { vx: ..=spd }
    path { ox >= 0.0; ox <= 1.0; }
    barrier h { px - ox }
    distance(h);
}

fn main() {}
