//! Validation of a parsed spec and its lowering into a [`Model`].
//!
//! All problems are gathered in one [`Ctxt`] pass. Declarations come first (so names used
//! before their section still resolve), then every block is lowered and checked.

use crate::checked::{BoundSpec, Field, SafetySpec};
use crate::ctxt::Ctxt;
use crate::degree::{relative_degree, DynamicsSparsity};
use crate::diff::Diff;
use crate::ir::{Graph, Id, Var};
use crate::items::{bound, default_value, safety};
use crate::keyword::Keyword;
use crate::lower::{int_literal, Context, Scope, Sym, Symbols};
use crate::names::{constant, did_you_mean};
use crate::ode;
use crate::parse::{Block, Decl, Header, Section, Spec, Stmt};
use quote::ToTokens;
use syn::{BinOp, Expr, Ident};

/// A validated spec, lowered into one DAG.
pub struct Model {
    /// The struct line.
    pub header: Header,
    /// Horizon `N`.
    pub horizon: usize,
    /// State names.
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Flattened global parameter names.
    pub params: Vec<String>,
    /// Flattened stage parameter names.
    pub stage_params: Vec<String>,
    /// Declared parameter names with their first flattened index.
    pub param_decls: Vec<(String, usize)>,
    /// Declared stage parameter names with their first flattened index.
    pub stage_param_decls: Vec<(String, usize)>,
    /// Declared parameters, in order, as fields of the emitted parameter struct.
    pub param_fields: Vec<Field>,
    /// Declared stage parameters, in order, as fields of the emitted stage parameter struct.
    pub stage_param_fields: Vec<Field>,
    /// Obstacle fields as declared.
    pub obstacle_idents: Vec<Ident>,
    /// Number of obstacles.
    pub obstacles: usize,
    /// Obstacle field names.
    pub obstacle_fields: Vec<String>,
    /// The expression DAG holding every function.
    pub graph: Graph,
    /// Derivative builder over `graph`.
    pub diff: Diff,
    /// `x+` per state.
    pub dynamics: Vec<Id>,
    /// Stage cost.
    pub stage_cost: Id,
    /// Terminal cost.
    pub terminal_cost: Id,
    /// Path rows reading the input.
    pub path: Vec<Id>,
    /// Path rows on the state only.
    pub state_path: Vec<Id>,
    /// The source text of each row of `path`, then of `state_path`, as the spec wrote it.
    pub path_text: (Vec<String>, Vec<String>),
    /// Barriers: name and expression.
    pub barriers: Vec<(String, Id)>,
    /// Relative degree per barrier.
    pub degrees: Vec<usize>,
    /// Input bounds.
    pub input_bounds: Vec<BoundSpec>,
    /// State bounds.
    pub state_bounds: Vec<BoundSpec>,
    /// Safety constraints.
    pub safety: Vec<SafetySpec>,
}

struct Decls {
    syms: Symbols,
    states: Vec<String>,
    /// Each state's name as declared in `states { .. }`, for errors about that state.
    state_idents: Vec<Ident>,
    inputs: Vec<String>,
    params: Vec<String>,
    stage_params: Vec<String>,
    param_decls: Vec<(String, usize)>,
    stage_param_decls: Vec<(String, usize)>,
    param_fields: Vec<Field>,
    stage_param_fields: Vec<Field>,
    obstacles: usize,
    obstacle_fields: Vec<String>,
    obstacle_idents: Vec<Ident>,
}

