//! Rendering a run: the paper's table layout on the terminal, `cases.jsonl` and `summary.csv`,
//! and one episode's trajectory as CSV.

use crate::episode::Snapshot;
use crate::metrics::Summary;
use crate::settings::TableSettings;
use crate::table::{CaseRecord, RowResult};
use std::fmt::Write;

fn gamma_text(g: Option<f64>) -> String {
    g.map(|g| format!("{g:.2}")).unwrap_or_else(|| "-".into())
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "-".into())
}

/// The table as the paper prints it (Controller, gamma, S, C, T, FS, ST) plus a timeout column
/// (TO), the share of applied plans whose exact penalty was not exact (inexact, `-` for
/// rows in which no step reported it) and the extended metrics of [`Summary`]: discomfort
/// (disc, its `danger_frequency`), mean path length of the successes (path, m), mean smallest
/// clearance (minsep, m), mean squared jerk (jerk, m^2/s^6) and mean braking time (brake, s),
/// `-` where a mean has no episode.
pub fn format_table(results: &[RowResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<10} {:>5} {:>6} {:>6} {:>6} {:>7} {:>7} {:>6} {:>7} {:>6} {:>6} {:>7} {:>8} {:>6}",
        "Controller",
        "gamma",
        "S",
        "C",
        "T",
        "FS",
        "ST",
        "TO",
        "inexact",
        "disc",
        "path",
        "minsep",
        "jerk",
        "brake"
    );
    for r in results {
        let m = Summary::of_stats(r.episodes.iter().map(|(_, e)| *e));
        let has_solver = m.solve_ms_mean.is_some();
        let fs = has_solver.then_some(m.failures_per_episode);
        let _ = writeln!(
            s,
            "{:<10} {:>5} {:>6.3} {:>6.3} {:>6} {:>7} {:>7} {:>6.3} {:>7} {:>6.3} {:>6} {:>7} {:>8} \
             {:>6.2}",
            r.row.controller.name(),
            gamma_text(r.row.gamma),
            m.success_rate(),
            m.collision_rate(),
            opt(m.nav_time, 2),
            opt(fs, 3),
            opt(m.solve_ms_mean, 2),
            m.timeout_rate(),
            opt(m.inexact_penalty_share, 3),
            m.danger_frequency,
            opt(m.path_length, 2),
            opt(m.mean_min_dist.filter(|v| v.is_finite()), 3),
            opt(m.jerk.filter(|v| v.is_finite()), 2),
            m.brake_time,
        );
    }
    s
}

/// `cases.jsonl`: one JSON object per row and case, rows in table order, cases ascending.
pub fn cases_jsonl(results: &[RowResult], time_limit: f64) -> String {
    let mut s = String::new();
    for r in results {
        for (case, e) in &r.episodes {
            let rec = CaseRecord::new(&r.row, *case, e, time_limit);
            if let Ok(line) = serde_json::to_string(&rec) {
                s.push_str(&line);
                s.push('\n');
            }
        }
    }
    s
}

/// The files of a table's directory, as `table` writes them and `merge` writes them from
/// shards: `cases.jsonl`, `summary.csv` and `settings.json`.
pub fn table_files(
    settings: &TableSettings,
    results: &[RowResult],
) -> Vec<(&'static str, Vec<u8>)> {
    vec![
        (
            "cases.jsonl",
            cases_jsonl(results, settings.time_limit).into_bytes(),
        ),
        ("summary.csv", summary_csv(results).into_bytes()),
        ("settings.json", settings.to_json().into_bytes()),
    ]
}

fn csv_num(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v}"),
        _ => String::new(),
    }
}

/// `summary.csv`: one line per row. The column `inexact_penalty` is the share of the row's
/// applied plans whose exact penalty was not exact ([`Summary::inexact_penalty_share`]), `-`
/// where no step reported it; the last four are the extended metrics of [`Summary`]:
/// `path_length` (mean over the successes), `mean_min_dist`, `jerk` and `brake_time`, empty
/// where a mean has no episode. `danger_frequency` is CrowdNav's discomfort.
pub fn summary_csv(results: &[RowResult]) -> String {
    let mut s = String::from(
        "controller,gamma,cases,success,collision,timeout,nav_time,danger_frequency,fs,st_ms,\
         min_dist,inexact_penalty,path_length,mean_min_dist,jerk,brake_time\n",
    );
    for r in results {
        let m = Summary::of_stats(r.episodes.iter().map(|(_, e)| *e));
        let inexact = m
            .inexact_penalty_share
            .map_or_else(|| "-".to_string(), |v| format!("{v}"));
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.row.controller.name(),
            csv_num(r.row.gamma),
            m.cases,
            m.success_rate(),
            m.collision_rate(),
            m.timeout_rate(),
            csv_num(m.nav_time),
            m.danger_frequency,
            m.failures_per_episode,
            csv_num(m.solve_ms_mean),
            csv_num(Some(m.min_dist)),
            inexact,
            csv_num(m.path_length),
            csv_num(m.mean_min_dist),
            csv_num(m.jerk),
            csv_num(Some(m.brake_time)),
        );
    }
    s
}

