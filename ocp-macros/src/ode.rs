//! Continuous-time dynamics: the `integrator = method(step[, substeps = n]);` setting, and the
//! symbolic expansion of `ode { .. }` into the discrete map `x+ = Phi(x, u, p, s)`.
//!
//! The expansion substitutes states into the lowered time derivatives `f(x)` on the DAG, so the
//! map is an ordinary expression of `x`, `u`, `p` and `s`: derivatives, Hessians, relative
//! degrees and emission treat it exactly like a written `dynamics` block. The input and the
//! parameters are held constant over the step.

use crate::ctxt::Ctxt;
use crate::diff::Diff;
use crate::ir::{Graph, Id, Node, Var};
use crate::lower::{int_literal, Scope};
use crate::names::did_you_mean;
use std::collections::HashMap;
use syn::{Expr, ExprAssign, Ident};

/// Largest number of sub-steps (the expanded map grows linearly with it).
pub const MAX_SUBSTEPS: i32 = 100;

/// An explicit one-step method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Forward Euler: `x+ = x + h f(x)`.
    Euler,
    /// The classical fourth-order Runge-Kutta method.
    Rk4,
}

impl Method {
    /// Every method, as named in a spec.
    const ALL: [(&'static str, Method); 2] = [("euler", Method::Euler), ("rk4", Method::Rk4)];

    /// The method spelled `name`, if any.
    fn from_name(name: &str) -> Option<Method> {
        Method::ALL.iter().find(|(n, _)| *n == name).map(|m| m.1)
    }
}

/// A checked `integrator` setting.
#[derive(Clone, Copy, Debug)]
pub struct Integrator {
    /// The one-step method.
    pub method: Method,
    /// The length of one stage, `dt`, on the DAG.
    pub step: Id,
    /// Sub-steps per stage, each of length `step / substeps`.
    pub substeps: usize,
}

/// The usage line quoted by the errors about the setting.
const USAGE: &str = "`integrator = rk4(dt);` or `integrator = euler(dt, substeps = 4);` with \
     `dt` the step length (a parameter)";

/// Checks the right-hand side of `integrator = ..;`. The step is lowered with `sc`, so it may
/// read whatever a stage may read; reading a state or an input is then reported.
pub fn integrator(
    cx: &Ctxt,
    g: &mut Graph,
    diff: &mut Diff,
    sc: &Scope<'_>,
    e: &Expr,
) -> Option<Integrator> {
    let Some((name, args)) = callee(e) else {
        return cx.none(e, format!("expected {USAGE}"));
    };
    let method = method(cx, name)?;
    let (positional, options): (Vec<&Expr>, Vec<&Expr>) = args
        .into_iter()
        .partition(|a| !matches!(a, Expr::Assign(_)));
    let substeps = substeps(cx, &options);
    let step = match positional[..] {
        [] => {
            let msg = format!(
                "missing time step: write `{name}(dt)` with `dt` the step length (a parameter)"
            );
            return cx.none(e, msg);
        }
        [s] => step(cx, g, diff, sc, s)?,
        _ => return cx.none(e, format!("wrong number of arguments: expected {USAGE}")),
    };
    Some(Integrator {
        method,
        step,
        substeps: substeps?,
    })
}

/// The method name and the arguments of `method` or `method(args)`.
fn callee(e: &Expr) -> Option<(&Ident, Vec<&Expr>)> {
    match e {
        Expr::Path(p) => Some((p.path.get_ident()?, Vec::new())),
        Expr::Call(c) => match &*c.func {
            Expr::Path(p) => Some((p.path.get_ident()?, c.args.iter().collect())),
            _ => None,
        },
        _ => None,
    }
}

/// The method named `name`, or an error with the closest known name.
fn method(cx: &Ctxt, name: &Ident) -> Option<Method> {
    let text = name.to_string();
    let found = Method::from_name(&text);
    if found.is_none() {
        let names = Method::ALL.map(|m| m.0);
        let hint = did_you_mean(&text, names);
        let hint = if hint.is_empty() {
            format!("; expected one of: {}", names.join(", "))
        } else {
            hint
        };
        cx.error(name, format!("unknown integrator `{text}`{hint}"));
    }
    found
}

/// The `substeps = n` option (at most once; `1` without it), or `None` after an error.
fn substeps(cx: &Ctxt, options: &[&Expr]) -> Option<usize> {
    let mut count = 1;
    for (k, o) in options.iter().enumerate() {
        let Expr::Assign(ExprAssign { left, right, .. }) = o else {
            continue;
        };
        let key = match &**left {
            Expr::Path(p) => p.path.get_ident().map(Ident::to_string),
            _ => None,
        };
        match key.as_deref() {
            Some("substeps") if k == 0 => {}
            Some("substeps") => return cx.none(o, "duplicate option `substeps`"),
            Some(other) => {
                let hint = match did_you_mean(other, ["substeps"]) {
                    h if h.is_empty() => "; the only option is `substeps = n`".to_string(),
                    h => h,
                };
                return cx.none(left, format!("unknown integrator option `{other}`{hint}"));
            }
            None => return cx.none(left, "expected the option `substeps = n`"),
        }
        count = match int_literal(right) {
            Some(n) if (1..=MAX_SUBSTEPS).contains(&n) => n as usize,
            _ => {
                let msg = format!(
                    "the number of sub-steps must be an integer literal from 1 to {MAX_SUBSTEPS}"
                );
                return cx.none(right, msg);
            }
        };
    }
    Some(count)
}

/// The time step: any expression of parameters, stage parameters and constants, positive when
/// it is a constant.
fn step(cx: &Ctxt, g: &mut Graph, diff: &mut Diff, sc: &Scope<'_>, e: &Expr) -> Option<Id> {
    let id = sc.lower(cx, g, e)?;
    if diff
        .leaves(g, id)
        .iter()
        .any(|v| matches!(v, Var::X(_) | Var::U(_)))
    {
        return cx.none(
            e,
            "the time step must not read states or inputs; it may read parameters, stage \
             parameters and constants",
        );
    }
    match g.as_const(id) {
        Some(v) if v <= 0.0 => cx.none(e, "the time step must be positive"),
        _ => Some(id),
    }
}

/// The discrete map of the time derivatives `f` (one per state, reading `Var::X(i)` for state
/// `i`): `substeps` steps of the method, each of length `h = step / substeps`.
pub fn discretise(g: &mut Graph, f: &[Id], it: &Integrator) -> Vec<Id> {
    let n = g.constant(it.substeps as f64);
    let h = g.div(it.step, n);
    let mut x: Vec<Id> = (0..f.len()).map(|i| g.var(Var::X(i))).collect();
    for _ in 0..it.substeps {
        x = match it.method {
            Method::Euler => euler(g, f, &x, h),
            Method::Rk4 => rk4(g, f, &x, h),
        };
    }
    x
}

/// `x + h f(x)`.
fn euler(g: &mut Graph, f: &[Id], x: &[Id], h: Id) -> Vec<Id> {
    let k1 = substitute(g, f, x);
    axpy(g, x, h, &k1)
}

/// `x + h/6 (k1 + 2 k2 + 2 k3 + k4)` with `k1 = f(x)`, `k2 = f(x + h/2 k1)`,
/// `k3 = f(x + h/2 k2)`, `k4 = f(x + h k3)`.
fn rk4(g: &mut Graph, f: &[Id], x: &[Id], h: Id) -> Vec<Id> {
    let (two, six) = (g.constant(2.0), g.constant(6.0));
    let half = g.div(h, two);
    let k1 = substitute(g, f, x);
    let x2 = axpy(g, x, half, &k1);
    let k2 = substitute(g, f, &x2);
    let x3 = axpy(g, x, half, &k2);
    let k3 = substitute(g, f, &x3);
    let x4 = axpy(g, x, h, &k3);
    let k4 = substitute(g, f, &x4);
    let sixth = g.div(h, six);
    (0..x.len())
        .map(|i| {
            let a = g.mul(two, k2[i]);
            let b = g.mul(two, k3[i]);
            let sum = g.add(k1[i], a);
            let sum = g.add(sum, b);
            let sum = g.add(sum, k4[i]);
            let inc = g.mul(sixth, sum);
            g.add(x[i], inc)
        })
        .collect()
}

/// `x + a k`, componentwise.
fn axpy(g: &mut Graph, x: &[Id], a: Id, k: &[Id]) -> Vec<Id> {
    x.iter()
        .zip(k)
        .map(|(&xi, &ki)| {
            let t = g.mul(a, ki);
            g.add(xi, t)
        })
        .collect()
}

/// The nodes `roots` with every leaf `Var::X(i)` replaced by `x[i]`, rebuilt through the
/// graph's builders (so the result is folded and hash-consed like lowered code).
fn substitute(g: &mut Graph, roots: &[Id], x: &[Id]) -> Vec<Id> {
    let mut memo: HashMap<Id, Id> = HashMap::new();
    for id in reachable(g, roots) {
        let new = match g.node(id) {
            Node::Const(_) => id,
            Node::Var(Var::X(i)) => x[i],
            Node::Var(_) => id,
            Node::Unary(op, a) => g.unary(op, memo[&a]),
            Node::Binary(op, a, b) => g.binary(op, memo[&a], memo[&b]),
            Node::Powi(a, n) => g.powi(memo[&a], n),
        };
        memo.insert(id, new);
    }
    roots.iter().map(|r| memo[r]).collect()
}

/// The nodes `roots` read, themselves included, in arena order (children before parents).
fn reachable(g: &Graph, roots: &[Id]) -> Vec<Id> {
    let mut seen: Vec<Id> = Vec::new();
    let mut marked = std::collections::HashSet::new();
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(id) = stack.pop() {
        if !marked.insert(id) {
            continue;
        }
        seen.push(id);
        match g.node(id) {
            Node::Const(_) | Node::Var(_) => {}
            Node::Unary(_, a) | Node::Powi(a, _) => stack.push(a),
            Node::Binary(_, a, b) => stack.extend([a, b]),
        }
    }
    seen.sort();
    seen
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `x' = -x` (one state, no input): a step of each method against its formula by hand.
    #[test]
    fn steps_of_a_linear_decay() {
        let mut g = Graph::default();
        let x = g.var(Var::X(0));
        let f = [g.neg(x)];
        let dt = g.var(Var::P(0));
        let eval = |g: &Graph, root: Id, x0: f64, dt0: f64| -> f64 {
            let mut vals: Vec<f64> = Vec::new();
            for i in 0..g.len() {
                let v = match g.node(Id(i as u32)) {
                    Node::Const(b) => f64::from_bits(b),
                    Node::Var(Var::X(0)) => x0,
                    Node::Var(_) => dt0,
                    Node::Unary(op, a) => crate::ir::eval1(op, vals[a.0 as usize]),
                    Node::Binary(op, a, b) => {
                        crate::ir::eval2(op, vals[a.0 as usize], vals[b.0 as usize])
                    }
                    Node::Powi(a, n) => vals[a.0 as usize].powi(n),
                };
                vals.push(v);
            }
            vals[root.0 as usize]
        };
        let rk4 = Integrator {
            method: Method::Rk4,
            step: dt,
            substeps: 1,
        };
        let euler3 = Integrator {
            method: Method::Euler,
            step: dt,
            substeps: 3,
        };
        let r = discretise(&mut g, &f, &rk4)[0];
        let e = discretise(&mut g, &f, &euler3)[0];
        let (x0, h): (f64, f64) = (1.5, 0.3);
        // RK4 on x' = -x multiplies by the degree-4 Taylor polynomial of exp(-h).
        let taylor = 1.0 - h + h * h / 2.0 - h.powi(3) / 6.0 + h.powi(4) / 24.0;
        assert!((eval(&g, r, x0, h) - x0 * taylor).abs() < 1e-15);
        // Three Euler steps of h / 3 multiply by (1 - h/3)^3.
        assert!((eval(&g, e, x0, h) - x0 * (1.0 - h / 3.0).powi(3)).abs() < 1e-15);
    }

    #[test]
    fn methods_by_name() {
        assert_eq!(Method::from_name("rk4"), Some(Method::Rk4));
        assert_eq!(Method::from_name("euler"), Some(Method::Euler));
        assert_eq!(Method::from_name("rk5"), None);
    }
}
