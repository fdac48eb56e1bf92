//! The benchmark runner behind `crowdnav table`: the paper's rows over CrowdNav's test cases,
//! cases in parallel, results independent of the number of workers.

use crate::controllers::{ControllerError, ControllerKind};
use crate::env::{Env, EnvConfig, EnvError};
use crate::episode::{run_episode, EpisodeOutcome, EpisodeResult, EpisodeStats};
use crate::scenario::Phase;
use indicatif::{ProgressBar, ProgressStyle};
use ocp_runtime::SqpSettings;
use problems::registry::Robot;
use rayon::prelude::*;
use serde::Serialize;

/// The paper's CBF decay rates.
pub const DEFAULT_GAMMAS: [f64; 3] = [0.08, 0.10, 0.12];

/// One table row: a controller and, where it has one, its gamma.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// The controller.
    pub controller: ControllerKind,
    /// CBF decay rate, `None` for controllers without one.
    pub gamma: Option<f64>,
}

/// The rows for `controllers`, each CBF controller once per gamma, in the given order.
pub fn rows(controllers: &[ControllerKind], gammas: &[f64]) -> Vec<Row> {
    let mut out = Vec::new();
    for &controller in controllers {
        if controller.uses_gamma() {
            out.extend(gammas.iter().map(|&g| Row {
                controller,
                gamma: Some(g),
            }));
        } else {
            out.push(Row {
                controller,
                gamma: None,
            });
        }
    }
    out
}

/// What every episode of a run shares.
#[derive(Clone, Debug, PartialEq)]
pub struct RunConfig {
    /// The robot model the MPC controllers drive.
    pub robot: Robot,
    /// The environment.
    pub env: EnvConfig,
    /// The phase the cases come from.
    pub phase: Phase,
    /// Overrides of the MPC controllers' tuning (`NAME=VALUE`).
    pub overrides: Vec<(String, f64)>,
    /// The MPC controllers' solver settings (full SQP or one real-time iteration per step,
    /// multistart).
    pub settings: SqpSettings,
}

/// Why a run could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The controller could not be built.
    #[error("{0}")]
    Controller(#[from] ControllerError),
    /// The environment could not be built.
    #[error("{0}")]
    Env(#[from] EnvError),
    /// The worker pool could not be started.
    #[error("cannot start {0} worker threads")]
    Pool(usize),
}

/// Runs one episode of `row` on `case`, building a fresh controller.
pub fn run_case(
    config: &RunConfig,
    row: &Row,
    case: u32,
    record: bool,
) -> Result<EpisodeResult, RunError> {
    let mut controller =
        row.controller
            .build(config.robot, row.gamma, &config.overrides, config.settings)?;
    let mut env = Env::new(config.env, config.phase, case)?;
    Ok(run_episode(&mut env, controller.as_mut(), record))
}

/// One line of `cases.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CaseRecord {
    /// Controller name.
    pub controller: &'static str,
    /// Gamma, `null` where none.
    pub gamma: Option<f64>,
    /// Case index.
    pub case: u32,
    /// `success`, `collision` or `timeout`.
    pub outcome: EpisodeOutcome,
    /// Final `global_time` (s); timeouts are recorded as the time limit, as CrowdNav does.
    pub time: f64,
    /// Steps taken.
    pub steps: usize,
    /// Dangerous steps.
    pub danger_steps: usize,
    /// Solver failures.
    pub failures: usize,
    /// Steps whose applied plan reported whether the exact penalty of its softened safety
    /// lines was exact; 0 for controllers without softened lines (ORCA, MPC-DC, MPC-D-CBF).
    pub penalty_steps: usize,
    /// Those of `penalty_steps` whose penalty was not exact (an active slack or a soft
    /// multiplier at `alpha`).
    pub inexact_penalty_steps: usize,
    /// Mean solve time per control step (ms), 0 for controllers without a solver.
    pub solve_ms_mean: f64,
    /// Largest solve time (ms).
    pub solve_ms_max: f64,
    /// Smallest robot-human clearance (m): the minimum separation, surface to surface.
    pub min_dist: f64,
    /// Length of the robot's path (m).
    pub path_length: f64,
    /// Share of the steps flagged as dangerous (CrowdNav's discomfort,
    /// [`EpisodeStats::discomfort`]).
    pub discomfort: f64,
    /// Mean squared jerk (m^2/s^6, [`Motion`](crate::metrics::Motion)), `null` for an
    /// episode of fewer than 2 steps.
    pub jerk: Option<f64>,
    /// Time spent braking (s): the steps whose executed action was a brake times the time
    /// step.
    pub brake_time: f64,
}

