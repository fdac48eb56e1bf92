//! The `crowdnav` subcommands.

use crate::cli::{self, CliError, Command, CompareArgs, MergeArgs, RunArgs, TableArgs};
use crate::controllers::ControllerKind;
use crate::episode::EpisodeResult;
use crate::output;
use crate::report;
use crate::runs::{run_config, run_error};
use crate::settings::{self, TableSettings};
use crate::shard;
use crate::table::{self, RunConfig};
use clap::ValueEnum;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn io_error(what: &str, path: &Path, e: std::io::Error) -> CliError {
    CliError::input(format!("cannot write {what} {}: {e}", path.display()))
}

/// Prints a command's output `text` with [`crate::stdout::print`]: a reader that closed the
/// pipe ends it quietly, any other failed write fails the command.
pub(crate) fn print_output(text: &str) -> Result<(), CliError> {
    crate::stdout::print(text)
        .map_err(|e| CliError::failure(format!("cannot write to standard output: {e}")))
}

/// [`print_output`] of `lines`, each ended by a newline.
pub(crate) fn print_lines(lines: &[String]) -> Result<(), CliError> {
    print_output(&lines.iter().map(|l| format!("{l}\n")).collect::<String>())
}

/// Runs a parsed command.
pub fn dispatch(command: Command) -> Result<(), CliError> {
    match command {
        Command::Table(a) => table_cmd(&a),
        Command::Merge(a) => merge_cmd(&a),
        Command::Run(a) => run_cmd(&a),
        Command::Plot(a) => crate::plot::plot_cmd(&a),
        Command::Animate(a) => crate::animate::animate_cmd(&a),
        Command::Compare(a) => compare_cmd(&a),
    }
}

/// The gammas of `table`: `--gammas` or `--set gamma`, not both; the paper's without either.
fn table_gammas(a: &TableArgs) -> Result<Vec<f64>, CliError> {
    match (a.gammas.as_deref(), a.env.gamma_override()?) {
        (Some(_), Some(_)) => Err(CliError::input(
            "give the gammas with --gammas or with --set gamma, not both",
        )),
        (None, Some(g)) => Ok(vec![g]),
        (list, None) => cli::gammas(list),
    }
}

/// `--set` as printed after a run: `; tuning a_max=2, eta=0.5`, or nothing.
fn overrides_text(overrides: &[(String, f64)]) -> String {
    if overrides.is_empty() {
        return String::new();
    }
    let items: Vec<String> = overrides.iter().map(|(n, v)| format!("{n}={v}")).collect();
    format!("; tuning {}", items.join(", "))
}

/// A checked `table` command: everything it runs and where it writes.
struct TablePlan {
    config: RunConfig,
    rows: Vec<table::Row>,
    cases: u32,
    jobs: usize,
    out: PathBuf,
    settings: TableSettings,
}

/// The name of a command-line value (`double-integrator`, `sqp`).
fn value_name<T: ValueEnum>(value: T) -> String {
    value
        .to_possible_value()
        .map_or_else(String::new, |v| v.get_name().to_owned())
}

/// What `settings.json` and a shard's `shard.json` record of a `table` command.
fn table_settings(
    a: &TableArgs,
    config: &RunConfig,
    rows: &[table::Row],
    cases: u32,
) -> TableSettings {
    TableSettings {
        crowdnav: settings::VERSION.to_string(),
        robot: value_name(a.env.robot),
        phase: value_name(a.env.phase),
        crossing: value_name(a.env.crossing),
        humans: config.env.scenario.human_num as u32,
        circle_radius: a.env.circle_radius,
        randomize_attributes: config.env.scenario.randomize_attributes,
        visible: config.env.robot_visible,
        time_step: config.env.time_step,
        time_limit: config.env.time_limit,
        solver: value_name(a.env.solver),
        multistart: value_name(a.env.multistart),
        budget_ms: a.env.budget_ms,
        overrides: TableSettings::override_settings(&config.overrides),
        rows: TableSettings::row_settings(rows),
        cases,
    }
}

