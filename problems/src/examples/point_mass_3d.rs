//! A 3-D point mass (a quadrotor's translational dynamics) with ellipsoidal keep-out zones:
//! forward-Euler position updates make the barrier relative degree 2.
//!
//! The closed loop that drives it is the example `problems/examples/point_mass_3d.rs`.

ocp::ocp! {
    /// 3-D point mass with ellipsoidal keep-out zones.
    pub struct PointMass3d;
    horizon = 15;
    states { px, py, pz, vx, vy, vz }
    inputs { ax, ay, az }
    params { dt, goal[3], w_pos, w_u, a_max, axes[3], gamma, eta, alpha }
    obstacles[3] { cx, cy, cz }
    dynamics {
        px = px + dt * vx;
        py = py + dt * vy;
        pz = pz + dt * vz;
        vx = vx + dt * ax;
        vy = vy + dt * ay;
        vz = vz + dt * (az - 9.81);
    }
    stage_cost {
        let e = (px - goal[0]).powi(2) + (py - goal[1]).powi(2) + (pz - goal[2]).powi(2);
        w_pos * e + w_u * (ax * ax + ay * ay + (az - 9.81).powi(2))
    }
    terminal_cost { 10.0 * w_pos * ((px - goal[0]).powi(2) + (py - goal[1]).powi(2) + (pz - goal[2]).powi(2)) }
    bounds { ax: -a_max..=a_max, ay: -a_max..=a_max, az: 0.0..=20.0, pz: 0.0.. }
    path { ax * ax + ay * ay <= a_max * a_max; }
    barrier keep_out {
        let q = ((px - cx) / axes[0]).powi(2) + ((py - cy) / axes[1]).powi(2) + ((pz - cz) / axes[2]).powi(2);
        q.sqrt() - 1.0
    }
    soft_dcbf(keep_out, gamma, alpha);
    gcbf(keep_out, eta);
}
