//! A kinematic bicycle (rear-axle reference point) with circular keep-out zones around moving
//! obstacles: the barrier reads the position, which the inputs reach through speed and heading
//! (relative degree 2).
//!
//! The closed loop that drives it is the example `problems/examples/bicycle.rs`.

ocp::ocp! {
    /// Kinematic bicycle with circular keep-out zones around moving obstacles.
    pub struct Bicycle;
    horizon = 20;
    states { px, py, psi, v }
    inputs { acc, delta }
    params {
        dt = 0.1, wheelbase = 2.5, gx = 30.0, gy = 0.0, w_pos = 1.0, w_v = 0.5, w_u = 1.0,
        w_term = 20.0, v_max = 6.0, a_max = 3.0, delta_max = 0.5, r_car = 1.5, gamma = 0.3,
        alpha = 1e4
    }
    obstacles[2] { ox, oy, orad }
    dynamics {
        px = px + dt * v * psi.cos();
        py = py + dt * v * psi.sin();
        psi = psi + dt * v / wheelbase * delta.tan();
        v = v + dt * acc;
    }
    stage_cost { w_pos * ((px - gx).powi(2) + (py - gy).powi(2)) + w_u * (acc * acc + 10.0 * delta * delta) }
    terminal_cost { w_term * ((px - gx).powi(2) + (py - gy).powi(2)) + w_v * v * v }
    bounds { acc: -a_max..=a_max, delta: -delta_max..=delta_max, v: 0.0..=v_max }
    barrier clearance { (px - ox).hypot(py - oy) - (r_car + orad) }
    soft_dcbf(clearance, gamma, alpha);
}
