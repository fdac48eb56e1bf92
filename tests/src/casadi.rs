//! A safe wrapper around one function of the CasADi-generated C code in `codegen/generated/`.
//!
//! Every generated function `F` follows the CasADi C convention:
//! `int F(const double** arg, double** res, long long* iw, double* w, int mem)`, with its work
//! sizes from `F_work` and its (dense, compact) argument shapes from `F_sparsity_in/out`.

use std::os::raw::c_int;

type Eval =
    unsafe extern "C" fn(*const *const f64, *mut *mut f64, *mut i64, *mut f64, c_int) -> c_int;
type Work = unsafe extern "C" fn(*mut i64, *mut i64, *mut i64, *mut i64) -> c_int;
type Sparsity = unsafe extern "C" fn(i64) -> *const i64;
type Count = unsafe extern "C" fn() -> i64;

/// The C entry points of one generated function.
#[derive(Clone, Copy)]
struct Symbols {
    eval: Eval,
    work: Work,
    sparsity_in: Sparsity,
    sparsity_out: Sparsity,
    n_in: Count,
    n_out: Count,
}

/// Declares the symbols of one generated function `$name` in a module `$m`.
macro_rules! symbols {
    ($m:ident, $($name:tt)+) => {
        pub mod $m {
            extern "C" {
                #[link_name = concat!($($name)+)]
                pub fn eval(a: *const *const f64, r: *mut *mut f64, iw: *mut i64, w: *mut f64, mem: std::os::raw::c_int) -> std::os::raw::c_int;
                #[link_name = concat!($($name)+, "_work")]
                pub fn work(a: *mut i64, r: *mut i64, iw: *mut i64, w: *mut i64) -> std::os::raw::c_int;
                #[link_name = concat!($($name)+, "_sparsity_in")]
                pub fn sparsity_in(i: i64) -> *const i64;
                #[link_name = concat!($($name)+, "_sparsity_out")]
                pub fn sparsity_out(i: i64) -> *const i64;
                #[link_name = concat!($($name)+, "_n_in")]
                pub fn n_in() -> i64;
                #[link_name = concat!($($name)+, "_n_out")]
                pub fn n_out() -> i64;
            }
        }
    };
}

/// The symbols of `$m::$sub` as a [`Symbols`] value.
macro_rules! table {
    ($($p:ident)::+) => {
        Symbols {
            eval: $($p)::+::eval,
            work: $($p)::+::work,
            sparsity_in: $($p)::+::sparsity_in,
            sparsity_out: $($p)::+::sparsity_out,
            n_in: $($p)::+::n_in,
            n_out: $($p)::+::n_out,
        }
    };
}

/// Declares, for every spec, the stage functions (value, `_jac`, `_hess`) and the NLP functions,
/// and a lookup by C name.
macro_rules! casadi {
    ($($spec:ident { $($f:ident),* })*) => {
        #[allow(dead_code, clippy::all)]
        mod sym {
            $(pub mod $spec {
                $(pub mod $f {
                    symbols!(value, stringify!($spec), "_", stringify!($f));
                    symbols!(jac, stringify!($spec), "_", stringify!($f), "_jac");
                    symbols!(hess, stringify!($spec), "_", stringify!($f), "_hess");
                })*
                symbols!(nlp_f, stringify!($spec), "_nlp_f");
                symbols!(nlp_grad_f, stringify!($spec), "_nlp_grad_f");
                symbols!(nlp_g, stringify!($spec), "_nlp_g");
                symbols!(nlp_jac_g, stringify!($spec), "_nlp_jac_g");
            })*
        }

        fn lookup(name: &str) -> Option<Symbols> {
            match name {
                $(
                    $(
                        concat!(stringify!($spec), "_", stringify!($f)) => Some(table!(sym::$spec::$f::value)),
                        concat!(stringify!($spec), "_", stringify!($f), "_jac") => Some(table!(sym::$spec::$f::jac)),
                        concat!(stringify!($spec), "_", stringify!($f), "_hess") => Some(table!(sym::$spec::$f::hess)),
                    )*
                    concat!(stringify!($spec), "_nlp_f") => Some(table!(sym::$spec::nlp_f)),
                    concat!(stringify!($spec), "_nlp_grad_f") => Some(table!(sym::$spec::nlp_grad_f)),
                    concat!(stringify!($spec), "_nlp_g") => Some(table!(sym::$spec::nlp_g)),
                    concat!(stringify!($spec), "_nlp_jac_g") => Some(table!(sym::$spec::nlp_jac_g)),
                )*
                _ => None,
            }
        }
    };
}

