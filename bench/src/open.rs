//! OpEn, the peer solver of the replays: the crate `optimization_engine` (PANOC inside an
//! augmented Lagrangian method) on exactly the NLP our SQP solves, from the same starting point.
//!
//! Our NLP `min f(z) s.t. c_E(z) = 0, c_I(z) >= 0, l <= z <= u` ([`Nlp`], transcribed by
//! [`OcpNlp`]) is given to OpEn as
//!
//! ```text
//! min f(z)   s.t.   z in U,   F1(z) in C
//! ```
//!
//! with the decision vector `z` our NLP's variables (states, inputs and slacks, in
//! `OcpNlp`'s order), `U` the box of the variable bounds (infinite where a side is unbounded),
//! which PANOC keeps by projection, and `F1 = c` with `C` the box `[0, 0]` on the `m_eq`
//! equality rows and `[0, +inf)` on the inequality rows, which the ALM handles. OpEn's
//! penalty-method mapping `F2` is not used. The ALM's `JF1(z)' y` products come from our sparse
//! Jacobian.

use crate::record::Instance;
use ocp_runtime::{Nlp, OcpModel, OcpNlp};
use optimization_engine::alm::{
    AlmCache, AlmFactory, AlmOptimizer, AlmOptimizerStatus, AlmProblem, NO_JACOBIAN_MAPPING,
    NO_MAPPING,
};
use optimization_engine::constraints::Rectangle;
use optimization_engine::panoc::PANOCCache;
use optimization_engine::{FunctionCallResult, SolverError};
use problems::registry::ModelOp;
use std::cell::RefCell;
use std::time::{Duration, Instant};

/// The version of `optimization_engine` that `Cargo.lock` pins (a test checks it).
pub const VERSION: &str = "0.12.0";

/// OpEn's settings of every solve, in one place.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Inner tolerance `epsilon` (PANOC's fixed-point residual and its AKKT test): our
    /// closed-loop stationarity tolerance.
    pub epsilon: f64,
    /// Outer tolerance `delta` on the ALM's infeasibility: our feasibility tolerance.
    pub delta: f64,
    /// The largest constraint or bound violation, recomputed at OpEn's point, of a success.
    pub max_violation: f64,
    pub max_outer_iterations: usize,
    /// PANOC iterations per inner problem.
    pub max_inner_iterations: usize,
    /// Wall-clock limit of one solve.
    pub max_time: Duration,
    pub lbfgs_memory: usize,
    /// OpEn's defaults, stated so that they show in the report: initial penalty `c0`, its
    /// update factor, the first inner tolerance, its update factor and the sufficient
    /// decrease coefficient that keeps the penalty.
    pub initial_penalty: f64,
    pub penalty_update_factor: f64,
    pub initial_inner_tolerance: f64,
    pub inner_tolerance_update_factor: f64,
    pub sufficient_decrease: f64,
    /// The ALM's multipliers are kept in `[-y_max, y_max]` (OpEn's set `Y`).
    pub y_max: f64,
}

/// The settings of the bench (`solver-bench --open-epsilon` replaces `epsilon`).
pub const SETTINGS: Settings = Settings {
    epsilon: 1e-4,
    delta: 1e-6,
    max_violation: 1e-6,
    max_outer_iterations: 50,
    max_inner_iterations: 5000,
    max_time: Duration::from_secs(1),
    lbfgs_memory: 10,
    initial_penalty: 10.0,
    penalty_update_factor: 5.0,
    initial_inner_tolerance: 0.1,
    inner_tolerance_update_factor: 0.1,
    sufficient_decrease: 0.1,
    y_max: 1e12,
};

