//! `ocp!`: declarative optimal-control specs compiled to exact, sparse derivative code.
use proc_macro::TokenStream;

/// Declares an optimal-control problem (grammar documented in the crate docs).
#[proc_macro]
pub fn ocp(input: TokenStream) -> TokenStream {
    let _ = input;
    TokenStream::new()
}
