//! Lowering of spec expressions (`syn::Expr`) into the DAG, with name resolution.
//!
//! Every problem is reported to the [`Ctxt`] with the span of the offending tokens; lowering
//! carries on with the rest of the expression so that one pass finds every error.

use crate::ctxt::Ctxt;
use crate::ir::{Graph, Id, Op1, Op2, Var};
use crate::names::{constant, did_you_mean, path_message, CONSTANTS};
use std::collections::HashMap;
use syn::{BinOp, Expr, Lit, UnOp};

/// What a declared name stands for.
#[derive(Clone, Copy, Debug)]
pub enum Sym {
    /// State component.
    State(usize),
    /// Input component.
    Input(usize),
    /// Global parameter: first flattened index, and vector length if declared as `name[n]`.
    Param(usize, Option<usize>),
    /// Stage parameter, as for `Param`.
    StageParam(usize, Option<usize>),
    /// Obstacle field.
    Obstacle(usize),
}

/// Declared names.
pub type Symbols = HashMap<String, Sym>;

/// Where an expression sits, which decides what it may read.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Context {
    /// `dynamics`, `stage_cost` and `path`: no obstacle fields.
    Stage,
    /// `terminal_cost`: no inputs, no obstacle fields.
    Terminal,
    /// A barrier: no inputs.
    Barrier,
}

/// Name resolution state while lowering one block.
pub struct Scope<'a> {
    /// Declared names.
    pub syms: &'a Symbols,
    /// `let` bindings so far, latest last (later ones shadow earlier ones); `None` for a
    /// binding whose value had errors, so that its uses add no further errors.
    pub lets: Vec<(String, Option<Id>)>,
    /// What the block may read.
    pub context: Context,
    /// Name of the block for messages (`"terminal cost"`, ``"barrier `h`"``).
    pub what: String,
}

/// Largest `powi` exponent magnitude (keeps derivative exponents far from overflow).
const MAX_POWI: i32 = 1 << 16;
/// The supported functions, callable as methods or free functions.
pub const FUNCTIONS: &[&str] = &[
    "sqrt", "exp", "ln", "sin", "cos", "tan", "tanh", "atan2", "hypot", "powi", "powf",
];
const NON_SMOOTH: &[&str] = &[
    "abs",
    "min",
    "max",
    "signum",
    "floor",
    "ceil",
    "round",
    "trunc",
    "fract",
    "clamp",
    "rem_euclid",
    "copysign",
    "minimum",
    "maximum",
];

