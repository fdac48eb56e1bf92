//! Sharded tables: `table --shard K/N` runs a deterministic share of a table's episodes and
//! `merge` puts the shares back together into the table an unsharded run writes.
//!
//! The episodes of a table are numbered row by row, cases ascending
//! ([`work_items`](crate::table::work_items)); shard `K` of `N` (`K` in `1..=N`) runs those
//! whose number `i` has `i % N == K - 1`, so that every shard gets about as many episodes of
//! every row. A shard directory holds [`SHARD_FILE`] (the shard, its number of episodes and
//! the table's full [`TableSettings`]) and [`EPISODES_FILE`] (one line per episode, every
//! number exact), with the [`INCOMPLETE`](crate::output::INCOMPLETE) marker until both are
//! written.

use crate::episode::{EpisodeOutcome, EpisodeStats};
use crate::metrics::Motion;
use crate::output;
use crate::settings::{exact, TableSettings};
use crate::table::{self, RowResult, WorkItem};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The metadata file of a shard directory.
pub const SHARD_FILE: &str = "shard.json";
/// The episodes file of a shard directory.
pub const EPISODES_FILE: &str = "episodes.jsonl";

/// Shard `index` of `count`, `index` in `1..=count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    index: u32,
    count: u32,
}

impl Shard {
    /// Shard `index` of `count`: `count` at least 1 and `index` in `1..=count`.
    pub fn new(index: u32, count: u32) -> Result<Shard, String> {
        if count == 0 || index == 0 || index > count {
            return Err(format!(
                "shard {index}/{count}: K/N needs N >= 1 and K in 1..=N (a 0-based array \
                 index i is shard i+1)"
            ));
        }
        Ok(Shard { index, count })
    }

    /// Parses `K/N`.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| format!("'{text}' is not K/N"))?;
        let number = |s: &str| {
            s.trim()
                .parse::<u32>()
                .map_err(|_| format!("'{text}' is not K/N: '{s}' is not a whole number"))
        };
        Shard::new(number(k)?, number(n)?)
    }

    /// `K`, from 1.
    pub fn index(self) -> u32 {
        self.index
    }

    /// `N`.
    pub fn count(self) -> u32 {
        self.count
    }

    /// The shard's share of `items`: every `N`-th, from the `K`-th.
    pub fn share(self, items: &[WorkItem]) -> Vec<WorkItem> {
        items
            .iter()
            .skip(self.index as usize - 1)
            .step_by(self.count as usize)
            .copied()
            .collect()
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// [`SHARD_FILE`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShardHeader {
    /// `K`.
    index: u32,
    /// `N`.
    count: u32,
    /// Lines of [`EPISODES_FILE`].
    episodes: usize,
    /// The whole table's settings.
    settings: TableSettings,
}

/// One line of [`EPISODES_FILE`]: [`EpisodeStats`] of row `row` (index into the settings'
/// rows) on `case`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EpisodeLine {
    row: usize,
    case: u32,
    outcome: EpisodeOutcome,
    #[serde(with = "exact")]
    global_time: f64,
    steps: usize,
    danger_steps: usize,
    failures: usize,
    penalty_steps: usize,
    inexact_penalty_steps: usize,
    #[serde(with = "exact")]
    solve_ms_sum: f64,
    solve_steps: usize,
    #[serde(with = "exact")]
    solve_ms_max: f64,
    #[serde(with = "exact")]
    min_dist: f64,
    #[serde(with = "exact")]
    path_length: f64,
    #[serde(with = "exact")]
    jerk_sq_sum: f64,
    jerk_terms: usize,
    brake_steps: usize,
    #[serde(with = "exact")]
    brake_time: f64,
}

impl EpisodeLine {
    fn new(&((row, case), e): &(WorkItem, EpisodeStats)) -> Self {
        EpisodeLine {
            row,
            case,
            outcome: e.outcome,
            global_time: e.global_time,
            steps: e.steps,
            danger_steps: e.danger_steps,
            failures: e.failures,
            penalty_steps: e.penalty_steps,
            inexact_penalty_steps: e.inexact_penalty_steps,
            solve_ms_sum: e.solve_ms_sum,
            solve_steps: e.solve_steps,
            solve_ms_max: e.solve_ms_max,
            min_dist: e.min_dist,
            path_length: e.motion.path_length,
            jerk_sq_sum: e.motion.jerk_sq_sum,
            jerk_terms: e.motion.jerk_terms,
            brake_steps: e.motion.brake_steps,
            brake_time: e.motion.brake_time,
        }
    }