/// One OpEn solve, judged.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    /// OpEn's exit status (`Converged`, `NotConvergedIterations`, `NotConvergedOutOfTime`) or
    /// the error it returned.
    pub status: String,
    pub converged: bool,
    /// Largest violation of a constraint row or a bound at OpEn's point, by our evaluation
    /// (infinite when not finite).
    pub violation: f64,
    /// Converged and `violation <= max_violation`.
    pub success: bool,
    pub outer_iterations: usize,
    pub inner_iterations: usize,
    /// OpEn's point.
    pub z: Vec<f64>,
    /// Its first input `u_0`.
    pub u0: Vec<f64>,
    /// Wall time of the solve (the problem's set-up and `AlmOptimizer::solve`), seconds.
    pub time: f64,
}

/// OpEn on one model: our NLP, OpEn's cache (allocated once, reused by every solve) and the
/// boxes `U`, `C`, `Y`.
pub struct OpenSolver<M: OcpModel> {
    settings: Settings,
    /// The closures OpEn calls are `Fn`; our NLP evaluates through `&mut self`.
    nlp: RefCell<OcpNlp<M>>,
    /// The Jacobian pattern (copied out of the shape) and a buffer for its values.
    jac_rows: Vec<usize>,
    jac_cols: Vec<usize>,
    jac: RefCell<Vec<f64>>,
    cache: AlmCache,
    c_lo: Vec<f64>,
    c_hi: Vec<f64>,
    y_lo: Vec<f64>,
    y_hi: Vec<f64>,
    /// `U` of the loaded instance (bounds may depend on the parameters).
    u_lo: Vec<f64>,
    u_hi: Vec<f64>,
    /// The ALM's starting multipliers, OpEn's sign.
    y0: Vec<f64>,
    /// Bound values in the order of `lower_bounded` / `upper_bounded`, and constraint values.
    lo: Vec<f64>,
    up: Vec<f64>,
    c: Vec<f64>,
}

impl<M: OcpModel> OpenSolver<M> {
    pub fn new(model: M, settings: Settings) -> Result<Self, String> {
        let nlp = OcpNlp::new(model).map_err(|e| e.to_string())?;
        let sh = nlp.shape().clone();
        let (n, m) = (sh.n, sh.m());
        let row = |eq: f64, ineq: f64| -> Vec<f64> {
            (0..m)
                .map(|r| if r < sh.m_eq { eq } else { ineq })
                .collect()
        };
        let panoc = PANOCCache::new(n, settings.epsilon, settings.lbfgs_memory);
        Ok(OpenSolver {
            settings,
            nlp: RefCell::new(nlp),
            jac: RefCell::new(vec![0.0; sh.jacobian.nnz()]),
            jac_rows: sh.jacobian.rows,
            jac_cols: sh.jacobian.cols,
            cache: AlmCache::new(panoc, m, 0),
            c_lo: vec![0.0; m],
            c_hi: row(0.0, f64::INFINITY),
            y_lo: vec![-settings.y_max; m],
            y_hi: row(settings.y_max, 0.0),
            u_lo: vec![f64::NEG_INFINITY; n],
            u_hi: vec![f64::INFINITY; n],
            y0: vec![0.0; m],
            lo: vec![0.0; sh.lower_bounded.len()],
            up: vec![0.0; sh.upper_bounded.len()],
            c: vec![0.0; m],
        })
    }

    /// Loads the data of `inst` (initial state, parameters, obstacles), sets `U` from the
    /// bounds and the starting multipliers from the instance's.
    ///
    /// A cold instance records zero multipliers ([`to_open_sign`] turns the others).
    pub fn load(&mut self, inst: &Instance) {
        let nlp = self.nlp.get_mut();
        // Every value was accepted by the same model in closed loop: the setters cannot refuse.
        let _ = nlp.set_initial_state(&inst.x_init);
        let _ = nlp.set_params(&inst.p);
        for (k, stage) in inst.obstacles.iter().enumerate() {
            for (i, o) in stage.iter().enumerate() {
                let _ = nlp.set_obstacle(k, i, o);
            }
        }
        nlp.bounds(&mut self.lo, &mut self.up);
        let sh = nlp.shape();
        self.u_lo.fill(f64::NEG_INFINITY);
        self.u_hi.fill(f64::INFINITY);
        for (&i, &l) in sh.lower_bounded.iter().zip(&self.lo) {
            self.u_lo[i] = l;
        }
        for (&i, &u) in sh.upper_bounded.iter().zip(&self.up) {
            self.u_hi[i] = u;
        }
        to_open_sign(&inst.lam, &mut self.y0);
    }

