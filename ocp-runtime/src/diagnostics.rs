//! What a solve says about the constraints of its model: the worst-violated constraint, named
//! as the spec declared it, and whether the exact penalty of the softened safety lines was
//! exact.

use crate::model::{ModelLayout, SafetyKind, Scalar};
use std::fmt;

/// Which side of a box bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConstraintSide {
    /// `lower <= v`.
    Lower,
    /// `v <= upper`.
    Upper,
}

/// A declared constraint of a model, at no particular stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Constraint {
    /// `x_0 = x_init` for this state component.
    InitialState {
        /// State index.
        state: usize,
    },
    /// The dynamics row of this state component.
    Dynamics {
        /// State index.
        state: usize,
    },
    /// Output `row` of the path rows that read the input.
    Path {
        /// Row index among the model's `Path` outputs.
        row: usize,
    },
    /// Output `row` of the path rows on the state only.
    StatePath {
        /// Row index among the model's `StatePath` outputs.
        row: usize,
    },
    /// Safety line `line` (index into [`ModelLayout::safety`]) for one obstacle.
    Safety {
        /// Index of the safety line.
        line: usize,
        /// Obstacle index.
        obstacle: usize,
    },
    /// The slack `zeta >= 0` of a softened safety line for one obstacle.
    Slack {
        /// Index of the safety line.
        line: usize,
        /// Obstacle index.
        obstacle: usize,
    },
    /// A bound on an input component.
    InputBound {
        /// Input index.
        input: usize,
        /// Which side.
        side: ConstraintSide,
    },
    /// A bound on a state component.
    StateBound {
        /// State index.
        state: usize,
        /// Which side.
        side: ConstraintSide,
    },
}

/// The worst-violated constraint at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    /// The declaration.
    pub constraint: Constraint,
    /// Stage `k` at which it is violated.
    pub stage: usize,
    /// By how much (absolute; positive).
    pub amount: f64,
}

impl Violation {
    /// Names the constraint as the spec declared it, e.g. ``gcbf(h, eta) for obstacle 3 at
    /// stage 1, violated by 0.12``, with the names of `layout` (the model's layout).
    pub fn describe(&self, layout: &ModelLayout) -> String {
        format!(
            "{} at stage {}, violated by {:.3e}",
            Named(self.constraint, layout),
            self.stage,
            self.amount
        )
    }
}

/// A constraint with the layout that names it.
struct Named<'a>(Constraint, &'a ModelLayout);

impl fmt::Display for Named<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let lay = self.1;
        let name = |list: &'static [&'static str], i: usize| list.get(i).copied().unwrap_or("?");
        match self.0 {
            Constraint::InitialState { state } => {
                write!(f, "initial state `{}`", name(lay.states, state))
            }
            Constraint::Dynamics { state } => {
                write!(f, "dynamics of `{}`", name(lay.states, state))
            }
            Constraint::Path { row } => match lay.path_rows.get(row) {
                Some(text) => write!(f, "path row `{text}`"),
                None => write!(f, "path row {row} (reads the input)"),
            },
            Constraint::StatePath { row } => match lay.state_path_rows.get(row) {
                Some(text) => write!(f, "path row `{text}`"),
                None => write!(f, "path row {row} (state only)"),
            },
            Constraint::Safety { line, obstacle } => {
                write!(f, "{} for obstacle {obstacle}", SafetyLine(line, lay))
            }
            Constraint::Slack { line, obstacle } => {
                let line = SafetyLine(line, lay);
                write!(f, "slack >= 0 of {line} for obstacle {obstacle}")
            }
            Constraint::InputBound { input, side } => {
                let b = lay.input_bounds.iter().find(|b| b.index == input);
                let scalar = b.and_then(|b| bound_side(b, side));
                write_bound(f, name(lay.inputs, input), side, scalar, lay)
            }
            Constraint::StateBound { state, side } => {
                let b = lay.state_bounds.iter().find(|b| b.index == state);
                let scalar = b.and_then(|b| bound_side(b, side));
                write_bound(f, name(lay.states, state), side, scalar, lay)
            }
        }
    }
}

fn bound_side(b: &crate::model::Bound, side: ConstraintSide) -> Option<Scalar> {
    match side {
        ConstraintSide::Lower => b.lower,
        ConstraintSide::Upper => b.upper,
    }
}

fn write_bound(
    f: &mut fmt::Formatter<'_>,
    var: &str,
    side: ConstraintSide,
    scalar: Option<Scalar>,
    lay: &ModelLayout,
) -> fmt::Result {
    let op = match side {
        ConstraintSide::Lower => ">=",
        ConstraintSide::Upper => "<=",
    };
    match scalar {
        Some(s) => write!(f, "bound `{var} {op} {}`", ScalarText(s, lay)),
        None => write!(f, "bound `{var} {op} ?`"),
    }
}

/// A safety line as written in a spec: `soft_dcbf(h, gamma, alpha)`.
struct SafetyLine<'a>(usize, &'a ModelLayout);

impl fmt::Display for SafetyLine<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let lay = self.1;
        let Some(s) = lay.safety.get(self.0) else {
            return write!(f, "safety line {}", self.0);
        };
        let h = lay.barriers.get(s.barrier).copied().unwrap_or("?");
        match s.kind {
            SafetyKind::Distance => write!(f, "`distance({h})`"),
            SafetyKind::Dcbf { gamma } => write!(f, "`dcbf({h}, {})`", ScalarText(gamma, lay)),
            SafetyKind::SoftDcbf { gamma, penalty, .. } => write!(
                f,
                "`soft_dcbf({h}, {}, {})`",
                ScalarText(gamma, lay),
                ScalarText(penalty, lay)
            ),
            SafetyKind::Gcbf { eta, .. } => write!(f, "`gcbf({h}, {})`", ScalarText(eta, lay)),
        }
    }
}

/// A constant or scaled parameter as a spec writes it: `0.5`, `a_max`, `-a_max`, `2 * p`.
struct ScalarText<'a>(Scalar, &'a ModelLayout);

impl fmt::Display for ScalarText<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Scalar::Const(v) => write!(f, "{v}"),
            Scalar::Param { index, scale } => {
                let p = self.1.params.get(index).copied().unwrap_or("?");
                if scale == 1.0 {
                    write!(f, "{p}")
                } else if scale == -1.0 {
                    write!(f, "-{p}")
                } else {
                    write!(f, "{scale} * {p}")
                }
            }
        }
    }
}

/// How the softened safety lines' exact penalty fared in a solve: the penalty is exact when
/// it exceeds every multiplier its rows would have as hard constraints (the paper's Remark),
/// which shows in the solution as soft multipliers strictly below the penalty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftPenalty {
    /// The largest multiplier of a softened row.
    pub max_multiplier: f64,
    /// The smallest penalty weight among the softened lines (their `alpha`).
    pub penalty: f64,
    /// Slacks above the feasibility tolerance: rows the solution relaxes.
    pub active_slacks: usize,
}

impl SoftPenalty {
    /// The penalty was exact: no multiplier reached it and no slack is active, so the solution
    /// is that of the hard problem.
    pub fn is_exact(&self) -> bool {
        self.active_slacks == 0 && self.max_multiplier < self.penalty
    }
}
