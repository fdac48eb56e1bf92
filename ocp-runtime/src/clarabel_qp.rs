//! The Clarabel QP backend: one persistent `DefaultSolver` per QP structure.
//!
//! The solver is created at the first solve, from that solve's data (so that Clarabel's
//! equilibration is computed from representative values), and from then on only updated in
//! place with `update_P/q/A/b`, which keeps the symbolic factorisation and the equilibration.
//! A solve that fails with an equilibration computed from another QP is set up again from its
//! own data and solved once more, and the new solver is kept: one odd QP at set-up would
//! otherwise spoil every later solve. Presolve is off (it
//! would forbid updates) and Clarabel's own output is silenced. Under a time budget
//! ([`SqpSettings::max_time`](crate::SqpSettings::max_time)) a termination callback stops an
//! interior-point solve at the deadline the SQP sets.

use crate::qp::{QpBackend, QpRequest, QpStatus, QpStructure};
use crate::settings::SettingsError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Interior-point iterations of one QP before it counts as failed.
const QP_MAX_ITER: u32 = 100;

/// No deadline, in [`Deadline`]'s encoding.
const NO_DEADLINE: u64 = u64::MAX;

/// A deadline shared with Clarabel's termination callback: nanoseconds after `epoch`.
#[derive(Clone, Debug)]
struct Deadline {
    epoch: Instant,
    nanos: Arc<AtomicU64>,
}

impl Deadline {
    fn new() -> Self {
        Deadline {
            epoch: Instant::now(),
            nanos: Arc::new(AtomicU64::new(NO_DEADLINE)),
        }
    }

    fn set(&self, deadline: Option<Instant>) {
        let nanos = deadline.map_or(NO_DEADLINE, |d| {
            let after = d.saturating_duration_since(self.epoch).as_nanos();
            u64::try_from(after).unwrap_or(NO_DEADLINE - 1)
        });
        self.nanos.store(nanos, Ordering::Relaxed);
    }

    fn passed(&self) -> bool {
        let nanos = self.nanos.load(Ordering::Relaxed);
        nanos != NO_DEADLINE && self.epoch.elapsed().as_nanos() >= u128::from(nanos)
    }
}

/// Clarabel's own settings, those [`QpRequest`] does not set; built with
/// [`ClarabelSettings::new`], which refuses a value Clarabel cannot use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClarabelSettings {
    max_step_fraction: f64,
}

impl ClarabelSettings {
    /// Settings with the fraction of the distance to the cone boundary that one
    /// interior-point step may cover (Clarabel's `max_step_fraction`).
    ///
    /// # Errors
    /// A fraction outside `(0, 1)`.
    pub fn new(max_step_fraction: f64) -> Result<Self, SettingsError> {
        if !(max_step_fraction > 0.0 && max_step_fraction < 1.0) {
            return Err(SettingsError {
                field: "max_step_fraction",
                reason: "must lie in (0, 1)",
            });
        }
        Ok(ClarabelSettings { max_step_fraction })
    }

    /// The step fraction: 0.999 by default rather than Clarabel's own 0.99, since the SQP's
    /// QPs are warm in the sense that their active set changes little, and the longer steps
    /// take fewer interior-point iterations at the same status.
    pub fn max_step_fraction(&self) -> f64 {
        self.max_step_fraction
    }
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        ClarabelSettings {
            max_step_fraction: 0.999,
        }
    }
}

/// Clarabel behind [`QpBackend`].
pub struct ClarabelQp {
    structure: QpStructure,
    settings: Option<DefaultSettings<f64>>,
    solver: Option<DefaultSolver<f64>>,
    x: Vec<f64>,
    y: Vec<f64>,
    /// Owned copies of the data (Clarabel's update methods take sized containers).
    buf: [Vec<f64>; 4],
    iterations: usize,
    /// The deadline of the following solves, when the settings have a time budget.
    deadline: Option<Deadline>,
}

impl ClarabelQp {
    fn settings_from(r: QpRequest, s: &ClarabelSettings) -> Option<DefaultSettings<f64>> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(QP_MAX_ITER)
            .tol_gap_abs(r.tol)
            .tol_gap_rel(r.tol)
            .tol_feas(r.tol)
            .equilibrate_enable(true)
            .iterative_refinement_enable(false)
            .max_step_fraction(s.max_step_fraction)
            .build()
            .ok()
    }

    fn setup(&mut self, p: &[f64], q: &[f64], a: &[f64], b: &[f64]) -> bool {
        let st = &self.structure;
        let Some(settings) = self.settings.clone() else {
            return false;
        };
        let pm = CscMatrix::new(
            st.n,
            st.n,
            st.p_colptr.clone(),
            st.p_rowval.clone(),
            p.to_vec(),
        );
        let am = CscMatrix::new(
            st.m,
            st.n,
            st.a_colptr.clone(),
            st.a_rowval.clone(),
            a.to_vec(),
        );
        let mut cones = Vec::new();
        if st.n_zero > 0 {
            cones.push(SupportedConeT::ZeroConeT(st.n_zero));
        }
        if st.n_nonneg > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(st.n_nonneg));
        }
        match DefaultSolver::new(&pm, q, &am, b, &cones, settings) {
            Ok(mut s) => {
                if let Some(d) = self.deadline.clone() {
                    s.set_termination_callback(move |_| d.passed());
                }
                self.solver = Some(s);
                true
            }
            Err(_) => false,
        }
    }

    /// Writes a solve's data into the set-up solver; false if they do not fit it.
    fn update(&mut self, p: &[f64], q: &[f64], a: &[f64], b: &[f64]) -> bool {
        let Some(s) = self.solver.as_mut() else {
            return false;
        };
        let [bp, bq, ba, bb] = &mut self.buf;
        if bp.len() != p.len() || bq.len() != q.len() || ba.len() != a.len() || bb.len() != b.len()
        {
            return false;
        }
        bp.copy_from_slice(p);
        bq.copy_from_slice(q);
        ba.copy_from_slice(a);
        bb.copy_from_slice(b);
        s.update_P(bp).is_ok()
            && s.update_q(bq).is_ok()
            && s.update_A(ba).is_ok()
            && s.update_b(bb).is_ok()
    }

    /// One interior-point solve of the data in the solver, and its status.
    fn run(&mut self) -> QpStatus {
        let Some(s) = self.solver.as_mut() else {
            return QpStatus::Failed;
        };
        s.solve();
        let sol = &s.solution;
        self.iterations = sol.iterations as usize;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let finite = sol.x.iter().chain(&sol.z).all(|v| v.is_finite());
                if !finite {
                    return QpStatus::Failed;
                }
                self.x.copy_from_slice(&sol.x);
                self.y.copy_from_slice(&sol.z);
                QpStatus::Solved
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpStatus::Infeasible
            }
            _ => QpStatus::Failed,
        }
    }

    /// Whether the deadline of the solves has passed.
    fn out_of_time(&self) -> bool {
        self.deadline.as_ref().is_some_and(|d| d.passed())
    }
}