/// Checks every argument of `table` and builds every controller once, before anything runs or
/// is written.
fn plan_table(a: &TableArgs) -> Result<TablePlan, CliError> {
    let config = run_config(&a.env)?;
    let kinds = cli::controllers(a.controllers.as_deref(), config.robot)?;
    let gammas = table_gammas(a)?;
    let cases = cli::count("--cases", a.cases, 1)?;
    a.env.case(cases as i64 - 1).map_err(|_| {
        CliError::input(format!(
            "--cases {cases} exceeds the {:?} phase's cases",
            a.env.phase
        ))
    })?;
    let jobs = match a.jobs {
        Some(j) => cli::jobs(j)?,
        None => std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(cli::MAX_JOBS as usize),
    };
    let rows = table::rows(&kinds, &gammas);
    table::check_run(&config, &rows, cases).map_err(run_error)?;
    let out = a.out.clone().unwrap_or_else(|| {
        let name = match a.shard {
            None => format!("table-{}", a.env.robot.slug()),
            Some(s) => format!(
                "table-{}-shard-{}-of-{}",
                a.env.robot.slug(),
                s.index(),
                s.count()
            ),
        };
        Path::new("results").join(name)
    });
    let settings = table_settings(a, &config, &rows, cases);
    Ok(TablePlan {
        config,
        rows,
        cases,
        jobs,
        out,
        settings,
    })
}

/// The episodes of a `table` command, for callers that want the records rather than the
/// files (the Python package): every check of `crowdnav table` first, with its messages, then
/// every row on every case, nothing written. Returns the settings `settings.json` would record
/// and the rows' results, from which [`report::cases_jsonl`] writes `cases.jsonl`. A sharded
/// command (`--shard`) is refused: its share is for `merge`, which `crowdnav table` serves.
pub fn table_results(a: &TableArgs) -> Result<(TableSettings, Vec<table::RowResult>), CliError> {
    if let Some(s) = a.shard {
        return Err(CliError::input(format!(
            "--shard {s}: a shard is run by `crowdnav table`, which writes it for `merge`"
        )));
    }
    let p = plan_table(a)?;
    let results =
        table::run_table(&p.config, &p.rows, p.cases, p.jobs, !a.no_progress).map_err(run_error)?;
    Ok((p.settings, results))
}

/// Creates `dir` and its [`output::INCOMPLETE`] marker.
fn start_dir(dir: &Path) -> Result<(), CliError> {
    output::prepare_dir(dir).map_err(|e| io_error("to output directory", dir, e))?;
    output::mark_incomplete(dir).map_err(|e| io_error("to output directory", dir, e))
}

