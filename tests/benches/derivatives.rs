//! Macro-generated stage functions against their CasADi C twins, on the same points.
//!
//!     CASADI_TWINS_OPT=2 cargo bench -p cross-validation --bench derivatives
//!
//! For `di_ours` and `uni_ours`: value, Jacobian and weighted Hessian of the dynamics, the stage
//! cost and the barrier, and a full-stage evaluation (value, Jacobian and Hessian of the
//! dynamics, the stage cost, the state path rows where the spec has them, and the barrier for
//! every obstacle). Each iteration evaluates all `POINTS` sample points, so criterion's time
//! per iteration divided by `POINTS` is the time per call. The macro side calls the concrete
//! model type (static dispatch, as the solver does); the C side calls through CasADi's calling
//! convention (`arg`/`res` pointer arrays, work vectors allocated once).
//!
//! The C twins (`codegen/twins/<spec>/<spec>.c`) are compiled when the bench starts, at the
//! level of `CASADI_TWINS_OPT` (0 to 3, default 0, as the tests compile them;
//! `TwinOptions::opt_level`). The level is part of every C benchmark's name (`casadi_c_O2`),
//! so a run at -O0 cannot be mistaken for an optimised one. The points are drawn from the
//! twin's check ranges (`Twin::check_ranges`).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use cross_validation::{CheckRanges, Function, Twin, TwinOptions};
use ocp_runtime::model::{OcpModel, StageArgs, StageFn};
use problems::double_integrator::DiOurs;
use problems::unicycle::UniOurs;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

/// Sample points per spec.
const POINTS: usize = 64;
/// Optimisation level of the C twins: `CASADI_TWINS_OPT`, 0 unless it is 1, 2 or 3.
fn c_opt() -> u32 {
    match std::env::var("CASADI_TWINS_OPT").as_deref() {
        Ok("1") => 1,
        Ok("2") => 2,
        Ok("3") => 3,
        Ok("0") | Err(_) => 0,
        Ok(other) => panic!("CASADI_TWINS_OPT must be 0, 1, 2 or 3, got {other:?}"),
    }
}

/// One sample point: state, input, parameters, one obstacle per obstacle slot, Hessian weights.
struct Point {
    x: Vec<f64>,
    u: Vec<f64>,
    p: Vec<f64>,
    o: Vec<Vec<f64>>,
    w_dyn: Vec<f64>,
    w_path: Vec<f64>,
}

fn draw(rng: &mut StdRng, ranges: &[[f64; 2]]) -> Vec<f64> {
    ranges
        .iter()
        .map(|&[lo, hi]| rng.random_range(lo..=hi))
        .collect()
}

fn points(model: &dyn OcpModel, r: &CheckRanges, seed: u64) -> Vec<Point> {
    let l = model.layout();
    let mut rng = StdRng::seed_from_u64(seed);
    let paths = model.info(StageFn::StatePath).outputs;
    (0..POINTS)
        .map(|_| {
            let x = draw(&mut rng, &r.x);
            let u = draw(&mut rng, &r.u);
            let p = draw(&mut rng, &r.p);
            let o = (0..l.obstacles).map(|_| draw(&mut rng, &r.o)).collect();
            let w_dyn = (0..l.nx()).map(|_| rng.random_range(-2.0..=2.0)).collect();
            let w_path = (0..paths).map(|i| 0.5 + i as f64).collect();
            Point {
                x,
                u,
                p,
                o,
                w_dyn,
                w_path,
            }
        })
        .collect()
}

/// The three C twins of one stage function.
struct Twins {
    value: Function,
    jac: Function,
    hess: Function,
    out: Vec<f64>,
    jac_out: Vec<f64>,
    hess_out: Vec<f64>,
}

