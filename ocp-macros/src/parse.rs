//! Syntax tree of an `ocp!` spec. Parsing only checks the shape of the input; meaning (names,
//! arities, required sections, ...) is checked by `check`, which reports every problem at once.

use crate::keyword::{Key, Keyword};
use crate::names::closest;
use proc_macro2::TokenStream;
use syn::parse::{Parse, ParseStream};
use syn::punctuated::Punctuated;
use syn::{braced, bracketed, parenthesized, Attribute, Expr, Ident, LitInt, Token, Visibility};

/// The header `/// docs  pub struct Name;`.
pub struct Header {
    /// Outer attributes (doc comments), forwarded to the struct.
    pub attrs: Vec<Attribute>,
    /// Visibility of the struct.
    pub vis: Visibility,
    /// The struct's name.
    pub name: Ident,
}

/// A whole spec: the header and the sections in source order.
pub struct Spec {
    /// The struct line.
    pub header: Header,
    /// Sections, in source order.
    pub sections: Vec<Section>,
}

/// One declaration of a name list: `dt`, `goal[2]` or `dt = 0.2`.
pub struct Decl {
    /// The declared name.
    pub name: Ident,
    /// Vector length for `name[n]`.
    pub len: Option<LitInt>,
    /// The default value after `=`, as written (checked by `check`).
    pub default: Option<Expr>,
}

/// A statement of a block.
pub enum Stmt {
    /// `let name = expr;`
    Let(Ident, Expr),
    /// `expr;` (an assignment in `dynamics`, a row in `path`).
    Expr(Expr),
}

/// A braced block: statements and an optional tail expression without `;`.
pub struct Block {
    /// Statements in order.
    pub stmts: Vec<Stmt>,
    /// Final expression without a trailing `;`.
    pub tail: Option<Expr>,
}

/// One top-level section. Every variant keeps its keyword for spans.
pub enum Section {
    /// `horizon = 10;`, `integrator = rk4(dt);`
    Setting(Key, Expr),
    /// `states { .. }`, `inputs { .. }`, `params { .. }`, `stage_params { .. }`.
    Names(Key, Vec<Decl>),
    /// `obstacles[M] { fields }`.
    Obstacles(Key, Expr, Vec<Ident>),
    /// `dynamics { .. }`, `ode { .. }`, `stage_cost { .. }`, `terminal_cost { .. }`,
    /// `path { .. }`.
    Block(Key, Block),
    /// `bounds { name: range, .. }`.
    Bounds(Key, Vec<(Ident, Expr)>),
    /// `barrier name { .. }` (the name is kept).
    Barrier(Ident, Block),
    /// `distance(..);`, `dcbf(..);`, `soft_dcbf(..);`, `gcbf(..);` with the span of the parens.
    Safety(Key, Vec<Expr>, proc_macro2::Span),
}

impl Section {
    /// The keyword of a section that may appear at most once (all but barriers and safety
    /// lines).
    pub fn unique_key(&self) -> Option<&Key> {
        match self {
            Section::Setting(k, _)
            | Section::Names(k, _)
            | Section::Obstacles(k, ..)
            | Section::Block(k, _)
            | Section::Bounds(k, _) => Some(k),
            Section::Barrier(..) | Section::Safety(..) => None,
        }
    }
}

impl Parse for Header {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        let vis: Visibility = input.parse()?;
        input.parse::<Token![struct]>()?;
        let name: Ident = input.parse()?;
        input.parse::<Token![;]>()?;
        Ok(Header { attrs, vis, name })
    }
}

impl Parse for Decl {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name: Ident = input.parse()?;
        let len = if input.peek(syn::token::Bracket) {
            let content;
            bracketed!(content in input);
            Some(content.parse()?)
        } else {
            None
        };
        let default = if input.peek(Token![=]) {
            input.parse::<Token![=]>()?;
            Some(input.parse()?)
        } else {
            None
        };
        Ok(Decl { name, len, default })
    }
}

