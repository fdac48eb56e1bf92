//! The portable description of a checked model (schema v1, documented in
//! `codegen/README.md`): its layout, and every stage function as the expression DAG of the IR
//! that the value and derivative code are generated from. Emitted as the model's `SPEC_JSON`.
//!
//! The macro crate has no JSON library: [`J`] is a minimal value tree and [`J::write`] prints it
//! with two-space indentation, keeping a container on one line when it fits in [`WIDTH`]
//! columns. Numbers are printed in Rust's shortest round-trip form (`{:?}`), so that a correct
//! JSON parser reads back the same `f64`; constants of the DAG also carry their bit pattern.

use crate::check::Model;
use crate::checked::{BoundSpec, Field, SafetyKind, Scalar};
use crate::ir::{Id, Node, Op1, Op2, Var};

/// The schema version written as `"version"`.
const VERSION: usize = 1;

/// Width up to which a container is written on one line.
const WIDTH: usize = 100;

/// A JSON value.
enum J {
    Null,
    Int(i64),
    Num(f64),
    Str(String),
    Arr(Vec<J>),
    Obj(Vec<(&'static str, J)>),
}

fn s(v: &str) -> J {
    J::Str(v.to_string())
}

fn int(v: usize) -> J {
    J::Int(i64::try_from(v).unwrap_or(i64::MAX))
}

fn strs(v: &[String]) -> J {
    J::Arr(v.iter().map(|x| s(x)).collect())
}

/// `v` with JSON string escapes, quoted.
fn quoted(v: &str, out: &mut String) {
    out.push('"');
    for c in v.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
}

/// A finite `f64` in shortest round-trip form (non-finite values, which a checked model never
/// holds, become `null`).
fn number(v: f64, out: &mut String) {
    if v.is_finite() {
        out.push_str(&format!("{v:?}"));
    } else {
        out.push_str("null");
    }
}

impl J {
    /// The value on one line.
    fn compact(&self, out: &mut String) {
        match self {
            J::Null => out.push_str("null"),
            J::Int(v) => out.push_str(&v.to_string()),
            J::Num(v) => number(*v, out),
            J::Str(v) => quoted(v, out),
            J::Arr(items) => {
                out.push('[');
                for (k, item) in items.iter().enumerate() {
                    if k > 0 {
                        out.push_str(", ");
                    }
                    item.compact(out);
                }
                out.push(']');
            }
            J::Obj(items) => {
                out.push('{');
                for (k, (key, item)) in items.iter().enumerate() {
                    if k > 0 {
                        out.push_str(", ");
                    }
                    quoted(key, out);
                    out.push_str(": ");
                    item.compact(out);
                }
                out.push('}');
            }
        }
    }

    /// The value indented by `indent` levels, starting at column `col`.
    fn write(&self, indent: usize, col: usize, out: &mut String) {
        let mut line = String::new();
        self.compact(&mut line);
        let fits = col + line.len() <= WIDTH;
        let pad = |out: &mut String, n: usize| out.push_str(&"  ".repeat(n));
        match self {
            J::Arr(items) if !fits && !items.is_empty() => {
                out.push_str("[\n");
                for (k, item) in items.iter().enumerate() {
                    pad(out, indent + 1);
                    item.write(indent + 1, 2 * (indent + 1), out);
                    out.push_str(if k + 1 < items.len() { ",\n" } else { "\n" });
                }
                pad(out, indent);
                out.push(']');
            }
            J::Obj(items) if !fits && !items.is_empty() => {
                out.push_str("{\n");
                for (k, (key, item)) in items.iter().enumerate() {
                    pad(out, indent + 1);
                    let start = out.len();
                    quoted(key, out);
                    out.push_str(": ");
                    let col = 2 * (indent + 1) + out.len() - start;
                    item.write(indent + 1, col, out);
                    out.push_str(if k + 1 < items.len() { ",\n" } else { "\n" });
                }
                pad(out, indent);
                out.push('}');
            }
            _ => out.push_str(&line),
        }
    }
}

/// The flattened global parameters with their defaults (`null` where none is declared).
fn params(m: &Model) -> J {
    let defaults = |f: &Field| match f.len {
        None => vec![f.default],
        Some(n) => vec![None; n],
    };
    let defaults: Vec<Option<f64>> = m.param_fields.iter().flat_map(defaults).collect();
    let items = m.params.iter().enumerate().map(|(k, name)| {
        let default = defaults.get(k).copied().flatten().map_or(J::Null, J::Num);
        J::Obj(vec![("name", s(name)), ("default", default)])
    });
    J::Arr(items.collect())
}

/// A bound side, rate or penalty: `{"const": v}` or `{"param": i, "name": .., "scale": c}`.
fn scalar(m: &Model, v: Scalar) -> J {
    match v {
        Scalar::Const(c) => J::Obj(vec![("const", J::Num(c))]),
        Scalar::Param(index, scale) => J::Obj(vec![
            ("param", int(index)),
            ("name", s(m.params.get(index).map_or("", String::as_str))),
            ("scale", J::Num(scale)),
        ]),
    }
}

fn bounds(m: &Model, list: &[BoundSpec], names: &[String]) -> J {
    let side = |v: Option<Scalar>| v.map_or(J::Null, |v| scalar(m, v));
    let items = list.iter().map(|b| {
        J::Obj(vec![
            ("index", int(b.index)),
            ("name", s(names.get(b.index).map_or("", String::as_str))),
            ("lower", side(b.lower)),
            ("upper", side(b.upper)),
        ])
    });
    J::Arr(items.collect())
}

fn safety(m: &Model) -> J {
    let items = m.safety.iter().map(|line| {
        let b = line.barrier;
        let mut o = vec![
            ("kind", s("")),
            ("barrier", int(b)),
            (
                "barrier_name",
                s(m.barriers.get(b).map_or("", |x| x.0.as_str())),
            ),
        ];
        match line.kind {
            SafetyKind::Distance => o[0].1 = s("distance"),
            SafetyKind::Dcbf(gamma) => {
                o[0].1 = s("dcbf");
                o.push(("gamma", scalar(m, gamma)));
            }
            SafetyKind::SoftDcbf(gamma, penalty, l2) => {
                o[0].1 = s("soft_dcbf");
                o.push(("gamma", scalar(m, gamma)));
                o.push(("penalty", scalar(m, penalty)));
                o.push(("norm", s(if l2 { "l2sq" } else { "l1" })));
            }
            SafetyKind::Gcbf(eta, degree) => {
                o[0].1 = s("gcbf");
                o.push(("eta", scalar(m, eta)));
                o.push(("degree", int(degree)));
            }
        }
        o.push((
            "barrier_degree",
            int(m.degrees.get(b).copied().unwrap_or(0)),
        ));
        J::Obj(o)
    });
    J::Arr(items.collect())
}

fn op1(op: Op1) -> &'static str {
    match op {
        Op1::Neg => "neg",
        Op1::Sqrt => "sqrt",
        Op1::Exp => "exp",
        Op1::Ln => "ln",
        Op1::Sin => "sin",
        Op1::Cos => "cos",
        Op1::Tan => "tan",
        Op1::Tanh => "tanh",
    }
}

fn op2(op: Op2) -> &'static str {
    match op {
        Op2::Add => "add",
        Op2::Sub => "sub",
        Op2::Mul => "mul",
        Op2::Div => "div",
        Op2::Atan2 => "atan2",
        Op2::Hypot => "hypot",
        Op2::Powf => "powf",
    }
}

