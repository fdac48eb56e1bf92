//! The checked forms of declarations, bounds and safety lines: built by `items`, gathered into a `Model` by
//! `check` and turned into code by `emit`. Kept apart so that those modules depend on this one
//! rather than on each other.

/// A constant or `scale * p[index]` (mirrors `ocp_runtime::Scalar`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scalar {
    /// A literal.
    Const(f64),
    /// `scale * p[index]`.
    Param(usize, f64),
}

/// Safety constraint kinds (mirrors `ocp_runtime::SafetyKind`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafetyKind {
    /// `h >= 0`.
    Distance,
    /// Hard discrete CBF.
    Dcbf(Scalar),
    /// Soft discrete CBF: rate, penalty, `true` for the squared l2 norm.
    SoftDcbf(Scalar, Scalar, bool),
    /// Generalised CBF: rate and degree.
    Gcbf(Scalar, usize),
}

/// One checked safety line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetySpec {
    /// Barrier index.
    pub barrier: usize,
    /// Constraint kind.
    pub kind: SafetyKind,
}

/// A box bound on one state or input component.
pub struct BoundSpec {
    /// Component index.
    pub index: usize,
    /// Lower side.
    pub lower: Option<Scalar>,
    /// Upper side.
    pub upper: Option<Scalar>,
}

/// A declared parameter, as a field of the emitted parameter struct.
pub struct Field {
    /// The name as declared (the field's name).
    pub ident: syn::Ident,
    /// Vector length for `name[n]`, `None` for a scalar.
    pub len: Option<usize>,
    /// The default value of a scalar parameter declared `name = value`.
    pub default: Option<f64>,
}