/// Checks and lowers a spec. On error the header comes back for the fallback output.
pub fn check(spec: Spec) -> Result<Model, (Header, syn::Error)> {
    let cx = Ctxt::default();
    let Spec { header, sections } = spec;
    // Section bookkeeping: duplicates and missing required sections.
    let mut seen: Vec<Keyword> = Vec::new();
    for key in sections.iter().filter_map(Section::unique_key) {
        if seen.contains(&key.kind) {
            cx.error(key, format!("duplicate section `{key}`"));
        } else {
            seen.push(key.kind);
        }
    }
    for r in Keyword::REQUIRED {
        match r.alternative() {
            _ if seen.contains(&r) => {}
            Some(a) if seen.contains(&a) => {}
            Some(a) => cx.error(
                &header.name,
                format!("missing required section `{r}` (or `{a}` with an `integrator`)"),
            ),
            None => cx.error(&header.name, format!("missing required section `{r}`")),
        }
    }
    let find = |kind: Keyword| {
        sections
            .iter()
            .find(|s| s.unique_key().is_some_and(|k| k.kind == kind))
    };
    let horizon = match find(Keyword::Horizon) {
        Some(Section::Setting(_, e)) => match int_literal(e) {
            Some(n) if n >= 1 => n as usize,
            _ => {
                cx.error(e, "the horizon must be an integer literal >= 1");
                1
            }
        },
        _ => 1,
    };
    let decls = declarations(&cx, &sections);
    let mut g = Graph::default();
    let mut diff = Diff::default();
    let scope = |context, what: &str| Scope {
        syms: &decls.syms,
        lets: Vec::new(),
        context,
        what: what.to_string(),
    };
    let dynamics = step_map(&cx, &mut g, &mut diff, &sections, &decls);
    let zero = g.constant(0.0);
    let stage_cost = match find(Keyword::StageCost) {
        Some(Section::Block(key, b)) => {
            cost(&cx, &mut g, scope(Context::Stage, "stage cost"), key, b)
        }
        _ => None,
    }
    .unwrap_or(zero);
    let terminal_cost = match find(Keyword::TerminalCost) {
        Some(Section::Block(key, b)) => cost(
            &cx,
            &mut g,
            scope(Context::Terminal, "the terminal cost"),
            key,
            b,
        ),
        _ => None,
    }
    .unwrap_or(zero);
    let (mut path, mut state_path) = (Vec::new(), Vec::new());
    let mut path_text = (Vec::new(), Vec::new());
    if let Some(Section::Block(_, b)) = find(Keyword::Path) {
        let mut sc = scope(Context::Stage, "path");
        for (row, text) in path_rows(&cx, &mut g, &mut sc, b) {
            if diff.leaves(&g, row).iter().any(|v| matches!(v, Var::U(_))) {
                path.push(row);
                path_text.0.push(text);
            } else {
                state_path.push(row);
                path_text.1.push(text);
            }
        }
    }
    let mut barriers: Vec<(String, Id)> = Vec::new();
    let mut barrier_idents: Vec<&Ident> = Vec::new();
    for s in &sections {
        let Section::Barrier(name, b) = s else {
            continue;
        };
        let what = format!("barrier `{name}`");
        let lowered = cost(&cx, &mut g, scope(Context::Barrier, &what), name, b);
        if barrier_idents.contains(&name) {
            cx.error(name, format!("duplicate barrier `{name}`"));
            continue;
        }
        let h = lowered.unwrap_or(zero);
        if lowered.is_some() && !diff.leaves(&g, h).iter().any(|v| matches!(v, Var::X(_))) {
            cx.error(
                name,
                format!("barrier `{name}` does not depend on any state"),
            );
        }
        barrier_idents.push(name);
        barriers.push((name.to_string(), h));
    }
    let (mut input_bounds, mut state_bounds) = (Vec::new(), Vec::new());
    if let Some(Section::Bounds(_, items)) = find(Keyword::Bounds) {
        let mut done: Vec<String> = Vec::new();
        for (name, e) in items {
            let Some((is_input, b)) = bound(&cx, &decls.syms, name, e) else {
                continue;
            };
            if done.contains(&name.to_string()) {
                cx.error(name, format!("duplicate bounds for `{name}`"));
                continue;
            }
            done.push(name.to_string());
            if is_input {
                input_bounds.push(b)
            } else {
                state_bounds.push(b)
            }
        }
    }
    // Relative degrees need complete dynamics.
    let mut degrees = vec![1; barriers.len()];
    if let Some(f) = &dynamics {
        let nx = decls.states.len();
        let nu = decls.inputs.len();
        let sp = DynamicsSparsity {
            fx: f
                .iter()
                .map(|&r| {
                    (0..nx)
                        .filter(|&j| has(&mut diff, &mut g, r, Var::X(j)))
                        .collect()
                })
                .collect(),
            fu: f
                .iter()
                .map(|&r| (0..nu).any(|j| has(&mut diff, &mut g, r, Var::U(j))))
                .collect(),
        };
        for (b, (name, h)) in barriers.iter().enumerate() {
            let reads: Vec<usize> = (0..nx)
                .filter(|&j| has(&mut diff, &mut g, *h, Var::X(j)))
                .collect();
            match relative_degree(&sp, &reads) {
                Some(d) => degrees[b] = d,
                None if !reads.is_empty() => cx.error(
                    barrier_idents[b],
                    format!("barrier `{name}` never depends on the input through the dynamics"),
                ),
                None => {}
            }
        }
    }
    let names: Vec<&str> = barriers.iter().map(|(n, _)| n.as_str()).collect();
    let mut safeties = Vec::new();
    for s in &sections {
        let Section::Safety(key, args, parens) = s else {
            continue;
        };
        if let Some(sf) = safety(
            &cx,
            &decls.syms,
            (key, args, *parens),
            &names,
            &degrees,
            horizon,
        ) {
            safeties.push(sf);
        }
    }
    if let Err(e) = cx.finish() {
        return Err((header, e));
    }
    Ok(Model {
        header,
        horizon,
        states: decls.states,
        inputs: decls.inputs,
        params: decls.params,
        stage_params: decls.stage_params,
        param_decls: decls.param_decls,
        stage_param_decls: decls.stage_param_decls,
        param_fields: decls.param_fields,
        stage_param_fields: decls.stage_param_fields,
        obstacle_idents: decls.obstacle_idents,
        obstacles: decls.obstacles,
        obstacle_fields: decls.obstacle_fields,
        graph: g,
        diff,
        dynamics: dynamics.unwrap_or_default(),
        stage_cost,
        terminal_cost,
        path,
        state_path,
        path_text,
        barriers,
        degrees,
        input_bounds,
        state_bounds,
        safety: safeties,
    })
}

