//! The OCP layer on the hand-written double-integrator controllers.

mod common;

use common::{crowd, human_ahead, set_crowd, step, Di, Kind, M, N};
use ocp_runtime::{
    Constraint, ConstraintSide, InputError, Nlp, OcpNlp, OcpSolver, SolveStatus, SqpMode,
    SqpSettings, Violation,
};

fn solver(kind: Kind, settings: SqpSettings) -> OcpSolver<Di> {
    OcpSolver::new(Di(kind), settings).unwrap()
}

fn scene(s: &mut OcpSolver<Di>, kind: Kind, x0: [f64; 4]) {
    s.set_initial_state(&x0).unwrap();
    s.set_params(&Di(kind).params([6.0, 0.0], 0.1)).unwrap();
    set_crowd(s, &crowd(), 0.0, 0.2);
}

#[test]
fn dimensions_follow_the_canonical_ordering() {
    let s = solver(Kind::Ours, SqpSettings::default());
    // z = 10 * (4 + 2) + 4 + 50 slacks.
    assert_eq!(s.num_variables(), 6 * N + 4 + N * M);
    // 44 equalities, 10 speed rows, 50 soft D-CBF rows, 5 D-GCBF rows.
    assert_eq!(s.num_constraints(), 4 * (N + 1) + N + N * M + M);
    let sh = s.sqp().shape();
    assert_eq!(sh.m_eq, 4 * (N + 1));
    // Input bounds (20 per side) and zeta >= 0 (50).
    assert_eq!(sh.lower_bounded.len(), 2 * N + N * M);
    assert_eq!(sh.upper_bounded.len(), 2 * N);
    assert_eq!(s.nlp().slack_offset(), 6 * N + 4);
}

/// Central finite differences of the transcribed NLP against its analytic derivatives.
#[test]
fn derivatives_match_finite_differences() {
    for kind in [Kind::Dc, Kind::Dcbf, Kind::Scmpc, Kind::Ours] {
        let mut s = solver(kind, SqpSettings::default());
        scene(&mut s, kind, [0.1, -0.2, 0.5, 0.3]);
        let nlp: &mut OcpNlp<Di> = &mut unsafe_free_nlp(&s, kind);
        let sh = nlp.shape().clone();
        let (n, m) = (sh.n, sh.m());
        let mut z = vec![0.0; n];
        nlp.initial_guess(&mut z);
        for (i, v) in z.iter_mut().enumerate() {
            *v += 0.05 * ((i * 7919 % 13) as f64 / 13.0 - 0.5);
        }
        let mut jac = vec![0.0; sh.jacobian.nnz()];
        nlp.jacobian(&z, &mut jac);
        let mut g = vec![0.0; n];
        nlp.gradient(&z, &mut g);
        let lam: Vec<f64> = (0..m)
            .map(|r| ((r * 31 % 17) as f64) / 17.0 - 0.3)
            .collect();
        let mut hess = vec![0.0; sh.hessian.nnz()];
        nlp.hessian(&z, 0.7, &lam, &mut hess);
        let mut dense_j = vec![0.0; m * n];
        for ((&r, &c), &v) in sh.jacobian.rows.iter().zip(&sh.jacobian.cols).zip(&jac) {
            dense_j[r * n + c] = v;
        }
        let mut dense_h = vec![0.0; n * n];
        for ((&r, &c), &v) in sh.hessian.rows.iter().zip(&sh.hessian.cols).zip(&hess) {
            dense_h[r * n + c] = v;
            dense_h[c * n + r] = v;
        }
        let eps = 1e-6;
        let (mut cp, mut cm) = (vec![0.0; m], vec![0.0; m]);
        let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
        let (mut jp, mut jm) = (jac.clone(), jac.clone());
        for j in 0..n {
            let mut zp = z.clone();
            let mut zm = z.clone();
            zp[j] += eps;
            zm[j] -= eps;
            let fd = (nlp.objective(&zp) - nlp.objective(&zm)) / (2.0 * eps);
            assert!(
                (fd - g[j]).abs() < 1e-5,
                "{kind:?} gradient {j}: {fd} vs {}",
                g[j]
            );
            nlp.constraints(&zp, &mut cp);
            nlp.constraints(&zm, &mut cm);
            for r in 0..m {
                let fd = (cp[r] - cm[r]) / (2.0 * eps);
                assert!(
                    (fd - dense_j[r * n + j]).abs() < 1e-5,
                    "{kind:?} jacobian ({r},{j}): {fd} vs {}",
                    dense_j[r * n + j]
                );
            }
            // Hessian column j of 0.7 f - lam' c from differences of the gradients.
            nlp.gradient(&zp, &mut gp);
            nlp.gradient(&zm, &mut gm);
            nlp.jacobian(&zp, &mut jp);
            nlp.jacobian(&zm, &mut jm);
            let mut col = vec![0.0; n];
            for i in 0..n {
                col[i] = 0.7 * (gp[i] - gm[i]) / (2.0 * eps);
            }
            for ((&r, &c), (a, b)) in sh
                .jacobian
                .rows
                .iter()
                .zip(&sh.jacobian.cols)
                .zip(jp.iter().zip(&jm))
            {
                col[c] -= lam[r] * (a - b) / (2.0 * eps);
            }
            for i in 0..n {
                assert!(
                    (col[i] - dense_h[i * n + j]).abs() < 1e-4,
                    "{kind:?} hessian ({i},{j}): {} vs {}",
                    col[i],
                    dense_h[i * n + j]
                );
            }
        }
    }
}

