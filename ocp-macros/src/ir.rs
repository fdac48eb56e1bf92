//! The symbolic expression DAG.
//!
//! Nodes live in an arena (`Vec<Node>`) and are addressed by [`Id`]. A node's children are always
//! created before it, so arena order is a valid evaluation order. Construction goes through
//! [`Graph`]'s builder methods, which hash-cons (an equal node is stored once, which is common
//! subexpression elimination), fold constants, and apply the algebraic identities
//! `x + 0 = x`, `x - 0 = x`, `0 - x = -x`, `x - x = 0`, `x * 0 = 0`, `x * 1 = x`, `x * -1 = -x`,
//! `x / 1 = x`, `0 / x = 0`, `--x = x`, `x^0 = 1`, `x^1 = x`. The identities are applied
//! symbolically: `x * 0` folds to `0` even though `inf * 0` is `NaN` in floating point.

use std::collections::HashMap;

/// Index of a node in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(pub u32);

/// A leaf reading one input of a stage function (or a Hessian weight).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Var {
    /// State component `x[i]`.
    X(usize),
    /// Input component `u[i]`.
    U(usize),
    /// Global parameter `p[i]`.
    P(usize),
    /// Stage parameter `s[i]`.
    S(usize),
    /// Obstacle value `o[i]`.
    O(usize),
    /// Hessian weight `weights[i]`.
    W(usize),
}

/// Functions of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Op1 {
    Neg,
    Sqrt,
    Exp,
    Ln,
    Sin,
    Cos,
    Tan,
    Tanh,
}

/// Functions of two arguments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Op2 {
    Add,
    Sub,
    Mul,
    Div,
    /// `atan2(y, x)` with `y` first, as `f64::atan2`.
    Atan2,
    Hypot,
    Powf,
}

/// One node of the DAG.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A literal, stored as its bit pattern (always finite, `-0.0` normalised to `0.0`).
    Const(u64),
    /// A leaf.
    Var(Var),
    /// A unary function.
    Unary(Op1, Id),
    /// A binary function.
    Binary(Op2, Id, Id),
    /// `a.powi(n)`.
    Powi(Id, i32),
}

/// The arena of nodes with its hash-consing table.
#[derive(Default)]
pub struct Graph {
    nodes: Vec<Node>,
    table: HashMap<Node, Id>,
}

