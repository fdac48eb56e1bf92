//! `table --shard K/N` and `merge`: four shards merge into the table an unsharded run writes,
//! and shards that are missing, given twice, unfinished or of another table are refused.

mod common;

use common::{crowdnav, crowdnav_ok};
use std::path::{Path, PathBuf};

/// Runs `args` and checks that it is refused as bad input with `needle` in its one-line
/// message.
fn assert_refused(args: &[&str], needle: &str) {
    let out = crowdnav(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: stderr {stderr}");
    assert!(
        stderr.contains(needle),
        "{args:?}: expected '{needle}' in {stderr}"
    );
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("shards", name)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8")
}

/// `table` with `args`, into `out`, as shard `shard` when given.
fn table(args: &[&str], shard: Option<&str>, out: &Path) {
    let mut all = vec!["table", "--no-progress", "--jobs", "1", "--out", s(out)];
    all.extend_from_slice(args);
    if let Some(k) = shard {
        all.extend(["--shard", k]);
    }
    crowdnav_ok(&all);
}

/// Shards `1..=count` of the table `args`, into `root/shard-K`.
fn shards(root: &Path, args: &[&str], count: u32) -> Vec<PathBuf> {
    (1..=count)
        .map(|k| {
            let dir = root.join(format!("shard-{k}"));
            table(args, Some(&format!("{k}/{count}")), &dir);
            dir
        })
        .collect()
}

fn merge_args<'a>(dirs: &'a [PathBuf], out: &'a Path) -> Vec<&'a str> {
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(|d| s(d)));
    args.extend(["--out", s(out)]);
    args
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// `cases.jsonl` without the solve times, which differ between runs.
fn without_solve_times(jsonl: &str) -> Vec<serde_json::Value> {
    jsonl
        .lines()
        .map(|line| {
            let mut v: serde_json::Value = serde_json::from_str(line).expect("json");
            let fields = v.as_object_mut().expect("object");
            assert!(fields.remove("solve_ms_mean").is_some(), "{line}");
            assert!(fields.remove("solve_ms_max").is_some(), "{line}");
            v
        })
        .collect()
}

/// `summary.csv` without its solve-time column `st_ms`.
fn without_st(csv: &str) -> Vec<Vec<String>> {
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let st = header.iter().position(|h| *h == "st_ms").expect("st_ms");
    csv.lines()
        .map(|line| {
            let mut cols: Vec<String> = line.split(',').map(String::from).collect();
            cols.remove(st);
            cols
        })
        .collect()
}

const SMALL: [&str; 4] = ["--controllers", "ORCA,MPC-DC", "--cases", "8"];

#[test]
fn four_merged_shards_are_the_unsharded_table() {
    let root = scratch("equal");
    let whole = root.join("whole");
    table(&SMALL, None, &whole);
    let dirs = shards(&root, &SMALL, 4);
    for dir in &dirs {
        assert!(dir.join("shard.json").is_file() && dir.join("episodes.jsonl").is_file());
        assert!(!dir.join("INCOMPLETE").exists());
        assert!(
            !dir.join("cases.jsonl").exists(),
            "a shard writes no partial table"
        );
        // 2 rows x 8 cases over 4 shards.
        assert_eq!(read(dir, "episodes.jsonl").lines().count(), 4);
    }
    let merged = root.join("merged");
    let out = crowdnav_ok(&merge_args(&dirs, &merged));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("merged from 4 shards"), "{stdout}");
    assert!(!merged.join("INCOMPLETE").exists());

    let mut names: Vec<String> = std::fs::read_dir(&merged)
        .expect("merged dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["cases.jsonl", "settings.json", "summary.csv"]);
    assert_eq!(
        read(&merged, "settings.json"),
        read(&whole, "settings.json")
    );
    let (cases_m, cases_w) = (read(&merged, "cases.jsonl"), read(&whole, "cases.jsonl"));
    assert_eq!(cases_m.lines().count(), 16);
    assert_eq!(without_solve_times(&cases_m), without_solve_times(&cases_w));
    // ORCA reports no solve times: its lines are the same bytes.
    let orca = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| l.contains("\"ORCA\""))
            .map(String::from)
            .collect()
    };
    assert_eq!(orca(&cases_m).len(), 8);
    assert_eq!(orca(&cases_m), orca(&cases_w));
    let (sum_m, sum_w) = (read(&merged, "summary.csv"), read(&whole, "summary.csv"));
    assert_eq!(without_st(&sum_m), without_st(&sum_w));
    assert_eq!(sum_m.lines().nth(1), sum_w.lines().nth(1), "the ORCA row");
}