/// A fresh NLP carrying the same parameters as the solver's.
fn unsafe_free_nlp(s: &OcpSolver<Di>, kind: Kind) -> OcpNlp<Di> {
    let mut nlp = OcpNlp::new(Di(kind)).unwrap();
    nlp.set_initial_state(s.nlp().initial_state()).unwrap();
    nlp.set_params(&Di(kind).params([6.0, 0.0], 0.1)).unwrap();
    let c = crowd();
    for k in 0..=N {
        for (i, w) in c.iter().enumerate() {
            let t = k as f64 * 0.2;
            nlp.set_obstacle(
                k,
                i,
                &[w.pos[0] + w.vel[0] * t, w.pos[1] + w.vel[1] * t, w.radius],
            )
            .unwrap();
        }
    }
    nlp
}

#[test]
fn ocp_solutions_satisfy_kkt_and_model() {
    for kind in [Kind::Dcbf, Kind::Ours, Kind::Dc, Kind::Scmpc] {
        let mut s = solver(kind, SqpSettings::default());
        scene(&mut s, kind, [0.0, 0.0, 0.5, 0.0]);
        let r = s.solve();
        assert_eq!(r.status, SolveStatus::Solved, "{kind:?}: {r:?}");
        assert!(
            r.kkt.stationarity < 1e-6 && r.kkt.feasibility < 1e-6,
            "{r:?}"
        );
        // Independent checks: dynamics and bounds from the test's own model step.
        for k in 0..N {
            let next = step(s.state(k), s.input(k), 0.2);
            for (a, b) in next.iter().zip(s.state(k + 1)) {
                assert!((a - b).abs() < 1e-6);
            }
            assert!(s.input(k).iter().all(|u| u.abs() <= 1.0 + 1e-7));
        }
        // The plan moves toward the goal.
        assert!(s.state(N)[0] > 0.5, "{kind:?} {:?}", s.state(N));
        let c: Vec<f64> = {
            let mut c = vec![0.0; s.num_constraints()];
            let z = s.primal().to_vec();
            let f = s.evaluate(&z, &mut c).unwrap();
            assert!((f - r.objective).abs() < 1e-9 * f.abs().max(1.0));
            c
        };
        let m_eq = s.sqp().shape().m_eq;
        assert!(c[m_eq..].iter().all(|&v| v >= -1e-6));
        assert!(s.multipliers()[m_eq..].iter().all(|&l| l >= -1e-8));
        println!("{kind:?}: {r:?}");
    }
}

/// Robot at 1 m/s straight at a human 0.3 m from contact: with gamma = 0.1 the first D-CBF
/// row needs h(x_1) >= 0.27 but braking at a_max still loses 0.18 m, so h(x_1) <= 0.12.
#[test]
fn unsatisfiable_hard_cbf_is_infeasible_and_soft_is_solved() {
    let mut hard = human_ahead(Kind::Dcbf, SqpSettings::default());
    let r = hard.solve();
    assert_eq!(r.status, SolveStatus::Infeasible, "{r:?}");
    assert!(r.kkt.feasibility > 1e-3);
    // D-GCBF is hard too: h(x_1) >= 0.7 * 0.3 cannot hold either.
    let mut ours = human_ahead(Kind::Ours, SqpSettings::default());
    let r = ours.solve();
    assert_eq!(r.status, SolveStatus::Infeasible, "{r:?}");
    let mut soft = human_ahead(Kind::Scmpc, SqpSettings::default());
    let r = soft.solve();
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    assert!(soft.slacks().iter().any(|&z| z > 1e-3));
    // The first row misses by at least 0.27 - 0.12 = 0.15; its slack covers it.
    assert!(soft.slacks()[0] >= 0.15 - 1e-6, "{:?}", soft.slacks());
}

