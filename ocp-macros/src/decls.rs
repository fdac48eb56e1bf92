//! The declaration sections of a spec (`states`, `inputs`, `params`, `stage_params`,
//! `obstacles`): every name with its symbol, checked before any block is lowered, so that
//! names used before their section still resolve.

use crate::checked::Field;
use crate::ctxt::Ctxt;
use crate::items::default_value;
use crate::keyword::{Key, Keyword};
use crate::lower::{int_literal, Sym, Symbols};
use crate::names::constant;
use crate::parse::{Decl, Section};
use std::collections::hash_map::Entry;
use syn::{Expr, Ident, LitInt};

/// Every declared name, in declaration order per section.
pub struct Decls {
    pub syms: Symbols,
    pub states: Vec<String>,
    /// Each state's name as declared in `states { .. }`, for errors about that state.
    pub state_idents: Vec<Ident>,
    pub inputs: Vec<String>,
    pub params: Vec<String>,
    pub stage_params: Vec<String>,
    pub param_decls: Vec<(String, usize)>,
    pub stage_param_decls: Vec<(String, usize)>,
    pub param_fields: Vec<Field>,
    pub stage_param_fields: Vec<Field>,
    pub obstacles: usize,
    pub obstacle_fields: Vec<String>,
    pub obstacle_idents: Vec<Ident>,
}

/// The declarations of every section, with their errors reported.
pub fn declarations(cx: &Ctxt, sections: &[Section]) -> Decls {
    let mut d = Decls {
        syms: Symbols::new(),
        states: Vec::new(),
        state_idents: Vec::new(),
        inputs: Vec::new(),
        params: Vec::new(),
        stage_params: Vec::new(),
        param_decls: Vec::new(),
        stage_param_decls: Vec::new(),
        param_fields: Vec::new(),
        stage_param_fields: Vec::new(),
        obstacles: 0,
        obstacle_fields: Vec::new(),
        obstacle_idents: Vec::new(),
    };
    for s in sections {
        match s {
            Section::Names(key, list) => {
                for decl in list {
                    d.name(cx, key, decl);
                }
            }
            Section::Obstacles(_, count, fields) => d.obstacles(cx, count, fields),
            _ => {}
        }
    }
    d
}

impl Decls {
    /// Enters `name` with `sym`; false (reported) when the name is taken. A built-in
    /// constant's name is reported but still declared, so the rest of the spec checks as
    /// written.
    fn declare(&mut self, cx: &Ctxt, name: &Ident, sym: Sym) -> bool {
        let s = name.to_string();
        if constant(&s).is_some() {
            cx.error(
                name,
                format!("`{s}` is a built-in constant and cannot be declared; choose another name"),
            );
        }
        match self.syms.entry(s) {
            Entry::Vacant(e) => {
                e.insert(sym);
                true
            }
            Entry::Occupied(e) => {
                cx.error(name, format!("duplicate declaration of `{}`", e.key()));
                false
            }
        }
    }

    /// One declaration of a `states`, `inputs`, `params` or `stage_params` section.
    fn name(&mut self, cx: &Ctxt, key: &Key, decl: &Decl) {
        let kind = key.kind;
        let Decl { name, len, default } = decl;
        let Ok(n) = vector_len(cx, kind, len.as_ref()) else {
            return;
        };
        let sym = match kind {
            Keyword::States => Sym::State(self.states.len()),
            Keyword::Inputs => Sym::Input(self.inputs.len()),
            Keyword::Params => Sym::Param(self.params.len(), n),
            _ => Sym::StageParam(self.stage_params.len(), n),
        };
        let default = default
            .as_ref()
            .and_then(|e| declared_default(cx, kind, name, n, e));
        if !self.declare(cx, name, sym) {
            return;
        }
        let text = name.to_string();
        let flat: Vec<String> = match n {
            None => vec![text.clone()],
            Some(n) => (0..n).map(|i| format!("{text}[{i}]")).collect(),
        };
        let field = Field {
            ident: name.clone(),
            len: n,
            default,
        };
        match kind {
            Keyword::States => {
                self.states.push(text);
                self.state_idents.push(name.clone());
            }
            Keyword::Inputs => self.inputs.push(text),
            Keyword::Params => {
                self.param_decls.push((text, self.params.len()));
                self.params.extend(flat);
                self.param_fields.push(field);
            }
            _ => {
                self.stage_param_decls.push((text, self.stage_params.len()));
                self.stage_params.extend(flat);
                self.stage_param_fields.push(field);
            }
        }
    }

    /// The `obstacles[M] { .. }` section: the count and the fields.
    fn obstacles(&mut self, cx: &Ctxt, count: &Expr, fields: &[Ident]) {
        match int_literal(count) {
            Some(m) if m >= 1 => self.obstacles = m as usize,
            _ => cx.error(count, "the obstacle count must be an integer literal >= 1"),
        }
        for f in fields {
            let sym = Sym::Obstacle(self.obstacle_fields.len());
            if self.declare(cx, f, sym) {
                self.obstacle_fields.push(f.to_string());
                self.obstacle_idents.push(f.clone());
            }
        }
    }
}

/// The vector length of a declaration in section `kind`: `None` for a scalar; `Err`
/// (reported) for a bad length or a vector outside `params` and `stage_params`.
fn vector_len(cx: &Ctxt, kind: Keyword, len: Option<&LitInt>) -> Result<Option<usize>, ()> {
    let Some(l) = len else {
        return Ok(None);
    };
    match l.base10_parse::<usize>() {
        Ok(n) if n >= 1 && matches!(kind, Keyword::Params | Keyword::StageParams) => Ok(Some(n)),
        Ok(n) if n >= 1 => {
            cx.error(
                l,
                format!("{kind} are scalars; vectors are only allowed in params and stage_params"),
            );
            Err(())
        }
        _ => {
            cx.error(l, "a vector length must be an integer literal >= 1");
            Err(())
        }
    }
}

/// The default of declaration `name` (vector length `len`) in section `kind`: only a scalar
/// in `params` takes one, and it must be a constant.
fn declared_default(
    cx: &Ctxt,
    kind: Keyword,
    name: &Ident,
    len: Option<usize>,
    e: &Expr,
) -> Option<f64> {
    if kind != Keyword::Params {
        return cx.none(
            e,
            format!("only `params` take default values; `{name}` is declared in `{kind}`"),
        );
    }
    if len.is_some() {
        return cx.none(
            e,
            format!("`{name}` is a vector; only a scalar parameter takes a default value"),
        );
    }
    default_value(cx, e)
}