impl Scope<'_> {
    /// Binds `name` for the rest of the block, unless it is a declared name.
    pub fn bind(&mut self, cx: &Ctxt, name: &syn::Ident, value: Option<Id>) {
        let s = name.to_string();
        if self.syms.contains_key(&s) {
            cx.error(
                name,
                format!("`{s}` is already declared; a `let` cannot rebind it"),
            );
            return;
        }
        if constant(&s).is_some() {
            cx.error(
                name,
                format!("`{s}` is a built-in constant; a `let` cannot rebind it"),
            );
            return;
        }
        self.lets.push((s, value));
    }

    /// A "did you mean" note for an unknown `name`: the closest declared name, `let` name or
    /// built-in constant, if one is close.
    fn suggest(&self, name: &str) -> String {
        let declared = self.syms.keys().map(String::as_str);
        let lets = self.lets.iter().map(|(n, _)| n.as_str());
        let constants = CONSTANTS.iter().map(|c| c.0);
        did_you_mean(name, declared.chain(lets).chain(constants))
    }

    /// Lowers one expression; `None` when it had errors (already reported).
    pub fn lower(&self, cx: &Ctxt, g: &mut Graph, e: &Expr) -> Option<Id> {
        match e {
            Expr::Lit(l) => literal(cx, g, &l.lit),
            Expr::Paren(p) => self.lower(cx, g, &p.expr),
            Expr::Group(p) => self.lower(cx, g, &p.expr),
            Expr::Path(p) => match p.path.get_ident() {
                Some(id) => self.name(cx, g, id, None, e),
                None => cx.none_once(e, path_message(&p.path, FUNCTIONS)),
            },
            Expr::Index(ix) => {
                let Expr::Path(p) = &*ix.expr else {
                    return cx.none(&ix.expr, "only declared vectors can be indexed");
                };
                let Some(id) = p.path.get_ident() else {
                    return cx.none_once(&ix.expr, path_message(&p.path, FUNCTIONS));
                };
                let k = match &*ix.index {
                    Expr::Lit(syn::ExprLit {
                        lit: Lit::Int(i), ..
                    }) => i.base10_parse::<usize>().ok(),
                    _ => None,
                };
                let Some(k) = k else {
                    return cx.none(&ix.index, "an index must be an integer literal");
                };
                self.name(cx, g, id, Some((k, &*ix.index)), e)
            }
            Expr::Unary(u) => {
                let a = self.lower(cx, g, &u.expr);
                match u.op {
                    UnOp::Neg(_) => Some(g.neg(a?)),
                    _ => cx.none(e, "unsupported operator; expressions support `+ - * /`"),
                }
            }
            Expr::Binary(b) => {
                let l = self.lower(cx, g, &b.left);
                let r = self.lower(cx, g, &b.right);
                let op = match b.op {
                    BinOp::Add(_) => Op2::Add,
                    BinOp::Sub(_) => Op2::Sub,
                    BinOp::Mul(_) => Op2::Mul,
                    BinOp::Div(_) => Op2::Div,
                    _ => {
                        return cx.none(
                            b.op,
                            "unsupported operator; expressions support `+ - * /` (comparisons \
                             only as path rows `a >= b` / `a <= b`)",
                        )
                    }
                };
                Some(g.binary(op, l?, r?))
            }
            Expr::MethodCall(m) => {
                let mut args: Vec<&Expr> = vec![&m.receiver];
                args.extend(m.args.iter());
                self.call(cx, g, &m.method, &args, e)
            }
            Expr::Call(c) => {
                let name = match &*c.func {
                    Expr::Path(p) => match p.path.get_ident() {
                        Some(name) => Some(name),
                        None => return cx.none_once(&c.func, path_message(&p.path, FUNCTIONS)),
                    },
                    _ => None,
                };
                let Some(name) = name else {
                    return cx.none(&c.func, "expected a function name");
                };
                let args: Vec<&Expr> = c.args.iter().collect();
                self.call(cx, g, name, &args, e)
            }
            _ => cx.none(e, "unsupported expression"),
        }
    }

    fn name(
        &self,
        cx: &Ctxt,
        g: &mut Graph,
        id: &syn::Ident,
        index: Option<(usize, &Expr)>,
        whole: &Expr,
    ) -> Option<Id> {
        let s = id.to_string();
        if index.is_none() {
            if let Some((_, v)) = self.lets.iter().rev().find(|(n, _)| *n == s) {
                return *v;
            }
        }
        let Some(&sym) = self.syms.get(&s) else {
            return match (constant(&s), index) {
                (Some(v), None) => Some(g.constant(v)),
                (Some(_), Some(_)) => {
                    cx.none_once(whole, format!("`{s}` is a constant and cannot be indexed"))
                }
                (None, _) => {
                    cx.unknown_name(id, &self.suggest(&s));
                    None
                }
            };
        };
        let vector = |base: usize, len: Option<usize>| -> Result<usize, String> {
            match (len, index) {
                (None, None) => Ok(base),
                (None, Some(_)) => Err(format!("`{s}` is a scalar and cannot be indexed")),
                (Some(n), None) => Err(format!(
                    "`{s}` is a vector of length {n}; use an element such as `{s}[0]`"
                )),
                (Some(n), Some((k, _))) if k >= n => {
                    Err(format!("index {k} is out of range for `{s}` of length {n}"))
                }
                (Some(_), Some((k, _))) => Ok(base + k),
            }
        };
        let scalar_only = |v: Var| -> Result<Var, String> {
            match index {
                None => Ok(v),
                Some(_) => Err(format!("`{s}` is a scalar and cannot be indexed")),
            }
        };
        let var = match sym {
            Sym::State(i) => scalar_only(Var::X(i)),
            Sym::Input(i) => match self.context {
                Context::Stage => scalar_only(Var::U(i)),
                _ => Err(format!("{} must not read input `{s}`", self.what)),
            },
            Sym::Param(b, n) => vector(b, n).map(Var::P),
            Sym::StageParam(b, n) => vector(b, n).map(Var::S),
            Sym::Obstacle(i) => match self.context {
                Context::Barrier => scalar_only(Var::O(i)),
                _ => Err(format!(
                    "obstacle field `{s}` can only be read inside a barrier"
                )),
            },
        };
        match var {
            Ok(v) => Some(g.var(v)),
            Err(msg) => cx.none_once(whole, msg),
        }
    }

    fn call(
        &self,
        cx: &Ctxt,
        g: &mut Graph,
        name: &syn::Ident,
        args: &[&Expr],
        whole: &Expr,
    ) -> Option<Id> {
        let f = name.to_string();
        let arity = match f.as_str() {
            "sqrt" | "exp" | "ln" | "sin" | "cos" | "tan" | "tanh" => 1,
            "atan2" | "hypot" | "powi" | "powf" => 2,
            _ if NON_SMOOTH.contains(&f.as_str()) => {
                return cx.none(
                    name,
                    format!(
                        "`{f}` is non-smooth and not supported: every function of a spec must \
                         be twice differentiable (supported: {})",
                        FUNCTIONS.join(", ")
                    ),
                )
            }
            _ => {
                return cx.none(
                    name,
                    format!(
                        "unsupported function `{f}`; supported: {}",
                        FUNCTIONS.join(", ")
                    ),
                )
            }
        };
        if args.len() != arity {
            return cx.none(
                whole,
                format!(
                    "`{f}` takes {arity} argument{} (counting the receiver of a method call), \
                     found {}",
                    if arity == 1 { "" } else { "s" },
                    args.len()
                ),
            );
        }
        if f == "powi" {
            let a = self.lower(cx, g, args[0]);
            let Some(n) = int_literal(args[1]).filter(|n| n.abs() <= MAX_POWI) else {
                return cx.none(
                    args[1],
                    format!("the exponent of `powi` must be an integer literal in -{MAX_POWI}..={MAX_POWI}"),
                );
            };
            return Some(g.powi(a?, n));
        }
        let lowered: Vec<Option<Id>> = args.iter().map(|a| self.lower(cx, g, a)).collect();
        let a = lowered[0]?;
        let op1 = match f.as_str() {
            "sqrt" => Some(Op1::Sqrt),
            "exp" => Some(Op1::Exp),
            "ln" => Some(Op1::Ln),
            "sin" => Some(Op1::Sin),
            "cos" => Some(Op1::Cos),
            "tan" => Some(Op1::Tan),
            "tanh" => Some(Op1::Tanh),
            _ => None,
        };
        if let Some(op) = op1 {
            return Some(g.unary(op, a));
        }
        let b = lowered[1]?;
        let op = match f.as_str() {
            "atan2" => Op2::Atan2,
            "hypot" => Op2::Hypot,
            _ => Op2::Powf,
        };
        Some(g.binary(op, a, b))
    }
}

/// An `i32` literal, possibly negated.
pub fn int_literal(e: &Expr) -> Option<i32> {
    match e {
        Expr::Lit(syn::ExprLit {
            lit: Lit::Int(i), ..
        }) => i.base10_parse().ok(),
        Expr::Unary(syn::ExprUnary {
            op: UnOp::Neg(_),
            expr,
            ..
        }) => int_literal(expr).map(|v: i32| -v),
        Expr::Paren(p) => int_literal(&p.expr),
        _ => None,
    }
}

/// The value of a numeric literal.
pub fn number(lit: &Lit) -> Option<f64> {
    match lit {
        Lit::Float(f) => f.base10_parse::<f64>().ok(),
        Lit::Int(i) => i.base10_parse::<f64>().ok(),
        _ => None,
    }
}

fn literal(cx: &Ctxt, g: &mut Graph, lit: &Lit) -> Option<Id> {
    match number(lit).and_then(|v| g.try_constant(v)) {
        Some(id) => Some(id),
        None => cx.none(lit, "expected a finite number literal"),
    }
}
