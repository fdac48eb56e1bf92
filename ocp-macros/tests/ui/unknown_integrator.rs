ocp::ocp! {
    pub struct Misspelt;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk5(dt);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct Unknown;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = midpoint(dt, substeps = 2);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct NotAMethod;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = 4;
    stage_cost { px * px + ax * ax }
}

fn main() {}
