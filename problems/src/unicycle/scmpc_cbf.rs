//! Unicycle, SCMPC-CBF (paper eq. 13).

/// Emits the spec as `$name` with `$slots` obstacle slots.
macro_rules! spec {
    ($name:ident, $slots:tt) => {
        ocp::ocp! {
            /// Unicycle with softened D-CBF constraints over the horizon, exact l1 penalty
            /// (paper eq. 13).
            ///
            #[doc = concat!("With ", stringify!($slots), " obstacle slots: the nearest ", stringify!($slots), " humans are constrained.")]
            pub struct $name;
            horizon = 10;
            states { px, py, theta }
            inputs { v, omega }
            params { dt, gx, gy, w_pos, w_u, w_term, r_robot, v_min, v_max, w_max, gamma, alpha }
            obstacles[$slots] { ox, oy, orad }
            dynamics {
                px = px + dt * v * theta.cos();
                py = py + dt * v * theta.sin();
                theta = theta + dt * omega;
            }
            stage_cost { w_pos * ((px - gx).powi(2) + (py - gy).powi(2)) + w_u * (v * v + omega * omega) }
            terminal_cost { w_term * ((px - gx).powi(2) + (py - gy).powi(2)) }
            bounds { v: v_min..=v_max, omega: -w_max..=w_max }
            barrier h { (px - ox).hypot(py - oy) - (r_robot + orad) }
            soft_dcbf(h, gamma, alpha);
        }
    };
}

spec!(UniScmpcCbf, 5);
spec!(UniScmpcCbf10, 10);
spec!(UniScmpcCbf20, 20);