    fn episode(&self) -> (WorkItem, EpisodeStats) {
        let stats = EpisodeStats {
            outcome: self.outcome,
            global_time: self.global_time,
            steps: self.steps,
            danger_steps: self.danger_steps,
            failures: self.failures,
            penalty_steps: self.penalty_steps,
            inexact_penalty_steps: self.inexact_penalty_steps,
            solve_ms_sum: self.solve_ms_sum,
            solve_steps: self.solve_steps,
            solve_ms_max: self.solve_ms_max,
            min_dist: self.min_dist,
            motion: Motion {
                path_length: self.path_length,
                jerk_sq_sum: self.jerk_sq_sum,
                jerk_terms: self.jerk_terms,
                brake_steps: self.brake_steps,
                brake_time: self.brake_time,
            },
        };
        ((self.row, self.case), stats)
    }
}

/// The files of a shard directory: [`SHARD_FILE`] and [`EPISODES_FILE`] of shard `shard` of
/// the table `settings`, with its episodes `done`.
pub fn shard_files(
    shard: Shard,
    settings: &TableSettings,
    done: &[(WorkItem, EpisodeStats)],
) -> Vec<(&'static str, Vec<u8>)> {
    let header = ShardHeader {
        index: shard.index,
        count: shard.count,
        episodes: done.len(),
        settings: settings.clone(),
    };
    let mut head = serde_json::to_string_pretty(&header).unwrap_or_default();
    head.push('\n');
    let mut lines = String::new();
    for e in done {
        if let Ok(line) = serde_json::to_string(&EpisodeLine::new(e)) {
            lines.push_str(&line);
            lines.push('\n');
        }
    }
    vec![
        (SHARD_FILE, head.into_bytes()),
        (EPISODES_FILE, lines.into_bytes()),
    ]
}

/// Why shards could not be merged.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MergeError {
    /// No directory was given.
    #[error("give the directories of every shard of the table")]
    NoShards,
    /// A directory still carries the [`INCOMPLETE`](output::INCOMPLETE) marker.
    #[error(
        "{0} holds an unfinished shard run (its {marker} marker is there: the run was \
         interrupted, failed or is still going); run that shard again",
        marker = output::INCOMPLETE
    )]
    Unfinished(String),
    /// A directory has no [`SHARD_FILE`].
    #[error("{0} holds no {SHARD_FILE}: it is not the output of `crowdnav table --shard K/N`")]
    NotAShard(String),
    /// A file could not be read.
    #[error("cannot read {0}: {1}")]
    Read(String, String),
    /// A file is not what a shard run writes.
    #[error("{0}: {1}")]
    Malformed(String, String),
    /// Two shards were cut into different numbers of shards.
    #[error("{0} is shard {1} but {2} is shard {3}: the shards of one table share their N")]
    Count(String, Shard, String, Shard),
    /// Two shards belong to different tables.
    #[error("{0} and {1} are shards of different tables: their settings differ in {2}")]
    Settings(String, String, String),
    /// A shard was given twice.
    #[error("shard {0} is given twice: {1} and {2}")]
    Duplicate(Shard, String, String),
    /// Shards are missing.
    #[error("shards missing: {0} (of {1}); every shard 1..={1} is needed once")]
    Missing(String, u32),
    /// A shard's episodes are not its share of the table.
    #[error("{0} does not hold the episodes of shard {1}: {2}")]
    Episodes(String, Shard, String),
}

/// The table merged from its shards.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The table's settings.
    pub settings: TableSettings,
    /// The number of shards.
    pub shards: u32,
    /// The rows, each with its episodes in case order, as an unsharded run returns them.
    pub results: Vec<RowResult>,
}

fn shown(path: &Path) -> String {
    path.display().to_string()
}

fn read_text(path: &Path) -> Result<String, MergeError> {
    std::fs::read_to_string(path).map_err(|e| MergeError::Read(shown(path), e.to_string()))
}

