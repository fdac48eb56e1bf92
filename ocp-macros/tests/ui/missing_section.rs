ocp::ocp! {
    pub struct M;
    states { px, vx }
    inputs { ax }
}

fn main() {}