#[test]
fn non_finite_inputs_are_invalid() {
    let mut s = solver(Kind::Ours, SqpSettings::default());
    scene(&mut s, Kind::Ours, [0.0; 4]);
    let e = s.set_initial_state(&[0.0, 0.0, f64::NAN, 0.0]);
    assert_eq!(
        e,
        Err(InputError::NonFinite {
            what: "initial state",
            index: 2
        })
    );
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::InvalidInput);
    assert_eq!(r.input_error, e.err());
    s.set_initial_state(&[0.0; 4]).unwrap();
    assert_eq!(s.solve().status, SolveStatus::Solved);
    let mut p = Di(Kind::Ours).params([6.0, 0.0], 0.1);
    p[8] = f64::INFINITY;
    assert!(s.set_params(&p).is_err());
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::InvalidInput);
    assert!(matches!(
        r.input_error,
        Some(InputError::NonFinite {
            what: "params",
            index: 8
        })
    ));
    assert!(matches!(
        s.set_obstacle(3, 1, &[0.0, f64::NAN, 0.3]),
        Err(InputError::NonFinite {
            what: "obstacle",
            index: 1
        })
    ));
    assert!(matches!(
        s.set_obstacle(N + 1, 0, &[0.0; 3]),
        Err(InputError::OutOfRange { what: "stage", .. })
    ));
    assert!(matches!(
        s.set_initial_state(&[0.0; 3]),
        Err(InputError::WrongLength {
            expected: 4,
            got: 3,
            ..
        })
    ));
    // Crossed bounds (a_max < 0) are invalid too.
    p[8] = -1.0;
    s.set_params(&p).unwrap();
    set_crowd(&mut s, &crowd(), 0.0, 0.2);
    assert!(matches!(
        s.solve().input_error,
        Some(InputError::CrossedBounds { .. })
    ));
}

/// Closed loop: returns (total SQP iterations, min distance margin, final x).
fn closed_loop(kind: Kind, warm: bool, settings: SqpSettings, steps: usize) -> (usize, f64, f64) {
    let mut s = solver(kind, settings);
    let p = Di(kind).params([6.0, 0.0], 0.1);
    s.set_params(&p).unwrap();
    let people = crowd();
    let mut x = [0.0, 0.0, 0.0, 0.0];
    let (mut iters, mut margin) = (0, f64::INFINITY);
    for t in 0..steps {
        s.set_initial_state(&x).unwrap();
        set_crowd(&mut s, &people, t as f64 * 0.2, 0.2);
        if !warm {
            s.reset_warm_start();
        }
        let r = s.solve();
        assert!(r.status.is_ok(), "step {t}: {r:?}");
        iters += r.sqp_iterations;
        x = step(&x, s.input(0), 0.2);
        let tn = (t + 1) as f64 * 0.2;
        for w in &people {
            let (dx, dy) = (
                x[0] - w.pos[0] - w.vel[0] * tn,
                x[1] - w.pos[1] - w.vel[1] * tn,
            );
            margin = margin.min((dx * dx + dy * dy).sqrt() - 0.3 - w.radius);
        }
        if warm {
            s.shift_warm_start();
        }
    }
    (iters, margin, x[0])
}

#[test]
fn warm_start_cuts_iterations_in_closed_loop() {
    let (warm, margin, x) = closed_loop(Kind::Ours, true, SqpSettings::default(), 20);
    let (cold, _, _) = closed_loop(Kind::Ours, false, SqpSettings::default(), 20);
    println!("warm {warm} cold {cold} margin {margin} x {x}");
    assert!(warm < cold, "warm {warm} vs cold {cold}");
    assert!(margin > 0.0, "collision: margin {margin}");
    assert!(x > 1.0, "no progress: x = {x}");
}

#[test]
fn rti_mode_runs_in_closed_loop() {
    let st = SqpSettings::builder().mode(SqpMode::Rti).build().unwrap();
    let (iters, margin, x) = closed_loop(Kind::Ours, true, st, 30);
    assert_eq!(iters, 30);
    assert!(margin > -0.05, "margin {margin}");
    assert!(x > 1.0, "x = {x}");
}

#[test]
fn settings_are_validated() {
    let e = SqpSettings::builder().max_iter(0).build().unwrap_err();
    assert_eq!(e.field, "max_iter");
    let e = SqpSettings::builder()
        .tol_stationarity(-1.0)
        .build()
        .unwrap_err();
    assert_eq!(e.field, "tol_stationarity");
    let e = SqpSettings::builder()
        .tol_feasibility(f64::NAN)
        .build()
        .unwrap_err();
    assert_eq!(e.field, "tol_feasibility");
    let e = SqpSettings::builder().armijo(0.7).build().unwrap_err();
    assert_eq!(e.field, "armijo");
    let e = SqpSettings::builder().backtrack(1.0).build().unwrap_err();
    assert_eq!(e.field, "backtrack");
    let e = SqpSettings::builder()
        .max_time(std::time::Duration::ZERO)
        .build()
        .unwrap_err();
    assert_eq!(e.field, "max_time");
    assert!(SqpSettings::builder().max_iter(5).tol(1e-7).build().is_ok());
}

#[test]
fn nan_in_evaluation_is_a_numerical_error() {
    // An obstacle centred exactly on the initial position: the barrier gradient is 0/0.
    let mut s = solver(Kind::Ours, SqpSettings::default());
    scene(&mut s, Kind::Ours, [0.0; 4]);
    s.set_obstacle(0, 0, &[0.0, 0.0, 0.3]).unwrap();
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::NumericalError, "{r:?}");
    assert!(!r.objective.is_nan());
    assert!(!r.kkt.stationarity.is_nan() && !r.kkt.feasibility.is_nan());
}