    /// Solves `inst` from its recorded starting point and judges the result.
    pub fn solve(&mut self, inst: &Instance) -> Outcome {
        self.load(inst);
        let mut z = inst.z.clone();
        let t0 = Instant::now();
        let r = self.run(&mut z);
        let time = t0.elapsed().as_secs_f64();
        let (status, converged, outer, inner) = match &r {
            Ok(s) => (
                format!("{:?}", s.exit_status()),
                s.exit_status() == optimization_engine::core::ExitStatus::Converged,
                s.num_outer_iterations(),
                s.num_inner_iterations(),
            ),
            Err(e) => (format!("Error: {e}"), false, 0, 0),
        };
        let violation = self.violation(&z);
        Outcome {
            status,
            converged,
            violation,
            success: converged && violation <= self.settings.max_violation,
            outer_iterations: outer,
            inner_iterations: inner,
            u0: self.u0(&z),
            z,
            time,
        }
    }

    /// OpEn's solve from `z` with the loaded data (what the timer measures).
    fn run(&mut self, z: &mut [f64]) -> Result<AlmOptimizerStatus, SolverError> {
        let s = self.settings;
        if self.u_lo.iter().zip(&self.u_hi).any(|(l, u)| !(l <= u)) {
            // Rectangle::new would panic on crossed bounds.
            return Err(SolverError::InvalidProblemState("crossed variable bounds"));
        }
        let (nlp, jac) = (&self.nlp, &self.jac);
        let (rows, cols) = (&self.jac_rows, &self.jac_cols);
        let f = |z: &[f64], cost: &mut f64| -> FunctionCallResult {
            *cost = nlp.borrow_mut().objective(z);
            Ok(())
        };
        let df = |z: &[f64], g: &mut [f64]| -> FunctionCallResult {
            nlp.borrow_mut().gradient(z, g);
            Ok(())
        };
        let f1 = |z: &[f64], c: &mut [f64]| -> FunctionCallResult {
            nlp.borrow_mut().constraints(z, c);
            Ok(())
        };
        // JF1(z)' d from the sparse Jacobian, entry k at (rows[k], cols[k]).
        let jf1t = |z: &[f64], d: &[f64], out: &mut [f64]| -> FunctionCallResult {
            let mut j = jac.borrow_mut();
            nlp.borrow_mut().jacobian(z, &mut j);
            transpose_times(rows, cols, &j, d, out);
            Ok(())
        };
        let set_c = Rectangle::new(Some(&self.c_lo), Some(&self.c_hi));
        let set_y = Rectangle::new(Some(&self.y_lo), Some(&self.y_hi));
        let set_u = Rectangle::new(Some(&self.u_lo), Some(&self.u_hi));
        let factory = AlmFactory::new(
            f,
            df,
            Some(&f1),
            Some(jf1t),
            NO_MAPPING,
            NO_JACOBIAN_MAPPING,
            Some(set_c),
            0,
        );
        let psi = |z: &[f64], xi: &[f64], cost: &mut f64| factory.psi(z, xi, cost);
        let d_psi = |z: &[f64], xi: &[f64], g: &mut [f64]| factory.d_psi(z, xi, g);
        let m = self.c.len();
        let problem = AlmProblem::new(
            set_u,
            Some(set_c),
            Some(set_y),
            psi,
            d_psi,
            Some(&f1),
            NO_MAPPING,
            m,
            0,
        );
        AlmOptimizer::new(&mut self.cache, problem)
            .with_epsilon_tolerance(s.epsilon)
            .with_delta_tolerance(s.delta)
            .with_max_outer_iterations(s.max_outer_iterations)
            .with_max_inner_iterations(s.max_inner_iterations)
            .with_max_duration(s.max_time)
            .with_initial_penalty(s.initial_penalty)
            .with_penalty_update_factor(s.penalty_update_factor)
            .with_initial_inner_tolerance(s.initial_inner_tolerance)
            .with_inner_tolerance_update_factor(s.inner_tolerance_update_factor)
            .with_sufficient_decrease_coefficient(s.sufficient_decrease)
            .with_initial_lagrange_multipliers(&self.y0)
            .solve(z)
    }

