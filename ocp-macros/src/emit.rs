//! Code generation: the struct, its `OcpModel` impl with static layout and patterns, and
//! straight-line evaluation code (`let tN = ...;` for exactly the nodes an output needs).

use crate::check::Model;
use crate::checked::{BoundSpec, SafetyKind, Scalar};
use crate::diff::Sparse;
use crate::ir::{Graph, Id, Node, Op1, Op2, Var};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

/// One stage function with its symbolic outputs and derivatives.
struct Func {
    variant: TokenStream,
    name: String,
    outputs: Vec<Id>,
    jac: Sparse,
    hes: Sparse,
}

/// A float literal with its sign as a separate token (a literal cannot be negative).
pub fn lit_f64(v: f64) -> TokenStream {
    let l = Literal::f64_suffixed(v.abs());
    if v < 0.0 {
        quote!(-#l)
    } else {
        quote!(#l)
    }
}

fn atom(g: &Graph, id: Id) -> TokenStream {
    match g.node(id) {
        Node::Const(b) => lit_f64(f64::from_bits(b)),
        Node::Var(v) => {
            let name = var_ident(v);
            quote!(#name)
        }
        _ => {
            let t = format_ident!("t{}", id.0);
            quote!(#t)
        }
    }
}

fn var_ident(v: Var) -> proc_macro2::Ident {
    match v {
        Var::X(i) => format_ident!("x{}", i),
        Var::U(i) => format_ident!("u{}", i),
        Var::P(i) => format_ident!("p{}", i),
        Var::S(i) => format_ident!("s{}", i),
        Var::O(i) => format_ident!("o{}", i),
        Var::W(i) => format_ident!("w{}", i),
    }
}

fn var_read(v: Var) -> TokenStream {
    let i = Literal::usize_unsuffixed(match v {
        Var::X(i) | Var::U(i) | Var::P(i) | Var::S(i) | Var::O(i) | Var::W(i) => i,
    });
    match v {
        Var::X(_) => quote!(a.x[#i]),
        Var::U(_) => quote!(a.u[#i]),
        Var::P(_) => quote!(a.p[#i]),
        Var::S(_) => quote!(a.s[#i]),
        Var::O(_) => quote!(a.o[#i]),
        Var::W(_) => quote!(weights[#i]),
    }
}

/// Straight-line code computing `targets` (an output slot expression and a node each).
fn straight(g: &Graph, targets: &[(TokenStream, Id)]) -> TokenStream {
    let mut body = TokenStream::new();
    for id in g.reachable(targets.iter().map(|t| t.1)) {
        let t = atom(g, id);
        let rhs = match g.node(id) {
            Node::Const(_) => continue,
            Node::Var(v) => var_read(v),
            Node::Powi(a, n) => {
                let a = atom(g, a);
                quote!(f64::powi(#a, #n))
            }
            Node::Unary(op, a) => {
                let a = atom(g, a);
                match op {
                    Op1::Neg => quote!(-#a),
                    Op1::Sqrt => quote!(f64::sqrt(#a)),
                    Op1::Exp => quote!(f64::exp(#a)),
                    Op1::Ln => quote!(f64::ln(#a)),
                    Op1::Sin => quote!(f64::sin(#a)),
                    Op1::Cos => quote!(f64::cos(#a)),
                    Op1::Tan => quote!(f64::tan(#a)),
                    Op1::Tanh => quote!(f64::tanh(#a)),
                }
            }
            Node::Binary(op, a, b) => {
                let (a, b) = (atom(g, a), atom(g, b));
                match op {
                    Op2::Add => quote!(#a + #b),
                    Op2::Sub => quote!(#a - #b),
                    Op2::Mul => quote!(#a * #b),
                    Op2::Div => quote!(#a / #b),
                    Op2::Atan2 => quote!(f64::atan2(#a, #b)),
                    Op2::Hypot => quote!(f64::hypot(#a, #b)),
                    Op2::Powf => quote!(f64::powf(#a, #b)),
                }
            }
        };
        body.extend(quote!(let #t: f64 = #rhs;));
    }
    for (slot, id) in targets {
        let v = atom(g, *id);
        body.extend(quote!(#slot = #v;));
    }
    body
}

fn slots(name: &str, ids: impl Iterator<Item = Id>) -> Vec<(TokenStream, Id)> {
    let out = format_ident!("{}", name);
    ids.enumerate()
        .map(|(k, id)| {
            let k = Literal::usize_unsuffixed(k);
            (quote!(#out[#k]), id)
        })
        .collect()
}

fn pattern(nrows: usize, ncols: usize, sp: &Sparse) -> TokenStream {
    let rows = sp.iter().map(|e| e.0);
    let cols = sp.iter().map(|e| e.1);
    quote!(::ocp::__private::Pattern {
        nrows: #nrows, ncols: #ncols, rows: &[#(#rows),*], cols: &[#(#cols),*],
    })
}

fn scalar(s: Scalar) -> TokenStream {
    match s {
        Scalar::Const(v) => {
            let v = lit_f64(v);
            quote!(::ocp::__private::Scalar::Const(#v))
        }
        Scalar::Param(index, scale) => {
            let scale = lit_f64(scale);
            quote!(::ocp::__private::Scalar::Param { index: #index, scale: #scale })
        }
    }
}

fn bounds(list: &[BoundSpec]) -> TokenStream {
    let items = list.iter().map(|b| {
        let index = b.index;
        let lo = b
            .lower
            .map(scalar)
            .map_or(quote!(None), |s| quote!(Some(#s)));
        let hi = b
            .upper
            .map(scalar)
            .map_or(quote!(None), |s| quote!(Some(#s)));
        quote!(::ocp::__private::Bound { index: #index, lower: #lo, upper: #hi })
    });
    quote!(&[#(#items),*])
}

fn layout(m: &Model) -> TokenStream {
    let name = m.header.name.to_string();
    let horizon = m.horizon;
    let (states, inputs, params) = (&m.states, &m.inputs, &m.params);
    let (stage_params, fields, obstacles) = (&m.stage_params, &m.obstacle_fields, m.obstacles);
    let ib = bounds(&m.input_bounds);
    let sb = bounds(&m.state_bounds);
    let barriers = m.barriers.iter().map(|b| &b.0);
    let degrees = &m.degrees;
    let (path_rows, state_path_rows) = &m.path_text;
    let safety = m.safety.iter().map(|s| {
        let barrier = s.barrier;
        let kind = match s.kind {
            SafetyKind::Distance => quote!(Distance),
            SafetyKind::Dcbf(g) => {
                let g = scalar(g);
                quote!(Dcbf { gamma: #g })
            }
            SafetyKind::SoftDcbf(g, p, l2) => {
                let (g, p) = (scalar(g), scalar(p));
                let norm = if l2 { quote!(SquaredL2) } else { quote!(L1) };
                quote!(SoftDcbf { gamma: #g, penalty: #p, norm: ::ocp::__private::SlackNorm::#norm })
            }
            SafetyKind::Gcbf(e, degree) => {
                let e = scalar(e);
                quote!(Gcbf { eta: #e, degree: #degree })
            }
        };
        quote!(::ocp::__private::Safety { barrier: #barrier, kind: ::ocp::__private::SafetyKind::#kind })
    });
    quote!(::ocp::__private::ModelLayout {
        name: #name,
        horizon: #horizon,
        states: &[#(#states),*],
        inputs: &[#(#inputs),*],
        params: &[#(#params),*],
        stage_params: &[#(#stage_params),*],
        obstacles: #obstacles,
        obstacle_fields: &[#(#fields),*],
        input_bounds: #ib,
        state_bounds: #sb,
        barriers: &[#(#barriers),*],
        barrier_degrees: &[#(#degrees),*],
        safety: &[#(#safety),*],
        path_rows: &[#(#path_rows),*],
        state_path_rows: &[#(#state_path_rows),*],
    })
}

fn functions(m: &mut Model) -> Vec<Func> {
    let nx = m.states.len();
    let nu = m.inputs.len();
    let vars: Vec<Var> = (0..nx).map(Var::X).chain((0..nu).map(Var::U)).collect();
    let mut list: Vec<(TokenStream, String, Vec<Id>)> = vec![
        (quote!(Dynamics), "dynamics".into(), m.dynamics.clone()),
        (quote!(StageCost), "stage_cost".into(), vec![m.stage_cost]),
        (
            quote!(TerminalCost),
            "terminal_cost".into(),
            vec![m.terminal_cost],
        ),
        (quote!(Path), "path".into(), m.path.clone()),
        (quote!(StatePath), "state_path".into(), m.state_path.clone()),
    ];
    for (b, (name, h)) in m.barriers.iter().enumerate() {
        list.push((quote!(Barrier(#b)), name.clone(), vec![*h]));
    }
    list.into_iter()
        .map(|(variant, name, outputs)| {
            let jac = m.diff.jacobian(&mut m.graph, &outputs, &vars);
            let hes = m.diff.weighted_hessian(&mut m.graph, &outputs, &vars);
            Func {
                variant,
                name,
                outputs,
                jac,
                hes,
            }
        })
        .collect()
}

fn consts(m: &Model) -> TokenStream {
    let mut out = TokenStream::new();
    let mut seen: Vec<String> = Vec::new();
    let mut push = |out: &mut TokenStream, name: String, value: usize, doc: String| {
        // Raw identifiers (`r#type`) have no plain constant name; they get none.
        if seen.contains(&name) || name.contains('#') {
            return;
        }
        let id = format_ident!("{}", name);
        out.extend(quote!(#[doc = #doc] pub const #id: usize = #value;));
        seen.push(name);
    };
    let dims = [
        ("NX", m.states.len(), "State dimension."),
        ("NU", m.inputs.len(), "Input dimension."),
        ("NP", m.params.len(), "Global parameter count."),
        ("NS", m.stage_params.len(), "Per-stage parameter count."),
        (
            "NO",
            m.obstacle_fields.len(),
            "Values per obstacle per stage.",
        ),
        ("HORIZON", m.horizon, "Horizon `N`."),
        ("OBSTACLES", m.obstacles, "Number of obstacles `M`."),
    ];
    for (n, v, d) in dims {
        push(&mut out, n.into(), v, d.into());
    }
    let groups: [(&str, Vec<(String, usize)>); 4] = [
        ("STATE", m.states.iter().cloned().zip(0..).collect()),
        ("INPUT", m.inputs.iter().cloned().zip(0..).collect()),
        ("PARAM", m.param_decls.clone()),
        ("STAGE_PARAM", m.stage_param_decls.clone()),
    ];
    for (prefix, items) in groups {
        for (name, index) in items {
            let c = format!("{prefix}_{}", name.to_uppercase());
            let doc = format!("Index of `{name}` (its first element for a vector).");
            push(&mut out, c, index, doc);
        }
    }
    out
}

/// The full output for a valid model.
pub fn emit(m: &mut Model) -> TokenStream {
    let funcs = functions(m);
    let g = &m.graph;
    let infos = funcs.iter().map(|f| {
        let (name, outputs) = (&f.name, f.outputs.len());
        let n = m.states.len() + m.inputs.len();
        let jp = pattern(outputs, n, &f.jac);
        let hp = pattern(n, n, &f.hes);
        quote!(::ocp::__private::FnInfo { name: #name, outputs: #outputs, jacobian: #jp, hessian: #hp })
    });
    let infos: Vec<TokenStream> = infos.collect();
    let count = funcs.len();
    let arm = |f: &Func, body: TokenStream| {
        let v = &f.variant;
        quote!(::ocp::__private::StageFn::#v => { #body })
    };
    let value = funcs
        .iter()
        .map(|f| arm(f, straight(g, &slots("out", f.outputs.iter().copied()))));
    let jac = funcs
        .iter()
        .map(|f| arm(f, straight(g, &slots("out", f.jac.iter().map(|e| e.2)))));
    let vj = funcs.iter().map(|f| {
        let mut t = slots("val", f.outputs.iter().copied());
        t.extend(slots("jac", f.jac.iter().map(|e| e.2)));
        arm(f, straight(g, &t))
    });
    let hes = funcs
        .iter()
        .map(|f| arm(f, straight(g, &slots("out", f.hes.iter().map(|e| e.2)))));
    let index = funcs.iter().enumerate().map(|(k, f)| {
        let v = &f.variant;
        quote!(::ocp::__private::StageFn::#v => &INFOS[#k])
    });
    let layout = layout(m);
    let consts = consts(m);
    let h = &m.header;
    let (attrs, vis, name) = (&h.attrs, &h.vis, &h.name);
    let n = m.states.len() + m.inputs.len();
    let values = crate::values::emit(m);
    let spec_json = crate::export::json(m);
    quote! {
        #(#attrs)*
        #[derive(Clone, Copy, Debug, Default)]
        #vis struct #name;

        impl #name {
            #consts
            /// The spec's portable description: layout and expression DAGs (schema v1 of
            /// `codegen/README.md`).
            pub const SPEC_JSON: &'static str = #spec_json;
        }

        #values

        #[allow(unused_variables, clippy::all)]
        impl ::ocp::__private::OcpModel for #name {
            fn layout(&self) -> &'static ::ocp::__private::ModelLayout {
                static LAYOUT: ::ocp::__private::ModelLayout = #layout;
                &LAYOUT
            }
            fn info(&self, f: ::ocp::__private::StageFn) -> &'static ::ocp::__private::FnInfo {
                static INFOS: [::ocp::__private::FnInfo; #count] = [#(#infos),*];
                static EMPTY: ::ocp::__private::FnInfo = ::ocp::__private::FnInfo {
                    name: "",
                    outputs: 0,
                    jacobian: ::ocp::__private::Pattern { nrows: 0, ncols: #n, rows: &[], cols: &[] },
                    hessian: ::ocp::__private::Pattern { nrows: #n, ncols: #n, rows: &[], cols: &[] },
                };
                match f {
                    #(#index,)*
                    _ => &EMPTY,
                }
            }
            fn value(&self, f: ::ocp::__private::StageFn, a: &::ocp::__private::StageArgs<'_>, out: &mut [f64]) {
                match f { #(#value)* _ => {} }
            }
            fn jacobian(&self, f: ::ocp::__private::StageFn, a: &::ocp::__private::StageArgs<'_>, out: &mut [f64]) {
                match f { #(#jac)* _ => {} }
            }
            fn value_jacobian(&self, f: ::ocp::__private::StageFn, a: &::ocp::__private::StageArgs<'_>, val: &mut [f64], jac: &mut [f64]) {
                match f { #(#vj)* _ => {} }
            }
            fn hessian(&self, f: ::ocp::__private::StageFn, a: &::ocp::__private::StageArgs<'_>, weights: &[f64], out: &mut [f64]) {
                match f { #(#hes)* _ => {} }
            }
            fn spec_json(&self) -> ::core::option::Option<&'static str> {
                ::core::option::Option::Some(Self::SPEC_JSON)
            }
        }
    }
}

/// The output after errors: the struct (so later uses resolve), a stub impl, and the errors.
pub fn fallback(header: Option<&crate::parse::Header>, err: syn::Error) -> TokenStream {
    let errors = err.to_compile_error();
    let Some(h) = header else { return errors };
    let (attrs, vis, name) = (&h.attrs, &h.vis, &h.name);
    quote! {
        #(#attrs)*
        #[derive(Clone, Copy, Debug, Default)]
        #vis struct #name;
        impl ::ocp::__private::OcpModel for #name {
            fn layout(&self) -> &'static ::ocp::__private::ModelLayout { ::core::unreachable!() }
            fn info(&self, _: ::ocp::__private::StageFn) -> &'static ::ocp::__private::FnInfo { ::core::unreachable!() }
            fn value(&self, _: ::ocp::__private::StageFn, _: &::ocp::__private::StageArgs<'_>, _: &mut [f64]) {}
            fn jacobian(&self, _: ::ocp::__private::StageFn, _: &::ocp::__private::StageArgs<'_>, _: &mut [f64]) {}
            fn hessian(&self, _: ::ocp::__private::StageFn, _: &::ocp::__private::StageArgs<'_>, _: &[f64], _: &mut [f64]) {}
        }
        #errors
    }
}