impl Twins {
    fn new(twin: &Twin, f: &str) -> Twins {
        let get = |suffix: &str| {
            let name = format!("{}_{f}{suffix}", twin.name());
            twin.function(&name).unwrap_or_else(|e| panic!("{e}"))
        };
        let (value, jac, hess) = (get(""), get("_jac"), get("_hess"));
        let len = |f: &Function| f.output_shape().0 * f.output_shape().1;
        Twins {
            out: vec![0.0; len(&value)],
            jac_out: vec![0.0; len(&jac)],
            hess_out: vec![0.0; len(&hess)],
            value,
            jac,
            hess,
        }
    }
    fn value(&mut self, pt: &Point, o: &[f64]) {
        let s: &[f64] = &[];
        let r = self.value.eval(&[&pt.x, &pt.u, &pt.p, s, o], &mut self.out);
        r.expect("C value");
    }
    fn jac(&mut self, pt: &Point, o: &[f64]) {
        let s: &[f64] = &[];
        let r = self
            .jac
            .eval(&[&pt.x, &pt.u, &pt.p, s, o], &mut self.jac_out);
        r.expect("C Jacobian");
    }
    fn hess(&mut self, pt: &Point, o: &[f64], w: &[f64]) {
        let s: &[f64] = &[];
        let r = self
            .hess
            .eval(&[&pt.x, &pt.u, &pt.p, s, o, w], &mut self.hess_out);
        r.expect("C Hessian");
    }
}

/// Output buffers of one macro function.
struct Bufs {
    out: Vec<f64>,
    jac: Vec<f64>,
    hess: Vec<f64>,
}

impl Bufs {
    fn new(model: &dyn OcpModel, f: StageFn) -> Bufs {
        let i = model.info(f);
        Bufs {
            out: vec![0.0; i.outputs],
            jac: vec![0.0; i.jacobian.nnz()],
            hess: vec![0.0; i.hessian.nnz()],
        }
    }
}

fn args<'a>(pt: &'a Point, o: &'a [f64]) -> StageArgs<'a> {
    StageArgs {
        x: &pt.x,
        u: &pt.u,
        p: &pt.p,
        s: &[],
        o,
    }
}

#[derive(Clone, Copy)]
enum What {
    Value,
    Jacobian,
    Hessian,
}

impl What {
    fn name(self) -> &'static str {
        match self {
            What::Value => "value",
            What::Jacobian => "jacobian",
            What::Hessian => "hessian",
        }
    }
}

