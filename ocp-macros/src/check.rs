//! Validation of a parsed spec and its lowering into a [`Model`].
//!
//! All problems are gathered in one [`Ctxt`] pass. Declarations come first (so names used
//! before their section still resolve), then every block is lowered and checked.

use crate::checked::{BoundSpec, Field, SafetySpec};
use crate::ctxt::Ctxt;
use crate::decls::{declarations, Decls};
use crate::degree::{relative_degree, DynamicsSparsity};
use crate::diff::Diff;
use crate::ir::{Graph, Id, Var};
use crate::items::{bound, safety};
use crate::keyword::Keyword;
use crate::lower::{int_literal, Context, Scope, Sym, Symbols};
use crate::names::did_you_mean;
use crate::ode;
use crate::parse::{Block, Header, Section, Spec, Stmt};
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

/// Checks and lowers a spec. On error the header comes back for the fallback output.
pub fn check(spec: Spec) -> Result<Model, (Header, syn::Error)> {
    let cx = Ctxt::default();
    let Spec { header, sections } = spec;
    check_sections(&cx, &header, &sections);
    let horizon = horizon(&cx, &sections);
    let decls = declarations(&cx, &sections);
    let mut g = Graph::default();
    let mut diff = Diff::default();
    let dynamics = step_map(&cx, &mut g, &mut diff, &sections, &decls);
    let zero = g.constant(0.0);
    let scope = |context, what: &str| Scope {
        syms: &decls.syms,
        lets: Vec::new(),
        context,
        what: what.to_string(),
    };
    let mut block_cost = |kind, context, what: &str| match find(&sections, kind) {
        Some(Section::Block(key, b)) => cost(&cx, &mut g, scope(context, what), key, b),
        _ => None,
    };
    let stage_cost = block_cost(Keyword::StageCost, Context::Stage, "stage cost").unwrap_or(zero);
    let terminal_cost = block_cost(
        Keyword::TerminalCost,
        Context::Terminal,
        "the terminal cost",
    )
    .unwrap_or(zero);
    let paths = match find(&sections, Keyword::Path) {
        Some(Section::Block(_, b)) => {
            let rows = path_rows(&cx, &mut g, &mut scope(Context::Stage, "path"), b);
            split_path_rows(&mut g, &mut diff, rows)
        }
        _ => Paths::default(),
    };
    let (barriers, barrier_idents) = barriers(&cx, &mut g, &mut diff, &sections, &decls.syms);
    let (input_bounds, state_bounds) = bounds(&cx, &sections, &decls.syms);
    let degrees = degrees(
        &cx,
        &mut g,
        &mut diff,
        dynamics.as_deref(),
        &decls,
        &barriers,
        &barrier_idents,
    );
    let names: Vec<&str> = barriers.iter().map(|(n, _)| n.as_str()).collect();
    let mut safeties = Vec::new();
    for s in &sections {
        let Section::Safety(key, args, parens) = s else {
            continue;
        };
        let line = (key, args.as_slice(), *parens);
        safeties.extend(safety(&cx, &decls.syms, line, &names, &degrees, horizon));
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
        path: paths.path,
        state_path: paths.state_path,
        path_text: (paths.path_text, paths.state_path_text),
        barriers,
        degrees,
        input_bounds,
        state_bounds,
        safety: safeties,
    })
}

/// The section of a kind that may appear once (the first, if repeated: reported).
fn find(sections: &[Section], kind: Keyword) -> Option<&Section> {
    sections
        .iter()
        .find(|s| s.unique_key().is_some_and(|k| k.kind == kind))
}

/// Reports repeated sections and missing required ones.
fn check_sections(cx: &Ctxt, header: &Header, sections: &[Section]) {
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
}

/// The horizon `N` (1 when missing or invalid: reported).
fn horizon(cx: &Ctxt, sections: &[Section]) -> usize {
    match find(sections, Keyword::Horizon) {
        Some(Section::Setting(_, e)) => match int_literal(e) {
            Some(n) if n >= 1 => n as usize,
            _ => {
                cx.error(e, "the horizon must be an integer literal >= 1");
                1
            }
        },
        _ => 1,
    }
}

