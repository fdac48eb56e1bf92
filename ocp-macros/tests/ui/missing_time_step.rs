ocp::ocp! {
    pub struct Bare;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4;
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct OnlySubsteps;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = euler(substeps = 2);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct ReadsState;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(vx);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct ReadsInput;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(dt * ax);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct NotPositive;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = euler(0.0);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct Misspelt;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(dtt);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct TwoSteps;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    integrator = rk4(dt, dt);
    stage_cost { px * px + ax * ax }
}

ocp::ocp! {
    pub struct NoIntegrator;
    horizon = 5;
    states { px, vx }
    inputs { ax }
    params { dt }
    ode { px = vx; vx = ax; }
    stage_cost { px * px + ax * ax }
}

fn main() {}
