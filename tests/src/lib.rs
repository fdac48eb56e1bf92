//! Cross-validation against CasADi-generated C code and IPOPT fixtures.
//!
//! - [`casadi`]: safe calls into the generated C code of `codegen/generated/`.
//! - [`manifest`]: the description of that code.
//! - [`specs`]: the eight `problems` specs under their manifest names.
//! - [`sample`]: random stage arguments in realistic ranges.
//! - [`compare`]: relative errors and dense scatter of sparse derivatives.
//! - [`fixtures`]: the IPOPT fixtures of `codegen/fixtures/`.
//! - [`kkt`]: the whole NLP through its C twins, and KKT residuals in CasADi's convention.

pub mod casadi;
pub mod compare;
pub mod fixtures;
pub mod kkt;
pub mod manifest;
pub mod sample;
pub mod specs;
