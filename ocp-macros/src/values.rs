//! The named-value structs emitted next to a model: `<Name>Params`, `<Name>StageParams` and
//! `<Name>Obstacle`, each with one field per declared value and an `apply` that writes it into
//! an `OcpSolver` of the model in the layout's order.

use crate::check::Model;
use crate::checked::Field;
use crate::emit::lit_f64;
use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};

/// The struct's field type: `f64`, or `[f64; K]` for a vector.
fn field_type(f: &Field) -> TokenStream {
    match f.len {
        None => quote!(f64),
        Some(n) => quote!([f64; #n]),
    }
}

/// The field's values in layout order: `self.dt`, or `self.goal[0], self.goal[1], ..`.
fn flattened(f: &Field) -> Vec<TokenStream> {
    let id = &f.ident;
    match f.len {
        None => vec![quote!(self.#id)],
        Some(n) => (0..n)
            .map(|k| {
                let k = Literal::usize_unsuffixed(k);
                quote!(self.#id[#k])
            })
            .collect(),
    }
}

fn field_doc(f: &Field) -> String {
    let name = f.ident.to_string();
    let name = name.trim_start_matches("r#");
    match (f.len, f.default) {
        (Some(n), _) => format!("`{name}[0..{n}]`."),
        (None, Some(v)) => format!("`{name}`, default `{v:?}`."),
        (None, None) => format!("`{name}`."),
    }
}

/// The struct declaration and its `to_array`, without `apply`.
fn named_struct(m: &Model, ty: &Ident, doc: String, fields: &[Field]) -> TokenStream {
    let vis = &m.header.vis;
    let names = fields.iter().map(|f| &f.ident);
    let types = fields.iter().map(field_type);
    let docs = fields.iter().map(field_doc);
    let values: Vec<TokenStream> = fields.iter().flat_map(flattened).collect();
    let len = values.len();
    let default = fields.iter().all(|f| f.default.is_some()).then(|| {
        let names = fields.iter().map(|f| &f.ident);
        let values = fields
            .iter()
            .map(|f| lit_f64(f.default.unwrap_or_default()));
        // A default such as `PI / 4.0` is emitted as its value, which clippy would take for an
        // approximation of the constant.
        quote! {
            #[allow(clippy::approx_constant)]
            impl ::core::default::Default for #ty {
                /// Every field at the default declared in the spec.
                fn default() -> Self {
                    #ty { #(#names: #values),* }
                }
            }
        }
    });
    quote! {
        #[doc = #doc]
        #[derive(Clone, Copy, Debug, PartialEq)]
        #vis struct #ty {
            #(#[doc = #docs] pub #names: #types,)*
        }

        impl #ty {
            /// The values in the order of the layout (vectors flattened element by element).
            pub fn to_array(&self) -> [f64; #len] {
                [#(#values),*]
            }
        }

        #default
    }
}

fn scalar_fields(idents: &[Ident]) -> Vec<Field> {
    idents
        .iter()
        .map(|ident| Field {
            ident: ident.clone(),
            len: None,
            default: None,
        })
        .collect()
}

/// `<Name>Params`, and `<Name>StageParams` and `<Name>Obstacle` when the spec declares stage
/// parameters and obstacles.
pub fn emit(m: &Model) -> TokenStream {
    let name = &m.header.name;
    let solver = quote!(::ocp::__private::OcpSolver<#name>);
    let error = quote!(::ocp::__private::InputError);
    let params = format_ident!("{}Params", name, span = name.span());
    let doc = format!(
        "The global parameters of [`{name}`], one field per parameter of its spec. \
         `Default` is implemented when every parameter declares a default (`dt = 0.2`)."
    );
    let mut out = named_struct(m, &params, doc, &m.param_fields);
    out.extend(quote! {
        impl #params {
            /// Sets these as the global parameters of `solver`.
            ///
            /// # Errors
            /// Those of `OcpSolver::set_params`.
            pub fn apply(&self, solver: &mut #solver) -> ::core::result::Result<(), #error> {
                solver.set_params(&self.to_array())
            }
        }
    });
    if !m.stage_param_fields.is_empty() {
        let ty = format_ident!("{}StageParams", name, span = name.span());
        let doc = format!(
            "The parameters of [`{name}`] at one stage, one field per stage parameter of its spec."
        );
        out.extend(named_struct(m, &ty, doc, &m.stage_param_fields));
        out.extend(quote! {
            impl #ty {
                /// Sets these as the parameters of stage `k` (`0..=N`) of `solver`.
                ///
                /// # Errors
                /// Those of `OcpSolver::set_stage_params` (a stage beyond the horizon).
                pub fn apply(&self, solver: &mut #solver, k: usize) -> ::core::result::Result<(), #error> {
                    solver.set_stage_params(k, &self.to_array())
                }
            }
        });
    }
    if m.obstacles > 0 {
        let ty = format_ident!("{}Obstacle", name, span = name.span());
        let doc = format!(
            "One obstacle of [`{name}`] at one stage, one field per obstacle value of its spec."
        );
        out.extend(named_struct(
            m,
            &ty,
            doc,
            &scalar_fields(&m.obstacle_idents),
        ));
        out.extend(quote! {
            impl #ty {
                /// Sets these as the values of obstacle `i` (`0..M`) at stage `k` (`0..=N`) of
                /// `solver`.
                ///
                /// # Errors
                /// Those of `OcpSolver::set_obstacle` (a stage or obstacle out of range).
                pub fn apply(&self, solver: &mut #solver, k: usize, i: usize) -> ::core::result::Result<(), #error> {
                    solver.set_obstacle(k, i, &self.to_array())
                }
            }
        });
    }
    out
}
