//! Cross-validation against CasADi-generated C code and IPOPT fixtures.