#[test]
fn iteration_and_time_limits_are_reported() {
    let st = SqpSettings::builder().max_iter(1).build().unwrap();
    let mut s = solver(Kind::Ours, st);
    scene(&mut s, Kind::Ours, [0.0, 0.0, 0.5, 0.0]);
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::MaxIterations, "{r:?}");
    assert_eq!(r.sqp_iterations, 1);
    let st = SqpSettings::builder()
        .max_time(std::time::Duration::from_nanos(1))
        .build()
        .unwrap();
    let mut s = solver(Kind::Ours, st);
    scene(&mut s, Kind::Ours, [0.0, 0.0, 0.5, 0.0]);
    assert_eq!(s.solve().status, SolveStatus::TimeLimit);
}

/// The shifted warm start satisfies every dynamics row of the previous solution, the last one
/// included (the last state is rolled out with the duplicated last input).
#[test]
fn shifted_warm_start_keeps_the_dynamics_satisfied() {
    let mut s = solver(Kind::Ours, SqpSettings::default());
    scene(&mut s, Kind::Ours, [0.0, 0.0, 0.8, 0.1]);
    assert_eq!(s.solve().status, SolveStatus::Solved);
    let last_u = s.input(N - 1).to_vec();
    let v_last = s.state(N)[2].hypot(s.state(N)[3]);
    assert!(v_last > 0.1, "the robot still moves at the end: {v_last}");
    s.shift_warm_start();
    let z = s.primal().to_vec();
    let mut c = vec![0.0; s.num_constraints()];
    s.evaluate(&z, &mut c).unwrap();
    // Rows 0..4 pin x_0 to the (unchanged) initial state; rows 4(k+1).. are the dynamics.
    let worst = c[4..4 * (N + 1)].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(worst < 1e-9, "dynamics violated by {worst} after the shift");
    assert_eq!(s.input(N - 1), &last_u[..]);
    assert_eq!(s.input(N - 2), &last_u[..]);
}

/// The per-variable bound multipliers read back what the next solve starts from: shifted by
/// `shift_warm_start`, zero after a warm start without multipliers.
#[test]
fn bound_multipliers_read_back_the_stored_iterate() {
    let mut s = solver(Kind::Ours, SqpSettings::default());
    scene(&mut s, Kind::Ours, [0.0, 0.0, 0.8, 0.1]);
    let n = s.num_variables();
    let lower: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
    let upper: Vec<f64> = (0..n).map(|i| 1000.0 + i as f64).collect();
    s.set_bound_multipliers(&lower, &upper).unwrap();
    s.shift_warm_start();
    // The accelerations are bounded on both sides at every stage.
    for k in 0..N - 1 {
        let (at, next) = (s.nlp().input_offset(k), s.nlp().input_offset(k + 1));
        for j in 0..2 {
            assert_eq!(
                s.lower_bound_multipliers()[at + j],
                lower[next + j],
                "stage {k}"
            );
            assert_eq!(
                s.upper_bound_multipliers()[at + j],
                upper[next + j],
                "stage {k}"
            );
        }
    }
    let z = s.primal().to_vec();
    s.set_warm_start(&z, None).unwrap();
    assert!(s.lower_bound_multipliers().iter().all(|&m| m == 0.0));
    assert!(s.upper_bound_multipliers().iter().all(|&m| m == 0.0));
}

/// The shift moves every constraint multiplier one stage forward; with
/// `zero_first_barrier_multipliers` after it those of the first D-CBF row of each obstacle start at
/// zero instead, hard or soft, and nothing else changes (the D-GCBF rows, which have no stage,
/// keep theirs; MPC-DC's distance rows, whose first row is at stage 1, are shifted). Every row
/// starts with its own multiplier value, so each one can be traced through the shift.
#[test]
fn shifted_multipliers_start_the_first_barrier_rows_at_zero_on_request() {
    // 44 equalities, 10 speed rows, then the 50 D-CBF or distance rows (stage-major) and, for
    // Ours, 5 D-GCBF rows.
    let speed = 4 * (N + 1);
    let first = speed + N;
    let row = |k: usize, i: usize| first + k * M + i;
    for kind in [Kind::Ours, Kind::Dcbf, Kind::Dc] {
        for cold in [false, true] {
            let mut s = solver(kind, SqpSettings::default());
            scene(&mut s, kind, [0.0, 0.0, 0.8, 0.1]);
            let z = s.primal().to_vec();
            let before: Vec<f64> = (0..s.num_constraints()).map(|j| 1.0 + j as f64).collect();
            s.set_warm_start(&z, Some(&before)).unwrap();
            s.shift_warm_start();
            if cold {
                s.zero_first_barrier_multipliers();
            }
            let after = s.multipliers();
            let zeroed = cold && kind != Kind::Dc;
            for i in 0..M {
                let want = if zeroed { 0.0 } else { before[row(1, i)] };
                assert_eq!(after[row(0, i)], want, "{kind:?} cold {cold}: obstacle {i}");
                for k in 1..N - 1 {
                    assert_eq!(
                        after[row(k, i)],
                        before[row(k + 1, i)],
                        "{kind:?} stage {k}"
                    );
                }
                if kind == Kind::Ours {
                    let g = first + N * M + i;
                    assert_eq!(after[g], before[g], "D-GCBF row of obstacle {i}");
                }
            }
            for k in 0..N - 1 {
                assert_eq!(after[speed + k], before[speed + k + 1], "speed row {k}");
            }
        }
    }
}

