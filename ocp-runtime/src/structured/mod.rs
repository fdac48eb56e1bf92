//! A QP backend for the stage structure of multiple shooting: a Riccati-recursion interior
//! point, with Clarabel behind it.
//!
//! When a QP's structure states its stages ([`QpStructure::stages`]) and has them (every
//! Hessian entry inside one stage, every row inside one stage or on the next stage's state),
//! each solve runs the interior point of [`ipm`], whose Newton systems cost `O(N)` small
//! dense factorisations. A solve it does not finish (an infeasible or degenerate QP, the
//! iteration limit) goes to Clarabel; so does every solve of a structure it does not cover,
//! and the elastic QP when [`StructuredSettings::elastic`] is off. Statuses and
//! multipliers follow the conventions of [`QpBackend`].

mod ipm;
mod plan;
mod riccati;
#[cfg(test)]
pub(crate) mod tests;

use crate::clarabel_qp::{ClarabelQp, ClarabelSettings};
use crate::qp::{QpBackend, QpRequest, QpStatus, QpStructure};
use ipm::Outcome;
use std::time::Instant;

/// Settings of [`StructuredQp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StructuredSettings {
    /// Clarabel's settings, for the solves the interior point does not finish.
    pub fallback: ClarabelSettings,
    /// Whether a QP with variables beyond its stage layout (the elastic QP, whose elastic
    /// variables relax every row) goes to the interior point too (on by default); off, it
    /// goes to Clarabel.
    pub elastic: bool,
}

impl Default for StructuredSettings {
    fn default() -> Self {
        StructuredSettings {
            fallback: ClarabelSettings::default(),
            elastic: true,
        }
    }
}

/// Counts of the solves of one [`StructuredQp`], by who answered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StructuredCounts {
    /// Solves the Riccati interior point finished.
    pub riccati: usize,
    /// Solves Clarabel answered (the interior point failed or the structure is not covered).
    pub fallback: usize,
}

/// The Riccati interior point over a QP's stages, with Clarabel for what it does not finish.
pub struct StructuredQp {
    ipm: Option<ipm::Ipm>,
    /// Lengths of the values `p`, `q`, `a`, `b` a solve must be given.
    lengths: [usize; 4],
    fallback: ClarabelQp,
    tol: f64,
    deadline: Option<Instant>,
    x: Vec<f64>,
    y: Vec<f64>,
    by_fallback: bool,
    iterations: usize,
    counts: StructuredCounts,
}

impl StructuredQp {
    /// Whether the structure is covered by the Riccati interior point.
    pub fn is_structured(&self) -> bool {
        self.ipm.is_some()
    }

    /// How many solves each method answered so far.
    pub fn counts(&self) -> StructuredCounts {
        self.counts
    }
}

impl QpBackend for StructuredQp {
    type Settings = StructuredSettings;

    fn create(structure: QpStructure, request: QpRequest, settings: &StructuredSettings) -> Self {
        let ipm = plan::Plan::new(&structure)
            .filter(|p| settings.elastic || !p.relaxes_rows)
            .map(ipm::Ipm::new);
        let (n, m) = (structure.n, structure.m);
        StructuredQp {
            ipm,
            lengths: [structure.p_rowval.len(), n, structure.a_rowval.len(), m],
            fallback: ClarabelQp::create(structure, request, &settings.fallback),
            tol: request.tol,
            deadline: None,
            x: vec![0.0; n],
            y: vec![0.0; m],
            by_fallback: false,
            iterations: 0,
            counts: StructuredCounts::default(),
        }
    }

    fn solve(&mut self, p: &[f64], q: &[f64], a: &[f64], b: &[f64]) -> QpStatus {
        self.iterations = 0;
        if [p.len(), q.len(), a.len(), b.len()] != self.lengths {
            return QpStatus::Failed;
        }
        if let Some(ipm) = self.ipm.as_mut() {
            let outcome = ipm.solve(
                p,
                q,
                a,
                b,
                self.tol,
                self.deadline,
                &mut self.x,
                &mut self.y,
            );
            self.iterations = ipm.iterations;
            let status = match outcome {
                Outcome::Solved => Some(QpStatus::Solved),
                Outcome::Infeasible => Some(QpStatus::Infeasible),
                Outcome::Unfinished => None,
            };
            if let Some(status) = status {
                self.by_fallback = false;
                self.counts.riccati += 1;
                return status;
            }
            if self.deadline.is_some_and(|d| Instant::now() >= d) {
                return QpStatus::Failed;
            }
        }
        self.by_fallback = true;
        self.counts.fallback += 1;
        let status = self.fallback.solve(p, q, a, b);
        self.iterations += self.fallback.iterations();
        status
    }

    fn primal(&self) -> &[f64] {
        if self.by_fallback {
            self.fallback.primal()
        } else {
            &self.x
        }
    }

    fn dual(&self) -> &[f64] {
        if self.by_fallback {
            self.fallback.dual()
        } else {
            &self.y
        }
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    fn set_deadline(&mut self, deadline: Option<Instant>) {
        self.deadline = deadline;
        self.fallback.set_deadline(deadline);
    }
}
