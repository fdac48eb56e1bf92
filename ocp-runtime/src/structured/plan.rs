//! The stage decomposition of a multiple-shooting QP, fixed at creation from its patterns.
//!
//! Stage `k` owns the local variables `w_k = [x_k, v_k]`: the state, then the input (for
//! `k < N`) and the extra variables of the stage. Every non-negative row is given to one
//! stage: to the stage of all its entries, or, when its entries lie in stages `k` and `k+1`
//! and those of `k+1` are states, to stage `k`, with `x_{k+1}` replaced by the linearised
//! dynamics (`x_{k+1} = F_k w_k - f_k`).
//!
//! Variables beyond the structure's [`StageLayout`] (the elastic variables of the elastic QP)
//! each relax one row, and belong to that row's stage: a dynamics row's to its stage, a
//! non-negative row's to the row's. When they relax the initial rows, `x_0` is no longer
//! fixed: a stage without a state before stage 0 holds them, with the initial rows as its
//! dynamics. Otherwise the initial rows fix `x_0`, and entries on `x_0` outside stage 0 are
//! constants.
//!
//! An elastic variable of a non-negative row that meets nothing but that row and its own
//! bound row (no Hessian entry), and likewise a slack of the layout (a diagonal Hessian entry
//! at most), gets no column: it is a [`SoftRow`], eliminated with its two rows, as soft
//! constraints are in HPIPM. The two elastic variables `p, n` of one zero-cone
//! row, each meeting only that row and its own bound row, share one column: an
//! [`ElasticPair`], whose column `d = p + (a_n / a_p) n` is all the dynamics (and the rows
//! moved through them) see.

use crate::nlp::StageLayout;
use crate::qp::QpStructure;

/// Where one entry of `A` goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Entry {
    /// On the local variable `local` of the row's stage.
    Local(usize),
    /// On component `i` of the next state, replaced through the dynamics: `(i, the
    /// zero-cone row that gives it)`.
    Next(usize, usize),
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

/// An elastic variable or a slack eliminated with the row it relaxes: the variable, that row
/// and its bound row (indices of [`Plan::rows`]), and the positions in `A` of its entries in
/// each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct SoftRow {
    pub var: usize,
    pub row: usize,
    pub bound: usize,
    pub at_row: usize,
    pub at_bound: usize,
    /// The position in `P` of its diagonal Hessian entry, if it has one.
    pub at_hessian: Option<usize>,
}

/// The elastic variables `p, n` of one zero-cone row, sharing the column `col` of their stage
/// `stage`: the positions in `A` of their entries in that row, their bound rows (indices of
/// [`Plan::rows`]) and the positions of their entries there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct ElasticPair {
    pub p: usize,
    pub n: usize,
    pub stage: usize,
    pub col: usize,
    pub at_row: [usize; 2],
    pub bound: [usize; 2],
    pub at_bound: [usize; 2],
}

/// One stage: its variables and where its data sit in the QP's values.
#[derive(Clone, Debug)]
pub(super) struct StagePlan {
    /// Global variable of each local column: the state, the input, the other extra
    /// variables, then the separable ones; for an [`ElasticPair`]'s column, its `p`.
    pub vars: Vec<usize>,
    /// The [`ElasticPair`] (index of [`Plan::pairs`]) of each local column that is one.
    pub pair_of: Vec<Option<usize>>,
    /// State dimension (0 for the stage before stage 0).
    pub nx: usize,
    /// Trailing separable extra variables: those without an entry in the dynamics. Their rows
    /// of the stage's Newton matrix are sparse (a slack's row, an elastic variable's row).
    pub separable: usize,
    /// First zero-cone row of the rows that give this stage's state (none without a state).
    pub fix_row: Option<usize>,
    /// First zero-cone row of this stage's dynamics (none at the last stage).
    pub dyn_row: Option<usize>,
    /// Dynamics entries `(position in A, row i, local column j)` of `F_k`.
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
    /// Whether the initial rows fix `x_0` (no stage before stage 0).
    pub fixed_x0: bool,
    /// Whether there are variables beyond the layout, each relaxing a row.
    pub relaxes_rows: bool,
    /// The elastic variables eliminated with their rows, and those sharing a column.
    pub soft: Vec<SoftRow>,
    pub pairs: Vec<ElasticPair>,
}

