//! `ocp!`: declarative optimal-control specs compiled to exact, sparse derivative code.
//!
//! The macro takes one spec and emits a unit struct implementing
//! `ocp::model::OcpModel`: a static layout, static sparsity patterns, and straight-line
//! code for every function's value, Jacobian and weighted Hessian. Derivatives are exact
//! (symbolic, on a hash-consed DAG shared by all outputs of a function), structurally zero
//! entries are never stored, and evaluation never allocates.
//!
//! # Example
//!
//! ```
//! use ocp::model::{OcpModel, StageArgs, StageFn};
//!
//! ocp::ocp! {
//!     /// Double integrator, SCMPC-CBF with D-GCBF.
//!     pub struct DiOurs;
//!     horizon = 10;
//!     states { px, py, vx, vy }
//!     inputs { ax, ay }
//!     params { dt, gx, gy, w_pos, w_u, w_term, r_robot, v_max, a_max, gamma, eta, alpha }
//!     stage_params { }
//!     obstacles[5] { ox, oy, orad }
//!     dynamics {
//!         let h2 = 0.5 * dt * dt;
//!         px = px + dt * vx + h2 * ax;
//!         py = py + dt * vy + h2 * ay;
//!         vx = vx + dt * ax;
//!         vy = vy + dt * ay;
//!     }
//!     stage_cost { w_pos * ((px - gx).powi(2) + (py - gy).powi(2)) + w_u * (ax * ax + ay * ay) }
//!     terminal_cost { w_term * ((px - gx).powi(2) + (py - gy).powi(2)) }
//!     bounds { ax: -a_max..=a_max, ay: -a_max..=a_max, vx: ..=v_max }
//!     path { vx * vx + vy * vy <= v_max * v_max; }
//!     barrier h { (px - ox).hypot(py - oy) - (r_robot + orad) }
//!     distance(h);
//!     dcbf(h, gamma);
//!     soft_dcbf(h, gamma, alpha);
//!     gcbf(h, eta);
//! }
//!
//! let m = DiOurs;
//! assert_eq!(m.layout().barrier_degrees, &[1]);
//! assert_eq!((DiOurs::NX, DiOurs::NU, DiOurs::PARAM_GAMMA), (4, 2, 9));
//! let p = [0.1, 1.0, 2.0, 1.0, 0.1, 10.0, 0.3, 1.0, 1.0, 0.1, 0.3, 100.0];
//! let a = StageArgs { x: &[0.0, 0.0, 1.0, 0.0], u: &[0.5, 0.0], p: &p, s: &[], o: &[] };
//! let mut next = [0.0; 4];
//! m.value(StageFn::Dynamics, &a, &mut next);
//! assert!((next[0] - (0.1 + 0.5 * 0.01 * 0.5)).abs() < 1e-15);
//! // The spec's portable description (schema v1 of `codegen/README.md`).
//! assert_eq!(m.spec_json(), Some(DiOurs::SPEC_JSON));
//! assert!(DiOurs::SPEC_JSON.contains(r#""kind": "gcbf""#));
//! ```
//!
//! # Grammar
//!
//! After the struct line (outer attributes such as doc comments are forwarded to the struct),
//! sections come in any order. `horizon`, `states`, `inputs`, `dynamics` (or `ode` with an
//! `integrator`) and `stage_cost` are required; the others are optional (an absent terminal cost
//! is `0`, an absent `path` has no rows, and so on).
//!
//! - `horizon = N;` an integer literal `>= 1`.
//! - `states { .. }`, `inputs { .. }`: scalar names. `params { .. }`, `stage_params { .. }`:
//!   names, or vectors `goal[2]` declaring `goal[0]`, `goal[1]` (flattened in the layout as
//!   `"goal[0]"`, `"goal[1]"`). Every declared name is unique across all lists. A scalar in
//!   `params` may declare a default, `dt = 0.2`: a constant (number literals and built-in
//!   constants combined with `+ - * /` and unary `-`, finite); a default anywhere else, on a
//!   vector, or reading a declared name is an error.
//! - `obstacles[M] { fields }`: `M` obstacles, each with per-stage values `fields`, readable
//!   only inside barriers.
//! - `dynamics { .. }`: `let name = expr;` bindings and one `state = expr;` per state. All
//!   right-hand sides read the current stage (assignments are simultaneous).
//! - `ode { .. }` instead of `dynamics`, for continuous-time models: the same form, with each
//!   right-hand side the time derivative of its state (`px = vx; vx = ax / m;`), and with it
//!   `integrator = method(step);` or `integrator = method(step, substeps = n);`. The methods are
//!   `euler` (`x+ = x + h f(x)`) and `rk4` (`k1 = f(x)`, `k2 = f(x + h/2 k1)`,
//!   `k3 = f(x + h/2 k2)`, `k4 = f(x + h k3)`, `x+ = x + h/6 (k1 + 2 k2 + 2 k3 + k4)`), applied
//!   `n` times (an integer literal from 1 to 100, default 1) with `h = step / n`, the input and
//!   parameters held over the step. The step is the stage length: an expression of parameters,
//!   stage parameters and constants (`dt`, `tf / 20.0`; a constant must be positive). The
//!   expansion is symbolic, so `StageFn::Dynamics` is the discrete map itself: its derivatives,
//!   Hessians and the relative degrees of barriers are those of the expanded steps (the code and
//!   its compile time grow linearly with `n`).
//!
//!   ```text
//!   ode {
//!       th = w;
//!       w = (tq - b * w) / (m * l * l) - g / l * th.sin();
//!   }
//!   integrator = rk4(dt, substeps = 2);
//!   ```
//! - `stage_cost { .. }`, `terminal_cost { .. }`, `barrier name { .. }`: `let` bindings followed
//!   by one expression without `;`. The terminal cost must not read inputs; a barrier must not
//!   read inputs and must depend on a state; obstacle fields are read only in barriers.
//! - `bounds { name: lo..=hi, .. }`: states or inputs, each side optional (`lo..`, `..=hi`).
//!   A side is a constant (number literals and built-in constants combined with `+ - * /` and
//!   unary `-`) or one scalar parameter scaled by a constant on either side: `p`, `-p`,
//!   `0.5 * p`, `p * 0.5`, `p / 2.0`, `-(p / 4.0)`. A side with a non-finite value (such as a
//!   division by zero) is an error.
//! - `path { a >= b; c <= d; }`: rows, with `let` bindings allowed between them. The value of a
//!   row is `a - b` for `a >= b` and `b - a` for `a <= b`, constrained `>= 0`. Rows whose value
//!   depends on an input become `StageFn::Path` (imposed at `k = 0..N-1`); the others become
//!   `StageFn::StatePath` (imposed at `k = 1..N`), both in source order.
//! - Safety lines: `distance(h);`, `dcbf(h, gamma);`, `soft_dcbf(h, gamma, alpha);` with an
//!   optional `norm = l1` (the default) or `norm = l2sq`, and `gcbf(h, eta);` with an optional
//!   `degree = d` overriding the computed relative degree. Rates and penalties take the forms
//!   of a bound side (`gamma`, `0.1`, `gamma / 2.0`, ...).
//!
//! Expressions use `+ - * /`, unary `-`, parentheses, number literals, the built-in constants
//! `PI`, `E` and `TAU` (the `f64` constants of the same names), declared names, `let`
//! names, vector elements `goal[1]` (literal index, range checked), and the functions `sqrt,
//! exp, ln, sin, cos, tan, tanh, atan2, hypot, powi, powf`, as methods (`x.sqrt()`,
//! `y.atan2(x)`, `a.hypot(b)`, `x.powi(2)`, `x.powf(y)`) or free calls (`sqrt(x)`,
//! `atan2(y, x)`). The exponent of `powi` is an integer literal. Non-smooth functions (`abs`,
//! `min`, `max`, `signum`, `floor`, ...) are rejected. The names `PI`, `E` and `TAU` are
//! reserved: declaring one, or binding one with `let`, is an error (so a constant never
//! silently changes meaning). Paths (`std::f64::consts::PI`, `f64::sqrt`, `a::b`) are not
//! supported; the error names the built-in constant or function to write instead.
//!
//! # Derivative conventions
//!
//! Derivatives are the textbook ones, built symbolically with constant folding and the
//! identities `x*0 = 0`, `x*1 = x`, `x+0 = x`, `x-x = 0`. They are not defined where the
//! function is not differentiable: `sqrt` at `0`, `hypot` at `(0, 0)`, `atan2` at `(0, 0)`,
//! `ln` and `powf(a, b)` for `a <= 0`; evaluating there yields non-finite values, so a spec must
//! keep such points out of its domain (a barrier `hypot` is fine away from the obstacle centre).
//!
//! # What is emitted
//!
//! `struct Name;` (deriving `Clone, Copy, Debug, Default`), inherent constants `NX, NU, NP, NS,
//! NO, HORIZON, OBSTACLES` and index constants `STATE_<NAME>`, `INPUT_<NAME>`, `PARAM_<NAME>`,
//! `STAGE_PARAM_<NAME>` (first element of a vector), `SPEC_JSON` (the spec's portable
//! description: layout, bounds, safety lines and every function's expression DAG, schema v1 of
//! `codegen/README.md`, also returned by `OcpModel::spec_json`), and the `OcpModel` impl. The
//! emitted code names the runtime as `::ocp::__private`, so the crate using the macro depends on
//! the `ocp` facade, which re-exports both.
//!
//! Next to the model, with the model's visibility, come the structs that carry its values by
//! name (deriving `Clone, Copy, Debug, PartialEq`, one public field per declaration in spec
//! order, `f64` for a scalar and `[f64; K]` for a vector `name[K]`), each with `to_array()`
//! (the values in layout order) and `apply`, which writes them into an `OcpSolver<Name>`:
//!
//! - `NameParams`, always: `apply(&mut solver)` sets the global parameters; it implements
//!   `Default` when every parameter declares a default.
//! - `NameStageParams`, when `stage_params` declares a value: `apply(&mut solver, k)` sets
//!   those of stage `k`.
//! - `NameObstacle`, when the spec declares obstacles: `apply(&mut solver, k, i)` sets
//!   obstacle `i` at stage `k`.
//!
//! These structs are not emitted after an error. The functions are
//! `Dynamics` (`nx` outputs), `StageCost`, `TerminalCost`, `Path`, `StatePath` and
//! `Barrier(b)` (one output each call, for one obstacle). Jacobians have columns `[x; u]`;
//! Hessians are the lower triangle of `sum_i w_i d2F_i/d(x,u)2`; patterns are sorted by column,
//! then row. A `StageFn::Barrier(b)` with no barrier `b` has an empty [`FnInfo`] (zero outputs)
//! and its evaluation writes nothing.
//!
//! # Errors
//!
//! Every problem is reported in one compile, each pointing at the offending tokens: unknown
//! names, wrong dimensions or indices, duplicate declarations, sections or assignments,
//! unsupported functions or operators, wrong argument counts, missing sections, missing
//! dynamics (at the state's declaration in `states { .. }`), barriers that read inputs, do not
//! depend on the state, or never reach the input through the dynamics, unknown barriers and
//! wrong arities in safety lines, a terminal cost reading an input, a bad horizon, obstacle
//! fields outside barriers, relative degrees above the horizon, and for `ode`: both `ode` and
//! `dynamics` given, a state without a derivative, a missing `integrator` or time step, an
//! unknown method (with a suggestion), a sub-step count that is not an integer literal from 1 to
//! 100, a time step reading a state or an input, and an `integrator` beside `dynamics`. On error the struct is
//! still emitted (with a stub impl) so that uses elsewhere do not produce follow-up errors.
//!
//! A cause is reported once per name, at its first occurrence, with the number of occurrences
//! when there are several (``unknown name `spd` (4 occurrences, the first is shown)``), and a
//! `let` whose value has errors adds none where it is used.
//!
//! An unknown name, section keyword or barrier comes with a "did you mean" suggestion when a
//! known one is within a small edit distance (one edit per three characters, fewer edits than
//! characters; letter case alone always counts): `w_poss` suggests `w_pos`, `stage_cots`
//! suggests `stage_cost`.
//!
//! # Relative degree
//!
//! With `D_1` the states of `x_{t+1}` depending structurally on `u_t` and `D_{j+1}` the states
//! of `x_{t+j+1}` depending on a state in `D_j`, a barrier's degree is the least `j` for which it
//! reads a state in `D_j` (exact discretisation of a double integrator: 1; forward Euler: 2;
//! unicycle: 1). For `ode` it is read off the expanded map: a double integrator integrated by
//! `rk4` has degree 1 like its exact discretisation, by one `euler` step 2 like forward Euler,
//! and by `euler` with `substeps = 2` or more 1 (the second sub-step carries the new velocity
//! into the position).
//!
//! [`FnInfo`]: https://docs.rs/ocp-runtime
#![warn(missing_docs)]