casadi! {
    di_dc { dynamics, stage_cost, terminal_cost, state_path, barrier }
    di_dcbf { dynamics, stage_cost, terminal_cost, state_path, barrier }
    di_scmpc { dynamics, stage_cost, terminal_cost, state_path, barrier }
    di_ours { dynamics, stage_cost, terminal_cost, state_path, barrier }
    uni_dc { dynamics, stage_cost, terminal_cost, barrier }
    uni_dcbf { dynamics, stage_cost, terminal_cost, barrier }
    uni_scmpc { dynamics, stage_cost, terminal_cost, barrier }
    uni_ours { dynamics, stage_cost, terminal_cost, barrier }
}

/// The number of entries of a dense argument from its compact CasADi sparsity
/// `[nrow, ncol, 1]` (a general pattern is rejected: every twin is dense).
fn dense_len(sp: *const i64, what: &str) -> usize {
    assert!(!sp.is_null(), "{what}: no sparsity");
    // SAFETY: a CasADi sparsity starts with `nrow, ncol` and, when compact dense, a `1`.
    let (nrow, ncol, dense) = unsafe { (*sp, *sp.add(1), *sp.add(2)) };
    assert_eq!(dense, 1, "{what}: not stored dense");
    (nrow * ncol) as usize
}

/// One generated function with its work vectors allocated once.
pub struct Function {
    name: String,
    sym: Symbols,
    in_len: Vec<usize>,
    out_len: Vec<usize>,
    arg: Vec<*const f64>,
    res: Vec<*mut f64>,
    iw: Vec<i64>,
    w: Vec<f64>,
}

impl Function {
    /// The generated function with C name `name` (e.g. `"di_ours_barrier_hess"`), if any.
    pub fn new(name: &str) -> Option<Function> {
        let sym = lookup(name)?;
        let (mut sa, mut sr, mut siw, mut sw) = (0i64, 0i64, 0i64, 0i64);
        // SAFETY: the C functions only read their arguments and write their output pointers.
        let (n_in, n_out, rc) = unsafe {
            let rc = (sym.work)(&mut sa, &mut sr, &mut siw, &mut sw);
            ((sym.n_in)() as usize, (sym.n_out)() as usize, rc)
        };
        assert_eq!(rc, 0, "{name}_work failed");
        let in_len = (0..n_in)
            .map(|i| dense_len(unsafe { (sym.sparsity_in)(i as i64) }, name))
            .collect();
        let out_len = (0..n_out)
            .map(|i| dense_len(unsafe { (sym.sparsity_out)(i as i64) }, name))
            .collect();
        Some(Function {
            name: name.to_string(),
            sym,
            in_len,
            out_len,
            arg: vec![std::ptr::null(); (sa as usize).max(n_in)],
            res: vec![std::ptr::null_mut(); (sr as usize).max(n_out)],
            iw: vec![0; siw as usize],
            w: vec![0.0; sw as usize],
        })
    }

    /// Like [`Function::new`], panicking when the function does not exist.
    pub fn get(name: &str) -> Function {
        Function::new(name).unwrap_or_else(|| panic!("no generated function {name}"))
    }

    /// The C name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Lengths of the (dense) inputs.
    pub fn input_lengths(&self) -> &[usize] {
        &self.in_len
    }

    /// Lengths of the (dense) outputs.
    pub fn output_lengths(&self) -> &[usize] {
        &self.out_len
    }

    /// Evaluates the function. Every slice must have exactly its declared length.
    pub fn eval(&mut self, args: &[&[f64]], out: &mut [&mut [f64]]) {
        assert_eq!(args.len(), self.in_len.len(), "{}: inputs", self.name);
        assert_eq!(out.len(), self.out_len.len(), "{}: outputs", self.name);
        for (i, (a, &n)) in args.iter().zip(&self.in_len).enumerate() {
            assert_eq!(a.len(), n, "{}: length of input {i}", self.name);
            self.arg[i] = a.as_ptr();
        }
        for (i, (r, &n)) in out.iter_mut().zip(&self.out_len).enumerate() {
            assert_eq!(r.len(), n, "{}: length of output {i}", self.name);
            self.res[i] = r.as_mut_ptr();
        }
        // SAFETY: every pointer refers to a live slice of the length the function expects, and
        // the work vectors have the sizes reported by `_work`.
        let rc = unsafe {
            (self.sym.eval)(
                self.arg.as_ptr(),
                self.res.as_mut_ptr(),
                self.iw.as_mut_ptr(),
                self.w.as_mut_ptr(),
                0,
            )
        };
        assert_eq!(rc, 0, "{} returned {rc}", self.name);
    }
}