    /// The largest violation at `z` of a constraint row (`|c_E|`, `-c_I`) or a bound, by our
    /// evaluation with the loaded data; infinite when any value is not finite.
    pub fn violation(&mut self, z: &[f64]) -> f64 {
        let nlp = self.nlp.get_mut();
        nlp.constraints(z, &mut self.c);
        let m_eq = nlp.shape().m_eq;
        let rows = self.c.iter().enumerate();
        let rows = rows.map(|(r, &v)| if r < m_eq { v.abs() } else { -v });
        let lower = self.u_lo.iter().zip(z).map(|(l, x)| l - x);
        let upper = self.u_hi.iter().zip(z).map(|(u, x)| x - u);
        rows.chain(lower).chain(upper).fold(
            0.0,
            |w, v| if v.is_nan() { f64::INFINITY } else { w.max(v) },
        )
    }

    /// The first input `u_0` of `z`, as `OcpSolver::input(0)` reads it.
    fn u0(&self, z: &[f64]) -> Vec<f64> {
        let nlp = self.nlp.borrow();
        let o = nlp.input_offset(0);
        z[o..o + nlp.layout().nu()].to_vec()
    }
}

/// `out = J' d` for the sparse `J` with entry `k` at `(rows[k], cols[k])` of value `vals[k]`.
fn transpose_times(rows: &[usize], cols: &[usize], vals: &[f64], d: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for ((&r, &c), &v) in rows.iter().zip(cols).zip(vals) {
        out[c] += v * d[r];
    }
}

/// Our constraint multipliers `lambda` in OpEn's sign, `y = -lambda`.
///
/// OpEn's Lagrangian is `f(z) + y' F1(z)` (`AlmOptimizer`'s documentation) and its update
/// `y+ = y + c (F1(z) - P_C(F1(z) + y / c))` keeps `y <= 0` on a row with `C_i = [0, +inf)`;
/// ours is `f(z) - lambda' c(z)` with `lambda >= 0` on `c_I >= 0` ([`Nlp`]). Stationarity
/// `grad f + J' y = grad f - J' lambda` holds with `y = -lambda` on every row, equality or
/// inequality. (The bound multipliers have no counterpart: PANOC keeps `U` by projection.)
pub fn to_open_sign(lambda: &[f64], y: &mut [f64]) {
    for (y, l) in y.iter_mut().zip(lambda) {
        *y = -l;
    }
}

/// The replays of one instance with OpEn: the wall time of each, the last one's outcome.
#[derive(Clone, Debug, Default)]
pub struct OpenTiming {
    pub times: Vec<f64>,
    /// Without its point `z`.
    pub last: Outcome,
}

/// Timed OpEn replays of the instances of one model, whichever it is.
pub trait OpenReplay {
    /// Solves the instances `idx` of `all` once each.
    fn replay(&mut self, all: &[Instance], idx: &[usize], out: &mut [OpenTiming]);
}

impl<M: OcpModel> OpenReplay for OpenSolver<M> {
    fn replay(&mut self, all: &[Instance], idx: &[usize], out: &mut [OpenTiming]) {
        for &i in idx {
            let mut o = self.solve(&all[i]);
            o.z = Vec::new();
            out[i].times.push(o.time);
            out[i].last = o;
        }
    }
}

/// OpEn on the model of a registry controller, with these settings.
pub struct NewOpen(pub Settings);

impl ModelOp for NewOpen {
    type Output = Result<Box<dyn OpenReplay>, String>;

