//! Continuous-time dynamics: `ode { .. }` with an `integrator` against integration steps
//! written out by hand in plain Rust (values to 1e-14, Jacobians and weighted Hessians against
//! forward-mode AD of the hand-written step and finite differences of the model), and the
//! relative degrees of the expanded maps against the discrete forms of the same model, and a
//! solve whose plan follows the hand-written steps.

mod common;
mod specs;

use common::{ad, check_fn, close, uniform, Oracle, Point, H};
use num_dual::DualNum;
use ocp::model::{OcpModel, StageArgs, StageFn};
use ocp::{OcpSolver, SqpSettings};
use problems::double_integrator::DiOurs;
use rand::rngs::StdRng;
use rand::SeedableRng;
use specs::DiEuler;
use std::f64::consts::PI;

ocp::ocp! {
    /// Cart-pole (pole angle from hanging down), one RK4 step per stage.
    pub struct CartPoleRk4;
    horizon = 20;
    states { x, th, v, w }
    inputs { f }
    params { dt, mc, mp, l, g }
    ode {
        let s = th.sin();
        let c = th.cos();
        let den = mc + mp * s * s;
        x = v;
        th = w;
        v = (f + mp * s * (l * w * w + g * c)) / den;
        w = -(f * c + mp * l * w * w * c * s + (mc + mp) * g * s) / (l * den);
    }
    integrator = rk4(dt);
    stage_cost { x * x + th * th + 0.1 * f * f }
    barrier h { 1.0 - x * x }
}

ocp::ocp! {
    /// Damped pendulum, three Euler sub-steps per stage of per-stage length `dt`.
    pub struct PendulumEuler;
    horizon = 8;
    states { th, w }
    inputs { tq }
    params { m, l, b, g }
    stage_params { dt }
    ode {
        th = w;
        w = (tq - b * w) / (m * l * l) - g / l * th.sin();
    }
    integrator = euler(dt, substeps = 3);
    stage_cost { th * th + tq * tq }
    barrier h { 1.0 - th * th }
}

ocp::ocp! {
    /// Damped pendulum over a horizon of duration `tf`, two RK4 sub-steps per stage.
    pub struct PendulumRk4;
    horizon = 8;
    states { th, w }
    inputs { tq }
    params { tf, m, l, b, g }
    ode {
        th = w;
        w = (tq - b * w) / (m * l * l) - g / l * th.sin();
    }
    integrator = rk4(tf / 8.0, substeps = 2);
    stage_cost { th * th + tq * tq }
}

/// A planar double integrator written as an ODE, integrated as given.
macro_rules! double_integrator {
    ($name:ident, $($integrator:tt)*) => {
        ocp::ocp! {
            pub struct $name;
            horizon = 10;
            states { px, py, vx, vy }
            inputs { ax, ay }
            params { dt, r }
            obstacles[1] { ox, oy }
            ode { px = vx; py = vy; vx = ax; vy = ay; }
            integrator = $($integrator)*;
            stage_cost { ax * ax + ay * ay }
            barrier h { (px - ox).hypot(py - oy) - r }
        }
    };
}

double_integrator!(DiOdeRk4, rk4(dt));
double_integrator!(DiOdeEuler, euler(dt));
double_integrator!(DiOdeEuler2, euler(dt, substeps = 2));

// ---- integration steps by hand ------------------------------------------------------------

/// One classical RK4 step of length `h` for `x' = f(x)`.
fn rk4_step<T: DualNum<Primitive = f64> + Copy, const N: usize>(
    f: impl Fn(&[T; N]) -> [T; N],
    x: [T; N],
    h: T,
) -> [T; N] {
    let k1 = f(&x);
    let k2 = f(&std::array::from_fn(|i| x[i] + h / 2.0 * k1[i]));
    let k3 = f(&std::array::from_fn(|i| x[i] + h / 2.0 * k2[i]));
    let k4 = f(&std::array::from_fn(|i| x[i] + h * k3[i]));
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]))
}

/// One forward Euler step of length `h` for `x' = f(x)`.
fn euler_step<T: DualNum<Primitive = f64> + Copy, const N: usize>(
    f: impl Fn(&[T; N]) -> [T; N],
    x: [T; N],
    h: T,
) -> [T; N] {
    let k = f(&x);
    std::array::from_fn(|i| x[i] + h * k[i])
}

/// Cart-pole time derivatives; `p = [dt, mc, mp, l, g]`.
fn cartpole_f<T: DualNum<Primitive = f64> + Copy>(x: &[T; 4], f: T, p: &[T]) -> [T; 4] {
    let (mc, mp, l, g) = (p[1], p[2], p[3], p[4]);
    let (th, v, w) = (x[1], x[2], x[3]);
    let (s, c) = (th.sin(), th.cos());
    let den = mc + mp * s * s;
    [
        v,
        w,
        (f + mp * s * (l * w * w + g * c)) / den,
        -(f * c + mp * l * w * w * c * s + (mc + mp) * g * s) / (l * den),
    ]
}