/// Reads the header of the shard in `dir`, refusing an unfinished one.
fn read_header(dir: &Path) -> Result<(Shard, ShardHeader), MergeError> {
    if output::is_incomplete(dir) {
        return Err(MergeError::Unfinished(shown(dir)));
    }
    let path = dir.join(SHARD_FILE);
    if !path.is_file() {
        return Err(MergeError::NotAShard(shown(dir)));
    }
    let header: ShardHeader = serde_json::from_str(&read_text(&path)?)
        .map_err(|e| MergeError::Malformed(shown(&path), e.to_string()))?;
    let shard = Shard::new(header.index, header.count)
        .map_err(|e| MergeError::Malformed(shown(&path), e))?;
    Ok((shard, header))
}

/// The most missing shards an error lists by number.
const MISSING_SHOWN: usize = 20;

/// Checks that the shards `found` (directory, shard, header) are every shard of one table,
/// each once.
fn check_set(found: &[(PathBuf, Shard, ShardHeader)]) -> Result<(), MergeError> {
    let Some((first_dir, first, first_header)) = found.first() else {
        return Err(MergeError::NoShards);
    };
    for (dir, shard, header) in &found[1..] {
        if shard.count != first.count {
            return Err(MergeError::Count(
                shown(dir),
                *shard,
                shown(first_dir),
                *first,
            ));
        }
        let differ = header.settings.differences(&first_header.settings);
        if !differ.is_empty() {
            return Err(MergeError::Settings(
                shown(first_dir),
                shown(dir),
                differ.join(", "),
            ));
        }
    }
    let mut seen: BTreeMap<u32, &PathBuf> = BTreeMap::new();
    for (dir, shard, _) in found {
        if let Some(before) = seen.insert(shard.index, dir) {
            return Err(MergeError::Duplicate(*shard, shown(before), shown(dir)));
        }
    }
    let absent = first.count as usize - seen.len();
    if absent > 0 {
        let mut missing: Vec<String> = (1..=first.count)
            .filter(|k| !seen.contains_key(k))
            .take(MISSING_SHOWN)
            .map(|k| k.to_string())
            .collect();
        if absent > MISSING_SHOWN {
            missing.push(format!("and {} more", absent - MISSING_SHOWN));
        }
        return Err(MergeError::Missing(missing.join(", "), first.count));
    }
    Ok(())
}

/// Reads the episodes of `shard` in `dir` and checks that they are its share `want`, in order.
fn read_episodes(
    dir: &Path,
    shard: Shard,
    header: &ShardHeader,
    want: &[WorkItem],
) -> Result<Vec<(WorkItem, EpisodeStats)>, MergeError> {
    let path = dir.join(EPISODES_FILE);
    let text = read_text(&path)?;
    let mut done = Vec::with_capacity(want.len());
    for (n, line) in text.lines().enumerate() {
        let line: EpisodeLine = serde_json::from_str(line).map_err(|e| {
            MergeError::Malformed(format!("{}:{}", shown(&path), n + 1), e.to_string())
        })?;
        done.push(line.episode());
    }
    let wrong = |problem: String| MergeError::Episodes(shown(&path), shard, problem);
    if done.len() != header.episodes || done.len() != want.len() {
        return Err(wrong(format!(
            "it has {} episodes, its {SHARD_FILE} says {} and the shard's share is {}",
            done.len(),
            header.episodes,
            want.len()
        )));
    }
    if let Some((n, (item, _))) = done
        .iter()
        .enumerate()
        .find(|(n, (item, _))| *item != want[*n])
    {
        return Err(wrong(format!(
            "line {} is row {} case {}, where the share has row {} case {}",
            n + 1,
            item.0,
            item.1,
            want[n].0,
            want[n].1
        )));
    }
    Ok(done)
}

