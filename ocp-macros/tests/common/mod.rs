//! Oracle harness: compares a model's value, Jacobian and weighted Hessian with an independent
//! forward-mode AD evaluation (hyper-dual numbers from `num-dual`) of hand-written formulas, and
//! with central finite differences of the model itself.

#![allow(dead_code)]

use num_dual::HyperDual64;
use ocp::model::{OcpModel, Pattern, StageArgs, StageFn};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The scalar type of the oracles.
pub type H = HyperDual64;

/// A hand-written formula: `z = [x; u]`, then global, stage and obstacle values.
pub type Oracle = fn(z: &[H], p: &[H], s: &[H], o: &[H]) -> Vec<H>;

/// One evaluation point.
pub struct Point {
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    pub p: Vec<f64>,
    pub s: Vec<f64>,
    pub o: Vec<f64>,
}

/// Uniform samples in `[lo, hi)`.
pub fn uniform(rng: &mut StdRng, n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(lo..hi)).collect()
}

/// `|a - b| <= tol * max(1, |b|)`.
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// Checks that a pattern is in compressed-column order without repeats, in range, and (for a
/// Hessian) lower triangular.
pub fn check_pattern(p: &Pattern, lower: bool, what: &str) {
    assert_eq!(p.rows.len(), p.cols.len(), "{what}: rows/cols lengths");
    for k in 0..p.nnz() {
        assert!(
            p.rows[k] < p.nrows && p.cols[k] < p.ncols,
            "{what}: entry {k} out of range"
        );
        if lower {
            assert!(
                p.rows[k] >= p.cols[k],
                "{what}: entry {k} above the diagonal"
            );
        }
        if k > 0 {
            let prev = (p.cols[k - 1], p.rows[k - 1]);
            assert!(
                prev < (p.cols[k], p.rows[k]),
                "{what}: entries not sorted at {k}"
            );
        }
    }
}

fn dense(p: &Pattern, vals: &[f64]) -> Vec<Vec<f64>> {
    let mut d = vec![vec![0.0; p.ncols]; p.nrows];
    for k in 0..p.nnz() {
        d[p.rows[k]][p.cols[k]] = vals[k];
    }
    d
}

fn args<'a>(x: &'a [f64], u: &'a [f64], pt: &'a Point) -> StageArgs<'a> {
    StageArgs {
        x,
        u,
        p: &pt.p,
        s: &pt.s,
        o: &pt.o,
    }
}

#[allow(clippy::needless_range_loop)]
/// AD oracle at one point: values, dense Jacobian, dense weighted Hessian (full matrix).
pub fn ad(oracle: Oracle, pt: &Point, w: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let z0: Vec<f64> = pt.x.iter().chain(&pt.u).copied().collect();
    let n = z0.len();
    let c = |v: &Vec<f64>| -> Vec<H> { v.iter().map(|&a| H::from_re(a)).collect() };
    let (p, s, o) = (c(&pt.p), c(&pt.s), c(&pt.o));
    let mut val = Vec::new();
    let mut jac: Vec<Vec<f64>> = Vec::new();
    let mut hes = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let z: Vec<H> = (0..n)
                .map(|k| H::new(z0[k], f64::from(k == i), f64::from(k == j), 0.0))
                .collect();
            let out = oracle(&z, &p, &s, &o);
            if jac.is_empty() {
                jac = vec![vec![0.0; n]; out.len()];
            }
            if j == 0 {
                val = out.iter().map(|v| v.re).collect();
                for (k, v) in out.iter().enumerate() {
                    jac[k][i] = v.eps1;
                }
            }
            let h: f64 = out.iter().zip(w).map(|(v, w)| w * v.eps1eps2).sum();
            hes[i][j] = h;
            hes[j][i] = h;
        }
    }
    (val, jac, hes)
}

/// Summary of one function's check, for reporting.
pub struct Report {
    pub points: usize,
    pub max_ad_err: f64,
    pub max_fd_err: f64,
}

