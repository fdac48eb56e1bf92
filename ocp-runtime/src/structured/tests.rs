//! The structured backend against Clarabel on the QPs of the double integrator's four
//! controllers (hard and soft D-CBF rows across stages, slacks, the D-GCBF row on `x_0` and
//! `x_d`), at points around a roll-out, with one human close ahead.

use super::*;
use crate::convexify::Convexifier;
use crate::nlp::Nlp;
use crate::qp::QpAssembly;
use crate::test_common::{Di, Kind, M, N};
use crate::transcription::OcpNlp;
use rand::{rngs::StdRng, Rng, SeedableRng};

/// QPs per controller and scene.
const COUNT: usize = 40;

/// One QP's values: `P`, `q`, `A`, `b`.
pub(crate) struct QpData {
    pub p: Vec<f64>,
    pub q: Vec<f64>,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

/// The normal QPs of `kind`'s NLP, a human `ahead` metres in front of the robot, at a
/// roll-out moved by noise of size `spread`, with their structure; the Hessian is the convexified Lagrangian Hessian at multipliers of size 1.
pub(crate) fn qps(kind: Kind, ahead: f64, spread: f64, seed: u64) -> (QpStructure, Vec<QpData>) {
    qps_of(kind, ahead, spread, seed, None)
}

/// The elastic QPs (elastic weight `weight`) at the same points as [`qps`].
pub(crate) fn elastic_qps(
    kind: Kind,
    ahead: f64,
    spread: f64,
    seed: u64,
    weight: f64,
) -> (QpStructure, Vec<QpData>) {
    qps_of(kind, ahead, spread, seed, Some(weight))
}

/// The normal QPs, or with `elastic` the elastic QPs of that weight.
fn qps_of(
    kind: Kind,
    ahead: f64,
    spread: f64,
    seed: u64,
    elastic: Option<f64>,
) -> (QpStructure, Vec<QpData>) {
    let mut nlp = OcpNlp::new(Di(kind)).unwrap();
    nlp.set_initial_state(&[0.0, 0.0, 1.0, 0.0]).unwrap();
    nlp.set_params(&Di(kind).params([6.0, 0.0], 0.1)).unwrap();
    for k in 0..=N {
        for i in 0..M {
            let o = if i == 0 {
                [ahead, 0.1 * k as f64, 0.3]
            } else {
                [-20.0, 10.0 * i as f64, 0.3]
            };
            nlp.set_obstacle(k, i, &o).unwrap();
        }
    }
    let shape = nlp.shape().clone();
    let (n, m) = (shape.n, shape.m());
    let mut conv = Convexifier::new(&shape);
    let (pc, pr) = conv.upper_pattern(0);
    let (mut asm, normal, elastic_structure) = QpAssembly::new(&shape, &pc, &pr);
    let (mut lo, mut up) = (vec![0.0; n], vec![0.0; n]);
    nlp.bounds(&mut lo, &mut up);
    let lo: Vec<f64> = shape.lower_bounded.iter().map(|&i| lo[i]).collect();
    let up: Vec<f64> = shape.upper_bounded.iter().map(|&i| up[i]).collect();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut z0 = vec![0.0; n];
    nlp.initial_guess(&mut z0);
    let mut out = Vec::new();
    for _ in 0..COUNT {
        let z: Vec<f64> = z0
            .iter()
            .map(|v| v + spread * rng.random_range(-1.0..1.0))
            .collect();
        let z: Vec<f64> = z
            .iter()
            .enumerate()
            .map(|(i, &v)| clamp(&shape, &lo, &up, i, v))
            .collect();
        let lam: Vec<f64> = (0..m).map(|_| rng.random_range(0.0..1.0)).collect();
        let mut g = vec![0.0; n];
        let mut c = vec![0.0; m];
        let mut jac = vec![0.0; shape.jacobian.nnz()];
        let mut hess = vec![0.0; shape.hessian.nnz()];
        nlp.gradient(&z, &mut g);
        nlp.constraints(&z, &mut c);
        nlp.jacobian(&z, &mut jac);
        nlp.hessian(&z, 1.0, &lam, &mut hess);
        let mut p = vec![0.0; pr.len()];
        conv.convexify(&hess, 1e-6, &mut p);
        out.push(match elastic {
            None => {
                asm.fill(&z, &c, &jac, &lo, &up);
                QpData {
                    p,
                    q: g,
                    a: asm.a.clone(),
                    b: asm.b.clone(),
                }
            }
            Some(w) => {
                asm.fill_elastic(&z, &g, &c, &jac, &lo, &up, w);
                QpData {
                    p,
                    q: asm.q_el.clone(),
                    a: asm.a_el.clone(),
                    b: asm.b_el.clone(),
                }
            }
        });
    }
    (
        if elastic.is_some() {
            elastic_structure
        } else {
            normal
        },
        out,
    )
}

/// `v` moved inside the bounds of variable `i`.
fn clamp(shape: &NlpShape, lo: &[f64], up: &[f64], i: usize, v: f64) -> f64 {
    let l = shape
        .lower_bounded
        .iter()
        .position(|&j| j == i)
        .map(|k| lo[k]);
    let u = shape
        .upper_bounded
        .iter()
        .position(|&j| j == i)
        .map(|k| up[k]);
    v.max(l.unwrap_or(f64::NEG_INFINITY))
        .min(u.unwrap_or(f64::INFINITY))
}

use crate::nlp::NlpShape;

pub(crate) fn request() -> QpRequest {
    QpRequest {
        tol: 1e-9,
        timed: false,
    }
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Solves every QP with both backends; returns (solved by both, infeasible by both).
fn agree(kind: Kind, ahead: f64, spread: f64, seed: u64) -> (usize, usize) {
    agree_on(kind, qps(kind, ahead, spread, seed), true)
}

/// [`agree`] on the QPs `(structure, data)` of `kind`, comparing the primal solutions when
/// they are `unique`.
fn agree_on(kind: Kind, (s, data): (QpStructure, Vec<QpData>), unique: bool) -> (usize, usize) {
    let settings = StructuredSettings {
        elastic: true,
        ..StructuredSettings::default()
    };
    let mut ours = StructuredQp::create(s.clone(), request(), &settings);
    assert!(
        ours.is_structured(),
        "{kind:?}: the stage structure is not recognised"
    );
    let sref = s.clone();
    let mut reference = ClarabelQp::create(s, request(), &ClarabelSettings::default());
    let (mut solved, mut infeasible) = (0, 0);
    for (i, d) in data.iter().enumerate() {
        let a = ours.solve(&d.p, &d.q, &d.a, &d.b);
        let r = reference.solve(&d.p, &d.q, &d.a, &d.b);
        assert_eq!(a, r, "{kind:?} QP {i}: structured {a:?}, Clarabel {r:?}");
        assert_eq!(
            ours.counts().fallback,
            0,
            "{kind:?} QP {i}: the Riccati interior point did not finish"
        );
        match a {
            QpStatus::Solved => {
                solved += 1;
                let (f, f_ref) = (
                    objective(&sref, d, ours.primal()),
                    objective(&sref, d, reference.primal()),
                );
                assert!(
                    (f - f_ref).abs() <= 1e-8 * (1.0 + f_ref.abs()),
                    "{kind:?} QP {i}: objective {f}, Clarabel {f_ref}"
                );
                // The multipliers need not be unique (active rows can be dependent, and then
                // ours can be far larger than Clarabel's): ours must satisfy the KKT
                // conditions, as Clarabel's do, relative to the larger of the two.
                let e = kkt_error(&sref, d, ours.primal(), ours.dual());
                let e_ref = kkt_error(&sref, d, reference.primal(), reference.dual());
                let duals = max_abs(reference.dual()).max(max_abs(ours.dual()));
                let scale = 1.0 + max_abs(&d.q) + duals;
                assert!(
                    e <= 1e-7 * scale,
                    "{kind:?} QP {i}: KKT error {e:e} (Clarabel {e_ref:e})"
                );
                // The elastic QP's l1 terms leave its minimisers unique only up to the
                // tolerance; the normal QP's convexified Hessian makes them unique.
                if unique {
                    let dx = max_diff(ours.primal(), reference.primal());
                    let sx = 1.0 + max_abs(reference.primal());
                    assert!(dx <= 1e-5 * sx, "{kind:?} QP {i}: primal differs by {dx:e}");
                }
            }
            QpStatus::Infeasible => infeasible += 1,
            QpStatus::Failed => {}
        }
    }
    (solved, infeasible)
}

#[test]
fn solutions_and_multipliers_match_clarabel_on_every_controller() {
    for (k, kind) in [Kind::Dc, Kind::Dcbf, Kind::Scmpc, Kind::Ours]
        .into_iter()
        .enumerate()
    {
        let (solved, _) = agree(kind, 3.0, 0.05, 7 + k as u64);
        assert!(
            solved >= COUNT / 2,
            "{kind:?}: only {solved} of {COUNT} QPs solved"
        );
    }
}

#[test]
fn infeasible_qps_get_the_same_verdict_as_clarabel() {
    // With the human 0.9 m ahead at 1 m/s the hard D-CBF's rows cannot hold.
    let (_, infeasible) = agree(Kind::Dcbf, 0.9, 0.05, 3);
    assert!(
        infeasible >= COUNT / 2,
        "only {infeasible} of {COUNT} QPs infeasible"
    );
}

/// [`agree_on`] the elastic QPs of weight `weight` of every controller (seeds from `seed`),
/// each of which must be solved.
fn elastic_qps_agree(seed: u64, weight: f64) {
    for (k, kind) in [Kind::Dc, Kind::Dcbf, Kind::Scmpc, Kind::Ours]
        .into_iter()
        .enumerate()
    {
        let (solved, _) = agree_on(
            kind,
            elastic_qps(kind, 0.9, 0.05, seed + k as u64, weight),
            false,
        );
        assert_eq!(
            solved, COUNT,
            "{kind:?}: {solved} of {COUNT} elastic QPs solved"
        );
    }
}

#[test]
fn elastic_qps_are_solved_as_clarabel_solves_them() {
    // With the human close ahead the normal QPs of the hard D-CBF are infeasible; their
    // elastic QPs (every row relaxed, x_0's initial rows too) always have a solution.
    elastic_qps_agree(21, 10.0);
}

#[test]
fn elastic_qps_of_a_large_weight_are_not_taken_for_infeasible() {
    // The SQP raises the elastic weight tenfold per iteration of its elastic phase. With a
    // weight of 1e6 the least-squares start lies far out, where `y' (C w - h)` is large
    // for any `y` with a small reduced residual: no certificate of infeasibility there.
    elastic_qps_agree(31, 1e6);
}

#[test]
fn the_soft_controllers_slacks_are_eliminated_with_their_rows() {
    // Each slack of a softened D-CBF row meets its row and its bound row and has a diagonal
    // Hessian entry only: it gets no column of its own.
    for kind in [Kind::Scmpc, Kind::Ours] {
        let (s, _) = qps(kind, 3.0, 0.05, 5);
        let lay = s.stages.clone().expect("stages");
        let plan = plan::Plan::new(&s).expect("stage structure");
        assert_eq!(plan.soft.len(), lay.extra_stage.len(), "{kind:?}");
        assert!(plan.stages.iter().all(|st| st.separable == 0), "{kind:?}");
    }
}

#[test]
fn a_structure_without_stages_goes_to_clarabel() {
    let (mut s, data) = qps(Kind::Dc, 3.0, 0.0, 1);
    s.stages = None;
    let mut qp = StructuredQp::create(s, request(), &StructuredSettings::default());
    assert!(!qp.is_structured());
    let d = &data[0];
    assert_eq!(qp.solve(&d.p, &d.q, &d.a, &d.b), QpStatus::Solved);
    assert_eq!(
        qp.counts(),
        StructuredCounts {
            riccati: 0,
            fallback: 1
        }
    );
}

#[test]
fn a_hessian_entry_across_stages_is_not_taken_for_the_stage_structure() {
    let (s, _) = qps(Kind::Dc, 3.0, 0.0, 1);
    let lay = s.stages.clone().unwrap();
    let nxu = lay.nx + lay.nu;
    // Put the last entry of column nxu (x_1's first component) on row 0 (x_0's first).
    let mut bad = s.clone();
    let first = bad.p_colptr[nxu];
    if bad.p_colptr[nxu + 1] > first {
        bad.p_rowval[first] = 0;
    }
    assert!(plan::Plan::new(&bad).is_none());
    assert!(plan::Plan::new(&s).is_some());
}

/// The largest violation of the QP's KKT conditions at `(x, y)` in the conic convention:
/// stationarity `P x + q + A' y = 0`, and on the non-negative rows `s = b - A x >= 0`,
/// `y >= 0`, `s y = 0` (zero-cone rows: `s = 0`).
fn kkt_error(st: &QpStructure, d: &QpData, x: &[f64], y: &[f64]) -> f64 {
    let mut r = d.q.clone();
    let mut slack = d.b.clone();
    for j in 0..st.n {
        for t in st.p_colptr[j]..st.p_colptr[j + 1] {
            let i = st.p_rowval[t];
            r[i] += d.p[t] * x[j];
            if i != j {
                r[j] += d.p[t] * x[i];
            }
        }
        for t in st.a_colptr[j]..st.a_colptr[j + 1] {
            r[j] += d.a[t] * y[st.a_rowval[t]];
            slack[st.a_rowval[t]] -= d.a[t] * x[j];
        }
    }
    let mut e = max_abs(&r).max(max_abs(&slack[..st.n_zero]));
    for (s, y) in slack.iter().zip(y).skip(st.n_zero) {
        e = e.max(-s).max(-y).max((s * y).abs());
    }
    e
}

/// The QP's objective at `x`.
fn objective(st: &QpStructure, d: &QpData, x: &[f64]) -> f64 {
    let mut f: f64 = d.q.iter().zip(x).map(|(q, x)| q * x).sum();
    for j in 0..st.n {
        for t in st.p_colptr[j]..st.p_colptr[j + 1] {
            let i = st.p_rowval[t];
            let w = if i == j { 0.5 } else { 1.0 };
            f += w * d.p[t] * x[i] * x[j];
        }
    }
    f
}

#[test]
fn the_elastic_qp_goes_to_clarabel_when_asked_to() {
    let (s, data) = elastic_qps(Kind::Dc, 0.9, 0.05, 2, 10.0);
    assert!(
        StructuredQp::create(s.clone(), request(), &StructuredSettings::default()).is_structured()
    );
    let off = StructuredSettings {
        elastic: false,
        ..StructuredSettings::default()
    };
    let mut qp = StructuredQp::create(s, request(), &off);
    assert!(!qp.is_structured());
    let d = &data[0];
    assert_eq!(qp.solve(&d.p, &d.q, &d.a, &d.b), QpStatus::Solved);
    assert_eq!(qp.counts().fallback, 1);
}

#[test]
fn values_of_the_wrong_length_fail_the_solve() {
    let (s, data) = qps(Kind::Dc, 3.0, 0.05, 1);
    let mut qp = StructuredQp::create(s, request(), &StructuredSettings::default());
    let d = &data[0];
    assert_eq!(qp.solve(&d.p, &d.q, &d.a[1..], &d.b), QpStatus::Failed);
    assert_eq!(qp.solve(&d.p, &d.q[1..], &d.a, &d.b), QpStatus::Failed);
    assert_eq!(qp.solve(&d.p, &d.q, &d.a, &d.b), QpStatus::Solved);
}