/// A leaf: its kind (`x`, `u`, `p`, `s`, `o`), index and name.
fn leaf(m: &Model, v: Var) -> J {
    let (kind, index, names): (&str, usize, &[String]) = match v {
        Var::X(i) => ("x", i, &m.states),
        Var::U(i) => ("u", i, &m.inputs),
        Var::P(i) => ("p", i, &m.params),
        Var::S(i) => ("s", i, &m.stage_params),
        Var::O(i) => ("o", i, &m.obstacle_fields),
        Var::W(i) => ("w", i, &[]),
    };
    let name = names.get(index).map_or("", String::as_str);
    J::Obj(vec![
        ("op", s(kind)),
        ("index", int(index)),
        ("name", s(name)),
    ])
}

/// One function as `{"function", .., "outputs", "nodes"}`, its nodes renumbered from 0.
fn function(m: &Model, head: Vec<(&'static str, J)>, outputs: &[Id]) -> J {
    let g = &m.graph;
    let ids = g.reachable(outputs.iter().copied());
    let mut local = vec![0usize; g.len()];
    for (k, id) in ids.iter().enumerate() {
        local[id.0 as usize] = k;
    }
    let at = |id: Id| int(local[id.0 as usize]);
    let nodes = ids.iter().map(|&id| match g.node(id) {
        Node::Const(bits) => J::Obj(vec![
            ("op", s("const")),
            ("value", J::Num(f64::from_bits(bits))),
            ("bits", J::Str(format!("{bits:016x}"))),
        ]),
        Node::Var(v) => leaf(m, v),
        Node::Unary(op, a) => J::Obj(vec![("op", s(op1(op))), ("args", J::Arr(vec![at(a)]))]),
        Node::Binary(op, a, b) => J::Obj(vec![
            ("op", s(op2(op))),
            ("args", J::Arr(vec![at(a), at(b)])),
        ]),
        Node::Powi(a, n) => J::Obj(vec![
            ("op", s("powi")),
            ("args", J::Arr(vec![at(a)])),
            ("exponent", J::Int(i64::from(n))),
        ]),
    });
    let mut o = head;
    o.push((
        "outputs",
        J::Arr(outputs.iter().map(|&id| at(id)).collect()),
    ));
    o.push(("nodes", J::Arr(nodes.collect())));
    J::Obj(o)
}

fn functions(m: &Model) -> J {
    let named = |name: &str| vec![("function", s(name))];
    let mut list = vec![
        function(m, named("dynamics"), &m.dynamics),
        function(m, named("stage_cost"), &[m.stage_cost]),
        function(m, named("terminal_cost"), &[m.terminal_cost]),
        function(m, named("path"), &m.path),
        function(m, named("state_path"), &m.state_path),
    ];
    for (b, (name, h)) in m.barriers.iter().enumerate() {
        let head = vec![
            ("function", s("barrier")),
            ("barrier", int(b)),
            ("name", s(name)),
        ];
        list.push(function(m, head, &[*h]));
    }
    J::Arr(list)
}

/// The export of a checked model, as JSON text ending in a newline.
pub fn json(m: &Model) -> String {
    let barriers = m.barriers.iter().enumerate().map(|(b, (name, _))| {
        let degree = m.degrees.get(b).copied().unwrap_or(0);
        J::Obj(vec![("name", s(name)), ("degree", int(degree))])
    });
    let doc = J::Obj(vec![
        ("schema", s("ocp-spec")),
        ("version", int(VERSION)),
        ("name", J::Str(m.header.name.to_string())),
        ("horizon", int(m.horizon)),
        ("states", strs(&m.states)),
        ("inputs", strs(&m.inputs)),
        ("params", params(m)),
        ("stage_params", strs(&m.stage_params)),
        ("obstacles", int(m.obstacles)),
        ("obstacle_fields", strs(&m.obstacle_fields)),
        ("input_bounds", bounds(m, &m.input_bounds, &m.inputs)),
        ("state_bounds", bounds(m, &m.state_bounds, &m.states)),
        ("path_rows", strs(&m.path_text.0)),
        ("state_path_rows", strs(&m.path_text.1)),
        ("barriers", J::Arr(barriers.collect())),
        ("safety", safety(m)),
        ("functions", functions(m)),
    ]);
    let mut out = String::new();
    doc.write(0, 0, &mut out);
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(v: &J) -> String {
        let mut out = String::new();
        v.write(0, 0, &mut out);
        out
    }

    #[test]
    fn strings_are_escaped() {
        let v = s("a\"b\\c\nd\u{1}é");
        assert_eq!(text(&v), r#""a\"b\\c\nd\u0001é""#);
    }

    #[test]
    fn numbers_round_trip() {
        for v in [0.1, -2.5e-300, 1e21, 1.0 / 3.0, f64::MAX, 5e-324] {
            let t = text(&J::Num(v));
            assert_eq!(t.parse::<f64>().ok(), Some(v), "{t}");
        }
        assert_eq!(text(&J::Num(f64::NAN)), "null");
    }

    #[test]
    fn long_containers_break_lines() {
        let short = J::Arr(vec![int(1), int(2)]);
        assert_eq!(text(&short), "[1, 2]");
        let long = J::Obj(vec![
            ("k", J::Arr((0..60).map(int).collect())),
            ("e", J::Arr(vec![])),
        ]);
        let t = text(&long);
        assert!(t.starts_with("{\n  \"k\": [\n    0,\n"), "{t}");
        assert!(t.ends_with("\"e\": []\n}"), "{t}");
    }
}
