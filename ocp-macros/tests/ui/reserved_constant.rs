ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px, TAU }
    inputs { ax }
    params { dt, PI }
    dynamics {
        let E = 2.0;
        px = px + dt * TAU;
        TAU = TAU + dt * ax;
    }
    stage_cost { px * px + ax * ax + PI + E[0] }
}

fn main() {}
