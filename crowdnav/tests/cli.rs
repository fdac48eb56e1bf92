//! The `crowdnav` binary: bad input gives one message on stderr and exit code 2; results do not
//! depend on the number of workers.

mod common;

use common::{crowdnav, crowdnav_ok};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli", name)
}

fn assert_bad_input(args: &[&str], needle: &str) {
    let out = crowdnav(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: stderr {stderr}");
    assert!(
        stderr.to_lowercase().contains(&needle.to_lowercase()),
        "{args:?}: expected '{needle}' in stderr: {stderr}"
    );
    assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
}

fn assert_one_line_error(args: &[&str], needle: &str) {
    assert_bad_input(args, needle);
    let out = crowdnav(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
}

/// `run --controller Ours --case 0` followed by `extra`.
fn ours_case_0<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    [&["run", "--controller", "Ours", "--case", "0"][..], extra].concat()
}

#[test]
fn unknown_controller() {
    assert_one_line_error(
        &["run", "--controller", "PID", "--case", "0"],
        "unknown controller",
    );
    assert_one_line_error(
        &["table", "--controllers", "ORCA,PID", "--cases", "1"],
        "unknown controller",
    );
}

#[test]
fn non_positive_time_step() {
    for dt in ["0", "-0.2", "nan"] {
        assert_one_line_error(
            &[
                "run",
                "--controller",
                "ORCA",
                "--case",
                "0",
                "--time-step",
                dt,
            ],
            "time-step",
        );
    }
}

#[test]
fn negative_counts() {
    assert_one_line_error(
        &["table", "--controllers", "ORCA", "--cases", "-5"],
        "--cases",
    );
    assert_one_line_error(
        &["table", "--controllers", "ORCA", "--cases", "0"],
        "--cases",
    );
    assert_one_line_error(
        &[
            "table",
            "--controllers",
            "ORCA",
            "--cases",
            "2",
            "--jobs",
            "-1",
        ],
        "--jobs",
    );
    assert_one_line_error(
        &[
            "run",
            "--controller",
            "ORCA",
            "--case",
            "0",
            "--humans",
            "-1",
        ],
        "--humans",
    );
}

#[test]
fn case_out_of_range() {
    assert_one_line_error(&["run", "--controller", "ORCA", "--case", "500"], "--case");
    assert_one_line_error(&["run", "--controller", "ORCA", "--case", "-1"], "--case");
    assert_one_line_error(
        &["table", "--controllers", "ORCA", "--cases", "501"],
        "--cases",
    );
    assert_one_line_error(
        &["plot", "--case", "500", "--controllers", "ORCA"],
        "--case",
    );
    assert_one_line_error(
        &["animate", "--case", "999", "--controllers", "ORCA"],
        "--case",
    );
}

#[test]
fn unwritable_output_dir() {
    let dir = scratch("unwritable");
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").expect("file");
    let out = file.join("sub");
    let out = out.to_str().expect("utf-8 path");
    assert_one_line_error(
        &[
            "table",
            "--controllers",
            "ORCA",
            "--cases",
            "2",
            "--out",
            out,
        ],
        "cannot write",
    );
    assert_one_line_error(
        &["plot", "--case", "0", "--controllers", "ORCA", "--out", out],
        "cannot write",
    );
}

#[test]
fn gamma_outside_unit_interval() {
    for g in ["0", "1.5", "-0.1"] {
        assert_one_line_error(
            &["run", "--controller", "Ours", "--gamma", g, "--case", "0"],
            "gamma",
        );
        assert_one_line_error(
            &[
                "table",
                "--controllers",
                "Ours",
                "--gammas",
                g,
                "--cases",
                "1",
            ],
            "gamma",
        );
    }
    assert_one_line_error(
        &[
            "run",
            "--controller",
            "ORCA",
            "--gamma",
            "0.1",
            "--case",
            "0",
        ],
        "gamma",
    );
}

#[test]
fn a_row_listed_twice_is_refused() {
    let table = |controllers: &'static str, gammas: &'static str| {
        [
            "table",
            "--controllers",
            controllers,
            "--gammas",
            gammas,
            "--cases",
            "1",
        ]
    };
    assert_one_line_error(&table("ORCA,orca", "0.1"), "ORCA twice");
    assert_one_line_error(&table("Ours", "0.1,0.10"), "0.1 twice");
}

#[test]
fn usage_errors_exit_2() {
    let out = crowdnav(&["table", "--no-such-flag"]);
    assert_eq!(out.status.code(), Some(2));
    let out = crowdnav(&["run", "--case", "0"]);
    assert_eq!(out.status.code(), Some(2), "missing --controller");
}

fn table(dir: &Path, jobs: &str) -> (String, String) {
    let out_dir = dir.join(format!("jobs{jobs}"));
    crowdnav_ok(&[
        "table",
        "--controllers",
        "ORCA",
        "--cases",
        "40",
        "--jobs",
        jobs,
        "--no-progress",
        "--out",
        out_dir.to_str().expect("utf-8"),
    ]);
    let leftovers: Vec<_> = std::fs::read_dir(&out_dir)
        .expect("out dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    assert!(!out_dir.join("INCOMPLETE").exists(), "marker left");
    (
        std::fs::read_to_string(out_dir.join("cases.jsonl")).expect("cases.jsonl"),
        std::fs::read_to_string(out_dir.join("summary.csv")).expect("summary.csv"),
    )
}

#[test]
fn results_do_not_depend_on_jobs() {
    let dir = scratch("jobs");
    let (cases1, summary1) = table(&dir, "1");
    let (cases2, summary2) = table(&dir, "2");
    assert_eq!(cases1.lines().count(), 40);
    let first: serde_json::Value =
        serde_json::from_str(cases1.lines().next().expect("a line")).expect("json");
    assert_eq!(first["controller"], "ORCA");
    assert!(first["gamma"].is_null());
    assert_eq!(first["case"], 0);
    assert_eq!(first["outcome"], "success");
    assert_eq!(cases1, cases2);
    assert_eq!(summary1, summary2);
}

#[test]
fn run_prints_the_episode() {
    let out = crowdnav(&["run", "--controller", "orca", "--case", "1"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    // Case 1 collides after 16 steps in CrowdNav's own run (tests/data fixture).
    assert!(text.contains("outcome collision"), "{text}");
    assert!(text.contains("steps 16"), "{text}");
}

/// A run whose solves fail: MPC-D-CBF at gamma 0.1 on case 1 cannot meet its hard D-CBF rows
/// before the collision.
const FAILING_RUN: &[&str] = &[
    "run",
    "--controller",
    "mpc-d-cbf",
    "--gamma",
    "0.1",
    "--case",
    "1",
];

#[test]
fn run_prints_a_line_per_failed_step() {
    let out = crowdnav_ok(FAILING_RUN);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let failures: usize = text
        .lines()
        .find_map(|l| l.strip_prefix("solver failures "))
        .and_then(|v| v.trim().parse().ok())
        .expect("failure count printed");
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("step ")).collect();
    assert!(failures > 0, "{text}");
    assert_eq!(lines.len(), failures, "{text}");
    for line in &lines {
        // `step K (t T s): brake: REASON; CONSTRAINT`, T being K time steps of 0.2 s.
        let (head, rest) = line.split_once("): brake: ").expect("step line");
        let (k, t) = head
            .strip_prefix("step ")
            .and_then(|h| h.split_once(" (t "))
            .expect("step and time");
        let k: f64 = k.parse().expect("step index");
        let t: f64 = t
            .strip_suffix(" s")
            .expect("seconds")
            .parse()
            .expect("time");
        assert!((t - 0.2 * k).abs() < 0.006, "{line}");
        let (reason, constraint) = rest.split_once("; ").expect("a named constraint");
        assert_eq!(reason, "the solve gave no usable plan", "{line}");
        // The spec's own form in backticks, then where and by how much.
        let spec = constraint
            .strip_prefix('`')
            .and_then(|c| c.split_once('`'))
            .map(|(form, after)| (form, after.contains("violated by")));
        assert!(
            matches!(spec, Some((form, true)) if form.contains('(')),
            "{line}"
        );
    }
    let orca = crowdnav_ok(&["run", "--controller", "orca", "--case", "1"]);
    let orca = String::from_utf8_lossy(&orca.stdout);
    assert!(!orca.lines().any(|l| l.starts_with("step ")), "{orca}");
}

#[test]
fn the_summary_gives_the_share_of_inexact_penalties() {
    let dir = scratch("inexact-penalty");
    let out = crowdnav_ok(&[
        "table",
        "--controllers",
        "ORCA,MPC-DC,Ours",
        "--gammas",
        "0.08",
        "--cases",
        "2",
        "--no-progress",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    let printed = String::from_utf8_lossy(&out.stdout).into_owned();
    let header: Vec<&str> = printed
        .lines()
        .next()
        .expect("header")
        .split_whitespace()
        .collect();
    assert_eq!(header.get(8), Some(&"inexact"), "{printed}");
    assert_eq!(
        header[9..],
        ["disc", "path", "minsep", "jerk", "brake"],
        "{printed}"
    );
    let summary = std::fs::read_to_string(dir.join("summary.csv")).expect("summary.csv");
    let mut lines = summary.lines();
    let names: Vec<&str> = lines.next().expect("header").split(',').collect();
    let column = names.iter().position(|n| *n == "inexact_penalty");
    assert_eq!(column, Some(11), "{summary}");
    assert_eq!(
        names[12..],
        ["path_length", "mean_min_dist", "jerk", "brake_time"],
        "{summary}"
    );
    let share: Vec<(String, String)> = lines
        .map(|l| {
            let cols: Vec<&str> = l.split(',').collect();
            assert_eq!(cols.len(), names.len(), "{l}");
            (cols[0].to_string(), cols[11].to_string())
        })
        .collect();
    assert_eq!(share.len(), 3, "{summary}");
    assert_eq!(share[0], ("ORCA".to_string(), "-".to_string()));
    assert_eq!(share[1], ("MPC-DC".to_string(), "-".to_string()));
    assert_eq!(share[2].0, "Ours");
    let ours: f64 = share[2].1.parse().expect("a number for Ours");
    assert!((0.0..=1.0).contains(&ours), "{summary}");
    let cases = std::fs::read_to_string(dir.join("cases.jsonl")).expect("cases.jsonl");
    for line in cases.lines() {
        let v: serde_json::Value = serde_json::from_str(line).expect("json");
        let steps = v["steps"].as_u64().expect("steps");
        let penalty = v["penalty_steps"].as_u64().expect("penalty_steps");
        let inexact = v["inexact_penalty_steps"].as_u64().expect("inexact");
        let failures = v["failures"].as_u64().expect("failures");
        assert!(inexact <= penalty, "{line}");
        if v["controller"] == "Ours" {
            // Every step without a brake applied a softened plan.
            assert_eq!(penalty + failures, steps, "{line}");
        } else {
            assert_eq!(penalty, 0, "{line}");
        }
        // Every brake is a solver failure here, and each lasts one step of 0.2 s.
        let brake_time = v["brake_time"].as_f64().expect("brake_time");
        assert_eq!(brake_time, failures as f64 * 0.2, "{line}");
        let danger = v["danger_steps"].as_u64().expect("danger_steps");
        let discomfort = v["discomfort"].as_f64().expect("discomfort");
        assert_eq!(discomfort, danger as f64 / steps as f64, "{line}");
        assert!(
            v["path_length"].as_f64().expect("path_length") > 0.0,
            "{line}"
        );
        assert!(v["jerk"].as_f64().expect("jerk") >= 0.0, "{line}");
    }
}

#[test]
fn bad_tuning_override() {
    assert_one_line_error(&ours_case_0(&["--set", "a_mx=2"]), "cannot set `a_mx`");
    assert_bad_input(&ours_case_0(&["--set", "a_max"]), "NAME=VALUE");
    assert_bad_input(&ours_case_0(&["--set", "a_max=x"]), "not a number");
    assert_one_line_error(
        &ours_case_0(&["--set", "spread=-0.1"]),
        "cannot set `spread`",
    );
}

#[test]
fn solver_option_reaches_the_controllers() {
    let run = |solver: &str| {
        let out = crowdnav_ok(&ours_case_0(&["--solver", solver]));
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(text.contains("outcome success"), "{solver}: {text}");
        // Everything but the timing lines, which differ from run to run.
        text.lines()
            .filter(|l| !l.starts_with("solve time"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    // One QP per step follows a different trajectory than SQP to convergence.
    assert_ne!(run("sqp"), run("rti"));
    assert_bad_input(&ours_case_0(&["--solver", "newton"]), "newton");
}

#[test]
fn multistart_option_reaches_the_controllers() {
    let run = |extra: &[&str]| {
        // Without the prediction spread, as the premise below was found.
        let mut args = vec![
            "run",
            "--controller",
            "MPC-DC",
            "--case",
            "2",
            "--set",
            "spread=0",
        ];
        args.extend_from_slice(extra);
        let out = crowdnav(&args);
        assert_eq!(out.status.code(), Some(0));
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        let line = |key: &str| {
            let l = text.lines().find(|l| l.starts_with(key));
            l.unwrap_or_else(|| panic!("no `{key}` in {text}"))
                .to_string()
        };
        (line("outcome"), line("solver failures"))
    };
    // Case 2 (humans predicted with their own radii): with one start per solve, MPC-DC
    // declares three steps infeasible, brakes and is hit; restarting before each verdict finds
    // a plan at every step.
    let one = (
        "outcome collision".to_string(),
        "solver failures 3".to_string(),
    );
    assert_eq!(run(&[]), one);
    assert_eq!(run(&["--multistart", "off"]), one);
    let restarted = (
        "outcome success".to_string(),
        "solver failures 0".to_string(),
    );
    assert_eq!(run(&["--multistart", "infeasible"]), restarted);
    assert_bad_input(&ours_case_0(&["--multistart", "sometimes"]), "sometimes");
}

#[test]
fn run_writes_the_trajectory() {
    let dir = scratch("trajectory");
    let args = |p| {
        [
            "run",
            "--controller",
            "orca",
            "--case",
            "1",
            "--trajectory",
            p,
        ]
    };
    let path = dir.join("sub").join("case1.csv");
    crowdnav_ok(&args(path.to_str().expect("utf-8 path")));
    let text = std::fs::read_to_string(&path).expect("trajectory written");
    let lines: Vec<&str> = text.lines().collect();
    // A header and the initial state, then one line per step (16 steps, as printed above).
    assert_eq!(lines.len(), 1 + 1 + 16, "{text}");
    assert!(lines[0].starts_with("time,px,py,vx,vy,heading,h0_px,"));
    assert!(lines[0].ends_with(",h4_vx,h4_vy,solver_failed"));
    let first: Vec<f64> = lines[1]
        .split(',')
        .map(|v| v.parse().expect("number"))
        .collect();
    assert_eq!(first.len(), 1 + 5 + 5 * 4 + 1);
    // ORCA solves nothing.
    assert!(lines[1..].iter().all(|l| l.ends_with(",0")));
    // CrowdNav's circle crossing starts the robot at rest at (0, -4).
    assert_eq!(&first[..5], &[0.0, 0.0, -4.0, 0.0, 0.0]);
    let last: Vec<f64> = lines[17]
        .split(',')
        .map(|v| v.parse().expect("number"))
        .collect();
    assert!((last[0] - 3.2).abs() < 1e-9, "final time {}", last[0]);
    // An unwritable path is bad input, and nothing is run.
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").expect("file");
    let bad = file.join("t.csv");
    assert_one_line_error(
        &args(bad.to_str().expect("utf-8 path")),
        "cannot write trajectory",
    );
}

#[test]
fn trajectory_marks_the_steps_whose_solve_failed() {
    let dir = scratch("trajectory-failures");
    let path = dir.join("t.csv");
    let args = [
        "run",
        "--controller",
        "Ours",
        "--gamma",
        "0.08",
        "--case",
        "373",
        "--trajectory",
        path.to_str().expect("utf-8 path"),
    ];
    let out = crowdnav(&args);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let failures: usize = text
        .lines()
        .find_map(|l| l.strip_prefix("solver failures "))
        .and_then(|v| v.trim().parse().ok())
        .expect("failure count printed");
    let csv = std::fs::read_to_string(&path).expect("trajectory written");
    let marked = csv.lines().skip(1).filter(|l| l.ends_with(",1")).count();
    // Case 373: the D-GCBF row cannot be met at step 2 (no input keeps the next state outside
    // the human's disc), the robot brakes and the human walks into it.
    assert!(failures > 0, "case 373 brakes at least once: {text}");
    assert_eq!(marked, failures, "{csv}");
    assert!(csv.lines().nth(1).expect("initial state").ends_with(",0"));
}

#[test]
fn a_softened_controller_is_not_cut_short_by_the_iteration_limit() {
    // Case 85, SCMPC-CBF at gamma 0.08: with the runtime's 50 SQP iterations one solve of
    // this episode stops 1e-6 to 5e-5 outside the speed limit and counts as a failure; the
    // softened controllers' limit (`registry::SOFT_ITERATION_LIMIT`) lets it converge.
    let out = crowdnav(&[
        "run",
        "--controller",
        "SCMPC-CBF",
        "--gamma",
        "0.08",
        "--case",
        "85",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(text.contains("outcome success"), "{text}");
    assert!(text.contains("solver failures 0"), "{text}");
}

#[test]
fn compare_counts_the_cases_only_one_row_won() {
    let dir = scratch("compare");
    crowdnav_ok(&[
        "table",
        "--controllers",
        "ORCA,MPC-DC",
        "--cases",
        "12",
        "--no-progress",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    // The split counted here from the records, independently of the command.
    let text = std::fs::read_to_string(dir.join("cases.jsonl")).expect("cases.jsonl");
    let mut won = std::collections::BTreeMap::new();
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).expect("json");
        let key = (
            v["controller"].as_str().expect("name").to_string(),
            v["case"].as_u64(),
        );
        won.insert(key, v["outcome"] == "success");
    }
    let (mut dc_only, mut orca_only) = (0, 0);
    for case in 0..12u64 {
        let dc = won[&("MPC-DC".to_string(), Some(case))];
        let orca = won[&("ORCA".to_string(), Some(case))];
        dc_only += usize::from(dc && !orca);
        orca_only += usize::from(orca && !dc);
    }
    assert!(
        dc_only + orca_only > 0,
        "the two rows differ somewhere in 12 cases"
    );

    let out = crowdnav_ok(&["compare", dir.to_str().expect("utf-8")]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let row = stdout
        .lines()
        .find(|l| l.starts_with("MPC-DC"))
        .unwrap_or_else(|| panic!("no MPC-DC line: {stdout}"));
    let fields: Vec<&str> = row.split_whitespace().collect();
    // A, B, cases, S(A), S(B), A only, B only, p
    assert_eq!(fields[1], "ORCA", "{row}");
    assert_eq!(fields[2], "12", "{row}");
    assert_eq!(fields[5], dc_only.to_string(), "{row}");
    assert_eq!(fields[6], orca_only.to_string(), "{row}");
    // The two-sided exact McNemar p-value, summed here from the binomial coefficients.
    let n = dc_only + orca_only;
    let mut binom = 1.0f64;
    let mut tail = 0.0;
    for j in 0..=dc_only.min(orca_only) {
        if j > 0 {
            binom *= (n - j + 1) as f64 / j as f64;
        }
        tail += binom / 2f64.powi(n as i32);
    }
    let want = (2.0 * tail).min(1.0);
    let p: f64 = fields[7].parse().expect("p");
    assert!((p - want).abs() <= 5e-4 + 1e-12, "{row}: want p {want}");

    // The metrics are compared on the cases both rows won, counted here from the records.
    let both = (0..12u64)
        .filter(|&c| won[&("MPC-DC".to_string(), Some(c))] && won[&("ORCA".to_string(), Some(c))])
        .count();
    let (_, metrics) = stdout
        .split_once("On the cases both rows succeeded in:")
        .unwrap_or_else(|| panic!("no metrics table: {stdout}"));
    let time = metrics
        .lines()
        .find(|l| l.starts_with("MPC-DC") && l.contains("T (s)"))
        .unwrap_or_else(|| panic!("no time line: {metrics}"));
    let fields: Vec<&str> = time.split_whitespace().collect();
    // A, B, "T", "(s)", cases, A<B, A>B, median d, p
    assert_eq!(
        (fields[1], fields[4]),
        ("ORCA", both.to_string().as_str()),
        "{time}"
    );
}

#[test]
fn compare_ends_quietly_when_its_reader_stops() {
    // Enough pairs that the output outgrows a pipe's buffer, so the writer meets the closed
    // pipe whenever the reader closes it.
    let dir = scratch("compare-pipe");
    let mut text = String::new();
    for i in 1..=300 {
        for c in ["Ours", "SCMPC-CBF"] {
            text.push_str(&format!(
                "{{\"controller\":\"{c}\",\"gamma\":{},\"case\":0,\"outcome\":\"success\",\"time\":{i}}}\n",
                i as f64 / 1000.0
            ));
        }
    }
    let path = dir.join("cases.jsonl");
    std::fs::write(&path, text).expect("write");
    let full = crowdnav_ok(&["compare", path.to_str().expect("utf-8")]);
    assert!(full.stdout.len() > 1 << 17, "{} bytes", full.stdout.len());
    assert_ends_quietly(&["compare", path.to_str().expect("utf-8")]);
}

/// Runs the binary with `args`, its standard output a pipe whose read end is closed at once.
fn with_stdout_closed(args: &[&str]) -> std::process::Output {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_crowdnav"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("binary runs");
    drop(child.stdout.take());
    child.wait_with_output().expect("waits")
}

/// `args`, their output unread, succeed and write nothing to stderr: no panic.
fn assert_ends_quietly(args: &[&str]) {
    let out = with_stdout_closed(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    assert!(stderr.is_empty(), "{args:?}: {stderr}");
}

#[test]
fn table_ends_quietly_when_its_reader_stops() {
    let dir = scratch("table-pipe");
    let out = dir.join("table");
    let out_s = out.to_str().expect("utf-8");
    assert_ends_quietly(&[
        "table",
        "--controllers",
        "ORCA",
        "--cases",
        "1",
        "--jobs",
        "1",
        "--no-progress",
        "--out",
        out_s,
    ]);
    // The files are the output that counts: written whole.
    assert!(out.join("summary.csv").is_file());
    assert!(!out.join("INCOMPLETE").exists(), "marker left");
}

#[test]
fn merge_ends_quietly_when_its_reader_stops() {
    let dir = scratch("merge-pipe");
    let shard = dir.join("shard");
    crowdnav_ok(&[
        "table",
        "--controllers",
        "ORCA",
        "--cases",
        "1",
        "--no-progress",
        "--shard",
        "1/1",
        "--out",
        shard.to_str().expect("utf-8"),
    ]);
    let merged = dir.join("merged");
    assert_ends_quietly(&[
        "merge",
        shard.to_str().expect("utf-8"),
        "--out",
        merged.to_str().expect("utf-8"),
    ]);
    assert!(merged.join("summary.csv").is_file());
}

#[test]
fn run_ends_quietly_when_its_reader_stops() {
    // The second prints a line per failed step as well (run_prints_a_line_per_failed_step).
    assert_ends_quietly(&["run", "--controller", "orca", "--case", "0"]);
    assert_ends_quietly(FAILING_RUN);
}

#[test]
fn plot_ends_quietly_when_its_reader_stops() {
    let dir = scratch("plot-pipe");
    let dir_s = dir.to_str().expect("utf-8");
    assert_ends_quietly(&[
        "plot",
        "--case",
        "0",
        "--controllers",
        "ORCA",
        "--out",
        dir_s,
    ]);
    assert!(dir.join("case0-di.png").is_file());
}

#[test]
fn animate_ends_quietly_when_its_reader_stops() {
    let page = scratch("animate-pipe").join("case0.html");
    let page_s = page.to_str().expect("utf-8");
    assert_ends_quietly(&[
        "animate",
        "--case",
        "0",
        "--controllers",
        "ORCA",
        "--out",
        page_s,
    ]);
    assert!(page.is_file());
}

#[test]
fn compare_refuses_what_it_cannot_read() {
    let dir = scratch("compare-bad");
    assert_bad_input(
        &[
            "compare",
            dir.join("missing.jsonl").to_str().expect("utf-8"),
        ],
        "cannot read",
    );
    let record = "{\"controller\":\"ORCA\",\"gamma\":null,\"case\":0,\"outcome\":\"success\"}\n";
    let bad = dir.join("bad.jsonl");
    std::fs::write(&bad, format!("{record}{{oops\n")).expect("write");
    assert_one_line_error(&["compare", bad.to_str().expect("utf-8")], "line 2");
    let lone = dir.join("lone.jsonl");
    std::fs::write(&lone, record).expect("write");
    assert_one_line_error(&["compare", lone.to_str().expect("utf-8")], "no two rows");
    let empty = dir.join("empty.jsonl");
    std::fs::write(&empty, "\n").expect("write");
    assert_one_line_error(
        &["compare", empty.to_str().expect("utf-8")],
        "no case records",
    );
    let twice = dir.join("twice.jsonl");
    std::fs::write(&twice, record.repeat(2)).expect("write");
    assert_one_line_error(
        &["compare", twice.to_str().expect("utf-8")],
        "appears twice",
    );
}

#[test]
fn set_gamma_eta_and_alpha_are_checked_like_the_flags() {
    for (set, name) in [
        ("gamma=5", "gamma"),
        ("gamma=0", "gamma"),
        ("eta=5", "eta"),
        ("eta=0.05", "eta"),
        ("alpha=0", "alpha"),
    ] {
        assert_one_line_error(&ours_case_0(&["--set", set]), name);
    }
    assert_one_line_error(
        &ours_case_0(&["--gamma", "0.1", "--set", "gamma=0.12"]),
        "not both",
    );
    assert_one_line_error(
        &[
            "table",
            "--controllers",
            "Ours",
            "--gammas",
            "0.1",
            "--set",
            "gamma=0.12",
            "--cases",
            "1",
        ],
        "not both",
    );
    assert_one_line_error(
        &[
            "run",
            "--controller",
            "MPC-DC",
            "--case",
            "0",
            "--set",
            "gamma=0.1",
        ],
        "takes no",
    );
    assert_one_line_error(
        &ours_case_0(&["--set", "a_max=2", "--set", "a_max=3"]),
        "twice",
    );
}

#[test]
fn a_gamma_set_by_name_labels_the_output() {
    let out = crowdnav_ok(&ours_case_0(&["--set", "gamma=0.12", "--set", "eta=0.5"]));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        text.lines()
            .next()
            .is_some_and(|l| l.starts_with("controller Ours  gamma 0.12")),
        "{text}"
    );
    assert!(text.contains("tuning eta=0.5"), "{text}");
    let dir = scratch("set-gamma");
    crowdnav_ok(&[
        "table",
        "--controllers",
        "MPC-DC,Ours",
        "--cases",
        "1",
        "--set",
        "gamma=0.12",
        "--no-progress",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    let cases = std::fs::read_to_string(dir.join("cases.jsonl")).expect("cases.jsonl");
    let gammas: Vec<serde_json::Value> = cases
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).expect("json")["gamma"].clone())
        .collect();
    assert_eq!(gammas, [serde_json::Value::Null, serde_json::json!(0.12)]);
    let summary = std::fs::read_to_string(dir.join("summary.csv")).expect("summary.csv");
    assert!(summary.contains("\nOurs,0.12,1,"), "{summary}");
}

#[test]
fn the_slot_count_is_chosen_with_set_slots() {
    for bad in ["slots=7", "slots=0", "slots=10.5"] {
        assert_one_line_error(&ours_case_0(&["--set", bad]), "`slots`");
        assert_bad_input(&ours_case_0(&["--set", bad]), "5, 10, 20");
    }
    // Ten humans, each in a slot of its own.
    let out = crowdnav_ok(&ours_case_0(&["--humans", "10", "--set", "slots=10"]));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("slots=10"), "{text}");
    assert!(text.lines().any(|l| l.starts_with("outcome ")), "{text}");
}

#[test]
fn physical_parameters_out_of_range_are_refused() {
    for (set, name, range) in [
        ("a_max=-1", "`a_max`", "> 0"),
        ("v_max=0", "`v_max`", "> 0"),
        ("r_robot=-5", "`r_robot`", ">= 0"),
        ("w_pos=-1", "`w_pos`", ">= 0"),
        ("w_term=-1", "`w_term`", ">= 0"),
    ] {
        assert_one_line_error(&ours_case_0(&["--set", set]), name);
        assert_bad_input(&ours_case_0(&["--set", set]), range);
    }
    let unicycle = |set| {
        [
            "run",
            "--robot",
            "unicycle",
            "--controller",
            "MPC-DC",
            "--case",
            "0",
            "--set",
            set,
        ]
    };
    assert_one_line_error(&unicycle("w_max=0"), "`w_max`");
    assert_one_line_error(&unicycle("v_min=0.5"), "`v_min`");
    assert_one_line_error(
        &[
            "run",
            "--controller",
            "MPC-DC",
            "--case",
            "0",
            "--set",
            "margin=-0.2",
        ],
        "`margin`",
    );
    assert_one_line_error(&ours_case_0(&["--set", "dt=5"]), "--time-step");
    assert_one_line_error(&ours_case_0(&["--set", "gx=1"]), "`gx`");
}

#[test]
fn time_steps_and_job_counts_that_would_not_finish_are_refused() {
    let orca = |dt| {
        [
            "run",
            "--controller",
            "ORCA",
            "--case",
            "0",
            "--time-step",
            dt,
        ]
    };
    assert_one_line_error(&orca("1e-9"), "at most 1000000");
    assert_one_line_error(&orca("1e-5"), "at most 1000000");
    assert_one_line_error(&orca("30"), "time limit");
    assert_one_line_error(
        &[
            "table",
            "--controllers",
            "ORCA",
            "--cases",
            "1",
            "--jobs",
            "100000",
        ],
        "from 1 to 1024",
    );
}

/// Each command, failing a check, leaves `dir` as it was: not created.
#[test]
fn nothing_is_created_before_every_check_has_passed() {
    let root = scratch("nothing-created");
    let new = root.join("new").join("dir");
    let new_s = new.to_str().expect("utf-8");
    let file = new.join("a.html");
    let file_s = file.to_str().expect("utf-8");
    let traj = new.join("t.csv");
    let traj_s = traj.to_str().expect("utf-8");
    let failing: [&[&str]; 6] = [
        &[
            "plot",
            "--case",
            "0",
            "--controllers",
            "PID",
            "--out",
            new_s,
        ],
        &["plot", "--case", "0", "--set", "a_mx=2", "--out", new_s],
        &[
            "animate",
            "--case",
            "0",
            "--controllers",
            "PID",
            "--out",
            file_s,
        ],
        &[
            "animate", "--case", "0", "--set", "a_max=-1", "--out", file_s,
        ],
        &[
            "table",
            "--controllers",
            "Ours",
            "--cases",
            "1",
            "--set",
            "a_mx=2",
            "--out",
            new_s,
        ],
        &[
            "run",
            "--controller",
            "Ours",
            "--case",
            "0",
            "--set",
            "a_mx=2",
            "--trajectory",
            traj_s,
        ],
    ];
    for args in failing {
        let out = crowdnav(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            !root.join("new").exists(),
            "{args:?} created {}",
            root.join("new").display()
        );
    }
}

fn record(controller: &str, gamma: &str, case: u32) -> String {
    format!(
        "{{\"controller\":\"{controller}\",\"gamma\":{gamma},\"case\":{case},\"outcome\":\"success\"}}\n"
    )
}

#[test]
fn compare_warns_when_the_rows_ran_unequal_numbers_of_cases() {
    let dir = scratch("compare-unequal");
    let path = dir.join("cases.jsonl");
    let text = [
        record("MPC-DC", "null", 0),
        record("MPC-DC", "null", 1),
        record("ORCA", "null", 0),
    ]
    .concat();
    std::fs::write(&path, text).expect("write");
    let out = crowdnav_ok(&["compare", path.to_str().expect("utf-8")]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.starts_with("warning: "), "{stderr}");
    assert!(stderr.contains("MPC-DC 2, ORCA 1"), "{stderr}");
    // Equal counts: no warning.
    std::fs::write(
        &path,
        [record("MPC-DC", "null", 0), record("ORCA", "null", 0)].concat(),
    )
    .expect("write");
    let out = crowdnav_ok(&["compare", path.to_str().expect("utf-8")]);
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn an_unfinished_table_directory_is_refused_and_a_finished_run_clears_it() {
    let dir = scratch("incomplete");
    let text = [record("MPC-DC", "null", 0), record("ORCA", "null", 0)].concat();
    std::fs::write(dir.join("cases.jsonl"), text).expect("write");
    // What an interrupted `table` leaves behind.
    std::fs::write(dir.join("INCOMPLETE"), "").expect("write");
    let dir_s = dir.to_str().expect("utf-8");
    assert_one_line_error(&["compare", dir_s], "unfinished table run");
    let file = dir.join("cases.jsonl");
    assert_one_line_error(&["compare", file.to_str().expect("utf-8")], "INCOMPLETE");
    crowdnav_ok(&[
        "table",
        "--controllers",
        "ORCA,MPC-DC",
        "--cases",
        "2",
        "--no-progress",
        "--out",
        dir_s,
    ]);
    assert!(!dir.join("INCOMPLETE").exists());
    crowdnav_ok(&["compare", dir_s]);
}

#[test]
fn a_larger_circle_makes_room_for_more_humans() {
    for bad in ["0", "-1", "nan", "inf", "101"] {
        let args = [
            "run",
            "--controller",
            "ORCA",
            "--case",
            "0",
            "--circle-radius",
            bad,
        ];
        assert_one_line_error(&args, "--circle-radius must be positive and at most 100 m");
    }
    let twenty = |extra: &[&'static str]| {
        let base = [
            "run",
            "--controller",
            "ORCA",
            "--case",
            "0",
            "--humans",
            "20",
        ];
        [&base[..], extra].concat()
    };
    let dir = scratch("circle-radius");
    let csv = dir.join("trajectory.csv");
    let path = csv.to_str().expect("utf-8");
    crowdnav_ok(
        &[
            &twenty(&["--circle-radius", "6"])[..],
            &["--trajectory", path],
        ]
        .concat(),
    );
    let text = std::fs::read_to_string(&csv).expect("trajectory");
    let first: Vec<f64> = text
        .lines()
        .nth(1)
        .expect("a first step")
        .split(',')
        .map(|v| v.parse().expect("a number"))
        .collect();
    // time, then the robot's px, py: the start (0, -R).
    assert_eq!((first[1], first[2]), (0.0, -6.0), "{text}");
}