/// Writes `files` into `dir` and removes its [`output::INCOMPLETE`] marker.
fn finish_dir(dir: &Path, files: Vec<(&'static str, Vec<u8>)>) -> Result<(), CliError> {
    let files: Vec<(PathBuf, Vec<u8>)> = files
        .into_iter()
        .map(|(name, data)| (dir.join(name), data))
        .collect();
    output::write_all_atomic(&files).map_err(|e| io_error("results to", dir, e))?;
    output::mark_complete(dir).map_err(|e| io_error("to output directory", dir, e))
}

fn table_cmd(a: &TableArgs) -> Result<(), CliError> {
    let p = plan_table(a)?;
    start_dir(&p.out)?;
    let start = Instant::now();
    let progress = !a.no_progress;
    let (done, files, table_text) = match a.shard {
        None => {
            let results = table::run_table(&p.config, &p.rows, p.cases, p.jobs, progress)
                .map_err(run_error)?;
            let files = report::table_files(&p.settings, &results);
            let text = format!("{} rows x {} cases", p.rows.len(), p.cases);
            (text, files, report::format_table(&results))
        }
        Some(s) => {
            let items = s.share(&table::work_items(p.rows.len(), p.cases));
            let episodes = table::run_items(&p.config, &p.rows, p.cases, &items, p.jobs, progress)
                .map_err(run_error)?;
            let text = format!(
                "shard {s}: {} of the {} episodes of {} rows x {} cases",
                episodes.len(),
                p.rows.len() * p.cases as usize,
                p.rows.len(),
                p.cases
            );
            (
                text,
                shard::shard_files(s, &p.settings, &episodes),
                String::new(),
            )
        }
    };
    let wall = start.elapsed().as_secs_f64();
    let names: Vec<&str> = files.iter().map(|(name, _)| *name).collect();
    finish_dir(&p.out, files)?;
    print_output(&format!(
        "{table_text}{done} in {wall:.3} s with {} jobs, MPC solver {}{}{}; wrote {} in {}\n",
        p.jobs,
        value_name(a.env.solver),
        budget_text(a.env.budget_ms),
        overrides_text(&p.config.overrides),
        names.join(", "),
        p.out.display()
    ))
}

/// Whether `a` and `b` name the same existing directory.
fn same_dir(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

fn merge_cmd(a: &MergeArgs) -> Result<(), CliError> {
    if let Some(dir) = a.shards.iter().find(|d| same_dir(d, &a.out)) {
        return Err(CliError::input(format!(
            "--out {} is the shard directory {}: merge into a directory of its own",
            a.out.display(),
            dir.display()
        )));
    }
    let merged = shard::merge(&a.shards).map_err(|e| CliError::input(e.to_string()))?;
    start_dir(&a.out)?;
    let files = report::table_files(&merged.settings, &merged.results);
    let names: Vec<&str> = files.iter().map(|(name, _)| *name).collect();
    finish_dir(&a.out, files)?;
    print_output(&format!(
        "{}{} rows x {} cases merged from {} shards; wrote {} in {}\n",
        report::format_table(&merged.results),
        merged.results.len(),
        merged.settings.cases,
        merged.shards,
        names.join(", "),
        a.out.display()
    ))
}

/// Refuses a table directory whose run did not finish ([`output::INCOMPLETE`]).
fn check_complete(dir: &Path) -> Result<(), CliError> {
    if output::is_incomplete(dir) {
        return Err(CliError::input(format!(
            "{} holds an unfinished table run (its {} marker is there: the run was interrupted, \
             failed or is still going), so its files may be stale; run the table again",
            dir.display(),
            output::INCOMPLETE
        )));
    }
    Ok(())
}

fn compare_cmd(a: &CompareArgs) -> Result<(), CliError> {
    let (dir, path) = if a.cases.is_dir() {
        (a.cases.clone(), a.cases.join("cases.jsonl"))
    } else {
        let dir = a.cases.parent().unwrap_or(Path::new("")).to_path_buf();
        (dir, a.cases.clone())
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".").to_path_buf()
    } else {
        dir
    };
    check_complete(&dir)?;
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CliError::input(format!("cannot read {}: {e}", path.display())))?;
    let rows = crate::paired::read_rows(&text)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    if let Some(counts) = crate::paired::unequal_case_counts(&rows) {
        eprintln!(
            "warning: {}: the rows ran unequal numbers of cases ({counts}); each pair is \
             compared on the cases both ran",
            path.display()
        );
    }
    let cmp = crate::paired::paper_pairs(&rows);
    if cmp.pairs.is_empty() {
        let names: Vec<String> = rows
            .iter()
            .map(|r| format!("{:?}", r.key.label()))
            .collect();
        return Err(CliError::input(format!(
            "{}: no two rows to compare along the paper's order (rows: {})",
            path.display(),
            names.join(", ")
        )));
    }
    let text = format!(
        "{}{}\n\nOn the cases both rows succeeded in:\n{}{}\n",
        crate::paired::format_pairs(&cmp),
        SUCCESS_LEGEND,
        crate::paired_metrics::format_metric_pairs(&cmp),
        crate::paired_metrics::METRIC_LEGEND
    );
    print_output(&text)
}

/// What the columns of the success table of `compare` mean.
const SUCCESS_LEGEND: &str = "cases: those both rows ran; A only / B only: cases one row won and \
     the other did not; p: two-sided exact McNemar test";

/// The gamma a single-controller command uses: the given one where the controller has a
/// gamma (0.10 when absent), none otherwise.
pub fn effective_gamma(kind: ControllerKind, gamma: Option<f64>) -> Result<Option<f64>, CliError> {
    match (kind.uses_gamma(), gamma) {
        (true, Some(g)) => Ok(Some(cli::gamma(g)?)),
        (true, None) => Ok(Some(0.10)),
        (false, None) => Ok(None),
        (false, Some(_)) => Err(CliError::input(format!("{} takes no --gamma", kind.name()))),
    }
}

