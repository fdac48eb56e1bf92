//! Error gathering: every check reports here and carries on, so one compile shows every problem.
//! Errors about a name can be keyed, so that a cause repeated at many places (an unknown name
//! used five times) is reported once, at its first place, with the number of places.

use proc_macro2::TokenStream;
use quote::ToTokens;
use std::cell::RefCell;
use std::fmt::Display;

/// One recorded error: where, what, and (for a keyed error) its key and how often it occurred.
struct Pending {
    at: TokenStream,
    msg: String,
    key: Option<String>,
    count: usize,
}

/// Collects errors with spans; [`Ctxt::finish`] combines them into one `syn::Error`.
#[derive(Default)]
pub struct Ctxt {
    errors: RefCell<Vec<Pending>>,
}

impl Ctxt {
    /// Records an error spanning the tokens of `at`.
    pub fn error<T: ToTokens, M: Display>(&self, at: T, msg: M) {
        self.errors.borrow_mut().push(Pending {
            at: at.into_token_stream(),
            msg: msg.to_string(),
            key: None,
            count: 1,
        });
    }

    /// Records an error once per `key`: the first report keeps its place and message, later
    /// ones only count.
    pub fn error_once<T: ToTokens, M: Display>(&self, key: String, at: T, msg: M) {
        let mut errors = self.errors.borrow_mut();
        if let Some(p) = errors.iter_mut().find(|p| p.key.as_ref() == Some(&key)) {
            p.count += 1;
            return;
        }
        errors.push(Pending {
            at: at.into_token_stream(),
            msg: msg.to_string(),
            key: Some(key),
            count: 1,
        });
    }

    /// Records an error and returns `None`, for use in expression lowering.
    pub fn none<T: ToTokens, M: Display, R>(&self, at: T, msg: M) -> Option<R> {
        self.error(at, msg);
        None
    }

    /// Records an error once per message (see [`Ctxt::error_once`]) and returns `None`.
    pub fn none_once<T: ToTokens, R>(&self, at: T, msg: String) -> Option<R> {
        self.error_once(msg.clone(), at, msg);
        None
    }

    /// Reports the unknown name `name`, once per name whatever the block; `hint` (a "did you
    /// mean" note or nothing) is taken from the first use.
    pub fn unknown_name(&self, name: &syn::Ident, hint: &str) {
        let key = format!("unknown name `{name}`");
        self.error_once(key.clone(), name, format!("{key}{hint}"));
    }

    /// All errors combined in report order, or `Ok` when there were none. A keyed error seen
    /// more than once says how often.
    pub fn finish(self) -> Result<(), syn::Error> {
        let mut errors = self.errors.into_inner().into_iter().map(|p| {
            let msg = match p.count {
                1 => p.msg,
                n => format!("{} ({n} occurrences, the first is shown)", p.msg),
            };
            syn::Error::new_spanned(p.at, msg)
        });
        match errors.next() {
            None => Ok(()),
            Some(mut first) => {
                for e in errors {
                    first.combine(e);
                }
                Err(first)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn messages(cx: Ctxt) -> Vec<String> {
        match cx.finish() {
            Ok(()) => Vec::new(),
            Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
        }
    }

    #[test]
    fn keyed_errors_are_reported_once_with_a_count() {
        let cx = Ctxt::default();
        let a: syn::Ident = syn::parse_quote!(a);
        cx.unknown_name(&a, "; did you mean `b`?");
        cx.error(&a, "something else");
        cx.unknown_name(&a, "");
        cx.unknown_name(&a, "");
        cx.error_once("k".into(), &a, "keyed");
        assert_eq!(
            messages(cx),
            [
                "unknown name `a`; did you mean `b`? (3 occurrences, the first is shown)",
                "something else",
                "keyed",
            ]
        );
        assert!(messages(Ctxt::default()).is_empty());
    }
}