/// The layout's sizes and where each variable of the layout lies.
struct Layout {
    nx: usize,
    nxu: usize,
    horizon: usize,
    /// Index of the first internal stage of the layout's stage 0 (1 with a stage before it).
    offset: usize,
}

impl Layout {
    /// The internal stage of a variable of the layout, and whether it is a state.
    fn stage_of(&self, lay: &StageLayout, j: usize) -> (usize, bool) {
        let first_extra = self.horizon * self.nxu + self.nx;
        if j < first_extra {
            (self.offset + j / self.nxu, j % self.nxu < self.nx)
        } else {
            (self.offset + lay.extra_stage[j - first_extra], false)
        }
    }
}

/// The one row each variable beyond the layout relaxes: the row among its entries that has
/// an entry on a variable of the layout.
fn relaxed_rows(s: &QpStructure, covered: usize) -> Option<Vec<usize>> {
    let mut core = vec![false; s.m];
    for pos in 0..s.a_colptr[covered] {
        core[s.a_rowval[pos]] = true;
    }
    (covered..s.n)
        .map(|j| {
            let mut rows = (s.a_colptr[j]..s.a_colptr[j + 1])
                .map(|pos| s.a_rowval[pos])
                .filter(|&r| core[r]);
            let r = rows.next()?;
            rows.next().is_none().then_some(r)
        })
        .collect()
}

/// Which variables after the states and inputs are separable (see
/// [`StagePlan::separable`]): those without an entry in a zero-cone row.
fn separable_extras(s: &QpStructure, first_extra: usize) -> Vec<bool> {
    (first_extra..s.n)
        .map(|j| (s.a_colptr[j]..s.a_colptr[j + 1]).all(|pos| s.a_rowval[pos] >= s.n_zero))
        .collect()
}

impl Plan {
    /// The decomposition of `s`, or `None` when its structure is not the stage structure it
    /// states (or states none).
    pub fn new(s: &QpStructure) -> Option<Plan> {
        let lay = s.stages.as_ref()?;
        let (nx, nxu, big_n) = (lay.nx, lay.nx + lay.nu, lay.horizon);
        let first_extra = big_n * nxu + nx;
        let covered = first_extra + lay.extra_stage.len();
        if s.n_zero != nx * (big_n + 1)
            || s.n_zero + s.n_nonneg != s.m
            || s.n < covered
            || lay.extra_stage.iter().any(|&k| k > big_n)
        {
            return None;
        }
        let relaxed = relaxed_rows(s, covered)?;
        let fixed_x0 = relaxed.iter().all(|&r| r >= nx);
        let l = Layout {
            nx,
            nxu,
            horizon: big_n,
            offset: usize::from(!fixed_x0),
        };
        let mut by_row = rows_of(s);
        let stage_of = variable_stages(s, lay, &l, &relaxed, &by_row, fixed_x0)?;
        let hessian = HessianUse::new(s);
        let mut soft = soft_rows(s, &relaxed, &by_row, &hessian);
        soft.extend(soft_slacks(s, first_extra, covered, &by_row, &hessian));
        // A row with two of them (two elastic variables, or a slack and the elastic variable
        // relaxing its row) keeps them as columns: its weight can be replaced once.
        let mut per_row = vec![0usize; s.n_nonneg];
        for sr in &soft {
            per_row[sr.row] += 1;
        }
        soft.retain(|sr| per_row[sr.row] == 1);
        let mut pairs = elastic_pairs(s, &relaxed, &by_row, &hessian);
        // Without a column: the soft rows' variables and every pair's `n`; out of the rows
        // (whose entries on them are handled apart): those and every pair's `p`.
        let mut without_column = vec![false; s.n];
        let mut out_of_rows = vec![false; s.n];
        for sr in &soft {
            without_column[sr.var] = true;
            out_of_rows[sr.var] = true;
        }
        for pair in &pairs {
            without_column[pair.n] = true;
            out_of_rows[pair.n] = true;
            out_of_rows[pair.p] = true;
        }
        for entries in &mut by_row {
            entries.retain(|e| !out_of_rows[e.1]);
        }
        let mut stages = stage_plans(&l);
        let separable = separable_extras(s, first_extra);
        let at = local_columns(
            &mut stages,
            &stage_of,
            &separable,
            &without_column,
            first_extra,
        );
        for st in &mut stages {
            st.pair_of = vec![None; st.vars.len()];
        }
        for (i, pair) in pairs.iter_mut().enumerate() {
            (pair.stage, pair.col) = at[pair.p];
            stages[pair.stage].pair_of[pair.col] = Some(i);
        }
        let identity = dynamics(s, &l, &at, &stage_of, &without_column, &mut stages)?;
        for j in (0..s.n).filter(|&j| !without_column[j]) {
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
            .map(|e| row_plan(e, &at, &stage_of, fixed_x0, &stages))
            .collect::<Option<Vec<_>>>()?;
        Some(Plan {
            nx,
            stages,
            rows,
            identity,
            n_zero: s.n_zero,
            fixed_x0,
            relaxes_rows: covered < s.n,
            soft,
            pairs,
        })
    }
}

/// Each variable's entries in the Hessian: the position of its diagonal entry, if any, and
/// whether it has one off the diagonal.
struct HessianUse {
    diagonal: Vec<Option<usize>>,
    coupled: Vec<bool>,
}

impl HessianUse {
    fn new(s: &QpStructure) -> Self {
        let mut diagonal = vec![None; s.n];
        let mut coupled = vec![false; s.n];
        for j in 0..s.n {
            for pos in s.p_colptr[j]..s.p_colptr[j + 1] {
                let i = s.p_rowval[pos];
                if i == j {
                    diagonal[j] = Some(pos);
                } else {
                    coupled[i] = true;
                    coupled[j] = true;
                }
            }
        }
        HessianUse { diagonal, coupled }
    }

