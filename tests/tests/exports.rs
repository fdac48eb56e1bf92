//! The spec exports (schema v1 of `codegen/README.md`) against the models they describe: the
//! layout read back from the JSON equals the model's `ModelLayout`, and every exported DAG,
//! evaluated here by a small interpreter, gives the model's own values (bit for bit: the DAG is
//! the one the generated code evaluates, node by node) and, in forward mode with hyper-dual
//! numbers, its Jacobians and weighted Hessians, at random points, for every model of
//! `problems::exports::MODELS`.

use ocp_runtime::model::{
    ModelLayout, OcpModel, SafetyKind, Scalar, SlackNorm, StageArgs, StageFn,
};
use problems::exports::MODELS;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde_json::Value;

/// Random points per model.
const POINTS: usize = 200;
/// Relative tolerance of the Jacobians and Hessians, `|a - b| <= TOL * max(1, |b|)`.
const TOL: f64 = 1e-12;

/// One node of an exported DAG.
#[derive(Clone, Debug)]
enum Node {
    Const(f64),
    Leaf(char, usize),
    Unary(String, usize),
    Binary(String, usize, usize),
    Powi(usize, i32),
}

/// One exported function: its stage function, outputs and nodes.
struct Function {
    f: StageFn,
    outputs: Vec<usize>,
    nodes: Vec<Node>,
}

fn field<'a>(v: &'a Value, key: &str) -> &'a Value {
    v.get(key).unwrap_or_else(|| panic!("no `{key}` in {v}"))
}

fn uint(v: &Value) -> usize {
    v.as_u64().unwrap_or_else(|| panic!("not an index: {v}")) as usize
}

fn text(v: &Value) -> &str {
    v.as_str().unwrap_or_else(|| panic!("not a string: {v}"))
}

fn names(v: &Value) -> Vec<&str> {
    v.as_array().expect("array").iter().map(text).collect()
}

fn node(v: &Value, layout: &ModelLayout) -> Node {
    let op = text(field(v, "op"));
    let args: Vec<usize> = v
        .get("args")
        .map(|a| a.as_array().expect("args").iter().map(uint).collect())
        .unwrap_or_default();
    match op {
        "const" => {
            let bits = u64::from_str_radix(text(field(v, "bits")), 16).expect("hex bits");
            let value = f64::from_bits(bits);
            // `value` is exact too, but serde_json's default parser may round the last bit.
            let read = field(v, "value").as_f64().expect("value");
            assert!(
                (read - value).abs() <= f64::EPSILON * value.abs(),
                "{v}: bits differ"
            );
            Node::Const(value)
        }
        "x" | "u" | "p" | "s" | "o" => {
            let index = uint(field(v, "index"));
            let list = match op {
                "x" => layout.states,
                "u" => layout.inputs,
                "p" => layout.params,
                "s" => layout.stage_params,
                _ => layout.obstacle_fields,
            };
            assert_eq!(text(field(v, "name")), list[index], "leaf {v}");
            Node::Leaf(op.chars().next().unwrap_or('?'), index)
        }
        "powi" => {
            let n = field(v, "exponent").as_i64().expect("exponent");
            Node::Powi(args[0], i32::try_from(n).expect("i32 exponent"))
        }
        _ if args.len() == 1 => Node::Unary(op.to_string(), args[0]),
        _ => Node::Binary(op.to_string(), args[0], args[1]),
    }
}

fn functions(doc: &Value, layout: &ModelLayout) -> Vec<Function> {
    let list = field(doc, "functions").as_array().expect("functions");
    list.iter()
        .map(|v| {
            let f = match text(field(v, "function")) {
                "dynamics" => StageFn::Dynamics,
                "stage_cost" => StageFn::StageCost,
                "terminal_cost" => StageFn::TerminalCost,
                "path" => StageFn::Path,
                "state_path" => StageFn::StatePath,
                "barrier" => StageFn::Barrier(uint(field(v, "barrier"))),
                other => panic!("unknown function {other}"),
            };
            let nodes = field(v, "nodes").as_array().expect("nodes");
            let nodes: Vec<Node> = nodes.iter().map(|n| node(n, layout)).collect();
            for (k, n) in nodes.iter().enumerate() {
                let args = match n {
                    Node::Unary(_, a) | Node::Powi(a, _) => vec![*a],
                    Node::Binary(_, a, b) => vec![*a, *b],
                    _ => vec![],
                };
                assert!(args.iter().all(|&a| a < k), "node {k} reads a later node");
            }
            let outputs = field(v, "outputs").as_array().expect("outputs");
            let outputs: Vec<usize> = outputs.iter().map(uint).collect();
            assert!(outputs.iter().all(|&o| o < nodes.len()));
            Function { f, outputs, nodes }
        })
        .collect()
}