/// Merges the shards in `dirs`: every shard `1..=N` of one table once, none unfinished, their
/// settings and `N` the same, each holding exactly its share of the episodes. Reads only.
pub fn merge(dirs: &[PathBuf]) -> Result<Merged, MergeError> {
    let mut found = Vec::with_capacity(dirs.len());
    for dir in dirs {
        let (shard, header) = read_header(dir)?;
        found.push((dir.clone(), shard, header));
    }
    check_set(&found)?;
    let (first_dir, _, first) = &found[0];
    let settings = first.settings.clone();
    let rows = settings
        .table_rows()
        .map_err(|e| MergeError::Malformed(shown(&first_dir.join(SHARD_FILE)), e.to_string()))?;
    let items = table::work_items(rows.len(), settings.cases);
    let mut done = Vec::with_capacity(items.len());
    for (dir, shard, header) in &found {
        done.extend(read_episodes(dir, *shard, header, &shard.share(&items))?);
    }
    Ok(Merged {
        shards: found[0].1.count,
        results: table::group_rows(&rows, done),
        settings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controllers::ControllerKind;
    use crate::report;
    use crate::settings::{OverrideSetting, RowSetting, VERSION};
    use crate::table::Row;
    use problems::registry::Kind;

    #[test]
    fn shards_are_parsed_and_checked() {
        assert_eq!(Shard::parse("2/4"), Ok(Shard { index: 2, count: 4 }));
        assert_eq!(Shard::parse("1/1").map(|s| s.to_string()), Ok("1/1".into()));
        for bad in ["0/4", "5/4", "1/0", "2", "a/4", "-1/4", "1/4/2"] {
            let e = Shard::parse(bad);
            assert!(e.is_err(), "{bad}: {e:?}");
        }
        assert!(Shard::parse("0/4").unwrap_err().contains("i+1"));
    }

    #[test]
    fn the_shares_cover_every_episode_once() {
        let items = table::work_items(3, 7);
        for count in [1, 2, 4, 21, 30] {
            let mut all: Vec<WorkItem> = (1..=count)
                .flat_map(|k| Shard::new(k, count).expect("shard").share(&items))
                .collect();
            all.sort();
            assert_eq!(all, items, "{count} shards");
        }
        let second = Shard::new(2, 4).expect("shard").share(&items);
        assert_eq!(second[..3], [(0, 1), (0, 5), (1, 2)]);
    }

    fn settings(rows: &[Row], cases: u32) -> TableSettings {
        TableSettings {
            crowdnav: VERSION.to_string(),
            robot: "double-integrator".into(),
            phase: "test".into(),
            crossing: "circle".into(),
            humans: 0,
            circle_radius: None,
            randomize_attributes: false,
            visible: false,
            time_step: 0.2,
            time_limit: 25.0,
            solver: "sqp".into(),
            multistart: "off".into(),
            budget_ms: None,
            overrides: vec![OverrideSetting {
                name: "alpha".into(),
                value: 150.0,
            }],
            rows: rows
                .iter()
                .map(|r| RowSetting {
                    controller: r.controller.name().into(),
                    gamma: r.gamma,
                })
                .collect(),
            cases,
        }
    }

    /// An episode with awkward numbers: sums of many terms, an infinite clearance.
    fn episode(r: usize, c: u32) -> EpisodeStats {
        let x = (r as f64 + 1.0) * std::f64::consts::PI + c as f64 / 7.0;
        EpisodeStats {
            outcome: [
                EpisodeOutcome::Success,
                EpisodeOutcome::Collision,
                EpisodeOutcome::Timeout,
            ][(r + c as usize) % 3],
            global_time: x.sqrt() * 3.0,
            steps: 40 + c as usize,
            danger_steps: c as usize % 4,
            failures: r,
            penalty_steps: if r == 0 { 0 } else { 40 - r },
            inexact_penalty_steps: if r == 0 { 0 } else { c as usize % 3 },
            solve_ms_sum: (1..=40).map(|k| x / k as f64).sum(),
            solve_steps: if r == 0 { 0 } else { 40 },
            solve_ms_max: x / 3.0,
            min_dist: if c == 5 { f64::INFINITY } else { x.ln() - 1.3 },
            motion: Motion {
                path_length: x * 1.7,
                jerk_sq_sum: if c == 2 {
                    0.0
                } else {
                    (1..=30).map(|k| x * x / k as f64).sum()
                },
                jerk_terms: if c == 2 { 0 } else { 39 + c as usize },
                brake_steps: r + c as usize % 2,
                brake_time: (r + c as usize % 2) as f64 * 0.2,
            },
        }
    }

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("crowdnav-shard-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    /// Writes the shards of the table `rows` x `cases` into `root/1`, `root/2`, ...
    fn write_shards(root: &Path, s: &TableSettings, count: u32) -> Vec<PathBuf> {
        let items = table::work_items(s.rows.len(), s.cases);
        (1..=count)
            .map(|k| {
                let shard = Shard::new(k, count).expect("shard");
                let done: Vec<_> = shard
                    .share(&items)
                    .into_iter()
                    .map(|(r, c)| ((r, c), episode(r, c)))
                    .collect();
                let dir = root.join(k.to_string());
                std::fs::create_dir_all(&dir).expect("dir");
                for (name, data) in shard_files(shard, s, &done) {
                    std::fs::write(dir.join(name), data).expect("write");
                }
                dir
            })
            .collect()
    }

    #[test]
    fn merged_shards_write_the_bytes_of_the_unsharded_table() {
        let rows = [
            Row {
                controller: ControllerKind::Orca,
                gamma: None,
            },
            Row {
                controller: ControllerKind::Mpc(Kind::Ours),
                gamma: Some(0.1 + 0.2),
            },
        ];
        let s = settings(&rows, 9);
        let items = table::work_items(rows.len(), s.cases);
        let all = items
            .iter()
            .map(|&(r, c)| ((r, c), episode(r, c)))
            .collect();
        let want = report::table_files(&s, &table::group_rows(&rows, all));
        let root = scratch("bytes");
        let dirs = write_shards(&root, &s, 4);
        let merged = merge(&dirs).expect("merges");
        assert_eq!(merged.shards, 4);
        assert_eq!(report::table_files(&merged.settings, &merged.results), want);
        // Shards may come in any order.
        let reversed: Vec<PathBuf> = dirs.iter().rev().cloned().collect();
        let merged = merge(&reversed).expect("merges");
        assert_eq!(report::table_files(&merged.settings, &merged.results), want);
        std::fs::remove_dir_all(&root).expect("clean up");
    }

    #[test]
    fn a_shard_with_episodes_not_its_own_is_refused() {
        let rows = [Row {
            controller: ControllerKind::Orca,
            gamma: None,
        }];
        let s = settings(&rows, 6);
        let root = scratch("episodes");
        let dirs = write_shards(&root, &s, 2);
        let path = dirs[1].join(EPISODES_FILE);
        let text = std::fs::read_to_string(&path).expect("read");
        // One episode lost.
        let fewer: String = text.lines().skip(1).map(|l| format!("{l}\n")).collect();
        std::fs::write(&path, &fewer).expect("write");
        let e = merge(&dirs);
        assert!(matches!(&e, Err(MergeError::Episodes(..))), "{e:?}");
        // The right number, but another shard's episode.
        let first = std::fs::read_to_string(dirs[0].join(EPISODES_FILE)).expect("read");
        let swapped = format!("{}\n{fewer}", first.lines().next().expect("a line"));
        std::fs::write(&path, swapped).expect("write");
        let e = merge(&dirs).map(|_| ()).unwrap_err();
        assert!(e.to_string().contains("line 1 is row 0 case 0"), "{e}");
        std::fs::write(&path, "not json\n").expect("write");
        assert!(matches!(merge(&dirs), Err(MergeError::Malformed(..))));
        std::fs::remove_dir_all(&root).expect("clean up");
    }

    #[test]
    fn a_shard_without_the_motion_metrics_is_refused() {
        let rows = [Row {
            controller: ControllerKind::Orca,
            gamma: None,
        }];
        let s = settings(&rows, 2);
        let root = scratch("motion");
        let dirs = write_shards(&root, &s, 1);
        assert!(merge(&dirs).is_ok());
        // A line as the previous version wrote it: everything up to the clearance.
        let path = dirs[0].join(EPISODES_FILE);
        let text = std::fs::read_to_string(&path).expect("read");
        let old: String = text
            .lines()
            .map(|l| format!("{}}}\n", &l[..l.find(",\"path_length\"").expect("motion")]))
            .collect();
        std::fs::write(&path, old).expect("write");
        let e = merge(&dirs).map(|_| ()).unwrap_err();
        assert!(matches!(e, MergeError::Malformed(..)), "{e:?}");
        assert!(e.to_string().contains("path_length"), "{e}");
        std::fs::remove_dir_all(&root).expect("clean up");
    }

    #[test]
    fn a_huge_shard_count_is_reported_without_listing_every_shard() {
        let rows = [Row {
            controller: ControllerKind::Orca,
            gamma: None,
        }];
        let s = settings(&rows, 2);
        let root = scratch("huge");
        let dirs = write_shards(&root, &s, 1);
        let path = dirs[0].join(SHARD_FILE);
        let text = std::fs::read_to_string(&path).expect("read");
        let text = text.replace("\"count\": 1,", "\"count\": 4000000000,");
        std::fs::write(&path, text).expect("write");
        let e = merge(&dirs).map(|_| ()).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("and 3999999979 more"), "{text}");
        assert!(text.len() < 400, "{text}");
        std::fs::remove_dir_all(&root).expect("clean up");
    }
}
