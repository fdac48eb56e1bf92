//! The whole NLP of one spec through its CasADi twins `S_nlp_*`, and KKT residuals there.
//!
//! Sign conventions are CasADi's: at a KKT point `grad f + J' lam_g + lam_x = 0`, with
//! `lam_g <= 0` on the `c >= 0` rows, `lam_x <= 0` at an active lower bound and `>= 0` at an
//! active upper bound.

use crate::casadi::Function;
use crate::manifest::{self, Spec};

/// KKT residuals at a point, each an infinity norm.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Kkt {
    /// `||grad f + J' lam_g + lam_x||_inf`.
    pub stationarity: f64,
    /// Largest `|c_eq|`, `max(0, -c_ineq)` and bound violation.
    pub feasibility: f64,
    /// Largest `|lam_g_i c_i|` over inequality rows and `|lam_x_i (z_i - bound_i)|`.
    pub complementarity: f64,
    /// Largest multiplier of the wrong sign (positive `lam_g` on an inequality row, a bound
    /// multiplier without its bound or of the wrong sign).
    pub dual_sign: f64,
}

impl Kkt {
    /// The largest of the four residuals.
    pub fn max(&self) -> f64 {
        self.stationarity
            .max(self.feasibility)
            .max(self.complementarity)
            .max(self.dual_sign)
    }
}

/// The NLP functions of one spec with their buffers.
pub struct CasadiNlp {
    spec: &'static Spec,
    f: Function,
    grad_f: Function,
    g: Function,
    jac_g: Function,
    grad: Vec<f64>,
    c: Vec<f64>,
    jac: Vec<f64>,
}

impl CasadiNlp {
    /// The NLP functions of `spec` as listed in the manifest.
    pub fn new(spec: &str) -> CasadiNlp {
        let s = manifest::spec(spec);
        let get = |role: &str| {
            let d = s.functions.nlp.get(role);
            Function::get(&d.unwrap_or_else(|| panic!("{spec}: no nlp {role}")).name)
        };
        CasadiNlp {
            spec: s,
            f: get("f"),
            grad_f: get("grad_f"),
            g: get("g"),
            jac_g: get("jac_g"),
            grad: vec![0.0; s.n],
            c: vec![0.0; s.m],
            jac: vec![0.0; s.m * s.n],
        }
    }

    /// Objective at `z` for NLP parameters `pp = [x_init, p, obstacles]`.
    pub fn objective(&mut self, z: &[f64], pp: &[f64]) -> f64 {
        let mut f = [0.0];
        self.f.eval(&[z, pp], &mut [&mut f]);
        f[0]
    }

    /// Constraint values at `z`.
    pub fn constraints(&mut self, z: &[f64], pp: &[f64]) -> &[f64] {
        self.g.eval(&[z, pp], &mut [&mut self.c]);
        &self.c
    }

    /// KKT residuals at `z` with multipliers `lam_g`, `lam_x` (CasADi's signs); `p` is the
    /// spec's global parameter vector (for the variable bounds).
    pub fn kkt(&mut self, z: &[f64], pp: &[f64], p: &[f64], lam_g: &[f64], lam_x: &[f64]) -> Kkt {
        let (n, m) = (self.spec.n, self.spec.m);
        assert_eq!(
            (z.len(), lam_g.len(), lam_x.len()),
            (n, m, n),
            "KKT argument lengths"
        );
        self.grad_f.eval(&[z, pp], &mut [&mut self.grad]);
        self.g.eval(&[z, pp], &mut [&mut self.c]);
        self.jac_g.eval(&[z, pp], &mut [&mut self.jac]);
        let mut k = Kkt::default();
        for j in 0..n {
            let col = &self.jac[j * m..(j + 1) * m];
            let jt: f64 = col.iter().zip(lam_g).map(|(a, l)| a * l).sum();
            k.stationarity = k.stationarity.max((self.grad[j] + jt + lam_x[j]).abs());
        }
        for (i, (&c, &l)) in self.c.iter().zip(lam_g).enumerate() {
            if self.spec.constraints.kinds[i] == "eq" {
                k.feasibility = k.feasibility.max(c.abs());
            } else {
                k.feasibility = k.feasibility.max(-c);
                k.complementarity = k.complementarity.max((l * c).abs());
                k.dual_sign = k.dual_sign.max(l);
            }
        }
        let b = &self.spec.variable_bounds;
        for j in 0..n {
            let lo = b.lower[j].as_ref().map(|v| v.value(p));
            let up = b.upper[j].as_ref().map(|v| v.value(p));
            let l = lam_x[j];
            if let Some(lo) = lo {
                k.feasibility = k.feasibility.max(lo - z[j]);
            }
            if let Some(up) = up {
                k.feasibility = k.feasibility.max(z[j] - up);
            }
            match (l < 0.0, lo, up) {
                (true, Some(lo), _) => {
                    k.complementarity = k.complementarity.max((l * (z[j] - lo)).abs())
                }
                (false, _, Some(up)) => {
                    k.complementarity = k.complementarity.max((l * (up - z[j])).abs())
                }
                _ => k.dual_sign = k.dual_sign.max(l.abs()),
            }
        }
        k
    }
}