fn cartpole_step<T: DualNum<Primitive = f64> + Copy>(z: &[T], p: &[T]) -> Vec<T> {
    let x = [z[0], z[1], z[2], z[3]];
    rk4_step(|x| cartpole_f(x, z[4], p), x, p[0]).to_vec()
}

/// Pendulum time derivatives; `p = [m, l, b, g]`.
fn pendulum_f<T: DualNum<Primitive = f64> + Copy>(x: &[T; 2], tq: T, p: &[T]) -> [T; 2] {
    let (m, l, b, g) = (p[0], p[1], p[2], p[3]);
    [x[1], (tq - b * x[1]) / (m * l * l) - g / l * x[0].sin()]
}

/// Three Euler steps of `dt / 3`; `p = [m, l, b, g]`, `s = [dt]`.
fn pendulum_euler_step<T: DualNum<Primitive = f64> + Copy>(z: &[T], p: &[T], s: &[T]) -> Vec<T> {
    let h = s[0] / 3.0;
    let mut x = [z[0], z[1]];
    for _ in 0..3 {
        x = euler_step(|x| pendulum_f(x, z[2], p), x, h);
    }
    x.to_vec()
}

/// Two RK4 steps of `tf / 8 / 2`; `p = [tf, m, l, b, g]`.
fn pendulum_rk4_step<T: DualNum<Primitive = f64> + Copy>(z: &[T], p: &[T]) -> Vec<T> {
    let h = p[0] / 8.0 / 2.0;
    let mut x = [z[0], z[1]];
    for _ in 0..2 {
        x = rk4_step(|x| pendulum_f(x, z[2], &p[1..]), x, h);
    }
    x.to_vec()
}

/// The exact discretisation of the double integrator with the input held over `dt = p[0]`.
fn di_exact<T: DualNum<Primitive = f64> + Copy>(z: &[T], p: &[T]) -> Vec<T> {
    let dt = p[0];
    let h2 = dt * dt * 0.5;
    vec![
        z[0] + dt * z[2] + h2 * z[4],
        z[1] + dt * z[3] + h2 * z[5],
        z[2] + dt * z[4],
        z[3] + dt * z[5],
    ]
}

/// Two Euler steps of `dt / 2` of the double integrator, expanded.
fn di_euler2<T: DualNum<Primitive = f64> + Copy>(z: &[T], p: &[T]) -> Vec<T> {
    let h = p[0] / 2.0;
    let (vx1, vy1) = (z[2] + h * z[4], z[3] + h * z[5]);
    vec![
        z[0] + h * z[2] + h * vx1,
        z[1] + h * z[3] + h * vy1,
        vx1 + h * z[4],
        vy1 + h * z[5],
    ]
}

fn cartpole_oracle(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    cartpole_step(z, p)
}
fn pendulum_euler_oracle(z: &[H], p: &[H], s: &[H], _: &[H]) -> Vec<H> {
    pendulum_euler_step(z, p, s)
}
fn pendulum_rk4_oracle(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    pendulum_rk4_step(z, p)
}
fn di_exact_oracle(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    di_exact(z, p)
}
fn di_euler2_oracle(z: &[H], p: &[H], _: &[H], _: &[H]) -> Vec<H> {
    di_euler2(z, p)
}

// ---- sampling and checks ------------------------------------------------------------------

fn cartpole_sample(rng: &mut StdRng) -> Point {
    Point {
        x: [
            uniform(rng, 1, -2.0, 2.0),
            uniform(rng, 1, -PI, PI),
            uniform(rng, 2, -3.0, 3.0),
        ]
        .concat(),
        u: uniform(rng, 1, -10.0, 10.0),
        p: [
            uniform(rng, 1, 0.01, 0.2),
            uniform(rng, 1, 0.5, 2.0),
            uniform(rng, 1, 0.1, 0.5),
            uniform(rng, 1, 0.3, 1.0),
            uniform(rng, 1, 9.0, 10.0),
        ]
        .concat(),
        s: Vec::new(),
        o: Vec::new(),
    }
}

/// Pendulum points; the parameters `[m, l, b, g]` follow `lead` leading ones (the step
/// length `tf` of [`PendulumRk4`]) and `stage` stage parameters (the `dt` of
/// [`PendulumEuler`]) are drawn.
fn pendulum_sample(lead: usize, stage: usize) -> impl Fn(&mut StdRng) -> Point {
    move |rng| Point {
        x: [uniform(rng, 1, -PI, PI), uniform(rng, 1, -4.0, 4.0)].concat(),
        u: uniform(rng, 1, -2.0, 2.0),
        p: [
            uniform(rng, lead, 0.5, 2.0),
            uniform(rng, 2, 0.5, 1.5),
            uniform(rng, 1, 0.0, 0.5),
            uniform(rng, 1, 9.0, 10.0),
        ]
        .concat(),
        s: uniform(rng, stage, 0.02, 0.3),
        o: Vec::new(),
    }
}