/// A warm start from an input sequence is the rollout of the exact dynamics with those inputs,
/// each moved strictly inside its bounds (`|a| <= a_max = 1`, pushed in by a tenth of the
/// range, 0.2); bad sequences are refused with the offending entry.
#[test]
fn warm_start_from_inputs_rolls_the_dynamics_out() {
    let mut s = solver(Kind::Scmpc, SqpSettings::default());
    let x0 = [0.5, -0.2, 0.3, 0.0];
    scene(&mut s, Kind::Scmpc, x0);
    // a_x inside the pushed bounds, a_y far outside them (-0.8 for 3 stages, then 0.8).
    let ay = |k: usize| if k < 3 { -5.0 } else { 5.0 };
    let u: Vec<f64> = (0..N).flat_map(|k| [0.1 * k as f64 - 0.5, ay(k)]).collect();
    s.set_warm_start_from_inputs(&u).unwrap();
    let mut x = x0;
    for k in 0..N {
        let uk = [u[2 * k], ay(k).clamp(-0.8, 0.8)];
        assert_eq!(s.input(k), &uk[..], "stage {k}");
        for (a, b) in s.state(k).iter().zip(&x) {
            assert!(
                (a - b).abs() < 1e-12,
                "stage {k}: {:?} vs {x:?}",
                s.state(k)
            );
        }
        x = step(&x, &uk, 0.2);
    }
    // Every row holds at the rollout (the speed stays below v_max = 1): the slacks take up
    // any violation of the soft rows.
    let z = s.primal().to_vec();
    let mut c = vec![0.0; s.num_constraints()];
    s.evaluate(&z, &mut c).unwrap();
    let worst = c[4 * (N + 1)..].iter().fold(0.0f64, |a, &v| a.min(v));
    assert!(worst > -1e-12, "a soft row is violated by {worst}");
    assert_eq!(s.solve().status, SolveStatus::Solved);
    assert_eq!(
        s.set_warm_start_from_inputs(&u[1..]),
        Err(InputError::WrongLength {
            what: "inputs",
            expected: 2 * N,
            got: 2 * N - 1
        })
    );
    let mut bad = u.clone();
    bad[5] = f64::NAN;
    assert_eq!(
        s.set_warm_start_from_inputs(&bad),
        Err(InputError::NonFinite {
            what: "inputs",
            index: 5
        })
    );
}

/// The transcription's alternative starts: one rollout per finite side of each input bound
/// (`|a_x|, |a_y| <= a_max = 1`), that input held at its bound moved inside by a tenth of the
/// range (to -0.8 or 0.8) over the whole horizon, every other input zero.
#[test]
fn restart_points_hold_one_input_at_each_bound() {
    let s = solver(Kind::Dcbf, SqpSettings::default());
    let mut nlp = OcpNlp::new(Di(Kind::Dcbf)).unwrap();
    let x0 = [0.5, -0.2, 0.3, 0.1];
    nlp.set_initial_state(&x0).unwrap();
    nlp.set_params(&Di(Kind::Dcbf).params([6.0, 0.0], 0.1))
        .unwrap();
    assert_eq!(nlp.restart_points(), 4);
    let mut z = vec![f64::NAN; s.num_variables()];
    for (index, held) in [[-0.8, 0.0], [0.8, 0.0], [0.0, -0.8], [0.0, 0.8]]
        .iter()
        .enumerate()
    {
        nlp.restart_point(index, &mut z);
        let mut x = x0;
        for k in 0..=N {
            let o = nlp.state_offset(k);
            assert_eq!(&z[o..o + 4], &x[..], "start {index}, stage {k}");
            if k < N {
                let o = nlp.input_offset(k);
                assert_eq!(&z[o..o + 2], &held[..], "start {index}, stage {k}");
                x = step(&x, held, 0.2);
            }
        }
    }
}