/// The path rows, split by whether they read an input, each with its source text.
#[derive(Default)]
struct Paths {
    path: Vec<Id>,
    path_text: Vec<String>,
    state_path: Vec<Id>,
    state_path_text: Vec<String>,
}

fn split_path_rows(g: &mut Graph, diff: &mut Diff, rows: Vec<(Id, String)>) -> Paths {
    let mut p = Paths::default();
    for (row, text) in rows {
        if diff.leaves(g, row).iter().any(|v| matches!(v, Var::U(_))) {
            p.path.push(row);
            p.path_text.push(text);
        } else {
            p.state_path.push(row);
            p.state_path_text.push(text);
        }
    }
    p
}

/// Every `barrier` section, lowered: name and expression, and the name as written.
fn barriers<'s>(
    cx: &Ctxt,
    g: &mut Graph,
    diff: &mut Diff,
    sections: &'s [Section],
    syms: &Symbols,
) -> (Vec<(String, Id)>, Vec<&'s Ident>) {
    let zero = g.constant(0.0);
    let mut barriers: Vec<(String, Id)> = Vec::new();
    let mut idents: Vec<&Ident> = Vec::new();
    for s in sections {
        let Section::Barrier(name, b) = s else {
            continue;
        };
        let sc = Scope {
            syms,
            lets: Vec::new(),
            context: Context::Barrier,
            what: format!("barrier `{name}`"),
        };
        let lowered = cost(cx, g, sc, name, b);
        if idents.contains(&name) {
            cx.error(name, format!("duplicate barrier `{name}`"));
            continue;
        }
        let h = lowered.unwrap_or(zero);
        if lowered.is_some() && !diff.leaves(g, h).iter().any(|v| matches!(v, Var::X(_))) {
            cx.error(
                name,
                format!("barrier `{name}` does not depend on any state"),
            );
        }
        idents.push(name);
        barriers.push((name.to_string(), h));
    }
    (barriers, idents)
}

/// The `bounds` section: input bounds, then state bounds; a name bounded twice is reported.
fn bounds(cx: &Ctxt, sections: &[Section], syms: &Symbols) -> (Vec<BoundSpec>, Vec<BoundSpec>) {
    let (mut input_bounds, mut state_bounds) = (Vec::new(), Vec::new());
    let Some(Section::Bounds(_, items)) = find(sections, Keyword::Bounds) else {
        return (input_bounds, state_bounds);
    };
    let mut done: Vec<String> = Vec::new();
    for (name, e) in items {
        let Some((is_input, b)) = bound(cx, syms, name, e) else {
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
    (input_bounds, state_bounds)
}

/// The relative degree of each barrier through the dynamics (1 where the dynamics are
/// missing); a barrier the input never reaches is reported.
fn degrees(
    cx: &Ctxt,
    g: &mut Graph,
    diff: &mut Diff,
    dynamics: Option<&[Id]>,
    decls: &Decls,
    barriers: &[(String, Id)],
    idents: &[&Ident],
) -> Vec<usize> {
    let mut degrees = vec![1; barriers.len()];
    let Some(f) = dynamics else {
        return degrees;
    };
    let (nx, nu) = (decls.states.len(), decls.inputs.len());
    let sp = DynamicsSparsity {
        fx: f
            .iter()
            .map(|&r| (0..nx).filter(|&j| has(diff, g, r, Var::X(j))).collect())
            .collect(),
        fu: f
            .iter()
            .map(|&r| (0..nu).any(|j| has(diff, g, r, Var::U(j))))
            .collect(),
    };
    for (b, (name, h)) in barriers.iter().enumerate() {
        let reads: Vec<usize> = (0..nx).filter(|&j| has(diff, g, *h, Var::X(j))).collect();
        match relative_degree(&sp, &reads) {
            Some(d) => degrees[b] = d,
            None if !reads.is_empty() => cx.error(
                idents[b],
                format!("barrier `{name}` never depends on the input through the dynamics"),
            ),
            None => {}
        }
    }
    degrees
}

fn has(diff: &mut Diff, g: &mut Graph, f: Id, v: Var) -> bool {
    let d = diff.derive(g, f, v);
    !g.is_const(d, 0.0)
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