/// One episode's states as CSV: a header, then one line per snapshot with `time`, the robot's
/// `px, py, vx, vy, heading`, `px, py, vx, vy` of each human (full `f64` precision) and
/// `solver_failed` (1 when the controller's solver failed in the step that led there).
pub fn trajectory_csv(trajectory: &[Snapshot]) -> String {
    let humans = trajectory.first().map_or(0, |s| s.humans.len());
    let mut s = String::from("time,px,py,vx,vy,heading");
    for i in 0..humans {
        let _ = write!(s, ",h{i}_px,h{i}_py,h{i}_vx,h{i}_vy");
    }
    s.push_str(",solver_failed\n");
    for snap in trajectory {
        let _ = write!(s, "{}", snap.time);
        for v in snap.robot.iter().chain(snap.humans.iter().flatten()) {
            let _ = write!(s, ",{v}");
        }
        let _ = writeln!(s, ",{}", u8::from(snap.solver_failed));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controllers::ControllerKind;
    use crate::episode::{EpisodeOutcome, EpisodeResult, EpisodeStats};
    use crate::table::Row;

    fn ep(outcome: EpisodeOutcome, t: f64, solve: Vec<f64>) -> EpisodeStats {
        EpisodeResult {
            outcome,
            global_time: t,
            steps: 10,
            danger_steps: 1,
            failures: 1,
            failed_steps: vec![],
            penalty_steps: 0,
            inexact_penalty_steps: 0,
            solve_ms: solve,
            min_dist: 0.1,
            motion: crate::metrics::Motion::default(),
            trajectory: vec![],
        }
        .stats()
    }

    #[test]
    fn table_and_files() {
        let orca = RowResult {
            row: Row {
                controller: ControllerKind::Orca,
                gamma: None,
            },
            episodes: vec![
                (0, ep(EpisodeOutcome::Success, 10.0, vec![])),
                (1, ep(EpisodeOutcome::Timeout, 24.2, vec![])),
            ],
        };
        let text = format_table(std::slice::from_ref(&orca));
        let line = text.lines().nth(1).expect("row");
        let cols: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(
            cols,
            [
                "ORCA", "-", "0.500", "0.000", "10.00", "-", "-", "0.500", "-", "0.100", "0.00",
                "0.100", "-", "0.00"
            ]
        );
        let jsonl = cases_jsonl(std::slice::from_ref(&orca), 25.0);
        let second: serde_json::Value =
            serde_json::from_str(jsonl.lines().nth(1).expect("line")).expect("json");
        assert_eq!(second["outcome"], "timeout");
        assert_eq!(second["time"], 25.0);
        let csv = summary_csv(&[orca]);
        let line = csv.lines().nth(1).expect("row");
        assert!(line.starts_with("ORCA,,2,0.5,0,0.5,10,"), "{line}");
        // min_dist, inexact_penalty, path_length, mean_min_dist, jerk (none), brake_time.
        assert!(line.ends_with(",0.1,-,0,0.1,,0"), "{line}");
        assert!(csv.starts_with("controller,gamma,cases,"), "{csv}");
        assert!(csv
            .lines()
            .next()
            .expect("header")
            .ends_with(",min_dist,inexact_penalty,path_length,mean_min_dist,jerk,brake_time"));
    }

    #[test]
    fn the_inexact_share_is_over_the_steps_that_reported_it() {
        let mut a = ep(EpisodeOutcome::Success, 10.0, vec![1.0; 10]);
        a.penalty_steps = 9;
        a.inexact_penalty_steps = 2;
        let mut b = a;
        b.penalty_steps = 7;
        b.inexact_penalty_steps = 0;
        let ours = RowResult {
            row: Row {
                controller: ControllerKind::Mpc(problems::registry::Kind::Ours),
                gamma: Some(0.08),
            },
            episodes: vec![(0, a), (1, b)],
        };
        // 2 of 9 + 7 steps: 0.125.
        let text = format_table(std::slice::from_ref(&ours));
        let cols: Vec<&str> = text
            .lines()
            .nth(1)
            .expect("row")
            .split_whitespace()
            .collect();
        assert_eq!(cols.get(8), Some(&"0.125"), "{text}");
        let csv = summary_csv(std::slice::from_ref(&ours));
        let row: Vec<&str> = csv.lines().nth(1).expect("row").split(',').collect();
        assert_eq!(row.get(11), Some(&"0.125"), "{csv}");
        let jsonl = cases_jsonl(&[ours], 25.0);
        let first: serde_json::Value =
            serde_json::from_str(jsonl.lines().next().expect("line")).expect("json");
        assert_eq!(first["penalty_steps"], 9);
        assert_eq!(first["inexact_penalty_steps"], 2);
    }
}