impl Graph {
    /// The node behind an id.
    pub fn node(&self, id: Id) -> Node {
        self.nodes[id.0 as usize]
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// The nodes `roots` depend on, themselves included, in arena (evaluation) order: every
    /// operand comes before the nodes that read it.
    pub fn reachable(&self, roots: impl IntoIterator<Item = Id>) -> Vec<Id> {
        let mut need = vec![false; self.len()];
        let mut stack: Vec<Id> = roots.into_iter().collect();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut need[id.0 as usize], true) {
                continue;
            }
            match self.node(id) {
                Node::Unary(_, a) | Node::Powi(a, _) => stack.push(a),
                Node::Binary(_, a, b) => stack.extend([a, b]),
                Node::Const(_) | Node::Var(_) => {}
            }
        }
        (0..self.len())
            .filter(|&i| need[i])
            .map(|i| Id(i as u32))
            .collect()
    }

    /// The literal value of a node, if it is a constant.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    /// Whether a node is the literal `v`.
    pub fn is_const(&self, id: Id, v: f64) -> bool {
        self.as_const(id) == Some(v)
    }

    fn intern(&mut self, n: Node) -> Id {
        if let Some(&id) = self.table.get(&n) {
            return id;
        }
        let id = Id(self.nodes.len() as u32);
        self.nodes.push(n);
        self.table.insert(n, id);
        id
    }

    /// A literal. Non-finite values are not representable and yield `None`.
    pub fn try_constant(&mut self, v: f64) -> Option<Id> {
        if !v.is_finite() {
            return None;
        }
        let v = if v == 0.0 { 0.0 } else { v };
        Some(self.intern(Node::Const(v.to_bits())))
    }

    /// A finite literal (`0` for a non-finite value, which callers never pass).
    pub fn constant(&mut self, v: f64) -> Id {
        match self.try_constant(v) {
            Some(id) => id,
            None => self.intern(Node::Const(0)),
        }
    }

    /// A leaf.
    pub fn var(&mut self, v: Var) -> Id {
        self.intern(Node::Var(v))
    }

    /// A unary function with folding.
    pub fn unary(&mut self, op: Op1, a: Id) -> Id {
        if let Some(x) = self.as_const(a) {
            if let Some(id) = self.try_constant(eval1(op, x)) {
                return id;
            }
        }
        if op == Op1::Neg {
            if let Node::Unary(Op1::Neg, inner) = self.node(a) {
                return inner;
            }
        }
        self.intern(Node::Unary(op, a))
    }

    /// A binary function with folding and identities.
    pub fn binary(&mut self, op: Op2, a: Id, b: Id) -> Id {
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            if let Some(id) = self.try_constant(eval2(op, x, y)) {
                return id;
            }
        }
        match op {
            Op2::Add => {
                if self.is_const(a, 0.0) {
                    return b;
                }
                if self.is_const(b, 0.0) {
                    return a;
                }
            }
            Op2::Sub => {
                if self.is_const(b, 0.0) {
                    return a;
                }
                if self.is_const(a, 0.0) {
                    return self.unary(Op1::Neg, b);
                }
                if a == b {
                    return self.constant(0.0);
                }
            }
            Op2::Mul => {
                if self.is_const(a, 0.0) || self.is_const(b, 0.0) {
                    return self.constant(0.0);
                }
                if self.is_const(a, 1.0) {
                    return b;
                }
                if self.is_const(b, 1.0) {
                    return a;
                }
                if self.is_const(a, -1.0) {
                    return self.unary(Op1::Neg, b);
                }
                if self.is_const(b, -1.0) {
                    return self.unary(Op1::Neg, a);
                }
            }
            Op2::Div => {
                if self.is_const(b, 1.0) {
                    return a;
                }
                if self.is_const(a, 0.0) {
                    return self.constant(0.0);
                }
            }
            Op2::Atan2 | Op2::Hypot | Op2::Powf => {}
        }
        // Commutative operations are stored with ordered operands so `a*b` and `b*a` coincide.
        let (a, b) = match op {
            Op2::Add | Op2::Mul | Op2::Hypot if b < a => (b, a),
            _ => (a, b),
        };
        self.intern(Node::Binary(op, a, b))
    }

    /// `a.powi(n)` with folding.
    pub fn powi(&mut self, a: Id, n: i32) -> Id {
        if n == 0 {
            return self.constant(1.0);
        }
        if n == 1 {
            return a;
        }
        if let Some(x) = self.as_const(a) {
            if let Some(id) = self.try_constant(x.powi(n)) {
                return id;
            }
        }
        self.intern(Node::Powi(a, n))
    }

    /// `a + b`.
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        self.binary(Op2::Add, a, b)
    }
    /// `a - b`.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        self.binary(Op2::Sub, a, b)
    }
    /// `a * b`.
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        self.binary(Op2::Mul, a, b)
    }
    /// `a / b`.
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        self.binary(Op2::Div, a, b)
    }
    /// `-a`.
    pub fn neg(&mut self, a: Id) -> Id {
        self.unary(Op1::Neg, a)
    }
}

/// Floating-point value of a unary function (used for folding).
pub fn eval1(op: Op1, x: f64) -> f64 {
    match op {
        Op1::Neg => -x,
        Op1::Sqrt => x.sqrt(),
        Op1::Exp => x.exp(),
        Op1::Ln => x.ln(),
        Op1::Sin => x.sin(),
        Op1::Cos => x.cos(),
        Op1::Tan => x.tan(),
        Op1::Tanh => x.tanh(),
    }
}

/// Floating-point value of a binary function (used for folding).
pub fn eval2(op: Op2, x: f64, y: f64) -> f64 {
    match op {
        Op2::Add => x + y,
        Op2::Sub => x - y,
        Op2::Mul => x * y,
        Op2::Div => x / y,
        Op2::Atan2 => x.atan2(y),
        Op2::Hypot => x.hypot(y),
        Op2::Powf => x.powf(y),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_and_identities() {
        let mut g = Graph::default();
        let x = g.var(Var::X(0));
        let y = g.var(Var::X(1));
        let a = g.mul(x, y);
        let b = g.mul(y, x);
        assert_eq!(a, b);
        let zero = g.constant(0.0);
        let one = g.constant(1.0);
        assert_eq!(g.mul(a, zero), zero);
        assert_eq!(g.mul(one, a), a);
        assert_eq!(g.add(a, zero), a);
        assert_eq!(g.sub(a, a), zero);
        let na = g.neg(a);
        assert_eq!(g.neg(na), a);
        let two = g.constant(2.0);
        let three = g.constant(3.0);
        let six = g.mul(two, three);
        assert_eq!(g.as_const(six), Some(6.0));
    }
}
