//! Relative degrees computed by the macro from the dynamics sparsity.

mod specs;

use ocp::model::{OcpModel, SafetyKind, Scalar, SlackNorm};
use problems::double_integrator::DiOurs;
use problems::unicycle::UniOurs;
use specs::{DiEuler, EverySafetyLine, Everything, SoftL2DegreeOverride};

#[test]
fn relative_degrees() {
    // Unicycle: v enters px+ directly. Exact DI: ax enters px+ through 0.5 dt^2.
    assert_eq!(UniOurs.layout().barrier_degrees, &[1]);
    assert_eq!(DiOurs.layout().barrier_degrees, &[1]);
    // Forward-Euler DI: ax reaches vx after one step and px only after two.
    assert_eq!(DiEuler.layout().barrier_degrees, &[2]);
    assert_eq!(Everything.layout().barrier_degrees, &[1, 1]);
}

#[test]
fn safety_lines_and_degree_override() {
    let l = SoftL2DegreeOverride.layout();
    assert_eq!(l.safety.len(), 2);
    assert_eq!(l.barrier_degrees, &[1]);
    let (gamma, alpha, eta) = (
        SoftL2DegreeOverride::PARAM_GAMMA,
        SoftL2DegreeOverride::PARAM_ALPHA,
        SoftL2DegreeOverride::PARAM_ETA,
    );
    assert_eq!(
        l.safety[0].kind,
        SafetyKind::SoftDcbf {
            gamma: Scalar::Param {
                index: gamma,
                scale: 1.0
            },
            penalty: Scalar::Param {
                index: alpha,
                scale: 1.0
            },
            norm: SlackNorm::SquaredL2,
        }
    );
    // `degree = 2` overrides the computed degree 1 in the constraint, not in the layout.
    assert_eq!(
        l.safety[1].kind,
        SafetyKind::Gcbf {
            eta: Scalar::Param {
                index: eta,
                scale: 1.0
            },
            degree: 2
        }
    );
    let d = EverySafetyLine.layout();
    let kinds: Vec<_> = d.safety.iter().map(|s| s.kind).collect();
    assert!(matches!(kinds[0], SafetyKind::Distance));
    assert!(matches!(kinds[3], SafetyKind::Gcbf { degree: 1, .. }));
    assert!(matches!(
        kinds[2],
        SafetyKind::SoftDcbf {
            norm: SlackNorm::L1,
            ..
        }
    ));
    let e = Everything.layout();
    assert_eq!(
        e.safety[0].kind,
        SafetyKind::Dcbf {
            gamma: Scalar::Const(0.1)
        }
    );
    assert_eq!(
        (e.safety[1].barrier, e.safety[1].kind),
        (1, SafetyKind::Distance)
    );
}

#[test]
fn layout_declarations() {
    let l = Everything.layout();
    assert_eq!(l.name, "Everything");
    assert_eq!(l.horizon, 3);
    assert_eq!(l.params, &["k", "goal[0]", "goal[1]", "r"]);
    assert_eq!(l.stage_params, &["q", "wts[0]", "wts[1]"]);
    assert_eq!((l.obstacles, l.obstacle_fields), (2, &["ox", "oy"][..]));
    assert_eq!(l.barriers, &["h", "h2"]);
    assert_eq!(
        (Everything::PARAM_GOAL, Everything::STAGE_PARAM_WTS),
        (1, 1)
    );
    assert_eq!(
        (
            Everything::NX,
            Everything::NU,
            Everything::NP,
            Everything::NS
        ),
        (3, 2, 4, 3)
    );
    assert_eq!(l.input_bounds.len(), 1);
    assert_eq!(l.input_bounds[0].lower, Some(Scalar::Const(-1.0)));
    assert_eq!(l.state_bounds.len(), 2);
    assert_eq!(
        l.state_bounds[0].lower,
        Some(Scalar::Param {
            index: 3,
            scale: -1.0
        })
    );
    assert_eq!(l.state_bounds[0].upper, None);
    assert_eq!(
        (l.state_bounds[1].index, l.state_bounds[1].lower),
        (2, None)
    );
    assert_eq!(
        l.state_bounds[1].upper,
        Some(Scalar::Param {
            index: 0,
            scale: 2.5
        })
    );
    let di = EverySafetyLine.layout();
    assert_eq!(
        di.state_bounds[0].upper,
        Some(Scalar::Param {
            index: EverySafetyLine::PARAM_V_MAX,
            scale: 1.0
        })
    );
    assert_eq!(EverySafetyLine.info(StageFn::StatePath).outputs, 1);
    let eu = DiEuler.layout();
    assert_eq!(
        eu.input_bounds[1].lower,
        Some(Scalar::Param {
            index: 8,
            scale: -1.0
        })
    );
    // Rows split by input dependence: 2 input rows, 2 state rows in Everything.
    use ocp::model::StageFn;
    assert_eq!(Everything.info(StageFn::Path).outputs, 2);
    assert_eq!(Everything.info(StageFn::StatePath).outputs, 2);
    assert_eq!(DiOurs.info(StageFn::Path).outputs, 0);
    assert_eq!(DiOurs.info(StageFn::StatePath).outputs, 1);
    // Linear dynamics have an empty Hessian.
    assert_eq!(DiOurs.info(StageFn::Dynamics).hessian.nnz(), 0);
}