/// A value with its first derivatives along two directions `a`, `b` and its second
/// derivative along both (hyper-dual number): `(f, f_a, f_b, f_ab)`.
#[derive(Clone, Copy, Debug)]
struct Hd(f64, f64, f64, f64);

impl Hd {
    /// `g(self)` from `g`, `g'` and `g''` at `self.0`.
    fn chain(self, g: f64, g1: f64, g2: f64) -> Hd {
        let Hd(_, a, b, ab) = self;
        Hd(g, g1 * a, g1 * b, g2 * a * b + g1 * ab)
    }

    /// `g(self, y)` from `g`, its gradient `[gx, gy]` and Hessian `[gxx, gxy, gyy]`.
    fn chain2(self, y: Hd, g: f64, d: [f64; 2], h: [f64; 3]) -> Hd {
        let (Hd(_, xa, xb, xab), Hd(_, ya, yb, yab)) = (self, y);
        let ab = h[0] * xa * xb + h[1] * (xa * yb + xb * ya) + h[2] * ya * yb;
        Hd(
            g,
            d[0] * xa + d[1] * ya,
            d[0] * xb + d[1] * yb,
            ab + d[0] * xab + d[1] * yab,
        )
    }
}

fn unary(op: &str, x: Hd) -> Hd {
    let v = x.0;
    match op {
        "neg" => x.chain(-v, -1.0, 0.0),
        "sqrt" => x.chain(v.sqrt(), 0.5 / v.sqrt(), -0.25 / (v * v.sqrt())),
        "exp" => x.chain(v.exp(), v.exp(), v.exp()),
        "ln" => x.chain(v.ln(), 1.0 / v, -1.0 / (v * v)),
        "sin" => x.chain(v.sin(), v.cos(), -v.sin()),
        "cos" => x.chain(v.cos(), -v.sin(), -v.cos()),
        "tan" => {
            let t = v.tan();
            x.chain(t, 1.0 + t * t, 2.0 * t * (1.0 + t * t))
        }
        "tanh" => {
            let t = v.tanh();
            x.chain(t, 1.0 - t * t, -2.0 * t * (1.0 - t * t))
        }
        _ => panic!("unknown unary op {op}"),
    }
}

fn binary(op: &str, x: Hd, y: Hd) -> Hd {
    let (a, b) = (x.0, y.0);
    match op {
        "add" => x.chain2(y, a + b, [1.0, 1.0], [0.0; 3]),
        "sub" => x.chain2(y, a - b, [1.0, -1.0], [0.0; 3]),
        "mul" => x.chain2(y, a * b, [b, a], [0.0, 1.0, 0.0]),
        "div" => {
            let (b2, b3) = (b * b, b * b * b);
            x.chain2(y, a / b, [1.0 / b, -a / b2], [0.0, -1.0 / b2, 2.0 * a / b3])
        }
        "atan2" => {
            let q = a * a + b * b;
            let q2 = q * q;
            let h = [-2.0 * a * b / q2, (a * a - b * b) / q2, 2.0 * a * b / q2];
            x.chain2(y, a.atan2(b), [b / q, -a / q], h)
        }
        "hypot" => {
            let r = a.hypot(b);
            let r3 = r * r * r;
            let h = [b * b / r3, -a * b / r3, a * a / r3];
            x.chain2(y, r, [a / r, b / r], h)
        }
        "powf" => {
            let (f, l) = (a.powf(b), a.ln());
            let d = [b * a.powf(b - 1.0), f * l];
            let h = [
                b * (b - 1.0) * a.powf(b - 2.0),
                a.powf(b - 1.0) * (1.0 + b * l),
                f * l * l,
            ];
            x.chain2(y, f, d, h)
        }
        _ => panic!("unknown binary op {op}"),
    }
}