fn run_cmd(a: &RunArgs) -> Result<(), CliError> {
    let config = run_config(&a.env)?;
    let kind = ControllerKind::parse(&a.controller).map_err(|e| CliError::input(e.to_string()))?;
    let gamma = effective_gamma(kind, a.env.chosen_gamma("--gamma", a.gamma)?)?;
    let case = a.env.case(a.case)?;
    let row = table::Row {
        controller: kind,
        gamma,
    };
    table::check_run(&config, &[row], case + 1).map_err(run_error)?;
    if let Some(path) = &a.trajectory {
        // Fail before the episode, not after it.
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(dir) = dir {
            crate::output::prepare_dir(dir).map_err(|e| io_error("trajectory", dir, e))?;
        }
    }
    let e = table::run_case(&config, &row, case, a.trajectory.is_some()).map_err(run_error)?;
    if let Some(path) = &a.trajectory {
        let csv = crate::report::trajectory_csv(&e.trajectory);
        crate::output::write_all_atomic(&[(path.clone(), csv.into_bytes())])
            .map_err(|e| io_error("trajectory", path, e))?;
    }
    let mut lines = vec![
        format!(
            "controller {}  gamma {}{}",
            kind.name(),
            gamma.map_or("-".into(), |g| format!("{g}")),
            overrides_text(&config.overrides)
        ),
        format!(
            "case {case} ({:?}), {:?} robot, time step {}, robot {}",
            a.env.phase,
            config.robot,
            config.env.time_step,
            if config.env.robot_visible {
                "visible"
            } else {
                "invisible"
            }
        ),
    ];
    lines.extend(episode_lines(&e));
    print_lines(&lines)
}

/// What `run` prints of the episode `e`, a line each: outcome, counts, the failed steps, solve
/// times and metrics.
fn episode_lines(e: &EpisodeResult) -> Vec<String> {
    let fmt_ms = |v: f64| {
        if e.solve_ms.is_empty() {
            "-".to_string()
        } else {
            format!("{v:.3}")
        }
    };
    let mut lines = vec![
        format!("outcome {}", e.outcome.as_str()),
        format!("time {:.3} s", e.global_time),
        format!("steps {}", e.steps),
        format!("danger steps {}", e.danger_steps),
        format!("solver failures {}", e.failures),
    ];
    lines.extend(e.failed_steps.iter().map(|f| f.to_string()));
    if e.penalty_steps > 0 {
        lines.push(format!(
            "inexact penalty in {} of {} applied plans",
            e.inexact_penalty_steps, e.penalty_steps
        ));
    }
    let stats = e.stats();
    lines.extend([
        format!(
            "solve time mean {} ms, max {} ms",
            fmt_ms(e.solve_ms_mean()),
            fmt_ms(e.solve_ms_max())
        ),
        format!("min clearance {:.4} m", e.min_dist),
        format!("path length {:.4} m", e.motion.path_length),
        format!("discomfort {:.4}", stats.discomfort()),
        match e.motion.mean_squared_jerk() {
            Some(j) => format!("jerk {j:.4} m^2/s^6"),
            None => "jerk - (fewer than 2 steps)".to_string(),
        },
        format!("braking {:.2} s", e.motion.brake_time),
    ]);
    lines
}

/// `", budget 100 ms per step"` for `--budget-ms 100`, empty without a budget.
fn budget_text(budget_ms: Option<f64>) -> String {
    budget_ms
        .map(|ms| format!(", budget {ms} ms per step"))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn table_args(args: &[&str]) -> TableArgs {
        let argv = ["crowdnav", "table"]
            .into_iter()
            .chain(args.iter().copied());
        match cli::Cli::try_parse_from(argv).map(|c| c.command) {
            Ok(Command::Table(a)) => a,
            other => panic!("not a table command: {other:?}"),
        }
    }

    #[test]
    fn table_results_runs_the_table_without_writing() {
        let a = table_args(&["--controllers", "ORCA", "--cases", "2", "--jobs", "1"]);
        let (settings, results) = table_results(&a).expect("runs");
        assert_eq!((settings.cases, settings.rows.len()), (2, 1));
        assert_eq!(results.len(), 1);
        let cases: Vec<u32> = results[0].episodes.iter().map(|(c, _)| *c).collect();
        assert_eq!(cases, [0, 1]);
    }

    #[test]
    fn table_results_checks_as_table_does_and_refuses_a_shard() {
        let e = table_results(&table_args(&["--controllers", "ORCA,orca"])).unwrap_err();
        assert_eq!(
            (e.code, e.message.as_str()),
            (2, "--controllers lists ORCA twice")
        );
        let e = table_results(&table_args(&["--shard", "1/2"])).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.message.starts_with("--shard 1/2: "), "{}", e.message);
    }
}