    /// Whether variable `j` has any Hessian entry.
    fn any(&self, j: usize) -> bool {
        self.coupled[j] || self.diagonal[j].is_some()
    }
}

/// A bounded elastic variable's entries: the position of its entry in the row it relaxes, its
/// bound row (index among the non-negative rows) and the position of its entry there.
type Bounded = (usize, usize, usize);

/// Variable `j`'s entries when it has exactly two, one of them in a single-entry non-negative
/// row (its bound): the other entry's row and position, and the bound row (index among the
/// non-negative rows) and the position there.
fn row_and_bound(
    s: &QpStructure,
    j: usize,
    by_row: &[Vec<(usize, usize)>],
) -> Option<((usize, usize), (usize, usize))> {
    let span = s.a_colptr[j]..s.a_colptr[j + 1];
    if span.len() != 2 {
        return None;
    }
    let (mut row, mut bound) = (None, None);
    for pos in span {
        let r = s.a_rowval[pos];
        match r.checked_sub(s.n_zero) {
            Some(k) if by_row[k].len() == 1 => bound = Some((k, pos)),
            _ => row = Some((r, pos)),
        }
    }
    Some((row?, bound?))
}

/// For an elastic variable `j` relaxing row `r`, without a Hessian entry: its [`Bounded`]
/// entries when its only entries are in `r` and in a single-entry non-negative row.
fn bounded_elastic(
    s: &QpStructure,
    j: usize,
    r: usize,
    by_row: &[Vec<(usize, usize)>],
    hessian: &HessianUse,
) -> Option<Bounded> {
    if hessian.any(j) {
        return None;
    }
    let ((row, at_row), (bound, at_bound)) = row_and_bound(s, j, by_row)?;
    (row == r).then_some((at_row, bound, at_bound))
}

/// The variables beyond the layout (the last `relaxed.len()`, each relaxing the row given
/// there) with the row each relaxes.
fn elastic_vars<'a>(
    s: &QpStructure,
    relaxed: &'a [usize],
) -> impl Iterator<Item = (usize, usize)> + 'a {
    (s.n - relaxed.len()..s.n).zip(relaxed.iter().copied())
}

/// The [`SoftRow`]s among the variables beyond the layout: their bounded elastic variables of
/// non-negative rows, with the entries `by_row` of the non-negative rows.
fn soft_rows(
    s: &QpStructure,
    relaxed: &[usize],
    by_row: &[Vec<(usize, usize)>],
    hessian: &HessianUse,
) -> Vec<SoftRow> {
    elastic_vars(s, relaxed)
        .filter(|&(_, r)| r >= s.n_zero)
        .filter_map(|(j, r)| {
            let (at_row, bound, at_bound) = bounded_elastic(s, j, r, by_row, hessian)?;
            Some(SoftRow {
                var: j,
                row: r - s.n_zero,
                bound,
                at_row,
                at_bound,
                at_hessian: None,
            })
        })
        .collect()
}

