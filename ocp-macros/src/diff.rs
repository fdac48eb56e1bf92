//! Exact symbolic derivatives on the DAG.
//!
//! `d(node)/d(var)` is built with the chain rule into the same [`Graph`], so derivative
//! expressions share subexpressions with the values and with each other. A derivative of a node
//! that does not read the variable is the literal `0` without any work.
//!
//! Conventions at points where the elementary derivative does not exist: `sqrt` at `0`, `hypot`
//! at `(0, 0)`, `ln` at `<= 0`, `powf(a, b)` at `a <= 0` and `atan2` at `(0, 0)` produce
//! non-finite derivatives (division by zero); specs should keep such points out of the domain.

use crate::ir::{Graph, Id, Node, Op1, Op2, Var};
use std::collections::HashMap;

/// Memoised symbolic differentiation over one graph.
#[derive(Default)]
pub struct Diff {
    memo: HashMap<(Id, Var), Id>,
    deps: Vec<Vec<Var>>,
}

/// A sparse matrix of symbolic entries in compressed-column order: `(row, col, entry)`.
pub type Sparse = Vec<(usize, usize, Id)>;

impl Diff {
    /// Whether node `id` structurally reads `v`.
    pub fn depends(&mut self, g: &Graph, id: Id, v: Var) -> bool {
        self.sync(g);
        self.deps[id.0 as usize].binary_search(&v).is_ok()
    }

    /// The leaves that node `id` reads.
    pub fn leaves(&mut self, g: &Graph, id: Id) -> &[Var] {
        self.sync(g);
        &self.deps[id.0 as usize]
    }

    fn sync(&mut self, g: &Graph) {
        for i in self.deps.len()..g.len() {
            let set = match g.node(Id(i as u32)) {
                Node::Const(_) => Vec::new(),
                Node::Var(v) => vec![v],
                Node::Unary(_, a) | Node::Powi(a, _) => self.deps[a.0 as usize].clone(),
                Node::Binary(_, a, b) => {
                    let mut s = self.deps[a.0 as usize].clone();
                    s.extend_from_slice(&self.deps[b.0 as usize]);
                    s.sort();
                    s.dedup();
                    s
                }
            };
            self.deps.push(set);
        }
    }

    /// `d(id)/d(v)`.
    pub fn derive(&mut self, g: &mut Graph, id: Id, v: Var) -> Id {
        if !self.depends(g, id, v) {
            return g.constant(0.0);
        }
        if let Some(&d) = self.memo.get(&(id, v)) {
            return d;
        }
        let d = match g.node(id) {
            Node::Const(_) => g.constant(0.0),
            Node::Var(w) => g.constant(if w == v { 1.0 } else { 0.0 }),
            Node::Unary(op, a) => {
                let da = self.derive(g, a, v);
                let local = match op {
                    Op1::Neg => g.constant(-1.0),
                    Op1::Sqrt => {
                        let two = g.constant(2.0);
                        let den = g.mul(two, id);
                        let one = g.constant(1.0);
                        g.div(one, den)
                    }
                    Op1::Exp => id,
                    Op1::Ln => {
                        let one = g.constant(1.0);
                        g.div(one, a)
                    }
                    Op1::Sin => g.unary(Op1::Cos, a),
                    Op1::Cos => {
                        let s = g.unary(Op1::Sin, a);
                        g.neg(s)
                    }
                    Op1::Tan => {
                        let one = g.constant(1.0);
                        let sq = g.mul(id, id);
                        g.add(one, sq)
                    }
                    Op1::Tanh => {
                        let one = g.constant(1.0);
                        let sq = g.mul(id, id);
                        g.sub(one, sq)
                    }
                };
                g.mul(local, da)
            }
            Node::Powi(a, n) => {
                let da = self.derive(g, a, v);
                let c = g.constant(f64::from(n));
                let p = g.powi(a, n - 1);
                let local = g.mul(c, p);
                g.mul(local, da)
            }
            Node::Binary(op, a, b) => {
                let da = self.derive(g, a, v);
                let db = self.derive(g, b, v);
                self.binary_rule(g, id, op, a, b, da, db)
            }
        };
        self.memo.insert((id, v), d);
        d
    }

