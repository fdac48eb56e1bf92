//! Where each row and bound of the transcription comes from in the model's declarations, for
//! diagnostics that name a constraint as the spec wrote it.

use super::OcpNlp;
use crate::diagnostics::{Constraint, ConstraintSide, SoftPenalty};
use crate::model::{OcpModel, SafetyKind};

impl<M: OcpModel> OcpNlp<M> {
    /// The declaration, stage and obstacle of constraint row `row` (canonical ordering of the
    /// module documentation); `None` past the last row.
    pub(crate) fn row_source(&self, row: usize) -> Option<(Constraint, usize)> {
        let d = self.d;
        let (nx, n) = (d.nx, d.n);
        if row < nx {
            return Some((Constraint::InitialState { state: row }, 0));
        }
        let mut r = row - nx;
        if r < n * nx {
            return Some((Constraint::Dynamics { state: r % nx }, r / nx));
        }
        r -= n * nx;
        if r < n * self.n_path {
            let path = Constraint::Path {
                row: r % self.n_path,
            };
            return Some((path, r / self.n_path));
        }
        r -= n * self.n_path;
        if r < n * self.n_spath {
            let path = Constraint::StatePath {
                row: r % self.n_spath,
            };
            return Some((path, 1 + r / self.n_spath));
        }
        for (line, s) in self.safety.iter().enumerate() {
            let rows = match s.kind {
                SafetyKind::Gcbf { .. } => d.mo,
                _ => n * d.mo,
            };
            if (s.row..s.row + rows).contains(&row) {
                let k = (row - s.row) / d.mo;
                let obstacle = (row - s.row) % d.mo;
                // Distance rows start at stage 1 (the row at stage 0 would be constant).
                let stage = if matches!(s.kind, SafetyKind::Distance) {
                    k + 1
                } else {
                    k
                };
                return Some((Constraint::Safety { line, obstacle }, stage));
            }
        }
        None
    }

    /// The declaration and stage of the bound on variable `var` (its `side`).
    pub(crate) fn bound_source(&self, var: usize, side: ConstraintSide) -> (Constraint, usize) {
        let d = self.d;
        if var >= self.slack0 {
            let soft = self
                .safety
                .iter()
                .enumerate()
                .filter(|(_, s)| matches!(s.kind, SafetyKind::SoftDcbf { .. }));
            for (line, s) in soft {
                if (s.slack..s.slack + d.n * d.mo).contains(&var) {
                    let k = (var - s.slack) / d.mo;
                    let obstacle = (var - s.slack) % d.mo;
                    return (Constraint::Slack { line, obstacle }, k);
                }
            }
        }
        let (k, c) = (var / d.nxu, var % d.nxu);
        if c < d.nx {
            (Constraint::StateBound { state: c, side }, k)
        } else {
            let input = c - d.nx;
            (Constraint::InputBound { input, side }, k)
        }
    }
}

impl<M: OcpModel> OcpNlp<M> {
    /// The exact-penalty report of the softened safety lines at the primal point `z` with
    /// constraint multipliers `lam`; `None` for a model without softened lines. A slack above
    /// `tol` counts as active.
    pub(crate) fn soft_penalty(&self, z: &[f64], lam: &[f64], tol: f64) -> Option<SoftPenalty> {
        let rows = self.d.n * self.d.mo;
        let mut report: Option<SoftPenalty> = None;
        for s in &self.safety {
            let SafetyKind::SoftDcbf { penalty, .. } = s.kind else {
                continue;
            };
            let r = report.get_or_insert(SoftPenalty {
                max_multiplier: 0.0,
                penalty: f64::INFINITY,
                active_slacks: 0,
            });
            r.penalty = r.penalty.min(penalty.value(&self.par.p));
            for &l in &lam[s.row..s.row + rows] {
                r.max_multiplier = r.max_multiplier.max(l);
            }
            r.active_slacks += z[s.slack..s.slack + rows]
                .iter()
                .filter(|&&v| v > tol)
                .count();
        }
        report
    }
}
