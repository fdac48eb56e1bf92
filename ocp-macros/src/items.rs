//! Checks of the non-expression items: scalars in bounds and safety lines, bounds, safety lines.

use crate::checked::{BoundSpec, SafetyKind, SafetySpec, Scalar};
use crate::ctxt::Ctxt;
use crate::keyword::{Key, Keyword};
use crate::lower::{number, Sym, Symbols, FUNCTIONS};
use crate::names::{constant, did_you_mean, path_message, CONSTANTS};
use syn::{BinOp, Expr, Ident, Lit, RangeLimits, UnOp};

const SCALAR_FORMS: &str = "expected a constant, or a scalar parameter scaled by a constant \
     (such as `1.5`, `-PI`, `a_max`, `-a_max`, `0.5 * a_max`, `a_max * 0.5`, `a_max / 2.0`)";

const DEFAULT_FORMS: &str = "a default must be a constant: number literals and the built-in \
     constants combined with `+ - * /` (such as `0.2`, `-1.5`, `PI / 4.0`)";

fn param_index(syms: &Symbols, e: &Expr) -> Option<usize> {
    match e {
        Expr::Path(p) => match syms.get(&p.path.get_ident()?.to_string())? {
            Sym::Param(i, None) => Some(*i),
            _ => None,
        },
        Expr::Index(ix) => {
            let Expr::Path(p) = &*ix.expr else {
                return None;
            };
            let Sym::Param(base, Some(n)) = syms.get(&p.path.get_ident()?.to_string())? else {
                return None;
            };
            let Expr::Lit(syn::ExprLit {
                lit: Lit::Int(k), ..
            }) = &*ix.index
            else {
                return None;
            };
            let k: usize = k.base10_parse().ok()?;
            (k < *n).then_some(base + k)
        }
        _ => None,
    }
}

fn ident_text(path: &syn::Path) -> Option<String> {
    path.get_ident().map(|i| i.to_string())
}

/// The value of a bound side or rate: constant arithmetic (`+ - * /` on literals and built-in
/// constants) and one parameter scaled by a constant, in either order.
fn scalar_form(syms: &Symbols, e: &Expr) -> Option<Scalar> {
    match e {
        Expr::Lit(l) => number(&l.lit).filter(|v| v.is_finite()).map(Scalar::Const),
        Expr::Paren(p) => scalar_form(syms, &p.expr),
        Expr::Group(g) => scalar_form(syms, &g.expr),
        Expr::Path(p) if !syms.contains_key(&ident_text(&p.path)?) => {
            constant(&ident_text(&p.path)?).map(Scalar::Const)
        }
        Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => match scalar_form(syms, &u.expr)? {
            Scalar::Const(v) => Some(Scalar::Const(-v)),
            Scalar::Param(i, s) => Some(Scalar::Param(i, -s)),
        },
        Expr::Binary(b) => combine(
            &b.op,
            scalar_form(syms, &b.left)?,
            scalar_form(syms, &b.right)?,
        ),
        _ => param_index(syms, e).map(|i| Scalar::Param(i, 1.0)),
    }
}

/// `l op r` when the result is still a constant or a scaled parameter, with a finite value
/// (a division by zero has none).
fn combine(op: &BinOp, l: Scalar, r: Scalar) -> Option<Scalar> {
    use Scalar::{Const, Param};
    let s = match (op, l, r) {
        (BinOp::Add(_), Const(a), Const(b)) => Const(a + b),
        (BinOp::Sub(_), Const(a), Const(b)) => Const(a - b),
        (BinOp::Mul(_), Const(a), Const(b)) => Const(a * b),
        (BinOp::Mul(_), Const(c), Param(i, s)) | (BinOp::Mul(_), Param(i, s), Const(c)) => {
            Param(i, c * s)
        }
        (BinOp::Div(_), Const(a), Const(b)) if b != 0.0 => Const(a / b),
        (BinOp::Div(_), Param(i, s), Const(c)) if c != 0.0 => Param(i, s / c),
        _ => return None,
    };
    let value = match s {
        Const(v) | Param(_, v) => v,
    };
    value.is_finite().then_some(s)
}

/// The default value of a parameter: constant arithmetic on literals and built-in constants,
/// finite (a declared name, parameter or not, is not a constant).
pub fn default_value(cx: &Ctxt, e: &Expr) -> Option<f64> {
    match scalar_form(&Symbols::new(), e) {
        Some(Scalar::Const(v)) => Some(v),
        _ => cx.none(e, DEFAULT_FORMS),
    }
}

