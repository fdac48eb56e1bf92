//! The named-value structs emitted next to a model: field order against the layout's names,
//! declared defaults, and `apply` writing into the solver what the model then reads.

use ocp::{InputError, OcpModel, OcpSolver, SqpSettings};
use std::f64::consts::PI;

ocp::ocp! {
    /// A point on a line with every kind of named value.
    pub struct Line;
    horizon = 1;
    states { x }
    inputs { u }
    params { dt = 0.5, goal[2], w = -1.5 }
    stage_params { c, r#ref }
    obstacles[2] { ox, oy }
    dynamics { x = x + dt * u; }
    stage_cost { w * (x - goal[0]).powi(2) + c * u * u }
    terminal_cost { c * (x - goal[1]).powi(2) + r#ref }
    barrier h { (x - ox).hypot(oy) }
    distance(h);
}

ocp::ocp! {
    /// Every parameter with a default, in each accepted form.
    pub struct Defaults;
    horizon = 1;
    states { x }
    inputs { u }
    params { a = 2.0, b = -0.25, c = PI / 4.0, d = 1e-3 * 2.0 }
    dynamics { x = a * x + b * u + c + d; }
    stage_cost { u * u }
}

#[test]
fn arrays_follow_the_layout_names() {
    let p = LineParams {
        dt: 0.1,
        goal: [2.0, 3.0],
        w: 4.0,
    };
    let by_name = |n: &str| match n {
        "dt" => 0.1,
        "goal[0]" => 2.0,
        "goal[1]" => 3.0,
        "w" => 4.0,
        _ => panic!("unexpected parameter {n}"),
    };
    let want: Vec<f64> = Line.layout().params.iter().map(|n| by_name(n)).collect();
    assert_eq!(p.to_array().to_vec(), want);
    let s = LineStageParams { c: 5.0, r#ref: 6.0 };
    assert_eq!(Line.layout().stage_params[0], "c");
    assert_eq!(s.to_array(), [5.0, 6.0]);
    let o = LineObstacle { oy: 8.0, ox: 7.0 };
    assert_eq!(Line.layout().obstacle_fields, &["ox", "oy"]);
    assert_eq!(o.to_array(), [7.0, 8.0]);
}

#[test]
fn defaults_are_the_declared_constants() {
    let d = DefaultsParams::default();
    assert_eq!(
        d,
        DefaultsParams {
            a: 2.0,
            b: -0.25,
            c: PI / 4.0,
            d: 2e-3,
        }
    );
}

#[test]
fn apply_writes_what_the_model_reads() {
    let mut s = OcpSolver::new(Line, SqpSettings::default()).unwrap();
    let (dt, goal, w) = (0.5, [1.0, -2.0], 3.0);
    LineParams { dt, goal, w }.apply(&mut s).unwrap();
    let (c0, c1, ref1) = (0.7, 1.3, 0.25);
    LineStageParams { c: c0, r#ref: 9.0 }
        .apply(&mut s, 0)
        .unwrap();
    LineStageParams { c: c1, r#ref: ref1 }
        .apply(&mut s, 1)
        .unwrap();
    let x0 = 0.4;
    s.set_initial_state(&[x0]).unwrap();
    for k in 0..=1 {
        LineObstacle { ox: 2.0, oy: 1.5 }
            .apply(&mut s, k, 0)
            .unwrap();
        LineObstacle { ox: x0, oy: 0.5 }
            .apply(&mut s, k, 1)
            .unwrap();
    }
    // The closer obstacle is the second: |x0 - ox| = 0 and oy = 0.5.
    assert_eq!(s.initial_distance(), Some(0.5));
    let (u0, x1) = (0.6, 0.9);
    let mut z = vec![0.0; s.num_variables()];
    z[s.nlp().state_offset(0)] = x0;
    z[s.nlp().input_offset(0)] = u0;
    z[s.nlp().state_offset(1)] = x1;
    let mut c = vec![0.0; s.num_constraints()];
    let f = s.evaluate(&z, &mut c).unwrap();
    let stage = w * (x0 - goal[0]).powi(2) + c0 * u0 * u0;
    let terminal = c1 * (x1 - goal[1]).powi(2) + ref1;
    assert!(
        (f - (stage + terminal)).abs() < 1e-12,
        "{f} vs {}",
        stage + terminal
    );
    // The dynamics row reads `dt`: its residual vanishes only at x1 = x0 + dt * u0.
    let mut z_feasible = z.clone();
    z_feasible[s.nlp().state_offset(1)] = x0 + dt * u0;
    let mut c_feasible = vec![0.0; s.num_constraints()];
    s.evaluate(&z_feasible, &mut c_feasible).unwrap();
    let m_eq = s.sqp().shape().m_eq;
    assert!(c[..m_eq].iter().any(|v| v.abs() > 1e-3));
    assert!(c_feasible[..m_eq].iter().all(|v| v.abs() < 1e-12));
}

#[test]
fn apply_out_of_range_is_an_error() {
    let mut s = OcpSolver::new(Line, SqpSettings::default()).unwrap();
    let o = LineObstacle { ox: 0.0, oy: 1.0 };
    assert_eq!(
        o.apply(&mut s, 0, 2),
        Err(InputError::OutOfRange {
            what: "obstacle",
            index: 2,
            limit: 2
        })
    );
    assert_eq!(
        o.apply(&mut s, 2, 0),
        Err(InputError::OutOfRange {
            what: "stage",
            index: 2,
            limit: 2
        })
    );
    let sp = LineStageParams { c: 1.0, r#ref: 0.0 };
    assert!(matches!(
        sp.apply(&mut s, 2),
        Err(InputError::OutOfRange { what: "stage", .. })
    ));
}
