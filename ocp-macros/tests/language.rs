//! Accepted syntax of the spec language, checked on the emitted models: the built-in
//! constants `PI`, `E`, `TAU` and the forms a bound side or rate may take.

mod common;

use common::{check_fn, uniform, Point, H};
use num_dual::DualNum;
use ocp::model::{Bound, OcpModel, SafetyKind, Scalar, StageFn};
use rand::rngs::StdRng;
use std::f64::consts::{E, PI, TAU};

ocp::ocp! {
    /// A pendulum written with the built-in constants in every kind of block.
    pub struct Consts;
    horizon = 4;
    states { th, w }
    inputs { tq }
    params { dt, k }
    obstacles[1] { c }
    dynamics {
        let half = PI / 2.0;
        th = th + dt * w;
        w = w + dt * (tq - k * (th - half).sin());
    }
    stage_cost { (th - PI).powi(2) + E * tq * tq + w * w / TAU }
    terminal_cost { (TAU * th).cos() }
    bounds { th: -PI..=PI, w: ..=TAU, tq: -E..=E }
    path { w * PI <= E + tq; }
    barrier h { th - c * PI }
    dcbf(h, PI / 10.0);
}

ocp::ocp! {
    /// Bound sides and rates in every accepted form: constant arithmetic, and one parameter
    /// scaled by a constant on either side of `*` or divided by a constant.
    pub struct Sides;
    horizon = 3;
    states { x1, x2, x3 }
    inputs { u1, u2, u3 }
    params { dt, a_max, gamma, alpha, w[2] }
    obstacles[1] { c }
    dynamics {
        x1 = x1 + dt * u1;
        x2 = x2 + dt * u2;
        x3 = x3 + dt * u3;
    }
    stage_cost { u1 * u1 + u2 * u2 + u3 * u3 }
    bounds {
        u1: -a_max..=a_max,
        u2: -(0.5 * a_max)..=a_max / 2.0,
        u3: a_max * -2.0..=(a_max * 0.25) * 4.0,
        x1: -PI / 4.0..=w[1] * 3.0,
        x2: 1.0 / 3.0..=-(w[0] / -8.0),
        x3: 2.0 - 0.5 * 3.0..,
    }
    barrier h { x1 - c }
    barrier h2 { x2 - c }
    dcbf(h, gamma / 2.0);
    soft_dcbf(h2, 0.5 * gamma, alpha * 10.0);
}

fn c(v: f64) -> H {
    H::from_re(v)
}

fn consts_dynamics(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let (th, w, tq, dt, k) = (z[0], z[1], z[2], p[0], p[1]);
    vec![th + dt * w, w + dt * (tq - k * (th - c(PI / 2.0)).sin())]
}

fn consts_stage_cost(z: &[H], _: &[H], _: &[H], _: &[H]) -> Vec<H> {
    let (th, w, tq) = (z[0], z[1], z[2]);
    vec![(th - c(PI)) * (th - c(PI)) + c(E) * tq * tq + w * w / c(TAU)]
}

fn consts_terminal_cost(z: &[H], _: &[H], _: &[H], _: &[H]) -> Vec<H> {
    vec![(c(TAU) * z[0]).cos()]
}

fn consts_path(z: &[H], _: &[H], _: &[H], _: &[H]) -> Vec<H> {
    vec![c(E) + z[2] - z[1] * c(PI)]
}

fn consts_barrier(z: &[H], _: &[H], _: &[H], o: &[H]) -> Vec<H> {
    vec![z[0] - o[0] * c(PI)]
}

fn consts_sample(rng: &mut StdRng) -> Point {
    Point {
        x: uniform(rng, 2, -2.0, 2.0),
        u: uniform(rng, 1, -1.0, 1.0),
        p: uniform(rng, 2, 0.1, 1.5),
        s: Vec::new(),
        o: uniform(rng, 1, -1.0, 1.0),
    }
}

#[test]
fn constants_in_expressions_match_hand_formulas() {
    let cases: [(StageFn, common::Oracle); 5] = [
        (StageFn::Dynamics, consts_dynamics),
        (StageFn::StageCost, consts_stage_cost),
        (StageFn::TerminalCost, consts_terminal_cost),
        (StageFn::Path, consts_path),
        (StageFn::Barrier(0), consts_barrier),
    ];
    for (f, oracle) in cases {
        check_fn(&Consts, f, oracle, &consts_sample, 200);
    }
}