/// The [`SoftRow`]s among the layout's extra variables (`first_extra..covered`, the slacks):
/// those with two entries, one in a single-entry non-negative row (their bound) and one in
/// another non-negative row, and no Hessian entry but their diagonal one.
fn soft_slacks(
    s: &QpStructure,
    first_extra: usize,
    covered: usize,
    by_row: &[Vec<(usize, usize)>],
    hessian: &HessianUse,
) -> Vec<SoftRow> {
    let candidate = |j: usize| -> Option<SoftRow> {
        if hessian.coupled[j] {
            return None;
        }
        let ((row, at_row), (bound, at_bound)) = row_and_bound(s, j, by_row)?;
        Some(SoftRow {
            var: j,
            row: row.checked_sub(s.n_zero)?,
            bound,
            at_row,
            at_bound,
            at_hessian: hessian.diagonal[j],
        })
    };
    (first_extra..covered).filter_map(candidate).collect()
}

/// The [`ElasticPair`]s among the variables beyond the layout: the zero-cone rows relaxed by
/// exactly two of them, both bounded elastic variables (stage and column set later).
fn elastic_pairs(
    s: &QpStructure,
    relaxed: &[usize],
    by_row: &[Vec<(usize, usize)>],
    hessian: &HessianUse,
) -> Vec<ElasticPair> {
    let mut of_row: Vec<Vec<(usize, Bounded)>> = vec![Vec::new(); s.n_zero];
    let mut count = vec![0usize; s.n_zero];
    for (j, r) in elastic_vars(s, relaxed).filter(|&(_, r)| r < s.n_zero) {
        count[r] += 1;
        if let Some(e) = bounded_elastic(s, j, r, by_row, hessian) {
            of_row[r].push((j, e));
        }
    }
    of_row
        .iter()
        .zip(&count)
        .filter(|(vars, &c)| vars.len() == 2 && c == 2)
        .map(|(vars, _)| {
            let [(p, ep), (n, en)] = [vars[0], vars[1]];
            ElasticPair {
                p,
                n,
                stage: 0,
                col: 0,
                at_row: [ep.0, en.0],
                bound: [ep.1, en.1],
                at_bound: [ep.2, en.2],
            }
        })
        .collect()
}

/// The internal stage of every variable and whether it is a state: the layout's, then for
/// each variable beyond it the stage of the row it relaxes.
fn variable_stages(
    s: &QpStructure,
    lay: &StageLayout,
    l: &Layout,
    relaxed: &[usize],
    by_row: &[Vec<(usize, usize)>],
    fixed_x0: bool,
) -> Option<Vec<(usize, bool)>> {
    let covered = s.n - relaxed.len();
    let mut stage_of: Vec<(usize, bool)> = (0..covered).map(|j| l.stage_of(lay, j)).collect();
    for &r in relaxed {
        let stage = if r < l.nx {
            0
        } else if r < s.n_zero {
            l.offset + (r - l.nx) / l.nx
        } else {
            let core: Vec<(usize, usize)> = by_row[r - s.n_zero]
                .iter()
                .copied()
                .filter(|e| e.1 < covered)
                .collect();
            row_stage(&core, &stage_of, fixed_x0)?
        };
        stage_of.push((stage, false));
    }
    Some(stage_of)
}

/// The entries `(position, variable)` of every non-negative row.
fn rows_of(s: &QpStructure) -> Vec<Vec<(usize, usize)>> {
    let mut by_row = vec![Vec::new(); s.n_nonneg];
    for j in 0..s.n {
        for pos in s.a_colptr[j]..s.a_colptr[j + 1] {
            let r = s.a_rowval[pos];
            if r >= s.n_zero {
                by_row[r - s.n_zero].push((pos, j));
            }
        }
    }
    by_row
}

/// The stages, without their variables yet: state sizes and the zero-cone rows that give
/// their states and hold their dynamics.
fn stage_plans(l: &Layout) -> Vec<StagePlan> {
    (0..l.offset + l.horizon + 1)
        .map(|k| {
            let real = k.checked_sub(l.offset);
            StagePlan {
                vars: Vec::new(),
                pair_of: Vec::new(),
                nx: if real.is_some() { l.nx } else { 0 },
                separable: 0,
                fix_row: real.map(|k| l.nx * k),
                dyn_row: match real {
                    None => Some(0),
                    Some(k) if k < l.horizon => Some(l.nx * (k + 1)),
                    Some(_) => None,
                },
                dynamics: Vec::new(),
                hessian: Vec::new(),
            }
        })
        .collect()
}