    fn apply<M: OcpModel + Default + Send + 'static>(self, model: M) -> Self::Output {
        Ok(Box::new(OpenSolver::new(model, self.0)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::ClosedLoop;
    use ocp_runtime::OcpSolver;
    use problems::double_integrator::DiMpcDc;
    use problems::registry::{self, Kind, Robot};

    /// The instances of one closed-loop episode (test case 0) of the double integrator's
    /// MPC-DC, as `solver-bench` records them.
    fn episode() -> Vec<Instance> {
        let (robot, kind) = (Robot::DoubleIntegrator, Kind::MpcDc);
        let run = ClosedLoop {
            robot,
            kind,
            gamma: 0.1,
            cases: 1,
        };
        registry::with_model(robot, kind, run).expect("the episode runs")
    }

    /// Our SQP solver of MPC-DC with the data of `inst` and `z` as its iterate.
    fn solver_at(inst: &Instance, z: &[f64]) -> OcpSolver<DiMpcDc> {
        let mut s = OcpSolver::new(DiMpcDc, registry::settings()).unwrap();
        s.set_initial_state(&inst.x_init).unwrap();
        s.set_params(&inst.p).unwrap();
        for (k, stage) in inst.obstacles.iter().enumerate() {
            for (i, o) in stage.iter().enumerate() {
                s.set_obstacle(k, i, o).unwrap();
            }
        }
        s.set_warm_start(z, None).unwrap();
        s
    }

    /// ocp-runtime's own check of `z` against the constraints and bounds of `inst`: the
    /// worst violation beyond its feasibility tolerance, if any.
    fn worst_violation(inst: &Instance, z: &[f64]) -> Option<f64> {
        let mut s = solver_at(inst, z);
        assert_eq!(s.sqp().settings().tol_feasibility, SETTINGS.max_violation);
        s.worst_violation().map(|v| v.amount)
    }

    /// A recorded warm instance that starts from our SQP's solution of it, with its
    /// multipliers.
    fn at_our_solution() -> Instance {
        let mut inst = episode()
            .into_iter()
            .find(|i| !i.cold && i.status.is_ok())
            .expect("a warm step our SQP solved");
        let mut s = solver_at(&inst, &inst.z);
        s.set_warm_start(&inst.z, Some(&inst.lam)).unwrap();
        assert!(s.solve().status.is_ok());
        inst.z = s.primal().to_vec();
        inst.lam = s.multipliers().to_vec();
        inst.u0 = s.input(0).to_vec();
        inst
    }

    #[test]
    fn a_success_holds_the_constraints_by_ocp_runtimes_own_check() {
        let inst = at_our_solution();
        // At the bench's epsilon 1e-4 OpEn's inner solutions leave the constraints by more
        // than 1e-6 and its ALM raises the penalty until PANOC overflows; 1e-6 converges here.
        let settings = Settings {
            epsilon: 1e-6,
            ..SETTINGS
        };
        let mut open = OpenSolver::new(DiMpcDc, settings).unwrap();
        let o = open.solve(&inst);
        assert!(o.success, "{o:?}");
        assert!(o.violation <= 1e-6, "{}", o.violation);
        assert_eq!(worst_violation(&inst, &o.z), None);
        assert_eq!(o.u0, solver_at(&inst, &o.z).input(0));
        let du0 = o.u0.iter().zip(&inst.u0).map(|(a, b)| (a - b).abs());
        assert!(
            du0.fold(0.0, f64::max) <= 1e-3,
            "{:?} vs {:?}",
            o.u0,
            inst.u0
        );
    }

    #[test]
    fn an_infeasible_instance_is_not_a_success() {
        let mut all = episode();
        let mut inst = all.swap_remove(3);
        // A disc of radius 5 m around the robot at every stage: in 2 s at 0.8 m/s it cannot
        // get out, and the distance rows of stages 1..N cannot hold.
        let (x, y) = (inst.x_init[0], inst.x_init[1]);
        for stage in &mut inst.obstacles {
            stage[0] = vec![x, y, 5.0];
        }
        let mut open = OpenSolver::new(DiMpcDc, SETTINGS).unwrap();
        let o = open.solve(&inst);
        assert!(!o.success, "{o:?}");
        assert!(o.violation > 1e-6, "{o:?}");
        assert!(worst_violation(&inst, &o.z).is_some());
    }

    #[test]
    fn the_jacobian_products_match_finite_differences() {
        let all = episode();
        let inst = all.iter().find(|i| !i.cold).unwrap();
        let mut open = OpenSolver::new(DiMpcDc, SETTINGS).unwrap();
        open.load(inst);
        let (n, m) = (inst.z.len(), inst.lam.len());
        let d: Vec<f64> = (0..m).map(|r| ((r * 7 % 11) as f64 - 5.0) / 3.0).collect();
        let nlp = open.nlp.get_mut();
        let mut j = vec![0.0; open.jac_rows.len()];
        nlp.jacobian(&inst.z, &mut j);
        let mut jt_d = vec![0.0; n];
        transpose_times(&open.jac_rows, &open.jac_cols, &j, &d, &mut jt_d);
        let mut c = vec![0.0; m];
        let mut d_c = |z: &[f64]| -> f64 {
            nlp.constraints(z, &mut c);
            c.iter().zip(&d).map(|(c, d)| c * d).sum()
        };
        let h = 1e-6;
        for v in 0..n {
            let mut z = inst.z.clone();
            z[v] += h;
            let up = d_c(&z);
            z[v] -= 2.0 * h;
            let fd = (up - d_c(&z)) / (2.0 * h);
            assert!(
                (fd - jt_d[v]).abs() <= 1e-5 * (1.0 + fd.abs()),
                "variable {v}"
            );
        }
    }

    #[test]
    fn our_multipliers_negated_make_opens_lagrangian_stationary() {
        let all = episode();
        let inst = all.iter().find(|i| !i.cold && i.status.is_ok()).unwrap();
        let mut s = solver_at(inst, &inst.z);
        assert!(s.solve().status.is_ok());
        let (z, lam) = (s.primal().to_vec(), s.multipliers().to_vec());
        let mut open = OpenSolver::new(DiMpcDc, SETTINGS).unwrap();
        open.load(inst);
        let mut y = vec![0.0; lam.len()];
        to_open_sign(&lam, &mut y);
        // grad f + J' y + mu_upper - mu_lower, the gradient of OpEn's Lagrangian with the
        // bound multipliers of our solution.
        let mut residual = |y: &[f64]| -> f64 {
            let nlp = open.nlp.get_mut();
            let mut j = vec![0.0; open.jac_rows.len()];
            nlp.jacobian(&z, &mut j);
            let (mut g, mut jt_y) = (vec![0.0; z.len()], vec![0.0; z.len()]);
            nlp.gradient(&z, &mut g);
            transpose_times(&open.jac_rows, &open.jac_cols, &j, y, &mut jt_y);
            let bounds = s.upper_bound_multipliers().iter();
            let bounds = bounds.zip(s.lower_bound_multipliers()).map(|(u, l)| u - l);
            let r = g.iter().zip(&jt_y).zip(bounds);
            r.map(|((g, j), b)| (g + j + b).abs()).fold(0.0, f64::max)
        };
        let flipped: Vec<f64> = y.iter().map(|v| -v).collect();
        let (right, wrong) = (residual(&y), residual(&flipped));
        assert!(right <= 1e-3, "{right}");
        assert!(wrong > 1e-1, "{wrong}");
    }

    #[test]
    fn the_version_is_the_locked_one() {
        let lock = include_str!("../../Cargo.lock");
        let entry = format!("name = \"optimization_engine\"\nversion = \"{VERSION}\"\n");
        assert!(lock.contains(&entry), "Cargo.lock does not pin {VERSION}");
    }
}