/// The function's outputs at `a`, with their derivatives along the variables `da`, `db` of
/// `[x; u]` (`None`: no direction, derivatives zero).
fn eval(fun: &Function, a: &StageArgs<'_>, da: Option<usize>, db: Option<usize>) -> Vec<Hd> {
    let nx = a.x.len();
    let mut v: Vec<Hd> = Vec::with_capacity(fun.nodes.len());
    for n in &fun.nodes {
        let d = match n {
            Node::Const(c) => Hd(*c, 0.0, 0.0, 0.0),
            Node::Leaf(kind, i) => {
                let (value, column) = match kind {
                    'x' => (a.x[*i], Some(*i)),
                    'u' => (a.u[*i], Some(nx + *i)),
                    'p' => (a.p[*i], None),
                    's' => (a.s[*i], None),
                    _ => (a.o[*i], None),
                };
                let seed =
                    |dir: Option<usize>| f64::from(u8::from(column.is_some() && column == dir));
                Hd(value, seed(da), seed(db), 0.0)
            }
            Node::Unary(op, x) => unary(op, v[*x]),
            Node::Binary(op, x, y) => binary(op, v[*x], v[*y]),
            Node::Powi(x, k) => {
                let (b, k) = (v[*x].0, *k);
                let kf = f64::from(k);
                v[*x].chain(
                    b.powi(k),
                    kf * b.powi(k - 1),
                    kf * (kf - 1.0) * b.powi(k - 2),
                )
            }
        };
        v.push(d);
    }
    fun.outputs.iter().map(|&o| v[o]).collect()
}

fn scalar(v: &Value) -> Scalar {
    match v.get("const") {
        Some(c) => Scalar::Const(c.as_f64().expect("const")),
        None => Scalar::Param {
            index: uint(field(v, "param")),
            scale: field(v, "scale").as_f64().expect("scale"),
        },
    }
}

fn check_bounds(v: &Value, bounds: &[ocp_runtime::model::Bound], names: &[&str]) {
    let list = v.as_array().expect("bounds");
    assert_eq!(list.len(), bounds.len());
    for (e, b) in list.iter().zip(bounds) {
        assert_eq!(uint(field(e, "index")), b.index);
        assert_eq!(text(field(e, "name")), names[b.index]);
        let side = |s: &Value| (!s.is_null()).then(|| scalar(s));
        assert_eq!(side(field(e, "lower")), b.lower, "{e}");
        assert_eq!(side(field(e, "upper")), b.upper, "{e}");
    }
}

fn check_safety(doc: &Value, layout: &ModelLayout) {
    let list = field(doc, "safety").as_array().expect("safety");
    assert_eq!(list.len(), layout.safety.len());
    for (e, s) in list.iter().zip(layout.safety) {
        assert_eq!(uint(field(e, "barrier")), s.barrier);
        assert_eq!(text(field(e, "barrier_name")), layout.barriers[s.barrier]);
        let degree = layout.barrier_degrees[s.barrier];
        assert_eq!(uint(field(e, "barrier_degree")), degree);
        let kind = match text(field(e, "kind")) {
            "distance" => SafetyKind::Distance,
            "dcbf" => SafetyKind::Dcbf {
                gamma: scalar(field(e, "gamma")),
            },
            "soft_dcbf" => SafetyKind::SoftDcbf {
                gamma: scalar(field(e, "gamma")),
                penalty: scalar(field(e, "penalty")),
                norm: match text(field(e, "norm")) {
                    "l1" => SlackNorm::L1,
                    "l2sq" => SlackNorm::SquaredL2,
                    other => panic!("unknown norm {other}"),
                },
            },
            "gcbf" => SafetyKind::Gcbf {
                eta: scalar(field(e, "eta")),
                degree: uint(field(e, "degree")),
            },
            other => panic!("unknown safety kind {other}"),
        };
        assert_eq!(kind, s.kind);
    }
}

