//! The spec exports (schema v1 of `codegen/README.md`) against the models they describe: the
//! layout read back from the JSON equals the model's `ModelLayout`, and every exported DAG,
//! evaluated here by a small interpreter, gives the model's own values (bit for bit: the DAG is
//! the one the generated code evaluates, node by node) and, in forward mode, its Jacobians, at
//! random points, for every model of `problems::exports::MODELS`.

use ocp_runtime::model::{
    ModelLayout, OcpModel, SafetyKind, Scalar, SlackNorm, StageArgs, StageFn,
};
use problems::exports::MODELS;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde_json::Value;

/// Random points per model.
const POINTS: usize = 200;
/// Relative tolerance of the Jacobians, `|a - b| <= TOL * max(1, |b|)`.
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

/// A value with its derivative along one direction.
#[derive(Clone, Copy, Debug)]
struct Dual(f64, f64);

fn unary(op: &str, Dual(a, da): Dual) -> Dual {
    match op {
        "neg" => Dual(-a, -da),
        "sqrt" => Dual(a.sqrt(), da / (2.0 * a.sqrt())),
        "exp" => Dual(a.exp(), da * a.exp()),
        "ln" => Dual(a.ln(), da / a),
        "sin" => Dual(a.sin(), da * a.cos()),
        "cos" => Dual(a.cos(), -da * a.sin()),
        "tan" => Dual(a.tan(), da * (1.0 + a.tan() * a.tan())),
        "tanh" => Dual(a.tanh(), da * (1.0 - a.tanh() * a.tanh())),
        _ => panic!("unknown unary op {op}"),
    }
}

fn binary(op: &str, Dual(a, da): Dual, Dual(b, db): Dual) -> Dual {
    match op {
        "add" => Dual(a + b, da + db),
        "sub" => Dual(a - b, da - db),
        "mul" => Dual(a * b, da * b + a * db),
        "div" => Dual(a / b, (da * b - a * db) / (b * b)),
        "atan2" => Dual(a.atan2(b), (b * da - a * db) / (a * a + b * b)),
        "hypot" => Dual(a.hypot(b), (a * da + b * db) / a.hypot(b)),
        "powf" => Dual(a.powf(b), a.powf(b) * (db * a.ln() + b * da / a)),
        _ => panic!("unknown binary op {op}"),
    }
}

/// The function's outputs at `a`, each with its derivative along variable `dir` of `[x; u]`
/// (`None`: no direction, derivatives zero).
fn eval(fun: &Function, a: &StageArgs<'_>, dir: Option<usize>) -> Vec<Dual> {
    let nx = a.x.len();
    let mut v: Vec<Dual> = Vec::with_capacity(fun.nodes.len());
    for n in &fun.nodes {
        let d = match n {
            Node::Const(c) => Dual(*c, 0.0),
            Node::Leaf(kind, i) => {
                let (value, column) = match kind {
                    'x' => (a.x[*i], Some(*i)),
                    'u' => (a.u[*i], Some(nx + *i)),
                    'p' => (a.p[*i], None),
                    's' => (a.s[*i], None),
                    _ => (a.o[*i], None),
                };
                Dual(
                    value,
                    f64::from(u8::from(column.is_some() && column == dir)),
                )
            }
            Node::Unary(op, x) => unary(op, v[*x]),
            Node::Binary(op, x, y) => binary(op, v[*x], v[*y]),
            Node::Powi(x, k) => {
                let Dual(b, db) = v[*x];
                Dual(b.powi(*k), f64::from(*k) * b.powi(*k - 1) * db)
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

/// Values bit for bit and forward-mode Jacobians of every function at random points.
fn check_functions(name: &str, model: &dyn OcpModel, funs: &[Function], rng: &mut StdRng) {
    let l = model.layout();
    let n = l.nx() + l.nu();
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
        let a = StageArgs {
            x: &x,
            u: &u,
            p: &p,
            s: &s,
            o: &o,
        };
        for fun in funs {
            let info = model.info(fun.f);
            assert_eq!(
                fun.outputs.len(),
                info.outputs,
                "{name} {:?}: outputs",
                fun.f
            );
            let mut value = vec![0.0; info.outputs];
            model.value(fun.f, &a, &mut value);
            let dag: Vec<f64> = eval(fun, &a, None).iter().map(|d| d.0).collect();
            let same = dag
                .iter()
                .zip(&value)
                .all(|(d, v)| d.to_bits() == v.to_bits());
            assert!(
                same,
                "{name} {:?} at {a:?}: export {dag:?}, model {value:?}",
                fun.f
            );
            let mut jac = vec![0.0; info.jacobian.nnz()];
            model.jacobian(fun.f, &a, &mut jac);
            let mut dense = vec![0.0; info.outputs * n];
            for (k, v) in jac.iter().enumerate() {
                dense[info.jacobian.rows[k] * n + info.jacobian.cols[k]] = *v;
            }
            for col in 0..n {
                for (row, d) in eval(fun, &a, Some(col)).iter().enumerate() {
                    let m = dense[row * n + col];
                    let err = (d.1 - m).abs() / m.abs().max(1.0);
                    assert!(
                        err <= TOL,
                        "{name} {:?} d{row}/d{col} at {a:?}: export {}, model {m}",
                        fun.f,
                        d.1
                    );
                }
            }
        }
    }
}

#[test]
fn exports_describe_their_models() {
    let mut rng = StdRng::seed_from_u64(19);
    for (name, model) in MODELS {
        let json = model.spec_json().expect("macro models have an export");
        let doc: Value = serde_json::from_str(json).expect("valid JSON");
        let layout = model.layout();
        check_layout(&doc, layout);
        let funs = functions(&doc, layout);
        let expected = 5 + layout.barriers.len();
        assert_eq!(funs.len(), expected, "{name}: one entry per stage function");
        check_functions(name, model, &funs, &mut rng);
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