impl Parse for Block {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let mut stmts = Vec::new();
        let mut tail = None;
        while !input.is_empty() {
            if input.peek(Token![let]) {
                input.parse::<Token![let]>()?;
                let name: Ident = input.parse()?;
                input.parse::<Token![=]>()?;
                let e: Expr = input.parse()?;
                input.parse::<Token![;]>()?;
                stmts.push(Stmt::Let(name, e));
                continue;
            }
            let e: Expr = input.parse()?;
            if input.peek(Token![;]) {
                input.parse::<Token![;]>()?;
                stmts.push(Stmt::Expr(e));
            } else if input.is_empty() {
                tail = Some(e);
            } else {
                return Err(input.error("expected `;`"));
            }
        }
        Ok(Block { stmts, tail })
    }
}

fn braced_block(input: ParseStream) -> syn::Result<Block> {
    let content;
    braced!(content in input);
    content.parse()
}

/// The error for an unknown section keyword: the closest keyword when one is close, the whole
/// list otherwise.
fn unknown_section(ident: &Ident) -> syn::Error {
    let text = ident.to_string();
    let names = Keyword::ALL.map(Keyword::name);
    let msg = match closest(&text, names) {
        Some(c) => format!("unknown section `{text}`; did you mean `{c}`?"),
        None => format!(
            "unknown section `{text}`; expected one of: {}",
            names.join(", ")
        ),
    };
    syn::Error::new(ident.span(), msg)
}

impl Parse for Section {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let ident: Ident = input.parse()?;
        let Some(kind) = Keyword::from_ident(&ident) else {
            return Err(unknown_section(&ident));
        };
        let key = Key { kind, ident };
        let section = match kind {
            Keyword::Horizon | Keyword::Integrator => {
                input.parse::<Token![=]>()?;
                let e: Expr = input.parse()?;
                input.parse::<Token![;]>()?;
                Section::Setting(key, e)
            }
            Keyword::States | Keyword::Inputs | Keyword::Params | Keyword::StageParams => {
                let content;
                braced!(content in input);
                let list = Punctuated::<Decl, Token![,]>::parse_terminated(&content)?;
                Section::Names(key, list.into_iter().collect())
            }
            Keyword::Obstacles => {
                let count;
                bracketed!(count in input);
                let count: Expr = count.parse()?;
                let content;
                braced!(content in input);
                let list = Punctuated::<Ident, Token![,]>::parse_terminated(&content)?;
                Section::Obstacles(key, count, list.into_iter().collect())
            }
            Keyword::Dynamics
            | Keyword::Ode
            | Keyword::StageCost
            | Keyword::TerminalCost
            | Keyword::Path => Section::Block(key, braced_block(input)?),
            Keyword::Bounds => {
                let content;
                braced!(content in input);
                let list = Punctuated::<BoundItem, Token![,]>::parse_terminated(&content)?;
                Section::Bounds(key, list.into_iter().map(|b| (b.0, b.1)).collect())
            }
            Keyword::Barrier => {
                let name: Ident = input.parse()?;
                Section::Barrier(name, braced_block(input)?)
            }
            Keyword::Distance | Keyword::Dcbf | Keyword::SoftDcbf | Keyword::Gcbf => {
                let content;
                let paren = parenthesized!(content in input);
                let args = Punctuated::<Expr, Token![,]>::parse_terminated(&content)?;
                input.parse::<Token![;]>()?;
                Section::Safety(key, args.into_iter().collect(), paren.span.join())
            }
        };
        Ok(section)
    }
}

struct BoundItem(Ident, Expr);

impl Parse for BoundItem {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        Ok(BoundItem(name, input.parse()?))
    }
}

/// Parses a spec. When the header parses but a later section does not, the header is still
/// returned (with the error) so the caller can emit the struct and avoid follow-up errors.
pub fn parse_spec(tokens: TokenStream) -> Result<Spec, (Option<Header>, syn::Error)> {
    use syn::parse::Parser;
    let mut header_out: Option<Header> = None;
    let parser = |input: ParseStream| -> syn::Result<Vec<Section>> {
        header_out = Some(input.parse()?);
        let mut sections = Vec::new();
        while !input.is_empty() {
            sections.push(input.parse()?);
        }
        Ok(sections)
    };
    match parser.parse2(tokens) {
        Ok(sections) => match header_out {
            Some(header) => Ok(Spec { header, sections }),
            None => Err((
                None,
                syn::Error::new(proc_macro2::Span::call_site(), "missing struct line"),
            )),
        },
        Err(e) => Err((header_out, e)),
    }
}