/// Rolling the iterate's own inputs out: from a start whose states ignore the dynamics (every
/// state at `x_init`), the dynamics afterwards hold exactly, the inputs are unchanged, the soft
/// rows are covered by their slacks, and the violation returned is the one evaluated
/// independently.
#[test]
fn rolling_out_the_inputs_makes_the_dynamics_exact() {
    let mut s = solver(Kind::Scmpc, SqpSettings::default());
    let x0 = [0.0, 0.0, 0.9, 0.3];
    scene(&mut s, Kind::Scmpc, x0);
    let mut z = vec![0.0; s.num_variables()];
    let u = |k: usize| [0.3, -0.2 + 0.05 * k as f64];
    for k in 0..=N {
        let o = s.nlp().state_offset(k);
        z[o..o + 4].copy_from_slice(&x0);
        if k < N {
            let o = s.nlp().input_offset(k);
            z[o..o + 2].copy_from_slice(&u(k));
        }
    }
    s.set_warm_start(&z, None).unwrap();
    let rows = |s: &mut OcpSolver<Di>| {
        let z = s.primal().to_vec();
        let mut c = vec![0.0; s.num_constraints()];
        s.evaluate(&z, &mut c).unwrap();
        let worst_dyn = c[..4 * (N + 1)].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let worst_row = c[4 * (N + 1)..].iter().fold(0.0f64, |a, &v| a.max(-v));
        (worst_dyn, worst_row)
    };
    let (before, _) = rows(&mut s);
    assert!(before > 0.1, "the start violates the dynamics by {before}");
    let reported = s.roll_out_inputs();
    let (after, inequalities) = rows(&mut s);
    assert!(
        after <= 1e-12,
        "dynamics violated by {after} after the rollout"
    );
    // No state bounds here: what is left is the violation of the inequality rows (the speed
    // limit; the soft CBF rows are met through their slacks).
    assert_eq!(reported, inequalities.max(after));
    let mut x = x0;
    for k in 0..N {
        assert_eq!(s.input(k), &u(k)[..], "input {k} changed");
        x = step(&x, &u(k), 0.2);
        for (a, b) in s.state(k + 1).iter().zip(&x) {
            assert!((a - b).abs() < 1e-12, "stage {}", k + 1);
        }
    }
    // Accelerating for two seconds from 0.95 m/s breaks the speed limit of 1 m/s.
    assert!(reported > 0.1, "{reported}");
}

/// Drives two solvers of `kind` (settings `sa`, `sb`) along the same closed loop of `steps`
/// steps (warm starts shifted, each step's state from the first solver's input) and asserts
/// that they end every solve the same way, with the same first input to the tolerances;
/// `each` sees both results of every step.
fn twin_closed_loop(
    kind: Kind,
    (sa, sb): (SqpSettings, SqpSettings),
    steps: usize,
    mut each: impl FnMut(&ocp_runtime::SolveResult, &ocp_runtime::SolveResult),
) {
    let (mut a, mut b) = (solver(kind, sa), solver(kind, sb));
    let p = Di(kind).params([6.0, 0.0], 0.1);
    a.set_params(&p).unwrap();
    b.set_params(&p).unwrap();
    let people = crowd();
    let mut x = [0.0; 4];
    for t in 0..steps {
        for s in [&mut a, &mut b] {
            s.set_initial_state(&x).unwrap();
            set_crowd(s, &people, t as f64 * 0.2, 0.2);
        }
        let (ra, rb) = (a.solve(), b.solve());
        assert_eq!(ra.status, rb.status, "{kind:?} step {t}: {ra:?} / {rb:?}");
        if ra.status.is_ok() {
            for (ua, ub) in a.input(0).iter().zip(b.input(0)) {
                assert!((ua - ub).abs() < 1e-5, "{kind:?} step {t}: u0 {ua} / {ub}");
            }
        }
        each(&ra, &rb);
        x = step(&x, a.input(0), 0.2);
        for s in [&mut a, &mut b] {
            s.shift_warm_start();
        }
    }
}

/// The QPs answered from a guessed active set are the QPs Clarabel answers: along a closed
/// loop, the solver with the guess ends every solve as the solver without it does, with the
/// same first input to the tolerances, and most of its QPs never reach Clarabel.
#[test]
fn guessed_active_sets_give_the_interior_point_solutions() {
    let plain = SqpSettings {
        qp_active_set_guess: None,
        ..SqpSettings::default()
    };
    for kind in [Kind::Ours, Kind::Dcbf] {
        let (mut qps, mut guessed, mut ipm) = (0, 0, [0, 0]);
        twin_closed_loop(kind, (plain, SqpSettings::default()), 25, |ra, rb| {
            qps += rb.sqp_iterations + rb.soc_iterations;
            guessed += rb.guessed_qps;
            ipm[0] += ra.qp_iterations;
            ipm[1] += rb.qp_iterations;
        });
        println!("{kind:?}: {guessed} of {qps} QPs guessed; IPM iterations {ipm:?}");
        assert!(
            2 * guessed > qps,
            "{kind:?}: only {guessed} of {qps} QPs guessed"
        );
        assert!(ipm[1] < ipm[0], "{kind:?}: IPM iterations {ipm:?}");
    }
}