fn has(diff: &mut Diff, g: &mut Graph, f: Id, v: Var) -> bool {
    let d = diff.derive(g, f, v);
    !g.is_const(d, 0.0)
}

fn declarations(cx: &Ctxt, sections: &[Section]) -> Decls {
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
    let declare = |d: &mut Decls, name: &Ident, sym: Sym| {
        let s = name.to_string();
        if constant(&s).is_some() {
            // Reported, but still declared: the rest of the spec then checks as written.
            cx.error(
                name,
                format!("`{s}` is a built-in constant and cannot be declared; choose another name"),
            );
        }
        match d.syms.entry(s) {
            std::collections::hash_map::Entry::Vacant(e) => {
                e.insert(sym);
                true
            }
            std::collections::hash_map::Entry::Occupied(e) => {
                cx.error(name, format!("duplicate declaration of `{}`", e.key()));
                false
            }
        }
    };
    for s in sections {
        match s {
            Section::Names(key, list) => {
                let kind = key.kind;
                for Decl { name, len, default } in list {
                    let n = match len {
                        None => None,
                        Some(l) => match l.base10_parse::<usize>() {
                            Ok(n)
                                if n >= 1
                                    && matches!(kind, Keyword::Params | Keyword::StageParams) =>
                            {
                                Some(n)
                            }
                            Ok(n) if n >= 1 => {
                                cx.error(l, format!("{kind} are scalars; vectors are only allowed in params and stage_params"));
                                continue;
                            }
                            _ => {
                                cx.error(l, "a vector length must be an integer literal >= 1");
                                continue;
                            }
                        },
                    };
                    let flat = |base: &str| match n {
                        None => vec![base.to_string()],
                        Some(n) => (0..n).map(|i| format!("{base}[{i}]")).collect(),
                    };
                    let text = name.to_string();
                    let sym = match kind {
                        Keyword::States => Sym::State(d.states.len()),
                        Keyword::Inputs => Sym::Input(d.inputs.len()),
                        Keyword::Params => Sym::Param(d.params.len(), n),
                        _ => Sym::StageParam(d.stage_params.len(), n),
                    };
                    let default = default
                        .as_ref()
                        .and_then(|e| declared_default(cx, kind, name, n, e));
                    if !declare(&mut d, name, sym) {
                        continue;
                    }
                    let field = Field {
                        ident: name.clone(),
                        len: n,
                        default,
                    };
                    match kind {
                        Keyword::States => {
                            d.states.push(text);
                            d.state_idents.push(name.clone());
                        }
                        Keyword::Inputs => d.inputs.push(text),
                        Keyword::Params => {
                            d.param_decls.push((text.clone(), d.params.len()));
                            d.params.extend(flat(&text));
                            d.param_fields.push(field);
                        }
                        _ => {
                            d.stage_param_decls
                                .push((text.clone(), d.stage_params.len()));
                            d.stage_params.extend(flat(&text));
                            d.stage_param_fields.push(field);
                        }
                    }
                }
            }
            Section::Obstacles(_, count, fields) => {
                match int_literal(count) {
                    Some(m) if m >= 1 => d.obstacles = m as usize,
                    _ => cx.error(count, "the obstacle count must be an integer literal >= 1"),
                }
                for f in fields {
                    let sym = Sym::Obstacle(d.obstacle_fields.len());
                    if declare(&mut d, f, sym) {
                        d.obstacle_fields.push(f.to_string());
                        d.obstacle_idents.push(f.clone());
                    }
                }
            }
            _ => {}
        }
    }
    d
}