#[test]
fn constants_in_bounds_and_rates() {
    let l = Consts.layout();
    assert_eq!(
        l.state_bounds,
        &[
            Bound {
                index: Consts::STATE_TH,
                lower: Some(Scalar::Const(-PI)),
                upper: Some(Scalar::Const(PI)),
            },
            Bound {
                index: Consts::STATE_W,
                lower: None,
                upper: Some(Scalar::Const(TAU)),
            },
        ]
    );
    assert_eq!(
        l.input_bounds,
        &[Bound {
            index: Consts::INPUT_TQ,
            lower: Some(Scalar::Const(-E)),
            upper: Some(Scalar::Const(E)),
        }]
    );
    assert_eq!(
        l.safety[0].kind,
        SafetyKind::Dcbf {
            gamma: Scalar::Const(PI / 10.0)
        }
    );
}

fn param(index: usize, scale: f64) -> Option<Scalar> {
    Some(Scalar::Param { index, scale })
}

#[test]
fn bound_sides_scale_a_parameter_in_either_order() {
    let l = Sides.layout();
    let a_max = Sides::PARAM_A_MAX;
    let w = Sides::PARAM_W;
    let input: Vec<_> = l.input_bounds.iter().map(|b| (b.lower, b.upper)).collect();
    assert_eq!(
        input,
        [
            (param(a_max, -1.0), param(a_max, 1.0)),
            (param(a_max, -0.5), param(a_max, 0.5)),
            (param(a_max, -2.0), param(a_max, 1.0)),
        ]
    );
    let state: Vec<_> = l.state_bounds.iter().map(|b| (b.lower, b.upper)).collect();
    assert_eq!(
        state,
        [
            (Some(Scalar::Const(-PI / 4.0)), param(w + 1, 3.0)),
            (Some(Scalar::Const(1.0 / 3.0)), param(w, 0.125)),
            (Some(Scalar::Const(0.5)), None),
        ]
    );
    // The values the solver reads for one parameter vector, against the spec by hand.
    let p = [0.1, 2.0, 0.4, 30.0, -1.5, 0.7];
    let value = |s: Option<Scalar>| s.map(|s| s.value(&p));
    let b = &l.input_bounds[1];
    assert_eq!((value(b.lower), value(b.upper)), (Some(-1.0), Some(1.0)));
    let b = &l.state_bounds[0];
    assert_eq!(value(b.upper), Some(0.7 * 3.0));
    let b = &l.state_bounds[1];
    assert_eq!(value(b.upper), Some(-(-1.5 / -8.0)));
}

#[test]
fn rates_scale_a_parameter_in_either_order() {
    let l = Sides.layout();
    let (gamma, alpha) = (Sides::PARAM_GAMMA, Sides::PARAM_ALPHA);
    assert_eq!(
        l.safety[0].kind,
        SafetyKind::Dcbf {
            gamma: Scalar::Param {
                index: gamma,
                scale: 0.5
            }
        }
    );
    let SafetyKind::SoftDcbf {
        gamma: g, penalty, ..
    } = l.safety[1].kind
    else {
        panic!("expected a soft D-CBF, found {:?}", l.safety[1].kind);
    };
    assert_eq!(
        g,
        Scalar::Param {
            index: gamma,
            scale: 0.5
        }
    );
    assert_eq!(
        penalty,
        Scalar::Param {
            index: alpha,
            scale: 10.0
        }
    );
}

ocp::ocp! {
    /// Path rows of both kinds, for the source text the layout keeps of each.
    pub struct Rows;
    horizon = 2;
    states { p, v }
    inputs { a }
    params { v_max, a_max }
    dynamics { p = p + v; v = v + a; }
    stage_cost { a * a }
    path {
        v * v <= v_max * v_max;
        let push = a * v;
        push <= a_max;
        p >= -1.0;
    }
}

#[test]
fn the_layout_keeps_each_path_row_as_written() {
    let lay = Rows.layout();
    // `push` reads the input: a `Path` row; the other two are on the state only.
    assert_eq!(lay.path_rows, &["push <= a_max"]);
    assert_eq!(
        lay.state_path_rows,
        &["v * v <= v_max * v_max", "p >= - 1.0"]
    );
    assert_eq!(Rows.info(StageFn::Path).outputs, lay.path_rows.len());
    assert_eq!(
        Rows.info(StageFn::StatePath).outputs,
        lay.state_path_rows.len()
    );
}
