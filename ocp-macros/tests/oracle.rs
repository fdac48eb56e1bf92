//! Values, Jacobians and weighted Hessians of emitted models against hand-written formulas
//! differentiated by forward-mode AD, and against central finite differences.

mod common;
mod specs;

use common::{check_fn, uniform, Oracle, Point, H};
use num_dual::DualNum;
use ocp::model::{OcpModel, StageArgs, StageFn};
use problems::double_integrator::DiOurs;
use problems::unicycle::UniOurs;
use rand::rngs::StdRng;
use specs::{DiEuler, Everything};

const POINTS: usize = 1000;

fn c(v: f64) -> H {
    H::from_re(v)
}

fn run(model: &dyn OcpModel, cases: &[(StageFn, Oracle)], sample: &dyn Fn(&mut StdRng) -> Point) {
    for &(f, oracle) in cases {
        let r = check_fn(model, f, oracle, sample, POINTS);
        println!(
            "{} {f:?}: {} points, max AD err {:.2e}, max FD err {:.2e}",
            model.layout().name,
            r.points,
            r.max_ad_err,
            r.max_fd_err
        );
    }
}

fn no_outputs(_: &[H], _: &[H], _: &[H], _: &[H]) -> Vec<H> {
    Vec::new()
}

// ---- double integrators -------------------------------------------------------------------

fn di_sample(np: usize) -> impl Fn(&mut StdRng) -> Point {
    move |rng| Point {
        x: uniform(rng, 4, -2.0, 2.0),
        u: uniform(rng, 2, -1.0, 1.0),
        p: uniform(rng, np, 0.1, 1.5),
        s: Vec::new(),
        o: [uniform(rng, 2, -4.0, 4.0), uniform(rng, 1, 0.1, 0.5)].concat(),
    }
}

fn di_cost(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let (px, py, ax, ay) = (z[0], z[1], z[4], z[5]);
    let pos = (px - p[1]) * (px - p[1]) + (py - p[2]) * (py - p[2]);
    vec![p[3] * pos + p[4] * (ax * ax + ay * ay)]
}

fn di_terminal(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let (px, py) = (z[0], z[1]);
    vec![p[5] * ((px - p[1]) * (px - p[1]) + (py - p[2]) * (py - p[2]))]
}

fn di_exact_dynamics(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let dt = p[0];
    let h2 = c(0.5) * dt * dt;
    vec![
        z[0] + dt * z[2] + h2 * z[4],
        z[1] + dt * z[3] + h2 * z[5],
        z[2] + dt * z[4],
        z[3] + dt * z[5],
    ]
}

fn di_speed(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    vec![p[7] * p[7] - (z[2] * z[2] + z[3] * z[3])]
}

fn di_barrier(z: &[H], p: &[H], _: &[H], o: &[H]) -> Vec<H> {
    let (dx, dy) = (z[0] - o[0], z[1] - o[1]);
    vec![(dx * dx + dy * dy).sqrt() - (p[6] + o[2])]
}

#[test]
fn double_integrator_exact() {
    run(
        &DiOurs,
        &[
            (StageFn::Dynamics, di_exact_dynamics),
            (StageFn::StageCost, di_cost),
            (StageFn::TerminalCost, di_terminal),
            (StageFn::Path, no_outputs),
            (StageFn::StatePath, di_speed),
            (StageFn::Barrier(0), di_barrier),
        ],
        &di_sample(12),
    );
}

fn di_euler_dynamics(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let dt = p[0];
    vec![
        z[0] + dt * z[2],
        z[1] + dt * z[3],
        z[2] + dt * z[4],
        z[3] + dt * z[5],
    ]
}

fn di_euler_barrier(z: &[H], p: &[H], _: &[H], o: &[H]) -> Vec<H> {
    let (dx, dy) = (z[0] - o[0], z[1] - o[1]);
    vec![(dx * dx + dy * dy).sqrt() - (p[6] + o[2] + p[9])]
}

#[test]
fn double_integrator_euler() {
    run(
        &DiEuler,
        &[
            (StageFn::Dynamics, di_euler_dynamics),
            (StageFn::StageCost, di_cost),
            (StageFn::TerminalCost, di_terminal),
            (StageFn::Barrier(0), di_euler_barrier),
        ],
        &di_sample(10),
    );
}

// ---- unicycle -----------------------------------------------------------------------------

fn uni_dynamics(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let (dt, th, v, w) = (p[0], z[2], z[3], z[4]);
    vec![
        z[0] + dt * v * th.cos(),
        z[1] + dt * v * th.sin(),
        th + dt * w,
    ]
}

fn uni_cost(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let (px, py, v, w) = (z[0], z[1], z[3], z[4]);
    let pos = (px - p[1]) * (px - p[1]) + (py - p[2]) * (py - p[2]);
    vec![p[3] * pos + p[4] * (v * v + w * w)]
}