/// The discrete map `x+`: the `dynamics` block as written, or the `ode` block expanded by the
/// `integrator` setting; `None` when it is missing or has errors (reported).
fn step_map(
    cx: &Ctxt,
    g: &mut Graph,
    diff: &mut Diff,
    sections: &[Section],
    decls: &Decls,
) -> Option<Vec<Id>> {
    let block = |kind: Keyword| {
        sections.iter().find_map(|s| match s {
            Section::Block(k, b) if k.kind == kind => Some((k, b)),
            _ => None,
        })
    };
    let integrator = sections.iter().find_map(|s| match s {
        Section::Setting(k, e) if k.kind == Keyword::Integrator => Some((k, e)),
        _ => None,
    });
    let scope = || Scope {
        syms: &decls.syms,
        lets: Vec::new(),
        context: Context::Stage,
        what: String::new(),
    };
    let (written, ode) = (block(Keyword::Dynamics), block(Keyword::Ode));
    if let (Some(_), Some((key, _))) = (written, ode) {
        cx.error(
            key,
            "`ode` and `dynamics` are both given; a spec has one of them (`dynamics` for the \
             discrete map, `ode` with an `integrator` for time derivatives)",
        );
    }
    if let Some((_, b)) = written {
        if let (None, Some((key, _))) = (ode, integrator) {
            cx.error(
                key,
                "`integrator` applies to `ode`; a `dynamics` block is already the discrete map",
            );
        }
        return state_rows(cx, g, scope(), b, decls, Keyword::Dynamics);
    }
    let (key, b) = ode?;
    let f = state_rows(cx, g, scope(), b, decls, Keyword::Ode);
    let Some((_, e)) = integrator else {
        return cx.none(
            key,
            "`ode` needs an integrator and its time step: add `integrator = rk4(dt);` with `dt` \
             the step length (a parameter)",
        );
    };
    let it = ode::integrator(cx, g, diff, &scope(), e);
    Some(ode::discretise(g, &f?, &it?))
}

/// One right-hand side per state from a `dynamics` block (the next state) or an `ode` block
/// (the time derivative), with `let` bindings; `kind` names the block in messages.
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