const TINY: [&str; 4] = ["--controllers", "ORCA", "--cases", "4"];

#[test]
fn missing_and_duplicate_shards_are_refused() {
    let root = scratch("set");
    let dirs = shards(&root, &TINY, 3);
    let out = root.join("out");
    assert_refused(&merge_args(&dirs[..2], &out), "shards missing: 3 (of 3)");
    let twice = [dirs[0].clone(), dirs[1].clone(), dirs[0].clone()];
    assert_refused(&merge_args(&twice, &out), "shard 1/3 is given twice");
    let copy = root.join("copy");
    std::fs::create_dir_all(&copy).expect("dir");
    for name in ["shard.json", "episodes.jsonl"] {
        std::fs::copy(dirs[1].join(name), copy.join(name)).expect("copy");
    }
    let twice = [dirs[0].clone(), dirs[1].clone(), copy, dirs[2].clone()];
    assert_refused(&merge_args(&twice, &out), "shard 2/3 is given twice");
    assert_refused(&merge_args(&dirs, &dirs[1]), "is the shard directory");
    assert_refused(
        &merge_args(std::slice::from_ref(&root), &out),
        "holds no shard.json",
    );
    assert!(!out.exists(), "a refused merge creates nothing");
    crowdnav_ok(&merge_args(&dirs, &out));
}

#[test]
fn shards_of_different_tables_are_refused() {
    let root = scratch("settings");
    let dirs = shards(&root, &TINY, 2);
    let out = root.join("out");
    let other = root.join("other-step");
    table(
        &[&TINY[..], &["--time-step", "0.25"]].concat(),
        Some("2/2"),
        &other,
    );
    let mixed = [dirs[0].clone(), other];
    assert_refused(&merge_args(&mixed, &out), "differ in time_step");
    let other = root.join("other-cases");
    table(
        &["--controllers", "ORCA", "--cases", "5"],
        Some("2/2"),
        &other,
    );
    let mixed = [dirs[0].clone(), other];
    assert_refused(&merge_args(&mixed, &out), "differ in cases");
    let other = root.join("other-count");
    table(&TINY, Some("2/3"), &other);
    let mixed = [dirs[0].clone(), other];
    assert_refused(&merge_args(&mixed, &out), "share their N");
    assert!(!out.exists(), "a refused merge creates nothing");
}

#[test]
fn an_unfinished_shard_is_refused() {
    let root = scratch("unfinished");
    let dirs = shards(&root, &TINY, 2);
    // What an interrupted shard run leaves behind.
    std::fs::write(dirs[1].join("INCOMPLETE"), "").expect("write");
    let out = root.join("out");
    assert_refused(&merge_args(&dirs, &out), "unfinished shard run");
    assert!(!out.exists(), "a refused merge creates nothing");
}

#[test]
fn a_shard_outside_its_count_is_refused_before_anything_runs() {
    let root = scratch("bad-shard");
    let out = root.join("never");
    for bad in ["0/4", "5/4", "2", "1/0"] {
        let args = [
            "table",
            "--controllers",
            "ORCA",
            "--cases",
            "4",
            "--shard",
            bad,
        ];
        let out_args = ["--out", s(&out)];
        let result = crowdnav(&[&args[..], &out_args[..]].concat());
        assert_eq!(result.status.code(), Some(2), "--shard {bad}");
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(stderr.contains("K/N"), "--shard {bad}: {stderr}");
        assert!(!out.exists(), "--shard {bad} created {}", out.display());
    }
}
