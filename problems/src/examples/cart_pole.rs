//! Cart-pole swing-up by a bounded horizontal force, written as an `ode` discretised by one
//! explicit Euler step per stage.
//!
//! The closed loop that drives it is the example `problems/examples/cart_pole.rs`.

ocp::ocp! {
    /// Cart-pole swing-up by a horizontal force on the cart.
    pub struct CartPole;
    horizon = 40;
    states { p, th, v, w }
    inputs { f }
    params {
        dt = 0.05, m_cart = 1.0, m_pole = 0.2, len = 0.5, g = 9.81, f_max = 8.0, p_max = 1.5,
        w_th = 10.0, w_p = 1.0, w_vel = 0.1, w_u = 0.01, w_term = 100.0
    }
    ode {
        let s = th.sin();
        let c = th.cos();
        let den = m_cart + m_pole * s * s;
        p = v;
        th = w;
        v = (f + m_pole * s * (len * w * w + g * c)) / den;
        w = -(f * c + m_pole * len * w * w * c * s + (m_cart + m_pole) * g * s) / (len * den);
    }
    integrator = euler(dt);
    stage_cost { w_th * (th - PI).powi(2) + w_p * p * p + w_vel * (v * v + w * w) + w_u * f * f }
    terminal_cost { w_term * ((th - PI).powi(2) + p * p + v * v + w * w) }
    bounds { f: -f_max..=f_max, p: -p_max..=p_max }
}