/// The layout read back from the export equals the model's.
fn check_layout(doc: &Value, layout: &ModelLayout) {
    assert_eq!(text(field(doc, "schema")), "ocp-spec");
    assert_eq!(uint(field(doc, "version")), 1);
    assert_eq!(text(field(doc, "name")), layout.name);
    assert_eq!(uint(field(doc, "horizon")), layout.horizon);
    assert_eq!(uint(field(doc, "obstacles")), layout.obstacles);
    assert_eq!(names(field(doc, "states")), layout.states);
    assert_eq!(names(field(doc, "inputs")), layout.inputs);
    let params = field(doc, "params").as_array().expect("params");
    let params: Vec<&str> = params.iter().map(|p| text(field(p, "name"))).collect();
    assert_eq!(params, layout.params);
    assert_eq!(names(field(doc, "stage_params")), layout.stage_params);
    assert_eq!(names(field(doc, "obstacle_fields")), layout.obstacle_fields);
    assert_eq!(names(field(doc, "path_rows")), layout.path_rows);
    assert_eq!(names(field(doc, "state_path_rows")), layout.state_path_rows);
    check_bounds(
        field(doc, "input_bounds"),
        layout.input_bounds,
        layout.inputs,
    );
    check_bounds(
        field(doc, "state_bounds"),
        layout.state_bounds,
        layout.states,
    );
    let barriers = field(doc, "barriers").as_array().expect("barriers");
    let barriers: Vec<(&str, usize)> = barriers
        .iter()
        .map(|b| (text(field(b, "name")), uint(field(b, "degree"))))
        .collect();
    let expected: Vec<(&str, usize)> = (layout.barriers.iter().copied())
        .zip(layout.barrier_degrees.iter().copied())
        .collect();
    assert_eq!(barriers, expected);
    check_safety(doc, layout);
}

fn uniform(rng: &mut StdRng, n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(lo..=hi)).collect()
}

/// `|a - b| <= TOL * max(1, |b|)`, or a message naming what differs.
fn close(what: &str, dag: f64, model: f64) -> Result<(), String> {
    let err = (dag - model).abs() / model.abs().max(1.0);
    if err <= TOL {
        Ok(())
    } else {
        Err(format!("{what}: export {dag}, model {model}"))
    }
}

/// The values bit for bit, and the Jacobian and weighted Hessian to [`TOL`], of one function
/// at one point.
fn check_point(
    model: &dyn OcpModel,
    fun: &Function,
    a: &StageArgs<'_>,
    w: &[f64],
) -> Result<(), String> {
    let info = model.info(fun.f);
    let n = a.x.len() + a.u.len();
    if fun.outputs.len() != info.outputs {
        return Err(format!(
            "{} outputs, the model has {}",
            fun.outputs.len(),
            info.outputs
        ));
    }
    let mut value = vec![0.0; info.outputs];
    model.value(fun.f, a, &mut value);
    let dag: Vec<f64> = eval(fun, a, None, None).iter().map(|d| d.0).collect();
    if dag
        .iter()
        .zip(&value)
        .any(|(d, v)| d.to_bits() != v.to_bits())
    {
        return Err(format!("values: export {dag:?}, model {value:?}"));
    }
    let mut jac = vec![0.0; info.jacobian.nnz()];
    model.jacobian(fun.f, a, &mut jac);
    let mut dense = vec![0.0; info.outputs * n];
    for (k, v) in jac.iter().enumerate() {
        dense[info.jacobian.rows[k] * n + info.jacobian.cols[k]] = *v;
    }
    let mut hes = vec![0.0; info.hessian.nnz()];
    model.hessian(fun.f, a, &w[..info.outputs], &mut hes);
    let mut lower = vec![0.0; n * n];
    for (k, v) in hes.iter().enumerate() {
        lower[info.hessian.rows[k] * n + info.hessian.cols[k]] = *v;
    }
    for i in 0..n {
        for (row, d) in eval(fun, a, Some(i), None).iter().enumerate() {
            close(&format!("d{row}/d{i}"), d.1, dense[row * n + i])?;
        }
        for j in 0..=i {
            let d = eval(fun, a, Some(i), Some(j));
            let h: f64 = d.iter().zip(w).map(|(d, w)| w * d.3).sum();
            close(&format!("hessian ({i}, {j})"), h, lower[i * n + j])?;
        }
    }
    Ok(())
}

/// [`check_point`] for every function at random points.
fn check_functions(name: &str, model: &dyn OcpModel, funs: &[Function], rng: &mut StdRng) {
    let l = model.layout();
    let outputs = funs.iter().map(|f| f.outputs.len()).max().unwrap_or(0);
    for _ in 0..POINTS {
        // Parameters positive, so that every model's divisions, roots and logs are defined.
        let (x, u) = (
            uniform(rng, l.nx(), -2.0, 2.0),
            uniform(rng, l.nu(), -2.0, 2.0),
        );
        let (p, s) = (
            uniform(rng, l.np(), 0.5, 1.5),
            uniform(rng, l.ns(), 0.5, 1.5),
        );
        let o = uniform(rng, l.no(), -2.0, 2.0);
        let w = uniform(rng, outputs, -1.0, 1.0);
        let a = StageArgs {
            x: &x,
            u: &u,
            p: &p,
            s: &s,
            o: &o,
        };
        for fun in funs {
            if let Err(e) = check_point(model, fun, &a, &w) {
                panic!("{name} {:?} at {a:?}: {e}", fun.f);
            }
        }
    }
}