fn state_rows(
    cx: &Ctxt,
    g: &mut Graph,
    mut sc: Scope<'_>,
    b: &Block,
    decls: &Decls,
    kind: Keyword,
) -> Option<Vec<Id>> {
    let noun = match kind {
        Keyword::Ode => "derivative",
        _ => "dynamics",
    };
    let mut next: Vec<Option<Id>> = vec![None; decls.states.len()];
    let mut assigned = vec![false; decls.states.len()];
    let mut ok = true;
    let tail = b.tail.clone().map(Stmt::Expr);
    for st in b.stmts.iter().chain(tail.iter()) {
        match st {
            Stmt::Let(name, e) => {
                let v = sc.lower(cx, g, e);
                sc.bind(cx, name, v);
            }
            Stmt::Expr(Expr::Assign(a)) => {
                let value = sc.lower(cx, g, &a.right);
                let target = match &*a.left {
                    Expr::Path(p) => p.path.get_ident(),
                    _ => None,
                };
                let Some(target) = target else {
                    cx.error(&a.left, "expected a state name");
                    ok = false;
                    continue;
                };
                match decls.syms.get(&target.to_string()) {
                    Some(Sym::State(i)) => {
                        if assigned[*i] {
                            cx.error(target, format!("duplicate {noun} for state `{target}`"));
                        }
                        assigned[*i] = true;
                        next[*i] = value;
                    }
                    Some(_) => cx.error(
                        target,
                        format!("`{target}` is not a state; `{kind}` assigns states only"),
                    ),
                    None => {
                        let hint = did_you_mean(
                            &target.to_string(),
                            decls.states.iter().map(String::as_str),
                        );
                        cx.unknown_name(target, &hint)
                    }
                }
            }
            Stmt::Expr(e) => cx.error(
                e,
                "expected `state = expression;` or `let name = expression;`",
            ),
        }
    }
    for (i, s) in decls.states.iter().enumerate() {
        if !assigned[i] {
            cx.error(
                &decls.state_idents[i],
                format!("missing {noun} for state `{s}` (no `{s} = ..;` in `{kind}`)"),
            );
            ok = false;
        }
    }
    let out: Option<Vec<Id>> = next.into_iter().collect();
    if ok {
        out
    } else {
        None
    }
}

/// A block of `let`s ending in one expression (costs and barriers).
fn cost(cx: &Ctxt, g: &mut Graph, mut sc: Scope<'_>, key: &impl ToTokens, b: &Block) -> Option<Id> {
    for st in &b.stmts {
        match st {
            Stmt::Let(name, e) => {
                let v = sc.lower(cx, g, e);
                sc.bind(cx, name, v);
            }
            Stmt::Expr(e) => cx.error(
                e,
                "only `let` statements may come before the final expression",
            ),
        }
    }
    match &b.tail {
        Some(e) => sc.lower(cx, g, e),
        None => cx.none(key, "expected a final expression (without `;`)"),
    }
}

/// The rows of a `path` block with their source text.
fn path_rows(cx: &Ctxt, g: &mut Graph, sc: &mut Scope<'_>, b: &Block) -> Vec<(Id, String)> {
    let mut rows = Vec::new();
    let tail = b.tail.clone().map(Stmt::Expr);
    for st in b.stmts.iter().chain(tail.iter()) {
        match st {
            Stmt::Let(name, e) => {
                let v = sc.lower(cx, g, e);
                sc.bind(cx, name, v);
            }
            Stmt::Expr(Expr::Binary(bin)) if matches!(bin.op, BinOp::Ge(_) | BinOp::Le(_)) => {
                let l = sc.lower(cx, g, &bin.left);
                let r = sc.lower(cx, g, &bin.right);
                if let (Some(l), Some(r)) = (l, r) {
                    let row = match bin.op {
                        BinOp::Ge(_) => g.sub(l, r),
                        _ => g.sub(r, l),
                    };
                    rows.push((row, bin.to_token_stream().to_string()));
                }
            }
            Stmt::Expr(e) => cx.error(e, "a path row must be `a >= b` or `a <= b`"),
        }
    }
    rows
}