/// A bound or rate value. When `e` has none of the accepted forms, the names it reads that are
/// unknown (with a suggestion) or not parameters are reported; otherwise the accepted forms.
pub fn scalar(cx: &Ctxt, syms: &Symbols, e: &Expr) -> Option<Scalar> {
    let s = scalar_form(syms, e);
    if s.is_none() {
        let mut paths = Vec::new();
        paths_read(e, &mut paths);
        let mut reported = false;
        for path in paths {
            reported |= match path.get_ident() {
                Some(id) => report_non_parameter(cx, syms, id),
                None => {
                    let msg = path_message(path, FUNCTIONS);
                    cx.error_once(msg.clone(), path, msg);
                    true
                }
            };
        }
        if !reported {
            cx.error(e, SCALAR_FORMS);
        }
    }
    s
}

/// The names and paths an expression reads, in source order (called functions are not read).
fn paths_read<'e>(e: &'e Expr, out: &mut Vec<&'e syn::Path>) {
    match e {
        Expr::Path(p) => out.push(&p.path),
        Expr::Paren(p) => paths_read(&p.expr, out),
        Expr::Group(g) => paths_read(&g.expr, out),
        Expr::Unary(u) => paths_read(&u.expr, out),
        Expr::Index(ix) => paths_read(&ix.expr, out),
        Expr::Binary(b) => {
            paths_read(&b.left, out);
            paths_read(&b.right, out);
        }
        Expr::MethodCall(m) => {
            paths_read(&m.receiver, out);
            m.args.iter().for_each(|a| paths_read(a, out));
        }
        Expr::Call(c) => c.args.iter().for_each(|a| paths_read(a, out)),
        _ => {}
    }
}

/// Reports `id` if it cannot appear in a bound side or rate: it is unknown (with the closest
/// parameter or constant as a suggestion) or declared as something other than a parameter.
/// Returns whether it reported.
fn report_non_parameter(cx: &Ctxt, syms: &Symbols, id: &Ident) -> bool {
    let text = id.to_string();
    let kind = match syms.get(&text) {
        None if constant(&text).is_some() => return false,
        None => {
            let params = syms
                .iter()
                .filter(|(_, s)| matches!(s, Sym::Param(..)))
                .map(|(n, _)| n.as_str());
            let hint = did_you_mean(&text, params.chain(CONSTANTS.iter().map(|c| c.0)));
            cx.unknown_name(id, &hint);
            return true;
        }
        Some(Sym::Param(..)) => return false,
        Some(Sym::State(_)) => "a state",
        Some(Sym::Input(_)) => "an input",
        Some(Sym::StageParam(..)) => "a stage parameter",
        Some(Sym::Obstacle(_)) => "an obstacle field",
    };
    let msg = format!(
        "`{text}` is {kind}; a bound side or rate may read only global parameters and constants"
    );
    cx.error_once(msg.clone(), id, msg);
    true
}

/// The declared names a bound may target: states and inputs.
fn bounded_names(syms: &Symbols) -> impl Iterator<Item = &str> {
    syms.iter()
        .filter(|(_, s)| matches!(s, Sym::State(_) | Sym::Input(_)))
        .map(|(n, _)| n.as_str())
}

/// One `name: lo..=hi` item; `true` for an input bound.
pub fn bound(cx: &Ctxt, syms: &Symbols, name: &Ident, e: &Expr) -> Option<(bool, BoundSpec)> {
    let target = match syms.get(&name.to_string()) {
        Some(Sym::State(i)) => Some((false, *i)),
        Some(Sym::Input(i)) => Some((true, *i)),
        Some(_) => {
            cx.error(
                name,
                format!("`{name}` is not a state or an input; only those can be bounded"),
            );
            None
        }
        None => {
            let hint = did_you_mean(&name.to_string(), bounded_names(syms));
            cx.unknown_name(name, &hint);
            None
        }
    };
    let Expr::Range(r) = e else {
        cx.error(e, "expected a range such as `lo..=hi`, `lo..` or `..=hi`");
        return None;
    };
    if matches!(r.limits, RangeLimits::HalfOpen(_)) && r.end.is_some() {
        cx.error(e, "use `..=` for an upper bound (bounds are inclusive)");
        return None;
    }
    let lower = r.start.as_ref().map(|s| scalar(cx, syms, s));
    let upper = r.end.as_ref().map(|s| scalar(cx, syms, s));
    let (is_input, index) = target?;
    Some((
        is_input,
        BoundSpec {
            index,
            lower: match lower {
                Some(v) => Some(v?),
                None => None,
            },
            upper: match upper {
                Some(v) => Some(v?),
                None => None,
            },
        },
    ))
}

