ocp::ocp! {
    pub struct Zero;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(dt, substeps = 0);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct Negative;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(dt, substeps = -2);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct Fraction;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = euler(dt, substeps = 2.5);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct Named;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = euler(dt, substeps = n);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct TooMany;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(dt, substeps = 1000);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct OtherOption;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(dt, steps = 2);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct Twice;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(dt, substeps = 2, substeps = 3);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct Misspelt;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(dt, substep = 2);
    stage_cost { px * px + ax * ax }
}

fn main() {}