/// A second-order correction whose QP the guessed active set does not answer is skipped when
/// `second_order_correction_unguessed` is off (the line search backtracks instead), and is
/// never skipped when it is on. The guess may not correct its working set here (`Some(0)`),
/// so that the corrections' guesses fail now and then. Along the same closed loop both
/// settings end every solve the same way, with the same first input to the tolerances.
#[test]
fn unguessed_corrections_are_skipped_only_when_asked() {
    let on = SqpSettings {
        qp_active_set_guess: Some(0),
        ..SqpSettings::default()
    };
    let off = SqpSettings {
        second_order_correction_unguessed: false,
        ..on
    };
    for kind in [Kind::Ours, Kind::Dcbf] {
        let (mut skipped, mut corrections) = ([0, 0], 0);
        twin_closed_loop(kind, (on, off), 60, |ra, rb| {
            assert!(rb.skipped_corrections <= rb.soc_iterations, "{rb:?}");
            skipped[0] += ra.skipped_corrections;
            skipped[1] += rb.skipped_corrections;
            corrections += rb.soc_iterations;
        });
        println!("{kind:?}: skipped corrections {skipped:?} of {corrections}");
        assert_eq!(
            skipped[0], 0,
            "{kind:?}: skipped although the setting is on"
        );
        assert!(
            skipped[1] > 0,
            "{kind:?}: none of {corrections} corrections skipped"
        );
    }
}

/// A solution saved through the per-variable getters and restored whole (primal, constraint
/// multipliers, bound multipliers) is a converged warm start: re-solving the same problem
/// from it takes at most one iteration, and the bound multipliers read back as saved.
#[test]
fn a_saved_iterate_restores_whole() {
    let kind = Kind::Ours;
    let mut s = solver(kind, SqpSettings::default());
    scene(&mut s, kind, [0.0, 0.0, 0.5, 0.0]);
    assert_eq!(s.solve().status, SolveStatus::Solved);
    let saved = (
        s.primal().to_vec(),
        s.multipliers().to_vec(),
        s.lower_bound_multipliers().to_vec(),
        s.upper_bound_multipliers().to_vec(),
    );
    assert!(
        saved.2.iter().chain(&saved.3).any(|&m| m > 1e-6),
        "no active bound"
    );
    // Another problem moves the iterate away.
    scene(&mut s, kind, [0.5, 1.0, 0.0, -0.5]);
    assert!(s.solve().status.is_ok());
    scene(&mut s, kind, [0.0, 0.0, 0.5, 0.0]);
    s.set_warm_start(&saved.0, Some(&saved.1)).unwrap();
    s.set_bound_multipliers(&saved.2, &saved.3).unwrap();
    assert_eq!(s.lower_bound_multipliers(), &saved.2[..]);
    assert_eq!(s.upper_bound_multipliers(), &saved.3[..]);
    let r = s.solve();
    assert_eq!(r.status, SolveStatus::Solved);
    // Converged at once: the restored multipliers, bound multipliers included, certify it
    // (with the bound multipliers left at zero it takes an iteration).
    assert_eq!(r.sqp_iterations, 0, "{r:?}");
    let n = s.num_variables();
    assert!(matches!(
        s.set_bound_multipliers(&saved.2[1..], &saved.3),
        Err(InputError::WrongLength { expected, .. }) if expected == n
    ));
}

/// MPC-DC's distance constraint at the current state, which the NLP has no row for: the
/// smallest barrier value over the obstacles at stage 0 (here `|p - o| - (0.3 + 0.3 + 0.2)`),
/// `None` for a model without distance constraints, and not finite for a non-finite state.
#[test]
fn the_initial_distance_is_the_smallest_stage_zero_barrier() {
    let place = |s: &mut OcpSolver<Di>, near: [f64; 3]| {
        for k in 0..=N {
            for i in 0..M {
                let o = if i == 0 {
                    near
                } else {
                    [-20.0, 10.0 * i as f64, 0.3]
                };
                s.set_obstacle(k, i, &o).unwrap();
            }
        }
    };
    let mut dc = solver(Kind::Dc, SqpSettings::default());
    dc.set_initial_state(&[0.0, 0.0, 0.5, 0.0]).unwrap();
    dc.set_params(&Di(Kind::Dc).params([6.0, 0.0], 0.1))
        .unwrap();
    place(&mut dc, [0.6, 0.3, 0.3]);
    // The nearest obstacle in a middle slot, another close one after it.
    dc.set_obstacle(0, 0, &[-20.0, 0.0, 0.3]).unwrap();
    dc.set_obstacle(0, 2, &[0.6, 0.3, 0.3]).unwrap();
    dc.set_obstacle(0, 3, &[0.0, -0.7, 0.3]).unwrap();
    let want = 0.6f64.hypot(0.3) - 0.8;
    let got = dc.initial_distance().unwrap();
    assert!((got - want).abs() < 1e-12, "{got} against {want}");
    // Only stage 0 counts: a later stage that is closer does not.
    dc.set_obstacle(3, 0, &[0.0, 0.1, 0.3]).unwrap();
    assert!((dc.initial_distance().unwrap() - want).abs() < 1e-12);
    // A non-finite state is refused but stored (the next solve reports it).
    assert!(dc.set_initial_state(&[f64::NAN, 0.0, 0.5, 0.0]).is_err());
    assert!(!dc.initial_distance().unwrap().is_finite());
    let mut dcbf = solver(Kind::Dcbf, SqpSettings::default());
    place(&mut dcbf, [0.6, 0.3, 0.3]);
    assert_eq!(dcbf.initial_distance(), None);
}

