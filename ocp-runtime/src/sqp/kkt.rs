//! Scaled KKT residuals and constraint violation measures.

use crate::nlp::NlpShape;
use crate::status::KktResiduals;

/// Largest objective gradient entry below which stationarity is measured unscaled (IPOPT's
/// `nlp_scaling_max_gradient`).
const STATIONARITY_GRADIENT_SCALE: f64 = 100.0;

/// Scaled KKT residuals (see [`KktResiduals`]); `r` is a work buffer of length `n`.
#[allow(clippy::too_many_arguments)]
pub fn kkt_residuals(
    shape: &NlpShape,
    z: &[f64],
    g: &[f64],
    c: &[f64],
    jac: &[f64],
    lo: &[f64],
    up: &[f64],
    lam: &[f64],
    mul: &[f64],
    muu: &[f64],
    r: &mut [f64],
) -> KktResiduals {
    r.copy_from_slice(g);
    let jp = &shape.jacobian;
    for ((&row, &col), &v) in jp.rows.iter().zip(&jp.cols).zip(jac) {
        r[col] -= v * lam[row];
    }
    let mut comp = 0.0f64;
    let mut feas = inf_violation(c, shape.m_eq);
    for ((&i, &l), &mu) in shape.lower_bounded.iter().zip(lo).zip(mul) {
        r[i] -= mu;
        feas = feas.max(l - z[i]);
        comp = comp.max((mu * (z[i] - l)).abs()).max(-mu);
    }
    for ((&i, &u), &mu) in shape.upper_bounded.iter().zip(up).zip(muu) {
        r[i] += mu;
        feas = feas.max(z[i] - u);
        comp = comp.max((mu * (u - z[i])).abs()).max(-mu);
    }
    for (&ci, &li) in c[shape.m_eq..].iter().zip(&lam[shape.m_eq..]) {
        comp = comp.max((ci * li).abs()).max(-li);
    }
    let gmax = g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let scale = (gmax / STATIONARITY_GRADIENT_SCALE).max(1.0);
    let rmax = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let fix = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
    KktResiduals {
        stationarity: fix(rmax / scale),
        feasibility: fix(feas),
        complementarity: fix(comp / scale),
    }
}

pub(super) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// l1 norm of the violation of `[c_E = 0; c_I >= 0]`.
pub fn l1_violation(c: &[f64], m_eq: usize) -> f64 {
    let (e, i) = c.split_at(m_eq);
    e.iter().map(|v| v.abs()).sum::<f64>() + i.iter().map(|v| (-v).max(0.0)).sum::<f64>()
}

/// Largest violation of `[c_E = 0; c_I >= 0]`.
pub fn inf_violation(c: &[f64], m_eq: usize) -> f64 {
    let (e, i) = c.split_at(m_eq);
    let a = e.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    i.iter().fold(a, |a, v| a.max(-v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::SparsityPattern;

    fn unconstrained(n: usize) -> NlpShape {
        NlpShape {
            n,
            m_eq: 0,
            m_in: 0,
            lower_bounded: vec![],
            upper_bounded: vec![],
            jacobian: SparsityPattern::from_coords(0, n, &[]).0,
            hessian: SparsityPattern::from_coords(n, n, &[]).0,
            blocks: vec![0..n],
            stages: None,
        }
    }

    fn stationarity(g: &[f64]) -> f64 {
        let shape = unconstrained(g.len());
        let mut r = vec![0.0; g.len()];
        let z = vec![0.0; g.len()];
        kkt_residuals(&shape, &z, g, &[], &[], &[], &[], &[], &[], &[], &mut r).stationarity
    }

    #[test]
    fn stationarity_is_unscaled_below_the_gradient_scale() {
        // Without multipliers the residual is the gradient itself.
        assert_eq!(stationarity(&[0.25, -40.0]), 40.0);
        assert_eq!(stationarity(&[1e-3]), 1e-3);
    }

    #[test]
    fn one_large_gradient_entry_scales_to_100_not_to_1() {
        // A penalty weight of 5000 on one variable scales the test by 5000 / 100 = 50.
        let s = stationarity(&[0.5, 5000.0]);
        assert!((s - 5000.0 / 50.0).abs() < 1e-12, "{s}");
        // A bound multiplier cancels the large entry exactly; the residual 0.5 left on the
        // other variable is measured as 0.5 / 50, not 0.5 / 5000.
        let shape = NlpShape {
            lower_bounded: vec![1],
            ..unconstrained(2)
        };
        let mut r = vec![0.0; 2];
        let k = kkt_residuals(
            &shape,
            &[0.0, 0.0],
            &[0.5, 5000.0],
            &[],
            &[],
            &[0.0],
            &[],
            &[],
            &[5000.0],
            &[],
            &mut r,
        );
        assert!((k.stationarity - 0.5 / 50.0).abs() < 1e-15, "{k:?}");
    }
}