/// One benchmark group per stage function of `spec`. Longer than most functions: it is a flat
/// list of criterion registrations sharing the same sampled points.
fn bench_spec<M: OcpModel + Default>(c: &mut Criterion, spec: &str, seed: u64) {
    let model = M::default();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../codegen/twins")
        .join(spec);
    let options = TwinOptions {
        opt_level: c_opt(),
        ..TwinOptions::default()
    };
    let twin = Twin::open_with(&dir, &options).unwrap_or_else(|e| panic!("{e}"));
    cross_validation::check_export(&model, &twin).unwrap_or_else(|e| panic!("{e}"));
    let pts = points(&model, twin.check_ranges(), seed);
    let no = model.layout().obstacle_fields.len();
    let zero_o = vec![0.0; no];
    let has_path = model.info(StageFn::StatePath).outputs > 0;
    let c_name = format!("casadi_c_O{}", options.opt_level);
    let barrier = format!("barrier_{}", model.layout().barriers[0]);

    // Benchmark names (`barrier_value`) and C names (`barrier_h`) of each function.
    for (fname, cname, f) in [
        ("dynamics", "dynamics", StageFn::Dynamics),
        ("stage_cost", "stage_cost", StageFn::StageCost),
        ("barrier", barrier.as_str(), StageFn::Barrier(0)),
    ] {
        let barrier = matches!(f, StageFn::Barrier(_));
        for what in [What::Value, What::Jacobian, What::Hessian] {
            let mut g = c.benchmark_group(format!("{spec}/{fname}_{}", what.name()));
            g.throughput(Throughput::Elements(POINTS as u64));
            let mut b = Bufs::new(&model, f);
            g.bench_function("macro", |bn| {
                bn.iter(|| {
                    for pt in &pts {
                        let o = if barrier { &pt.o[0][..] } else { &zero_o[..] };
                        let a = args(pt, o);
                        match what {
                            What::Value => model.value(f, &a, &mut b.out),
                            What::Jacobian => model.jacobian(f, &a, &mut b.jac),
                            What::Hessian => {
                                let w = if f == StageFn::Dynamics {
                                    &pt.w_dyn[..]
                                } else {
                                    &[1.0][..]
                                };
                                model.hessian(f, &a, w, &mut b.hess)
                            }
                        }
                        black_box((&b.out, &b.jac, &b.hess));
                    }
                })
            });
            let mut t = Twins::new(&twin, cname);
            g.bench_function(&c_name, |bn| {
                bn.iter(|| {
                    for pt in &pts {
                        let o = if barrier { &pt.o[0][..] } else { &zero_o[..] };
                        match what {
                            What::Value => t.value(pt, o),
                            What::Jacobian => t.jac(pt, o),
                            What::Hessian => {
                                let w = if f == StageFn::Dynamics {
                                    &pt.w_dyn[..]
                                } else {
                                    &[1.0][..]
                                };
                                t.hess(pt, o, w)
                            }
                        }
                        black_box((&t.out, &t.jac_out, &t.hess_out));
                    }
                })
            });
            g.finish();
        }
    }

    // A full stage: everything the transcription evaluates at one interior stage.
    let mut g = c.benchmark_group(format!("{spec}/full_stage"));
    g.throughput(Throughput::Elements(POINTS as u64));
    let mut bd = Bufs::new(&model, StageFn::Dynamics);
    let mut bc = Bufs::new(&model, StageFn::StageCost);
    let mut bp = Bufs::new(&model, StageFn::StatePath);
    let mut bb = Bufs::new(&model, StageFn::Barrier(0));
    g.bench_function("macro", |bn| {
        bn.iter(|| {
            for pt in &pts {
                let a = args(pt, &zero_o);
                model.value(StageFn::Dynamics, &a, &mut bd.out);
                model.jacobian(StageFn::Dynamics, &a, &mut bd.jac);
                model.hessian(StageFn::Dynamics, &a, &pt.w_dyn, &mut bd.hess);
                model.value(StageFn::StageCost, &a, &mut bc.out);
                model.jacobian(StageFn::StageCost, &a, &mut bc.jac);
                model.hessian(StageFn::StageCost, &a, &[1.0], &mut bc.hess);
                if has_path {
                    model.value(StageFn::StatePath, &a, &mut bp.out);
                    model.jacobian(StageFn::StatePath, &a, &mut bp.jac);
                    model.hessian(StageFn::StatePath, &a, &pt.w_path, &mut bp.hess);
                }
                for o in &pt.o {
                    let a = args(pt, o);
                    model.value(StageFn::Barrier(0), &a, &mut bb.out);
                    model.jacobian(StageFn::Barrier(0), &a, &mut bb.jac);
                    model.hessian(StageFn::Barrier(0), &a, &[1.0], &mut bb.hess);
                    black_box(&bb.hess);
                }
                black_box((&bd.hess, &bc.hess, &bp.hess));
            }
        })
    });
    let mut td = Twins::new(&twin, "dynamics");
    let mut tc = Twins::new(&twin, "stage_cost");
    let mut tp = has_path.then(|| Twins::new(&twin, "state_path"));
    let mut tb = Twins::new(&twin, &barrier);
    g.bench_function(&c_name, |bn| {
        bn.iter(|| {
            for pt in &pts {
                td.value(pt, &zero_o);
                td.jac(pt, &zero_o);
                td.hess(pt, &zero_o, &pt.w_dyn);
                tc.value(pt, &zero_o);
                tc.jac(pt, &zero_o);
                tc.hess(pt, &zero_o, &[1.0]);
                if let Some(tp) = tp.as_mut() {
                    tp.value(pt, &zero_o);
                    tp.jac(pt, &zero_o);
                    tp.hess(pt, &zero_o, &pt.w_path);
                }
                for o in &pt.o {
                    tb.value(pt, o);
                    tb.jac(pt, o);
                    tb.hess(pt, o, &[1.0]);
                    black_box(&tb.hess_out);
                }
                black_box((&td.hess_out, &tc.hess_out));
            }
        })
    });
    g.finish();
}

fn derivatives(c: &mut Criterion) {
    eprintln!(
        "CasADi C twins compiled at -O{}{}; {POINTS} points per iteration",
        c_opt(),
        if c_opt() == 0 {
            " (set CASADI_TWINS_OPT=2 for a fair comparison)"
        } else {
            ""
        }
    );
    bench_spec::<DiOurs>(c, "di_ours", 1);
    bench_spec::<UniOurs>(c, "uni_ours", 2);
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(40);
    targets = derivatives
}
criterion_main!(benches);