#[test]
fn an_infeasible_solve_names_its_worst_violated_constraint() {
    let mut hard = human_ahead(Kind::Dcbf, SqpSettings::default());
    let r = hard.solve();
    assert_eq!(r.status, SolveStatus::Infeasible);
    let v = hard
        .worst_violation()
        .expect("an infeasible point violates a row");
    // The human ahead is obstacle 0; the violation is the infeasibility's size.
    assert_eq!(
        v.constraint,
        Constraint::Safety {
            line: 0,
            obstacle: 0
        },
        "{v:?}"
    );
    assert!((v.amount - r.kkt.feasibility).abs() < 1e-12, "{v:?} {r:?}");
    let text = v.describe(hard.layout());
    assert!(
        text.starts_with(&format!(
            "`dcbf(h, gamma)` for obstacle 0 at stage {}",
            v.stage
        )),
        "{text}"
    );
    assert!(hard.soft_penalty().is_none());
}

#[test]
fn a_solved_point_violates_nothing_and_reports_its_soft_penalty() {
    let mut soft = human_ahead(Kind::Scmpc, SqpSettings::default());
    assert_eq!(soft.solve().status, SolveStatus::Solved);
    assert_eq!(soft.worst_violation(), None);
    // The human cannot be avoided: slacks are active and the penalty is not exact.
    let p = soft.soft_penalty().expect("a softened line");
    assert_eq!(p.penalty, 100.0);
    assert!(p.active_slacks > 0 && !p.is_exact(), "{p:?}");
    assert!(p.max_multiplier <= p.penalty * (1.0 + 1e-6), "{p:?}");
    // Without the human the penalty is exact.
    let mut free = solver(Kind::Scmpc, SqpSettings::default());
    scene(&mut free, Kind::Scmpc, [0.0, 0.0, 0.0, 0.0]);
    for k in 0..=N {
        for i in 0..M {
            free.set_obstacle(k, i, &[-20.0, 10.0 * i as f64, 0.3])
                .unwrap();
        }
    }
    assert_eq!(free.solve().status, SolveStatus::Solved);
    let p = free.soft_penalty().unwrap();
    assert!(p.is_exact(), "{p:?}");
}

#[test]
fn a_violated_bound_is_named_as_the_spec_wrote_it() {
    let s = solver(Kind::Dc, SqpSettings::default());
    let v = Violation {
        constraint: Constraint::InputBound {
            input: 1,
            side: ConstraintSide::Lower,
        },
        stage: 4,
        amount: 0.5,
    };
    assert_eq!(
        v.describe(s.layout()),
        "bound `ay >= -a_max` at stage 4, violated by 5.000e-1"
    );
    let v = Violation {
        constraint: Constraint::StatePath { row: 0 },
        stage: 7,
        amount: 0.25,
    };
    assert_eq!(
        v.describe(s.layout()),
        "path row `vx * vx + vy * vy <= v_max * v_max` at stage 7, violated by 2.500e-1"
    );
}

/// The same through an [`Iterate`]: saved, moved away from, restored, and converged at once;
/// an iterate of another model's sizes is refused and changes nothing.
#[test]
fn an_iterate_saves_and_restores_the_solver_whole() {
    let kind = Kind::Ours;
    let mut s = solver(kind, SqpSettings::default());
    scene(&mut s, kind, [0.0, 0.0, 0.5, 0.0]);
    assert_eq!(s.solve().status, SolveStatus::Solved);
    let mut plan = s.new_iterate();
    s.save_iterate(&mut plan).unwrap();
    assert_eq!(plan.primal(), s.primal());
    scene(&mut s, kind, [0.5, 1.0, 0.0, -0.5]);
    assert!(s.solve().status.is_ok());
    assert_ne!(plan.primal(), s.primal());
    scene(&mut s, kind, [0.0, 0.0, 0.5, 0.0]);
    s.restore_iterate(&plan).unwrap();
    let r = s.solve();
    assert_eq!(
        (r.status, r.sqp_iterations),
        (SolveStatus::Solved, 0),
        "{r:?}"
    );
    let other = solver(Kind::Dc, SqpSettings::default()).new_iterate();
    let before = s.primal().to_vec();
    assert!(matches!(
        s.restore_iterate(&other),
        Err(InputError::WrongLength { .. })
    ));
    assert_eq!(s.primal(), &before[..]);
}
