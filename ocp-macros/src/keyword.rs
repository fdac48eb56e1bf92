//! Section keywords of a spec, as a type: the parser maps a keyword's identifier to a
//! [`Keyword`] once, and the checker matches on the enum instead of comparing strings.

use proc_macro2::TokenStream;
use quote::ToTokens;
use std::fmt;
use syn::Ident;

/// One section keyword.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Keyword {
    /// `horizon = N;`
    Horizon,
    /// `states { .. }`
    States,
    /// `inputs { .. }`
    Inputs,
    /// `params { .. }`
    Params,
    /// `stage_params { .. }`
    StageParams,
    /// `obstacles[M] { .. }`
    Obstacles,
    /// `dynamics { .. }`
    Dynamics,
    /// `ode { .. }`
    Ode,
    /// `integrator = method(step);`
    Integrator,
    /// `stage_cost { .. }`
    StageCost,
    /// `terminal_cost { .. }`
    TerminalCost,
    /// `bounds { .. }`
    Bounds,
    /// `path { .. }`
    Path,
    /// `barrier name { .. }`
    Barrier,
    /// `distance(..);`
    Distance,
    /// `dcbf(..);`
    Dcbf,
    /// `soft_dcbf(..);`
    SoftDcbf,
    /// `gcbf(..);`
    Gcbf,
}

impl Keyword {
    /// Every keyword, in the order the grammar documents them.
    pub const ALL: [Keyword; 18] = [
        Keyword::Horizon,
        Keyword::States,
        Keyword::Inputs,
        Keyword::Params,
        Keyword::StageParams,
        Keyword::Obstacles,
        Keyword::Dynamics,
        Keyword::Ode,
        Keyword::Integrator,
        Keyword::StageCost,
        Keyword::TerminalCost,
        Keyword::Bounds,
        Keyword::Path,
        Keyword::Barrier,
        Keyword::Distance,
        Keyword::Dcbf,
        Keyword::SoftDcbf,
        Keyword::Gcbf,
    ];

    /// The sections a spec must have (`dynamics` or its [`alternative`](Keyword::alternative)).
    pub const REQUIRED: [Keyword; 5] = [
        Keyword::Horizon,
        Keyword::States,
        Keyword::Inputs,
        Keyword::Dynamics,
        Keyword::StageCost,
    ];

    /// The keyword as written in a spec.
    pub fn name(self) -> &'static str {
        match self {
            Keyword::Horizon => "horizon",
            Keyword::States => "states",
            Keyword::Inputs => "inputs",
            Keyword::Params => "params",
            Keyword::StageParams => "stage_params",
            Keyword::Obstacles => "obstacles",
            Keyword::Dynamics => "dynamics",
            Keyword::Ode => "ode",
            Keyword::Integrator => "integrator",
            Keyword::StageCost => "stage_cost",
            Keyword::TerminalCost => "terminal_cost",
            Keyword::Bounds => "bounds",
            Keyword::Path => "path",
            Keyword::Barrier => "barrier",
            Keyword::Distance => "distance",
            Keyword::Dcbf => "dcbf",
            Keyword::SoftDcbf => "soft_dcbf",
            Keyword::Gcbf => "gcbf",
        }
    }

    /// The section that may stand in for a required one: `ode` (with an `integrator`) for
    /// `dynamics`.
    pub fn alternative(self) -> Option<Keyword> {
        match self {
            Keyword::Dynamics => Some(Keyword::Ode),
            _ => None,
        }
    }

    /// The keyword spelled by `id`, if any.
    pub fn from_ident(id: &Ident) -> Option<Keyword> {
        Keyword::ALL.into_iter().find(|k| id == k.name())
    }
}

/// A keyword as it appears in the source: its kind and its identifier (for spans).
pub struct Key {
    /// Which keyword.
    pub kind: Keyword,
    /// The identifier written in the spec.
    pub ident: Ident,
}

impl ToTokens for Key {
    fn to_tokens(&self, tokens: &mut TokenStream) {
        self.ident.to_tokens(tokens);
    }
}

impl fmt::Display for Keyword {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.kind.fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for k in Keyword::ALL {
            let id = Ident::new(k.name(), proc_macro2::Span::call_site());
            assert_eq!(Keyword::from_ident(&id), Some(k));
        }
        let other = Ident::new("stage_cots", proc_macro2::Span::call_site());
        assert_eq!(Keyword::from_ident(&other), None);
    }
}