fn di_sample(rng: &mut StdRng) -> Point {
    Point {
        x: uniform(rng, 4, -2.0, 2.0),
        u: uniform(rng, 2, -1.0, 1.0),
        p: uniform(rng, 2, 0.05, 0.5),
        s: Vec::new(),
        o: uniform(rng, 2, -4.0, 4.0),
    }
}

/// The model's `x+` at `pt`.
fn next_state(model: &dyn OcpModel, pt: &Point) -> Vec<f64> {
    let a = StageArgs {
        x: &pt.x,
        u: &pt.u,
        p: &pt.p,
        s: &pt.s,
        o: &pt.o,
    };
    let mut out = vec![f64::NAN; pt.x.len()];
    model.value(StageFn::Dynamics, &a, &mut out);
    out
}

/// A hand-written step in `f64`: `z = [x; u]`, global and stage parameters.
type Step = fn(&[f64], &[f64], &[f64]) -> Vec<f64>;

/// The model's `x+` against the hand-written step `step(z, p, s)` in `f64` at 500 points,
/// to `1e-14` relative to `max(1, |x+|)`.
fn values_match(model: &dyn OcpModel, step: Step, sample: &dyn Fn(&mut StdRng) -> Point) {
    let mut rng = StdRng::seed_from_u64(0x0de);
    for _ in 0..500 {
        let pt = sample(&mut rng);
        let z: Vec<f64> = pt.x.iter().chain(&pt.u).copied().collect();
        let (got, want) = (next_state(model, &pt), step(&z, &pt.p, &pt.s));
        assert_eq!(got.len(), want.len());
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(close(*g, *w, 1e-14), "x+[{i}]: {g} vs {w} at {:?}", pt.x);
        }
    }
}

/// The model's dynamics Jacobian and weighted Hessian entries against forward-mode AD of the
/// hand-written step, entry by entry, to `tol` relative to `max(1, |entry|)`.
fn derivatives_match(
    model: &dyn OcpModel,
    oracle: Oracle,
    sample: &dyn Fn(&mut StdRng) -> Point,
    tol: f64,
) {
    let info = model.info(StageFn::Dynamics);
    let (jp, hp) = (info.jacobian, info.hessian);
    let mut rng = StdRng::seed_from_u64(0xd1ff);
    for _ in 0..200 {
        let pt = sample(&mut rng);
        let w = uniform(&mut rng, info.outputs, -2.0, 2.0);
        let a = StageArgs {
            x: &pt.x,
            u: &pt.u,
            p: &pt.p,
            s: &pt.s,
            o: &pt.o,
        };
        let mut jv = vec![f64::NAN; jp.nnz()];
        let mut hv = vec![f64::NAN; hp.nnz()];
        model.jacobian(StageFn::Dynamics, &a, &mut jv);
        model.hessian(StageFn::Dynamics, &a, &w, &mut hv);
        let (_, oj, oh) = ad(oracle, &pt, &w);
        for k in 0..jp.nnz() {
            let (r, c) = (jp.rows[k], jp.cols[k]);
            assert!(
                close(jv[k], oj[r][c], tol),
                "J[{r},{c}] {} vs {}",
                jv[k],
                oj[r][c]
            );
        }
        for k in 0..hp.nnz() {
            let (r, c) = (hp.rows[k], hp.cols[k]);
            assert!(
                close(hv[k], oh[r][c], tol),
                "H[{r},{c}] {} vs {}",
                hv[k],
                oh[r][c]
            );
        }
    }
}

// ---- tests --------------------------------------------------------------------------------

#[test]
fn cartpole_rk4_matches_a_hand_expanded_step() {
    values_match(
        &CartPoleRk4,
        |z, p, _| cartpole_step(z, p),
        &cartpole_sample,
    );
    derivatives_match(&CartPoleRk4, cartpole_oracle, &cartpole_sample, 1e-12);
    // Patterns, structural zeros and finite differences of the model itself.
    check_fn(
        &CartPoleRk4,
        StageFn::Dynamics,
        cartpole_oracle,
        &cartpole_sample,
        300,
    );
}

#[test]
fn pendulum_euler_substeps_match_hand_expanded_steps() {
    let sample = pendulum_sample(0, 1);
    values_match(&PendulumEuler, pendulum_euler_step, &sample);
    derivatives_match(&PendulumEuler, pendulum_euler_oracle, &sample, 1e-12);
    check_fn(
        &PendulumEuler,
        StageFn::Dynamics,
        pendulum_euler_oracle,
        &sample,
        300,
    );
}

