//! The test models shared by the integration tests: each exercises declarations that the
//! models of `problems` (the paper's specs and the examples) do not combine. Tests that need a
//! real model use `problems`' own.

#![allow(dead_code)]

ocp::ocp! {
    /// One barrier under all four safety lines, a state bound and a path row that reads states
    /// only.
    pub struct EverySafetyLine;
    horizon = 4;
    states { p, v }
    inputs { a }
    params { dt, v_max, gamma, eta, alpha }
    obstacles[2] { c }
    dynamics {
        p = p + dt * v + 0.5 * dt * dt * a;
        v = v + dt * a;
    }
    stage_cost { p * p + a * a }
    terminal_cost { p * p }
    bounds { a: -1.0..=1.0, v: ..=v_max }
    path { v * v <= v_max * v_max; }
    barrier h { p - c }
    distance(h);
    dcbf(h, gamma);
    soft_dcbf(h, gamma, alpha);
    gcbf(h, eta);
}

ocp::ocp! {
    /// Double integrator, forward Euler.
    pub struct DiEuler;
    horizon = 10;
    states { px, py, vx, vy }
    inputs { ax, ay }
    params { dt, gx, gy, w_pos, w_u, w_term, r_robot, v_max, a_max, margin }
    obstacles[5] { ox, oy, orad }
    dynamics {
        px = px + dt * vx;
        py = py + dt * vy;
        vx = vx + dt * ax;
        vy = vy + dt * ay;
    }
    stage_cost { w_pos * ((px - gx).powi(2) + (py - gy).powi(2)) + w_u * (ax * ax + ay * ay) }
    terminal_cost { w_term * ((px - gx).powi(2) + (py - gy).powi(2)) }
    bounds { ax: -a_max..=a_max, ay: -1.0 * a_max..=a_max }
    barrier h { ((px - ox).powi(2) + (py - oy).powi(2)).sqrt() - (r_robot + orad + margin) }
    distance(h);
}

ocp::ocp! {
    /// A squared-L2 softened D-CBF and a D-GCBF whose degree 2 overrides the derived 1.
    pub struct SoftL2DegreeOverride;
    horizon = 3;
    states { p }
    inputs { a }
    params { dt, gamma, eta, alpha }
    obstacles[1] { c }
    dynamics { p = p + dt * a; }
    stage_cost { a * a }
    terminal_cost { p * p }
    barrier h { p - c }
    soft_dcbf(h, gamma, alpha, norm = l2sq);
    gcbf(h, eta, degree = 2);
}

ocp::ocp! {
    /// Every supported function, vector and stage parameters, both kinds of path rows.
    pub struct Everything;
    horizon = 3;
    states { a, b, c }
    inputs { u, v }
    params { k, goal[2], r }
    stage_params { q, wts[2] }
    obstacles[2] { ox, oy }
    dynamics {
        let e = (a * k).tanh();
        a = a + k * u.sin() / (1.0 + b * b);
        b = b.exp() * 0.1 + c.cos() * v - goal[1];
        c = atan2(b, a + 3.0) + (1.0 + c * c).ln() * u.powi(3) + v.tan() * e;
    }
    stage_cost {
        let d = a - goal[0];
        d.powi(2) + q * (u * u + (v * wts[1]).powi(2)) + (1.0 + b * b).powf(0.7)
            + sqrt(1.0 + c * c) + (2.0 + a.sin()).powf(u) - 2.0 / (3.0 + v * v)
    }
    terminal_cost { (a * b).cos() + wts[0] * exp(c) - ln(2.0 + b.sin()) + (1.0 + tan(0.3 * c).powi(2)).powi(-2) }
    bounds { u: -1.0..=1.0, a: -r.., c: ..=2.5 * k }
    path {
        u * a + v >= -1.0;
        a * a + b * b <= r * r + c.powi(2);
        let t = v.tanh();
        t - u / (2.0 + a * a) <= 3.0;
        hypot(b, 1.0) >= c * goal[1];
    }
    barrier h { hypot(a - ox, b - oy) - r }
    barrier h2 { ((a - ox).powi(2) + (c - oy).powi(2)).sqrt() - r * q }
    dcbf(h, 0.1);
    distance(h2);
}