impl CaseRecord {
    /// The record of `result`.
    pub fn new(row: &Row, case: u32, result: &EpisodeStats, time_limit: f64) -> Self {
        CaseRecord {
            controller: row.controller.name(),
            gamma: row.gamma,
            case,
            outcome: result.outcome,
            time: match result.outcome {
                EpisodeOutcome::Timeout => time_limit,
                _ => result.global_time,
            },
            steps: result.steps,
            danger_steps: result.danger_steps,
            failures: result.failures,
            penalty_steps: result.penalty_steps,
            inexact_penalty_steps: result.inexact_penalty_steps,
            solve_ms_mean: result.solve_ms_mean(),
            solve_ms_max: result.solve_ms_max,
            min_dist: result.min_dist,
            path_length: result.motion.path_length,
            discomfort: result.discomfort(),
            jerk: result.motion.mean_squared_jerk(),
            brake_time: result.motion.brake_time,
        }
    }
}

/// The episodes of one row, in case order.
#[derive(Clone, Debug)]
pub struct RowResult {
    /// The row.
    pub row: Row,
    /// `(case, result)` in increasing case order.
    pub episodes: Vec<(u32, EpisodeStats)>,
}

/// Checks that every row's controller can be built (name, gamma, tuning overrides) and that
/// cases `0..cases` exist, without running anything.
pub fn check_run(config: &RunConfig, rows: &[Row], cases: u32) -> Result<(), RunError> {
    for row in rows {
        row.controller
            .build(config.robot, row.gamma, &config.overrides, config.settings)?;
    }
    if cases > 0 {
        Env::new(config.env, config.phase, cases - 1)?;
    }
    Ok(())
}

/// One episode of a table: the row's index in the table and the case.
pub type WorkItem = (usize, u32);

/// Every episode of `rows` rows on cases `0..cases`, row by row, cases ascending: the order
/// of `cases.jsonl`, and the numbering a shard's share is taken from.
pub fn work_items(rows: usize, cases: u32) -> Vec<WorkItem> {
    (0..rows)
        .flat_map(|r| (0..cases).map(move |c| (r, c)))
        .collect()
}

/// Runs every row on cases `0..cases` with `jobs` workers, showing a progress bar when
/// `progress` is set. The run is checked first ([`check_run`]) so that an unavailable
/// controller is reported before any work starts.
pub fn run_table(
    config: &RunConfig,
    rows: &[Row],
    cases: u32,
    jobs: usize,
    progress: bool,
) -> Result<Vec<RowResult>, RunError> {
    let items = work_items(rows.len(), cases);
    let done = run_items(config, rows, cases, &items, jobs, progress)?;
    Ok(group_rows(rows, done))
}

/// Runs the episodes `items` of the table of `rows` on cases `0..cases` (checked first, as
/// [`run_table`] does), and returns them with their results in the order of `items`.
pub fn run_items(
    config: &RunConfig,
    rows: &[Row],
    cases: u32,
    items: &[WorkItem],
    jobs: usize,
    progress: bool,
) -> Result<Vec<(WorkItem, EpisodeStats)>, RunError> {
    check_run(config, rows, cases)?;
    let bar = if progress {
        let bar = ProgressBar::new(items.len() as u64);
        if let Ok(style) = ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} episodes ({eta})",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar
    } else {
        ProgressBar::hidden()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|_| RunError::Pool(jobs))?;
    let done = pool.install(|| {
        items
            .par_iter()
            .map(|&(r, c)| {
                let result = run_case(config, &rows[r], c, false);
                bar.inc(1);
                result.map(|e| ((r, c), e.stats()))
            })
            .collect::<Result<Vec<_>, RunError>>()
    })?;
    bar.finish_and_clear();
    Ok(done)
}

/// The rows of a table from its episodes `done`, in any order: each row's episodes in
/// increasing case order. The row indices of `done` are those of `rows`, as [`run_items`]
/// returns them and the merge of shards checks them.
pub fn group_rows(rows: &[Row], mut done: Vec<(WorkItem, EpisodeStats)>) -> Vec<RowResult> {
    done.sort_by_key(|&(item, _)| item);
    let mut out: Vec<RowResult> = rows
        .iter()
        .map(|&row| RowResult {
            row,
            episodes: Vec::new(),
        })
        .collect();
    for ((r, c), e) in done {
        if let Some(row) = out.get_mut(r) {
            row.episodes.push((c, e));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_rows() {
        let di = rows(
            &ControllerKind::defaults(Robot::DoubleIntegrator),
            &DEFAULT_GAMMAS,
        );
        assert_eq!(di.len(), 11);
        assert_eq!(di[0].controller, ControllerKind::Orca);
        assert_eq!(di[0].gamma, None);
        assert_eq!(di[1].gamma, None, "MPC-DC has no gamma");
        assert_eq!(di[2].gamma, Some(0.08));
        assert_eq!(di[4].gamma, Some(0.12));
        let uni = rows(&ControllerKind::defaults(Robot::Unicycle), &DEFAULT_GAMMAS);
        assert_eq!(uni.len(), 10);
        assert!(uni.iter().all(|r| r.controller != ControllerKind::Orca));
    }
}