#[test]
fn unicycle() {
    let sample = |rng: &mut StdRng| Point {
        x: [uniform(rng, 2, -2.0, 2.0), uniform(rng, 1, -3.0, 3.0)].concat(),
        u: uniform(rng, 2, -1.0, 1.0),
        p: uniform(rng, 13, 0.1, 1.5),
        s: Vec::new(),
        o: [uniform(rng, 2, -4.0, 4.0), uniform(rng, 1, 0.1, 0.5)].concat(),
    };
    run(
        &UniOurs,
        &[
            (StageFn::Dynamics, uni_dynamics),
            (StageFn::StageCost, uni_cost),
            (StageFn::TerminalCost, di_terminal),
            (StageFn::Barrier(0), di_barrier),
        ],
        &sample,
    );
}

// ---- every function -----------------------------------------------------------------------
// z = [a, b, c, u, v]; p = [k, goal0, goal1, r]; s = [q, wts0, wts1]; o = [ox, oy]

fn ev_dynamics(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let (a, b, cc, u, v) = (z[0], z[1], z[2], z[3], z[4]);
    let e = (a * p[0]).tanh();
    vec![
        a + p[0] * u.sin() / (c(1.0) + b * b),
        b.exp() * c(0.1) + cc.cos() * v - p[2],
        b.atan2(a + c(3.0)) + (c(1.0) + cc * cc).ln() * u * u * u + v.tan() * e,
    ]
}

fn ev_cost(z: &[H], p: &[H], s: &[H], _: &[H]) -> Vec<H> {
    let (a, b, cc, u, v) = (z[0], z[1], z[2], z[3], z[4]);
    let d = a - p[1];
    let vw = v * s[2];
    let pow = ((c(1.0) + b * b).ln() * c(0.7)).exp();
    let pow_u = ((c(2.0) + a.sin()).ln() * u).exp();
    vec![
        d * d + s[0] * (u * u + vw * vw) + pow + (c(1.0) + cc * cc).sqrt() + pow_u
            - c(2.0) / (c(3.0) + v * v),
    ]
}

fn ev_terminal(z: &[H], _: &[H], s: &[H], _: &[H]) -> Vec<H> {
    let (a, b, cc) = (z[0], z[1], z[2]);
    let t = (c(0.3) * cc).tan();
    let q = c(1.0) + t * t;
    vec![(a * b).cos() + s[1] * cc.exp() - (c(2.0) + b.sin()).ln() + c(1.0) / (q * q)]
}

fn ev_path(z: &[H], _: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let (a, u, v) = (z[0], z[3], z[4]);
    vec![
        u * a + v + c(1.0),
        c(3.0) - (v.tanh() - u / (c(2.0) + a * a)),
    ]
}

fn ev_state_path(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let (a, b, cc) = (z[0], z[1], z[2]);
    vec![
        p[3] * p[3] + cc * cc - (a * a + b * b),
        (b * b + c(1.0)).sqrt() - cc * p[2],
    ]
}

fn ev_h(z: &[H], p: &[H], _: &[H], o: &[H]) -> Vec<H> {
    let (dx, dy) = (z[0] - o[0], z[1] - o[1]);
    vec![(dx * dx + dy * dy).sqrt() - p[3]]
}

fn ev_h2(z: &[H], p: &[H], s: &[H], o: &[H]) -> Vec<H> {
    let (dx, dy) = (z[0] - o[0], z[2] - o[1]);
    vec![(dx * dx + dy * dy).sqrt() - p[3] * s[0]]
}

#[test]
fn every_function() {
    let sample = |rng: &mut StdRng| Point {
        x: uniform(rng, 3, -1.5, 1.5),
        u: uniform(rng, 2, -1.0, 1.0),
        p: uniform(rng, 4, 0.1, 1.5),
        s: uniform(rng, 3, 0.1, 1.5),
        o: uniform(rng, 2, -4.0, 4.0),
    };
    run(
        &Everything,
        &[
            (StageFn::Dynamics, ev_dynamics),
            (StageFn::StageCost, ev_cost),
            (StageFn::TerminalCost, ev_terminal),
            (StageFn::Path, ev_path),
            (StageFn::StatePath, ev_state_path),
            (StageFn::Barrier(0), ev_h),
            (StageFn::Barrier(1), ev_h2),
        ],
        &sample,
    );
}

#[test]
fn invalid_barrier_writes_nothing() {
    let m = Everything;
    let f = StageFn::Barrier(7);
    let info = m.info(f);
    assert_eq!(
        (info.outputs, info.jacobian.nnz(), info.hessian.nnz()),
        (0, 0, 0)
    );
    let a = StageArgs {
        x: &[0.1, 0.2, 0.3],
        u: &[0.0, 0.0],
        p: &[1.0; 4],
        s: &[1.0; 3],
        o: &[0.0; 2],
    };
    let mut out = [42.0; 4];
    let mut jac = [42.0; 4];
    m.value(f, &a, &mut out);
    m.jacobian(f, &a, &mut out);
    m.value_jacobian(f, &a, &mut out, &mut jac);
    m.hessian(f, &a, &[], &mut out);
    assert_eq!((out, jac), ([42.0; 4], [42.0; 4]));
}
