//! The stage decomposition of a multiple-shooting QP, fixed at creation from its patterns.
//!
//! Stage `k` owns the local variables `w_k = [x_k, v_k]`: the state, then the input (for
//! `k < N`) and the extra variables of the stage. Every non-negative row is given to one
//! stage: to the stage of all its entries, or, when its entries lie in stages `k` and `k+1`
//! and those of `k+1` are states, to stage `k`, with `x_{k+1}` replaced by the linearised
//! dynamics (`x_{k+1} = F_k w_k - f_k`). Entries on `x_0` are constants outside stage 0,
//! since the initial rows fix `x_0`.

use crate::nlp::StageLayout;
use crate::qp::QpStructure;

/// Where one entry of `A` goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Entry {
    /// On the local variable `local` of the row's stage.
    Local(usize),
    /// On component `i` of the next state, replaced through the dynamics.
    Next(usize),
    /// On component `i` of `x_0`, a constant.
    Initial(usize),
}

/// One non-negative row: its stage, its entries (positions in `A`'s values) and the local
/// columns its stage-wise form touches.
#[derive(Clone, Debug)]
pub(super) struct RowPlan {
    pub stage: usize,
    pub entries: Vec<(usize, Entry)>,
    pub cols: Vec<usize>,
}

/// One stage: its variables and where its data sit in the QP's values.
#[derive(Clone, Debug)]
pub(super) struct StagePlan {
    /// Global variable of each local column: the state, the input, the other extra
    /// variables, then the separable ones.
    pub vars: Vec<usize>,
    /// Trailing separable extra variables: no Hessian entry with another variable, no entry in
    /// the dynamics, no row shared with another extra variable. Their block of the stage's
    /// Newton matrix is diagonal.
    pub separable: usize,
    /// Dynamics entries `(position in A, row i, local column j)` of `F_k` (empty at `N`).
    pub dynamics: Vec<(usize, usize, usize)>,
    /// Hessian entries `(position in P, local row, local column)`.
    pub hessian: Vec<(usize, usize, usize)>,
}

impl StagePlan {
    pub fn nw(&self) -> usize {
        self.vars.len()
    }
}

/// The whole decomposition.
#[derive(Clone, Debug)]
pub(super) struct Plan {
    pub nx: usize,
    pub stages: Vec<StagePlan>,
    pub rows: Vec<RowPlan>,
    /// Positions in `A` of the `-1` entries: `x_0` in the initial rows, then `x_{k+1}` in the
    /// dynamics rows, one per zero-cone row.
    pub identity: Vec<usize>,
    pub n_zero: usize,
}

/// Which extra variables are separable (see [`StagePlan::separable`]).
fn separable_extras(s: &QpStructure, first_extra: usize) -> Vec<bool> {
    let mut coupled = vec![false; s.n - first_extra];
    let mut mark = |j: usize| {
        if j >= first_extra {
            coupled[j - first_extra] = true;
        }
    };
    for j in 0..s.n {
        for pos in s.p_colptr[j]..s.p_colptr[j + 1] {
            let i = s.p_rowval[pos];
            if i != j {
                mark(i);
                mark(j);
            }
        }
    }
    let mut row_extras: Vec<Vec<usize>> = vec![Vec::new(); s.m];
    for j in first_extra..s.n {
        for pos in s.a_colptr[j]..s.a_colptr[j + 1] {
            row_extras[s.a_rowval[pos]].push(j);
        }
    }
    for (r, extras) in row_extras.iter().enumerate() {
        if r < s.n_zero || extras.len() > 1 {
            extras.iter().for_each(|&j| mark(j));
        }
    }
    coupled.iter().map(|c| !c).collect()
}

/// The stage and local column of every variable, and the number of separable extra
/// variables of every stage (its last local columns).
type Located = (Vec<(usize, usize)>, Vec<usize>);

/// Where every variable goes ([`Located`]).
fn locate(s: &QpStructure, lay: &StageLayout) -> Option<Located> {
    let (nx, nu, big_n) = (lay.nx, lay.nu, lay.horizon);
    let nxu = nx + nu;
    let first_extra = big_n * nxu + nx;
    if s.n != first_extra + lay.extra_stage.len() || lay.extra_stage.iter().any(|&k| k > big_n) {
        return None;
    }
    let separable = separable_extras(s, first_extra);
    let mut count: Vec<usize> = (0..=big_n)
        .map(|k| if k < big_n { nxu } else { nx })
        .collect();
    let mut at = Vec::with_capacity(s.n);
    for j in 0..first_extra {
        at.push((j / nxu, j % nxu));
    }
    at.resize(s.n, (0, 0));
    let mut n_sep = vec![0; big_n + 1];
    for last in [false, true] {
        for (e, &k) in lay.extra_stage.iter().enumerate() {
            if separable[e] == last {
                at[first_extra + e] = (k, count[k]);
                count[k] += 1;
                n_sep[k] += usize::from(last);
            }
        }
    }
    Some((at, n_sep))
}