use proc_macro::TokenStream;

mod check;
mod checked;
mod ctxt;
mod decls;
mod degree;
mod diff;
mod emit;
mod export;
mod ir;
mod items;
mod keyword;
mod lower;
mod names;
mod ode;
mod parse;
mod values;

/// Declares an optimal-control problem (grammar documented in the crate docs).
#[proc_macro]
pub fn ocp(input: TokenStream) -> TokenStream {
    expand(input.into()).into()
}

fn expand(input: proc_macro2::TokenStream) -> proc_macro2::TokenStream {
    let spec = match parse::parse_spec(input) {
        Ok(spec) => spec,
        Err((header, e)) => return emit::fallback(header.as_ref(), e),
    };
    match check::check(spec) {
        Ok(mut model) => emit::emit(&mut model),
        Err((header, e)) => emit::fallback(Some(&header), e),
    }
}

#[cfg(test)]
mod tests {
    use proc_macro2::TokenTree;

    fn idents(ts: proc_macro2::TokenStream, out: &mut Vec<String>) {
        for t in ts {
            match t {
                TokenTree::Ident(i) => out.push(i.to_string()),
                TokenTree::Group(g) => idents(g.stream(), out),
                _ => {}
            }
        }
    }

    #[test]
    fn emitted_code_is_straight_line() {
        let spec: proc_macro2::TokenStream = quote::quote! {
            pub struct Uni;
            horizon = 10;
            states { px, py, theta }
            inputs { v, omega }
            params { dt, r }
            obstacles[3] { ox, oy }
            dynamics {
                px = px + dt * v * theta.cos();
                py = py + dt * v * theta.sin();
                theta = theta + dt * omega;
            }
            stage_cost { px * px + py * py + v * v + omega * omega }
            barrier h { ((px - ox).powi(2) + (py - oy).powi(2)).sqrt() - r }
            distance(h);
        };
        let out = super::expand(spec);
        let mut names = Vec::new();
        idents(out, &mut names);
        // The only `for` is the one of `impl OcpModel for Uni`.
        assert_eq!(names.iter().filter(|n| *n == "for").count(), 1);
        for banned in [
            "while",
            "loop",
            "Vec",
            "vec",
            "Box",
            "String",
            "compile_error",
        ] {
            assert!(
                !names.iter().any(|n| n == banned),
                "emitted code uses `{banned}`"
            );
        }
        assert!(names.iter().any(|n| n == "OcpModel"));
    }
}
