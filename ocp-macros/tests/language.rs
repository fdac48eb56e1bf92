//! Accepted syntax of the spec language, checked on the emitted models: the built-in
//! constants `PI`, `E`, `TAU`.

mod common;

use common::{check_fn, uniform, Point, H};
use num_dual::DualNum;
use ocp_runtime::model::{Bound, OcpModel, SafetyKind, Scalar, StageFn};
use rand::rngs::StdRng;
use std::f64::consts::{E, PI, TAU};

ocp_macros::ocp! {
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
    dcbf(h, PI);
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
            gamma: Scalar::Const(PI)
        }
    );
}