/// One safety line such as `soft_dcbf(h, gamma, alpha, norm = l2sq)`: its keyword, arguments
/// and the span of its parentheses.
pub fn safety(
    cx: &Ctxt,
    syms: &Symbols,
    (key, args, parens): (&Key, &[Expr], proc_macro2::Span),
    barriers: &[&str],
    degrees: &[usize],
    horizon: usize,
) -> Option<SafetySpec> {
    let kind = key.kind;
    let (positional, named, usage) = match kind {
        Keyword::Distance => (1, None, "distance(barrier)"),
        Keyword::Dcbf => (2, None, "dcbf(barrier, gamma)"),
        Keyword::SoftDcbf => (
            3,
            Some("norm"),
            "soft_dcbf(barrier, gamma, alpha[, norm = l1 | l2sq])",
        ),
        _ => (2, Some("degree"), "gcbf(barrier, eta[, degree = d])"),
    };
    // `key` followed by a token spanning the parentheses: errors cover the whole line.
    let mut group = proc_macro2::Group::new(
        proc_macro2::Delimiter::Parenthesis,
        proc_macro2::TokenStream::new(),
    );
    group.set_span(parens);
    let whole = quote::quote!(#key #group);
    let pos: Vec<&Expr> = args
        .iter()
        .filter(|a| !matches!(a, Expr::Assign(_)))
        .collect();
    let opts: Vec<&syn::ExprAssign> = args
        .iter()
        .filter_map(|a| match a {
            Expr::Assign(x) => Some(x),
            _ => None,
        })
        .collect();
    if pos.len() != positional || opts.len() > usize::from(named.is_some()) {
        cx.error(
            whole,
            format!("wrong number of arguments: expected `{usage}`"),
        );
        return None;
    }
    let barrier = match pos[0] {
        Expr::Path(p) => p
            .path
            .get_ident()
            .and_then(|id| barriers.iter().position(|b| id == b)),
        _ => None,
    };
    let Some(barrier) = barrier else {
        let e = pos[0];
        let text = quote::quote!(#e).to_string();
        let hint = did_you_mean(&text, barriers.iter().copied());
        cx.error(e, format!("unknown barrier `{text}`{hint}"));
        return None;
    };
    let rates: Vec<Option<Scalar>> = pos[1..].iter().map(|e| scalar(cx, syms, e)).collect();
    let mut l2 = false;
    let mut degree = degrees.get(barrier).copied().unwrap_or(1);
    for o in &opts {
        let key_ok = matches!(&*o.left, Expr::Path(p) if named.is_some_and(|n| p.path.is_ident(n)));
        if !key_ok {
            cx.error(&o.left, format!("unexpected option: expected `{usage}`"));
            return None;
        }
        match (named, &*o.right) {
            (Some("norm"), Expr::Path(p)) if p.path.is_ident("l1") => l2 = false,
            (Some("norm"), Expr::Path(p)) if p.path.is_ident("l2sq") => l2 = true,
            (Some("norm"), r) => {
                cx.error(r, "expected `l1` or `l2sq`");
                return None;
            }
            (_, r) => match crate::lower::int_literal(r) {
                Some(d) if d >= 1 => degree = d as usize,
                _ => {
                    cx.error(r, "the degree must be an integer literal >= 1");
                    return None;
                }
            },
        }
    }
    if kind == Keyword::Gcbf && degree > horizon {
        cx.error(
            whole,
            format!("relative degree {degree} exceeds the horizon {horizon}"),
        );
        return None;
    }
    let r: Vec<Scalar> = rates.into_iter().collect::<Option<_>>()?;
    let kind = match kind {
        Keyword::Distance => SafetyKind::Distance,
        Keyword::Dcbf => SafetyKind::Dcbf(r[0]),
        Keyword::SoftDcbf => SafetyKind::SoftDcbf(r[0], r[1], l2),
        _ => SafetyKind::Gcbf(r[0], degree),
    };
    Some(SafetySpec { barrier, kind })
}