#[test]
fn pendulum_rk4_substeps_match_hand_expanded_steps() {
    let sample = pendulum_sample(1, 0);
    values_match(&PendulumRk4, |z, p, _| pendulum_rk4_step(z, p), &sample);
    derivatives_match(&PendulumRk4, pendulum_rk4_oracle, &sample, 1e-12);
    check_fn(
        &PendulumRk4,
        StageFn::Dynamics,
        pendulum_rk4_oracle,
        &sample,
        300,
    );
}

#[test]
fn double_integrator_steps_are_the_discrete_forms() {
    // RK4 is exact for a double integrator with the input held over the step.
    values_match(&DiOdeRk4, |z, p, _| di_exact(z, p), &di_sample);
    check_fn(
        &DiOdeRk4,
        StageFn::Dynamics,
        di_exact_oracle,
        &di_sample,
        100,
    );
    // One Euler step is the written forward-Euler map; two are its composition.
    let euler = |z: &[f64], p: &[f64], _: &[f64]| {
        let dt = p[0];
        vec![
            z[0] + dt * z[2],
            z[1] + dt * z[3],
            z[2] + dt * z[4],
            z[3] + dt * z[5],
        ]
    };
    values_match(&DiOdeEuler, euler, &di_sample);
    values_match(&DiOdeEuler2, |z, p, _| di_euler2(z, p), &di_sample);
    check_fn(
        &DiOdeEuler2,
        StageFn::Dynamics,
        di_euler2_oracle,
        &di_sample,
        100,
    );
    // The sparsity of the expanded maps is that of the written ones; all are linear.
    let pattern = |m: &dyn OcpModel| m.info(StageFn::Dynamics).jacobian;
    assert_eq!(pattern(&DiOdeRk4), pattern(&DiOurs));
    assert_eq!(pattern(&DiOdeEuler), pattern(&DiEuler));
    for m in [&DiOdeRk4 as &dyn OcpModel, &DiOdeEuler, &DiOdeEuler2] {
        assert_eq!(m.info(StageFn::Dynamics).hessian.nnz(), 0);
    }
}

#[test]
fn relative_degrees_come_from_the_expanded_map() {
    let degrees = |m: &dyn OcpModel| m.layout().barrier_degrees.to_vec();
    // RK4 lets the input reach the position within one step, as the exact discretisation.
    assert_eq!(degrees(&DiOdeRk4), degrees(&DiOurs));
    assert_eq!(degrees(&DiOdeRk4), [1]);
    // One Euler step reaches the velocity only, as the written forward-Euler map.
    assert_eq!(degrees(&DiOdeEuler), degrees(&DiEuler));
    assert_eq!(degrees(&DiOdeEuler), [2]);
    // A second Euler sub-step carries the new velocity into the position.
    assert_eq!(degrees(&DiOdeEuler2), [1]);
    // The cart position and the pendulum angle: degree 1 through RK4 and Euler sub-steps.
    assert_eq!(degrees(&CartPoleRk4), [1]);
    assert_eq!(degrees(&PendulumEuler), [1]);
}

#[test]
fn the_solver_runs_on_an_expanded_map() {
    let mut s = OcpSolver::new(PendulumRk4, SqpSettings::default()).expect("solver");
    let p = [1.6, 1.0, 0.8, 0.1, 9.81];
    s.set_params(&p).unwrap();
    s.set_initial_state(&[1.0, 0.0]).unwrap();
    let r = s.solve();
    assert!(r.status.is_ok(), "{r:?}");
    // Every stage of the solution is two hand-written RK4 sub-steps of the previous one.
    for k in 0..PendulumRk4::HORIZON {
        let z = [s.state(k), s.input(k)].concat();
        let next = pendulum_rk4_step(&z, &p);
        for (i, (got, want)) in s.state(k + 1).iter().zip(&next).enumerate() {
            assert!(
                (got - want).abs() < 1e-6,
                "x_{}[{i}]: {got} vs {want}",
                k + 1
            );
        }
    }
    // Its cost, summed by hand, is the reported one and below that of free swinging.
    let n = PendulumRk4::HORIZON;
    let cost: f64 = (0..n)
        .map(|k| s.state(k)[0].powi(2) + s.input(k)[0].powi(2))
        .sum();
    assert!(close(r.objective, cost, 1e-9), "{} vs {cost}", r.objective);
    let mut x = vec![1.0, 0.0];
    let mut free = 0.0;
    for _ in 0..n {
        free += x[0] * x[0];
        x = pendulum_rk4_step(&[x[0], x[1], 0.0], &p);
    }
    assert!(cost < free, "{cost} vs {free} without input");
}