impl QpBackend for ClarabelQp {
    type Settings = ClarabelSettings;

    fn create(structure: QpStructure, request: QpRequest, settings: &ClarabelSettings) -> Self {
        let (n, m) = (structure.n, structure.m);
        ClarabelQp {
            settings: Self::settings_from(request, settings),
            solver: None,
            buf: [
                vec![0.0; structure.p_rowval.len()],
                vec![0.0; n],
                vec![0.0; structure.a_rowval.len()],
                vec![0.0; m],
            ],
            x: vec![0.0; n],
            y: vec![0.0; m],
            iterations: 0,
            deadline: request.timed.then(Deadline::new),
            structure,
        }
    }

    fn set_deadline(&mut self, deadline: Option<Instant>) {
        if let Some(d) = &self.deadline {
            d.set(deadline);
        }
    }

    fn solve(&mut self, p: &[f64], q: &[f64], a: &[f64], b: &[f64]) -> QpStatus {
        self.iterations = 0;
        let set_up_here = self.solver.is_none();
        let ready = if set_up_here {
            self.setup(p, q, a, b)
        } else {
            self.update(p, q, a, b)
        };
        if !ready {
            return QpStatus::Failed;
        }
        let status = self.run();
        // The equilibration is that of the QP the solver was set up with: when that was
        // another QP, a failure may be the scaling's, so set up again from this one, once.
        if status == QpStatus::Failed && !set_up_here && !self.out_of_time() {
            let spent = self.iterations;
            if self.setup(p, q, a, b) {
                let status = self.run();
                self.iterations += spent;
                return status;
            }
        }
        status
    }

    fn primal(&self) -> &[f64] {
        &self.x
    }

    fn dual(&self) -> &[f64] {
        &self.y
    }

    fn iterations(&self) -> usize {
        self.iterations
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// min x1^2 + x2^2 - x1  s.t.  x1 + x2 >= 1 (as `-x1 - x2 + s = -1`, `s >= 0`).
    fn small_qp(timed: bool, settings: &ClarabelSettings) -> ClarabelQp {
        let structure = QpStructure {
            n: 2,
            m: 1,
            p_colptr: vec![0, 1, 2],
            p_rowval: vec![0, 1],
            a_colptr: vec![0, 1, 2],
            a_rowval: vec![0, 0],
            n_zero: 0,
            n_nonneg: 1,
            stages: None,
        };
        let request = QpRequest { tol: 1e-9, timed };
        ClarabelQp::create(structure, request, settings)
    }

    fn solve(qp: &mut ClarabelQp) -> QpStatus {
        qp.solve(&[2.0, 2.0], &[-1.0, 0.0], &[-1.0, -1.0], &[-1.0])
    }

    #[test]
    fn a_passed_deadline_stops_the_solve_and_a_lifted_one_lets_it_finish() {
        let mut qp = small_qp(true, &ClarabelSettings::default());
        qp.set_deadline(Some(Instant::now()));
        assert_eq!(solve(&mut qp), QpStatus::Failed);
        qp.set_deadline(None);
        assert_eq!(solve(&mut qp), QpStatus::Solved);
        // x = (0.75, 0.25) on the constraint.
        assert!((qp.primal()[0] - 0.75).abs() < 1e-6, "{:?}", qp.primal());
        qp.set_deadline(Some(Instant::now() + Duration::from_secs(3600)));
        assert_eq!(solve(&mut qp), QpStatus::Solved);
    }

    #[test]
    fn without_a_budget_a_deadline_is_ignored() {
        let mut qp = small_qp(false, &ClarabelSettings::default());
        qp.set_deadline(Some(Instant::now()));
        assert_eq!(solve(&mut qp), QpStatus::Solved);
    }

    #[test]
    fn a_step_fraction_outside_the_unit_interval_is_refused() {
        for bad in [0.0, 1.0, -0.5, f64::NAN] {
            let e = ClarabelSettings::new(bad).unwrap_err();
            assert_eq!(e.field, "max_step_fraction", "{bad}");
        }
        let s = ClarabelSettings::new(0.99).unwrap();
        assert_eq!(s.max_step_fraction(), 0.99);
        let mut qp = small_qp(false, &s);
        assert_eq!(solve(&mut qp), QpStatus::Solved);
    }
}
