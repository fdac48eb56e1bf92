ocp::ocp! {
    pub struct M;
    horizon = 5;
    states { px }
    inputs { ax }
    params { dt = 0.1, w }
    dynamics { px = px + dt * ax; }
    stage_cost { px * px + w * ax * ax }
}

fn main() {
    // Only a spec in which every parameter has a default gets `Default`.
    let _p = MParams::default();
}