/// Checks one function of a model at `points` random points against its oracle.
pub fn check_fn(
    model: &dyn OcpModel,
    f: StageFn,
    oracle: Oracle,
    sample: &dyn Fn(&mut StdRng) -> Point,
    points: usize,
) -> Report {
    let info = model.info(f);
    let (m, jp, hp) = (info.outputs, info.jacobian, info.hessian);
    let nx = model.layout().nx();
    let n = nx + model.layout().nu();
    assert_eq!(
        (jp.nrows, jp.ncols, hp.nrows, hp.ncols),
        (m, n, n, n),
        "{f:?}: shapes"
    );
    check_pattern(&jp, false, &format!("{f:?} jacobian"));
    check_pattern(&hp, true, &format!("{f:?} hessian"));
    let mut rng = StdRng::seed_from_u64(0x5eed ^ (m as u64) << 8 ^ n as u64);
    let mut jac_seen = vec![vec![false; n]; m];
    let mut hes_seen = vec![vec![false; n]; n];
    let (mut max_ad, mut max_fd) = (0.0f64, 0.0f64);
    for _ in 0..points {
        let pt = sample(&mut rng);
        let w = uniform(&mut rng, m, -2.0, 2.0);
        let a = args(&pt.x, &pt.u, &pt);
        let mut val = vec![f64::NAN; m];
        let mut jv = vec![f64::NAN; jp.nnz()];
        let mut hv = vec![f64::NAN; hp.nnz()];
        model.value(f, &a, &mut val);
        model.jacobian(f, &a, &mut jv);
        model.hessian(f, &a, &w, &mut hv);
        let (mut val2, mut jv2) = (vec![f64::NAN; m], vec![f64::NAN; jp.nnz()]);
        model.value_jacobian(f, &a, &mut val2, &mut jv2);
        assert_eq!(val, val2, "{f:?}: value_jacobian values");
        assert_eq!(jv, jv2, "{f:?}: value_jacobian Jacobian");
        let (ov, oj, oh) = ad(oracle, &pt, &w);
        assert_eq!(ov.len(), m, "{f:?}: oracle output count");
        let (jd, hd) = (dense(&jp, &jv), dense(&hp, &hv));
        for k in 0..m {
            assert!(
                close(val[k], ov[k], 1e-8),
                "{f:?}: value {k}: {} vs {}",
                val[k],
                ov[k]
            );
            max_ad = max_ad.max((val[k] - ov[k]).abs() / ov[k].abs().max(1.0));
            for i in 0..n {
                let (got, want) = (jd[k][i], oj[k][i]);
                assert!(close(got, want, 1e-8), "{f:?}: J[{k},{i}] {got} vs {want}");
                max_ad = max_ad.max((got - want).abs() / want.abs().max(1.0));
                jac_seen[k][i] |= want != 0.0;
            }
        }
        for i in 0..n {
            for j in 0..=i {
                let (got, want) = (hd[i][j], oh[i][j]);
                assert!(close(got, want, 1e-8), "{f:?}: H[{i},{j}] {got} vs {want}");
                max_ad = max_ad.max((got - want).abs() / want.abs().max(1.0));
                hes_seen[i][j] |= want != 0.0;
            }
        }
        max_fd = max_fd.max(finite_differences(model, f, &pt, &w, &jd, &hd));
    }
    // Structural zeros: an entry is stored exactly when the AD oracle ever saw it nonzero.
    let jac_in = dense(&jp, &vec![1.0; jp.nnz()]);
    let hes_in = dense(&hp, &vec![1.0; hp.nnz()]);
    for k in 0..m {
        for i in 0..n {
            assert_eq!(
                jac_in[k][i] == 1.0,
                jac_seen[k][i],
                "{f:?}: Jacobian pattern at ({k},{i})"
            );
        }
    }
    for i in 0..n {
        for j in 0..=i {
            assert_eq!(
                hes_in[i][j] == 1.0,
                hes_seen[i][j],
                "{f:?}: Hessian pattern at ({i},{j})"
            );
        }
    }
    Report {
        points,
        max_ad_err: max_ad,
        max_fd_err: max_fd,
    }
}

/// Central differences of the model's values (for its Jacobian) and of its weighted gradient
/// (for its Hessian). Returns the largest mixed error seen.
fn finite_differences(
    model: &dyn OcpModel,
    f: StageFn,
    pt: &Point,
    w: &[f64],
    jd: &[Vec<f64>],
    hd: &[Vec<f64>],
) -> f64 {
    let info = model.info(f);
    let (m, jp) = (info.outputs, info.jacobian);
    let nx = pt.x.len();
    let z0: Vec<f64> = pt.x.iter().chain(&pt.u).copied().collect();
    let n = z0.len();
    let eval = |z: &[f64], out: &mut [f64], jac: &mut [f64]| {
        let a = args(&z[..nx], &z[nx..], pt);
        model.value(f, &a, out);
        model.jacobian(f, &a, jac);
    };
    let grad = |jac: &[f64]| -> Vec<f64> {
        let mut g = vec![0.0; n];
        for k in 0..jp.nnz() {
            g[jp.cols[k]] += w[jp.rows[k]] * jac[k];
        }
        g
    };
    let mut worst = 0.0f64;
    for i in 0..n {
        let h = 1e-6 * z0[i].abs().max(1.0);
        let (mut zp, mut zm) = (z0.clone(), z0.clone());
        zp[i] += h;
        zm[i] -= h;
        let (mut vp, mut vm) = (vec![0.0; m], vec![0.0; m]);
        let (mut jp_, mut jm_) = (vec![0.0; jp.nnz()], vec![0.0; jp.nnz()]);
        eval(&zp, &mut vp, &mut jp_);
        eval(&zm, &mut vm, &mut jm_);
        for k in 0..m {
            let fd = (vp[k] - vm[k]) / (2.0 * h);
            let err = (fd - jd[k][i]).abs() / jd[k][i].abs().max(1.0);
            assert!(err <= 1e-5, "{f:?}: FD J[{k},{i}] {fd} vs {}", jd[k][i]);
            worst = worst.max(err);
        }
        let (gp, gm) = (grad(&jp_), grad(&jm_));
        for j in i..n {
            let fd = (gp[j] - gm[j]) / (2.0 * h);
            let err = (fd - hd[j][i]).abs() / hd[j][i].abs().max(1.0);
            assert!(err <= 1e-5, "{f:?}: FD H[{j},{i}] {fd} vs {}", hd[j][i]);
            worst = worst.max(err);
        }
    }
    worst
}