ocp::ocp! {
    /// Every operation of the schema, vector and stage parameters, state bounds, both path
    /// kinds, two barriers, every safety kind with the squared l2 norm and a degree override,
    /// and an `ode` expanded by `rk4`: what the models of `MODELS` leave out.
    pub struct Everything;
    horizon = 4;
    states { px, py, th }
    inputs { v, w }
    params { dt = 0.1, k[2], r = 0.5, gamma = 0.2, alpha = 10.0, eta = 0.3 }
    stage_params { ref_x, ref_y }
    obstacles[2] { ox, oy }
    ode {
        px = v * th.cos();
        py = v * th.sin();
        th = w.tanh() + (0.1 * th).tan();
    }
    integrator = rk4(dt, substeps = 2);
    stage_cost {
        let e = (px - ref_x).powi(2) + (py - ref_y - 4.0).powi(-2);
        let f = k[1] * (w * w + 1.0).ln() + (v * v + 1.0).powf(k[0]);
        e + k[0] * v.exp() + f + th.atan2(px + 3.0)
    }
    terminal_cost { -(py * PI).sin() + (px * px + 1.0).sqrt() / k[1] }
    bounds { v: -1.0..=1.0, w: -r..=r, px: ..=10.0, th: -(k[0] / 4.0).. }
    path { v * v + w * w <= 4.0; px >= -10.0; }
    barrier h { (px - ox).hypot(py - oy) - r }
    barrier g { oy - py }
    soft_dcbf(h, gamma, alpha, norm = l2sq);
    gcbf(h, eta, degree = 2);
    dcbf(g, gamma / 2.0);
    distance(g);
}

/// The layout and every function of one export against its model.
fn check_model(name: &str, model: &'static (dyn OcpModel + Sync), rng: &mut StdRng) {
    let json = model.spec_json().expect("macro models have an export");
    let doc: Value = serde_json::from_str(json).expect("valid JSON");
    let layout = model.layout();
    check_layout(&doc, layout);
    let funs = functions(&doc, layout);
    let expected = 5 + layout.barriers.len();
    assert_eq!(funs.len(), expected, "{name}: one entry per stage function");
    check_functions(name, model, &funs, rng);
}

#[test]
fn every_operation_and_section_is_exported() {
    let json = Everything::SPEC_JSON;
    for op in [
        "neg", "sqrt", "exp", "ln", "sin", "cos", "tan", "tanh", "add", "sub", "mul", "div",
        "atan2", "hypot", "powf", "powi", "const", "x", "u", "p", "s", "o",
    ] {
        assert!(json.contains(&format!("\"op\": \"{op}\"")), "no {op} node");
    }
    for kind in ["distance", "dcbf", "soft_dcbf", "gcbf", "l2sq"] {
        assert!(json.contains(&format!("\"{kind}\"")), "no {kind}");
    }
    check_model("Everything", &Everything, &mut StdRng::seed_from_u64(7));
}

#[test]
fn exports_describe_their_models() {
    let mut rng = StdRng::seed_from_u64(19);
    for (name, model) in MODELS {
        check_model(name, model, &mut rng);
    }
}

#[test]
fn a_changed_constant_is_caught() {
    // The check above can fail: the same comparison on a spoiled DAG does not pass.
    let (_, model) = MODELS[0];
    let doc: Value = serde_json::from_str(model.spec_json().expect("export")).expect("JSON");
    let mut funs = functions(&doc, model.layout());
    let dynamics = &mut funs[0];
    let k = (dynamics.nodes.iter())
        .position(|n| matches!(n, Node::Const(_)))
        .expect("a constant in the dynamics");
    dynamics.nodes[k] = Node::Const(0.25);
    let spoiled = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut rng = StdRng::seed_from_u64(1);
        check_functions("spoiled", model, &funs[..1], &mut rng);
    }));
    assert!(spoiled.is_err());
}