impl Plan {
    /// The decomposition of `s`, or `None` when its structure is not the stage structure it
    /// states (or states none).
    pub fn new(s: &QpStructure) -> Option<Plan> {
        let lay = s.stages.as_ref()?;
        let (nx, big_n) = (lay.nx, lay.horizon);
        if s.n_zero != nx * (big_n + 1) || s.n_zero + s.n_nonneg != s.m {
            return None;
        }
        let (at, n_sep) = locate(s, lay)?;
        let mut stages: Vec<StagePlan> = n_sep
            .iter()
            .map(|&separable| StagePlan {
                vars: Vec::new(),
                separable,
                dynamics: Vec::new(),
                hessian: Vec::new(),
            })
            .collect();
        for (j, &(k, l)) in at.iter().enumerate() {
            let vars = &mut stages[k].vars;
            if vars.len() <= l {
                vars.resize(l + 1, usize::MAX);
            }
            vars[l] = j;
        }
        let mut identity = vec![usize::MAX; s.n_zero];
        let mut by_row: Vec<Vec<(usize, usize)>> = vec![Vec::new(); s.n_nonneg];
        for j in 0..s.n {
            let (k, l) = at[j];
            for pos in s.a_colptr[j]..s.a_colptr[j + 1] {
                let r = s.a_rowval[pos];
                if r >= s.n_zero {
                    by_row[r - s.n_zero].push((pos, j));
                } else if r < nx {
                    // Initial rows: only x_0's own component.
                    if (k, l) != (0, r) {
                        return None;
                    }
                    identity[r] = pos;
                } else {
                    let (kd, i) = ((r - nx) / nx, (r - nx) % nx);
                    if (k, l) == (kd + 1, i) {
                        identity[r] = pos;
                    } else if k == kd {
                        stages[k].dynamics.push((pos, i, l));
                    } else {
                        return None;
                    }
                }
            }
        }
        if identity.contains(&usize::MAX) {
            return None;
        }
        for j in 0..s.n {
            for pos in s.p_colptr[j]..s.p_colptr[j + 1] {
                let (ki, li) = at[s.p_rowval[pos]];
                let (kj, lj) = at[j];
                if ki != kj {
                    return None;
                }
                stages[kj].hessian.push((pos, li, lj));
            }
        }
        let rows = by_row
            .iter()
            .map(|e| row_plan(e, &at, nx, &stages))
            .collect::<Option<Vec<_>>>()?;
        Some(Plan {
            nx,
            stages,
            rows,
            identity,
            n_zero: s.n_zero,
        })
    }
}

/// The stage and entries of one non-negative row with the entries `(position, variable)`.
fn row_plan(
    entries: &[(usize, usize)],
    at: &[(usize, usize)],
    nx: usize,
    stages: &[StagePlan],
) -> Option<RowPlan> {
    let is_x0 = |j: usize| at[j].0 == 0 && at[j].1 < nx;
    let kmax = entries
        .iter()
        .filter(|e| !is_x0(e.1))
        .map(|e| at[e.1].0)
        .max()
        .unwrap_or(0);
    let single = entries.iter().all(|e| is_x0(e.1) || at[e.1].0 == kmax);
    let stage = if single {
        kmax
    } else {
        let next_states = entries
            .iter()
            .filter(|e| !is_x0(e.1))
            .all(|e| at[e.1].0 + 1 == kmax || (at[e.1].0 == kmax && at[e.1].1 < nx));
        if !next_states {
            return None;
        }
        kmax - 1
    };
    let mut cols = Vec::new();
    let mut plan = Vec::with_capacity(entries.len());
    for &(pos, j) in entries {
        let (k, l) = at[j];
        let entry = if is_x0(j) && stage > 0 {
            Entry::Initial(l)
        } else if k == stage {
            cols.push(l);
            Entry::Local(l)
        } else {
            cols.extend(
                stages[stage]
                    .dynamics
                    .iter()
                    .filter(|d| d.1 == l)
                    .map(|d| d.2),
            );
            Entry::Next(l)
        };
        plan.push((pos, entry));
    }
    cols.sort_unstable();
    cols.dedup();
    Some(RowPlan {
        stage,
        entries: plan,
        cols,
    })
}
