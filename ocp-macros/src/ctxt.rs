//! Error gathering: every check reports here and carries on, so one compile shows every problem.

use quote::ToTokens;
use std::cell::RefCell;
use std::fmt::Display;

/// Collects errors with spans; [`Ctxt::finish`] combines them into one `syn::Error`.
#[derive(Default)]
pub struct Ctxt {
    errors: RefCell<Vec<syn::Error>>,
}

impl Ctxt {
    /// Records an error spanning the tokens of `at`.
    pub fn error<T: ToTokens, M: Display>(&self, at: T, msg: M) {
        self.errors
            .borrow_mut()
            .push(syn::Error::new_spanned(at.into_token_stream(), msg));
    }

    /// Records an error and returns `None`, for use in expression lowering.
    pub fn none<T: ToTokens, M: Display, R>(&self, at: T, msg: M) -> Option<R> {
        self.error(at, msg);
        None
    }

    /// All errors combined in report order, or `Ok` when there were none.
    pub fn finish(self) -> Result<(), syn::Error> {
        let mut errors = self.errors.into_inner().into_iter();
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