    #[allow(clippy::too_many_arguments)]
    fn binary_rule(&mut self, g: &mut Graph, id: Id, op: Op2, a: Id, b: Id, da: Id, db: Id) -> Id {
        match op {
            Op2::Add => g.add(da, db),
            Op2::Sub => g.sub(da, db),
            Op2::Mul => {
                let l = g.mul(da, b);
                let r = g.mul(a, db);
                g.add(l, r)
            }
            Op2::Div => {
                // d(a/b) = (da - (a/b) db) / b
                let t = g.mul(id, db);
                let num = g.sub(da, t);
                g.div(num, b)
            }
            Op2::Atan2 => {
                // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2), with y = a, x = b
                let l = g.mul(b, da);
                let r = g.mul(a, db);
                let num = g.sub(l, r);
                let aa = g.mul(a, a);
                let bb = g.mul(b, b);
                let den = g.add(aa, bb);
                g.div(num, den)
            }
            Op2::Hypot => {
                let l = g.mul(a, da);
                let r = g.mul(b, db);
                let num = g.add(l, r);
                g.div(num, id)
            }
            Op2::Powf => {
                if g.is_const(db, 0.0) {
                    // d a^b = b a^(b-1) da for an exponent that does not depend on v
                    let one = g.constant(1.0);
                    let bm1 = g.sub(b, one);
                    let p = g.binary(Op2::Powf, a, bm1);
                    let c = g.mul(b, p);
                    g.mul(c, da)
                } else {
                    // d a^b = a^b (db ln a + b da / a)
                    let ln = g.unary(Op1::Ln, a);
                    let l = g.mul(db, ln);
                    let q = g.div(da, a);
                    let r = g.mul(b, q);
                    let s = g.add(l, r);
                    g.mul(id, s)
                }
            }
        }
    }

    /// Jacobian of `outputs` with respect to `vars`, structural zeros dropped.
    pub fn jacobian(&mut self, g: &mut Graph, outputs: &[Id], vars: &[Var]) -> Sparse {
        let mut out = Vec::new();
        for (col, &v) in vars.iter().enumerate() {
            for (row, &f) in outputs.iter().enumerate() {
                let d = self.derive(g, f, v);
                if !g.is_const(d, 0.0) {
                    out.push((row, col, d));
                }
            }
        }
        out
    }

    /// Lower triangle of the Hessian of `sum_i W(i) * outputs[i]` with respect to `vars`,
    /// structural zeros dropped. The weights are symbols, so the result is exact for all weights.
    pub fn weighted_hessian(&mut self, g: &mut Graph, outputs: &[Id], vars: &[Var]) -> Sparse {
        let mut lagrangian = g.constant(0.0);
        for (i, &f) in outputs.iter().enumerate() {
            let w = g.var(Var::W(i));
            let t = g.mul(w, f);
            lagrangian = g.add(lagrangian, t);
        }
        let grad: Vec<Id> = vars
            .iter()
            .map(|&v| self.derive(g, lagrangian, v))
            .collect();
        let mut out = Vec::new();
        for (col, &v) in vars.iter().enumerate() {
            for (row, &gr) in grad.iter().enumerate().skip(col) {
                let d = self.derive(g, gr, v);
                if !g.is_const(d, 0.0) {
                    out.push((row, col, d));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_rule_and_structural_zero() {
        let mut g = Graph::default();
        let x = g.var(Var::X(0));
        let y = g.var(Var::X(1));
        let u = g.var(Var::U(0));
        let f = g.mul(x, y);
        let mut d = Diff::default();
        assert_eq!(d.derive(&mut g, f, Var::X(0)), y);
        let du = d.derive(&mut g, f, Var::U(0));
        assert!(g.is_const(du, 0.0));
        let jac = d.jacobian(&mut g, &[f, u], &[Var::X(0), Var::X(1), Var::U(0)]);
        assert_eq!(jac.len(), 3);
        let hes = d.weighted_hessian(&mut g, &[f], &[Var::X(0), Var::X(1)]);
        assert_eq!(hes.len(), 1);
        assert_eq!((hes[0].0, hes[0].1), (1, 0));
    }
}
