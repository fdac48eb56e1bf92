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
    barrier h { px - ox - orad }
    dcbf(h);
    soft_dcbf(h, gamma);
    gcbf(h, gamma, norm = l1);
    soft_dcbf(h, gamma, 10.0, norm = l3);
    distance(h, gamma);
}

fn main() {}
