//! Double integrator, MPC-DC (paper eq. 3).

/// Emits the spec as `$name` with `$slots` obstacle slots.
macro_rules! spec {
    ($name:ident, $slots:tt) => {
        ocp::ocp! {
            /// Double integrator with distance constraints at every stage, safety margin `margin`
            /// (paper eq. 3).
            ///
            #[doc = concat!("With ", stringify!($slots), " obstacle slots: the nearest ", stringify!($slots), " humans are constrained.")]
            pub struct $name;
            horizon = 10;
            states { px, py, vx, vy }
            inputs { ax, ay }
            params { dt, gx, gy, w_pos, w_u, w_term, r_robot, v_max, a_max, margin }
            obstacles[$slots] { ox, oy, orad }
            dynamics {
                let h2 = 0.5 * dt * dt;
                px = px + dt * vx + h2 * ax;
                py = py + dt * vy + h2 * ay;
                vx = vx + dt * ax;
                vy = vy + dt * ay;
            }
            stage_cost { w_pos * ((px - gx).powi(2) + (py - gy).powi(2)) + w_u * (ax * ax + ay * ay) }
            terminal_cost { w_term * ((px - gx).powi(2) + (py - gy).powi(2)) }
            bounds { ax: -a_max..=a_max, ay: -a_max..=a_max }
            path { vx * vx + vy * vy <= v_max * v_max; }
            barrier h { (px - ox).hypot(py - oy) - (r_robot + orad + margin) }
            distance(h);
        }
    };
}

spec!(DiMpcDc, 5);
spec!(DiMpcDc10, 10);
spec!(DiMpcDc20, 20);