/// Gives every variable but those `without_column` its local column: per stage the state,
/// the input and the other extra variables, then the separable ones (`separable`, from
/// `first_extra` on); fills each stage's variables and separable count. Returns
/// `(stage, local)` per variable (`local` unused for those without a column).
fn local_columns(
    stages: &mut [StagePlan],
    stage_of: &[(usize, bool)],
    separable: &[bool],
    without_column: &[bool],
    first_extra: usize,
) -> Vec<(usize, usize)> {
    let class = |j: usize| match stage_of[j] {
        _ if without_column[j] => 3,
        (_, true) => 0,
        _ if j >= first_extra && separable[j - first_extra] => 2,
        _ => 1,
    };
    let mut at = vec![(0, 0); stage_of.len()];
    for pass in 0..3 {
        for (j, &(k, _)) in stage_of.iter().enumerate() {
            if class(j) == pass {
                at[j] = (k, stages[k].vars.len());
                stages[k].vars.push(j);
                stages[k].separable += usize::from(pass == 2);
            }
        }
    }
    at
}

/// The identity entries of the zero-cone rows and every stage's dynamics entries (none of the
/// variables `without_column`); `None` if a zero-cone row has an entry outside the stage its
/// row belongs to.
fn dynamics(
    s: &QpStructure,
    l: &Layout,
    at: &[(usize, usize)],
    stage_of: &[(usize, bool)],
    without_column: &[bool],
    stages: &mut [StagePlan],
) -> Option<Vec<usize>> {
    let nx = l.nx;
    let mut identity = vec![usize::MAX; s.n_zero];
    for j in (0..s.n).filter(|&j| !without_column[j]) {
        let (k, loc) = at[j];
        for pos in s.a_colptr[j]..s.a_colptr[j + 1] {
            let r = s.a_rowval[pos];
            if r >= s.n_zero {
                continue;
            }
            // Row r gives component i of the state of stage `next`, from stage `next - 1`.
            let (next, i) = (l.offset + r / nx, r % nx);
            if k == next && stage_of[j].1 && loc == i {
                identity[r] = pos;
            } else if next >= 1 && k == next - 1 {
                stages[k].dynamics.push((pos, i, loc));
            } else {
                return None;
            }
        }
    }
    (!identity.contains(&usize::MAX)).then_some(identity)
}

/// The stage of a non-negative row with the entries `(position, variable)`: that of all its
/// entries, or `k` when they lie in `k` and on the states of `k + 1`. With `fixed_x0`,
/// entries on `x_0` do not count.
fn row_stage(
    entries: &[(usize, usize)],
    stage_of: &[(usize, bool)],
    fixed_x0: bool,
) -> Option<usize> {
    let is_x0 = |j: usize| fixed_x0 && stage_of[j].0 == 0 && stage_of[j].1;
    let counted = || {
        entries
            .iter()
            .filter(|e| !is_x0(e.1))
            .map(|e| stage_of[e.1])
    };
    let kmax = counted().map(|(k, _)| k).max().unwrap_or(0);
    if counted().all(|(k, _)| k == kmax) {
        return Some(kmax);
    }
    let split = counted().all(|(k, state)| k + 1 == kmax || (k == kmax && state));
    split.then(|| kmax - 1)
}

/// The stage and entries of one non-negative row with the entries `(position, variable)`.
fn row_plan(
    entries: &[(usize, usize)],
    at: &[(usize, usize)],
    stage_of: &[(usize, bool)],
    fixed_x0: bool,
    stages: &[StagePlan],
) -> Option<RowPlan> {
    let stage = row_stage(entries, stage_of, fixed_x0)?;
    let mut cols = Vec::new();
    let mut plan = Vec::with_capacity(entries.len());
    for &(pos, j) in entries {
        let (k, l) = at[j];
        let x0 = fixed_x0 && k == 0 && stage_of[j].1;
        let entry = if x0 && stage > 0 {
            Entry::Initial(l)
        } else if k == stage {
            cols.push(l);
            Entry::Local(l)
        } else {
            let st = &stages[stage];
            cols.extend(st.dynamics.iter().filter(|d| d.1 == l).map(|d| d.2));
            Entry::Next(l, st.dyn_row? + l)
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
