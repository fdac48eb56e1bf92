//! Paired comparison of two table rows on the same cases: how many episodes only one of them
//! won, and whether that split could be chance (the exact McNemar test).
//!
//! Two rows of a table run on the same cases, so their success rates are paired: an episode
//! that both win or both lose says nothing about which is better. Only the discordant cases
//! count. Under the hypothesis that both controllers are equally good, each discordant case
//! is won by either with probability 1/2, and the two-sided p-value is that of the observed
//! split under Binomial(b + c, 1/2). The rows' metrics on the cases both won are compared in
//! [`crate::paired_metrics`].

use crate::episode::EpisodeOutcome;
use crate::paired_metrics::CaseMetrics;
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};

/// One row of a table: controller name and gamma (`None` where the controller has none).
#[derive(Clone, Debug, PartialEq)]
pub struct RowKey {
    /// Controller name as written in `cases.jsonl`.
    pub controller: String,
    /// Gamma, `None` where none.
    pub gamma: Option<f64>,
}

impl RowKey {
    /// `Ours 0.08`, or the name alone where there is no gamma. Two decimals as the table
    /// prints them where they give the gamma exactly, all its digits otherwise.
    pub fn label(&self) -> String {
        match self.gamma {
            Some(g) => {
                let short = format!("{g:.2}");
                if short.parse::<f64>() == Ok(g) {
                    format!("{} {short}", self.controller)
                } else {
                    format!("{} {g}", self.controller)
                }
            }
            None => self.controller.clone(),
        }
    }
}

/// The successes of one row, by case, and the metrics of each case.
#[derive(Clone, Debug)]
pub struct RowOutcomes {
    /// Which row.
    pub key: RowKey,
    /// Case index -> the episode was a success.
    pub success: BTreeMap<u32, bool>,
    /// Case index -> the metrics its record holds.
    pub metrics: BTreeMap<u32, CaseMetrics>,
}

/// The paired comparison of row `a` against row `b` on the cases both ran.
#[derive(Clone, Debug, PartialEq)]
pub struct Paired {
    /// Cases both rows ran.
    pub cases: usize,
    /// Successes of `a` on those cases.
    pub successes_a: usize,
    /// Successes of `b` on those cases.
    pub successes_b: usize,
    /// Cases `a` won and `b` did not.
    pub only_a: usize,
    /// Cases `b` won and `a` did not.
    pub only_b: usize,
    /// `log10` of the two-sided exact McNemar p-value of the split `only_a` : `only_b`.
    pub log10_p: f64,
}

impl Paired {
    /// The p-value itself (0 where it is below `f64`'s range; see `log10_p`).
    pub fn p_value(&self) -> f64 {
        10f64.powf(self.log10_p)
    }
}

/// Compares row `a` with row `b` case for case.
pub fn compare(a: &RowOutcomes, b: &RowOutcomes) -> Paired {
    let (mut cases, mut sa, mut sb, mut only_a, mut only_b) = (0, 0, 0, 0, 0);
    for (case, &wa) in &a.success {
        let Some(&wb) = b.success.get(case) else {
            continue;
        };
        cases += 1;
        sa += usize::from(wa);
        sb += usize::from(wb);
        only_a += usize::from(wa && !wb);
        only_b += usize::from(wb && !wa);
    }
    Paired {
        cases,
        successes_a: sa,
        successes_b: sb,
        only_a,
        only_b,
        log10_p: mcnemar_exact_log10(only_a, only_b),
    }
}

/// Two-sided exact McNemar p-value for `b` and `c` discordant pairs:
/// `min(1, 2 P(X <= min(b, c)))` with `X ~ Binomial(b + c, 1/2)`; 1 when there are none.
/// Below about 1e-308 it is 0 in `f64`; [`mcnemar_exact_log10`] keeps its exponent.
pub fn mcnemar_exact(b: usize, c: usize) -> f64 {
    10f64.powf(mcnemar_exact_log10(b, c))
}

/// `log10` of [`mcnemar_exact`], computed in log space so that no split underflows.
pub fn mcnemar_exact_log10(b: usize, c: usize) -> f64 {
    let n = b + c;
    let k = b.min(c);
    // ln of the terms C(n, j) / 2^n, j = 0..=k; they grow with j, so the last is the largest.
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    let mut ln_terms = Vec::with_capacity(k + 1);
    let mut ln_binom = 0.0f64;
    for j in 0..=k {
        if j > 0 {
            ln_binom += ((n - j + 1) as f64).ln() - (j as f64).ln();
        }
        ln_terms.push(ln_binom + ln_half_n);
    }
    let top = ln_terms[k];
    let ln_tail = top + ln_terms.iter().map(|t| (t - top).exp()).sum::<f64>().ln();
    ((std::f64::consts::LN_2 + ln_tail) / std::f64::consts::LN_10).min(0.0)
}

/// Why `cases.jsonl` could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// A line is not a case record.
    #[error("line {line}: {message}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// The same row and case appear twice.
    #[error("line {line}: case {case} of {row:?} appears twice")]
    Duplicate {
        /// 1-based line number of the second one.
        line: usize,
        /// The row.
        row: String,
        /// The case.
        case: u32,
    },
    /// No records at all.
    #[error("no case records")]
    Empty,
}

#[derive(Deserialize)]
struct Line {
    controller: String,
    gamma: Option<f64>,
    case: u32,
    outcome: String,
    #[serde(flatten)]
    metrics: CaseMetrics,
}

/// serde_json's message without its own "at line L column C", which counts within one line.
fn json_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let text = text
        .rfind(" at line ")
        .map_or(text.as_str(), |i| &text[..i]);
    format!("{text} (column {})", e.column())
}

/// Reads the rows of a `cases.jsonl` text, in the order they first appear.
pub fn read_rows(text: &str) -> Result<Vec<RowOutcomes>, ReadError> {
    let mut rows: Vec<RowOutcomes> = Vec::new();
    // (controller in lower case, gamma's bits) -> index into `rows`; `table` writes each gamma
    // as the shortest text that reads back to the same f64, so equal rows have equal bits.
    let mut index: HashMap<(String, Option<u64>), usize> = HashMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        if raw.trim().is_empty() {
            continue;
        }
        let rec: Line = serde_json::from_str(raw).map_err(|e| ReadError::Line {
            line,
            message: json_message(&e),
        })?;
        let success = match rec.outcome.as_str() {
            s if s == EpisodeOutcome::Success.as_str() => true,
            s if s == EpisodeOutcome::Collision.as_str()
                || s == EpisodeOutcome::Timeout.as_str() =>
            {
                false
            }
            other => {
                return Err(ReadError::Line {
                    line,
                    message: format!("unknown outcome {other:?}"),
                })
            }
        };
        let key = (rec.controller.to_lowercase(), rec.gamma.map(f64::to_bits));
        let idx = *index.entry(key).or_insert_with(|| {
            rows.push(RowOutcomes {
                key: RowKey {
                    controller: rec.controller,
                    gamma: rec.gamma,
                },
                success: BTreeMap::new(),
                metrics: BTreeMap::new(),
            });
            rows.len() - 1
        });
        let row = &mut rows[idx];
        if row.success.insert(rec.case, success).is_some() {
            return Err(ReadError::Duplicate {
                line,
                row: row.key.label(),
                case: rec.case,
            });
        }
        row.metrics.insert(rec.case, rec.metrics);
    }
    if rows.is_empty() {
        return Err(ReadError::Empty);
    }
    Ok(rows)
}

/// `ORCA 12, Ours 0.10 8, ...`: every row with its number of cases, when the rows do not all
/// hold the same number; `None` when they do.
pub fn unequal_case_counts(rows: &[RowOutcomes]) -> Option<String> {
    let first = rows.first()?.success.len();
    if rows.iter().all(|r| r.success.len() == first) {
        return None;
    }
    let items: Vec<String> = rows
        .iter()
        .map(|r| format!("{} {}", r.key.label(), r.success.len()))
        .collect();
    Some(items.join(", "))
}

/// The paper's claimed order of success, best first.
pub const PAPER_ORDER: [&str; 5] = ["Ours", "SCMPC-CBF", "MPC-D-CBF", "MPC-DC", "ORCA"];

/// The rows of a file set against each other along [`PAPER_ORDER`].
#[derive(Debug)]
pub struct Comparison<'a> {
    /// `(better, worse)` as the paper claims, with at least one case in common.
    pub pairs: Vec<(&'a RowOutcomes, &'a RowOutcomes)>,
    /// Pairs left out because the two rows ran no case in common.
    pub disjoint: Vec<(&'a RowOutcomes, &'a RowOutcomes)>,
    /// Rows whose controller is not in the paper's order.
    pub unknown: Vec<&'a RowOutcomes>,
}

fn order_of(row: &RowOutcomes) -> Option<usize> {
    PAPER_ORDER
        .iter()
        .position(|c| c.eq_ignore_ascii_case(&row.key.controller))
}

/// Each row against the rows of the next controller down [`PAPER_ORDER`] that the file holds:
/// at the same gamma where both have one; a row with a gamma against one without (MPC-D-CBF
/// against MPC-DC); two rows without (MPC-DC against ORCA).
pub fn paper_pairs(rows: &[RowOutcomes]) -> Comparison<'_> {
    let mut out = Comparison {
        pairs: Vec::new(),
        disjoint: Vec::new(),
        unknown: rows.iter().filter(|r| order_of(r).is_none()).collect(),
    };
    let present: Vec<usize> = (0..PAPER_ORDER.len())
        .filter(|&i| rows.iter().any(|r| order_of(r) == Some(i)))
        .collect();
    for w in present.windows(2) {
        let (hi, lo) = (w[0], w[1]);
        for a in rows.iter().filter(|r| order_of(r) == Some(hi)) {
            for b in rows.iter().filter(|r| order_of(r) == Some(lo)) {
                let paired = match (a.key.gamma, b.key.gamma) {
                    (Some(x), Some(y)) => x.to_bits() == y.to_bits(),
                    (_, None) => true,
                    (None, Some(_)) => false,
                };
                if !paired {
                    continue;
                }
                if b.success.keys().any(|c| a.success.contains_key(c)) {
                    out.pairs.push((a, b));
                } else {
                    out.disjoint.push((a, b));
                }
            }
        }
    }
    out
}

/// A p-value from its `log10`: three decimals, or two significant digits and an exponent
/// below 0.001 (which `f64` could not hold below 1e-308).
pub fn p_text(log10_p: f64) -> String {
    if log10_p >= -3.0 {
        return format!("{:.3}", 10f64.powf(log10_p));
    }
    let mut exponent = log10_p.floor();
    let mut mantissa = 10f64.powf(log10_p - exponent);
    if format!("{mantissa:.1}") == "10.0" {
        mantissa = 1.0;
        exponent += 1.0;
    }
    format!("{mantissa:.1}e{exponent}")
}

/// The comparison table: one line per pair, then what was left out.
pub fn format_pairs(cmp: &Comparison<'_>) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<16} {:<16} {:>5} {:>6} {:>6} {:>7} {:>7} {:>8}",
        "A", "B", "cases", "S(A)", "S(B)", "A only", "B only", "p"
    );
    for (a, b) in &cmp.pairs {
        let p = compare(a, b);
        // `pairs` holds only rows with a case in common, so `p.cases >= 1`.
        let rate = |k: usize| k as f64 / p.cases.max(1) as f64;
        let _ = writeln!(
            s,
            "{:<16} {:<16} {:>5} {:>6.3} {:>6.3} {:>7} {:>7} {:>8}",
            a.key.label(),
            b.key.label(),
            p.cases,
            rate(p.successes_a),
            rate(p.successes_b),
            p.only_a,
            p.only_b,
            p_text(p.log10_p)
        );
    }
    for (a, b) in &cmp.disjoint {
        let _ = writeln!(
            s,
            "not compared: {} and {} ran no case in common",
            a.key.label(),
            b.key.label()
        );
    }
    for r in &cmp.unknown {
        let _ = writeln!(
            s,
            "not compared: {:?} is not one of the paper's controllers",
            r.key.controller
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_mcnemar_matches_the_binomial_tail_by_hand() {
        // No discordant pairs, or an even split: no evidence either way.
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        assert_eq!(mcnemar_exact(3, 3), 1.0);
        // 0 : 6 -> 2 * (1/2)^6 = 1/32.
        assert!((mcnemar_exact(0, 6) - 0.03125).abs() < 1e-15);
        // 1 : 9 -> 2 * (1 + 10) / 1024.
        assert!((mcnemar_exact(1, 9) - 22.0 / 1024.0).abs() < 1e-15);
        // 2 : 8 and 8 : 2 -> 2 * (1 + 10 + 45) / 1024, symmetric in its arguments.
        assert!((mcnemar_exact(8, 2) - 112.0 / 1024.0).abs() < 1e-15);
        assert_eq!(mcnemar_exact(2, 8), mcnemar_exact(8, 2));
        // 1 : 2 -> 2 * (1 + 3) / 8 = 1, capped there.
        assert_eq!(mcnemar_exact(1, 2), 1.0);
    }

    fn close(got: f64, want: f64, rel: f64) -> bool {
        ((got - want) / want).abs() < rel
    }

    #[test]
    fn many_discordant_pairs_match_exact_rational_values() {
        // Reference values from exact integer arithmetic (Python's fractions and math.comb).
        assert!(close(mcnemar_exact(990, 1010), 0.6709544855556545, 1e-9));
        assert!(close(
            mcnemar_exact(850, 1150),
            2.1112304670079334e-11,
            1e-9
        ));
        // 2 * 2^-1100 and 2 * 1101 * 2^-1101: far below f64's range, kept as logarithms.
        assert!(close(
            mcnemar_exact_log10(0, 1100),
            -330.83196523471537,
            1e-12
        ));
        assert!(close(
            mcnemar_exact_log10(1, 1100),
            -328.0908136358636,
            1e-12
        ));
        assert_eq!(mcnemar_exact(0, 1100), 0.0);
    }

    #[test]
    fn p_values_print_with_their_exponent() {
        assert_eq!(p_text(0.0), "1.000");
        assert_eq!(p_text(0.4f64.log10()), "0.400");
        assert_eq!(p_text(2.9e-39f64.log10()), "2.9e-39");
        assert_eq!(p_text(-330.83196523471537), "1.5e-331");
        // 9.96e-5 rounds up to the next power of ten.
        assert_eq!(p_text(9.96e-5f64.log10()), "1.0e-4");
    }

    #[test]
    fn labels_keep_a_gamma_two_decimals_would_change() {
        let key = |g| RowKey {
            controller: "Ours".into(),
            gamma: Some(g),
        };
        assert_eq!(key(0.1).label(), "Ours 0.10");
        assert_eq!(key(0.104).label(), "Ours 0.104");
    }

    fn line(controller: &str, gamma: Option<f64>, case: u32, outcome: &str) -> String {
        let g = gamma.map_or("null".to_string(), |g| g.to_string());
        format!(
            r#"{{"controller":"{controller}","gamma":{g},"case":{case},"outcome":"{outcome}","time":1.0}}"#
        )
    }

    #[test]
    fn only_the_cases_both_rows_ran_are_compared() {
        let text = [
            line("Ours", Some(0.08), 0, "success"),
            line("Ours", Some(0.08), 1, "success"),
            line("Ours", Some(0.08), 2, "collision"),
            line("Ours", Some(0.08), 3, "success"),
            line("SCMPC-CBF", Some(0.08), 0, "success"),
            line("SCMPC-CBF", Some(0.08), 1, "timeout"),
            line("SCMPC-CBF", Some(0.08), 2, "success"),
        ]
        .join("\n");
        let rows = read_rows(&text).unwrap();
        assert_eq!(rows.len(), 2);
        let p = compare(&rows[0], &rows[1]);
        assert_eq!(
            (p.cases, p.successes_a, p.successes_b, p.only_a, p.only_b),
            (3, 2, 2, 1, 1)
        );
        assert_eq!(p.p_value(), 1.0);
    }

    #[test]
    fn pairs_follow_the_paper_order_at_equal_gamma() {
        let mut lines = Vec::new();
        for (c, g) in [
            ("ORCA", None),
            ("MPC-DC", None),
            ("MPC-D-CBF", Some(0.08)),
            ("MPC-D-CBF", Some(0.1)),
            ("SCMPC-CBF", Some(0.08)),
            ("SCMPC-CBF", Some(0.1)),
            ("Ours", Some(0.08)),
        ] {
            lines.push(line(c, g, 0, "success"));
        }
        let rows = read_rows(&lines.join("\n")).unwrap();
        let labels: Vec<(String, String)> = paper_pairs(&rows)
            .pairs
            .iter()
            .map(|(a, b)| (a.key.label(), b.key.label()))
            .collect();
        let want = [
            ("Ours 0.08", "SCMPC-CBF 0.08"),
            ("SCMPC-CBF 0.08", "MPC-D-CBF 0.08"),
            ("SCMPC-CBF 0.10", "MPC-D-CBF 0.10"),
            ("MPC-D-CBF 0.08", "MPC-DC"),
            ("MPC-D-CBF 0.10", "MPC-DC"),
            ("MPC-DC", "ORCA"),
        ];
        assert_eq!(labels, pairs_of(&want));
    }

    fn pairs_of(want: &[(&str, &str)]) -> Vec<(String, String)> {
        want.iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn a_missing_controller_is_skipped_and_the_rest_reported() {
        let lines = [
            line("Ours", Some(0.08), 0, "success"),
            line("MPC-D-CBF", Some(0.08), 0, "success"),
            // Same gamma, but no case in common with Ours 0.08.
            line("Ours", Some(0.1), 0, "success"),
            line("MPC-D-CBF", Some(0.1), 7, "success"),
            line("RL", None, 0, "success"),
        ];
        let rows = read_rows(&lines.join("\n")).unwrap();
        let cmp = paper_pairs(&rows);
        let label = |v: &[(&RowOutcomes, &RowOutcomes)]| -> Vec<(String, String)> {
            v.iter()
                .map(|(a, b)| (a.key.label(), b.key.label()))
                .collect()
        };
        assert_eq!(
            label(&cmp.pairs),
            pairs_of(&[("Ours 0.08", "MPC-D-CBF 0.08")])
        );
        assert_eq!(
            label(&cmp.disjoint),
            pairs_of(&[("Ours 0.10", "MPC-D-CBF 0.10")])
        );
        assert_eq!(cmp.unknown.len(), 1);
        let text = format_pairs(&cmp);
        assert!(text.contains("ran no case in common"), "{text}");
        assert!(text.contains("\"RL\" is not one of"), "{text}");
    }

    #[test]
    fn unequal_case_counts_name_every_row() {
        let equal = [
            line("Ours", Some(0.08), 0, "success"),
            line("MPC-DC", None, 0, "success"),
        ];
        assert_eq!(
            unequal_case_counts(&read_rows(&equal.join("\n")).unwrap()),
            None
        );
        let unequal = [
            line("Ours", Some(0.08), 0, "success"),
            line("Ours", Some(0.08), 1, "success"),
            line("MPC-DC", None, 0, "success"),
        ];
        assert_eq!(
            unequal_case_counts(&read_rows(&unequal.join("\n")).unwrap()).as_deref(),
            Some("Ours 0.08 2, MPC-DC 1")
        );
    }

    #[test]
    fn bad_lines_are_named_by_number() {
        let dup = [
            line("Ours", Some(0.08), 0, "success"),
            line("Ours", Some(0.08), 0, "success"),
        ]
        .join("\n");
        let e = read_rows(&dup).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("twice"), "{e}");
        let bad = format!("{}\nnot json", line("Ours", Some(0.08), 0, "success"));
        assert!(read_rows(&bad).unwrap_err().to_string().contains("line 2"));
        let outcome = line("Ours", Some(0.08), 0, "won\\nlost");
        let e = read_rows(&outcome).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("won"), "{e}");
        assert_eq!(
            e.lines().count(),
            1,
            "a newline in the file stays escaped: {e}"
        );
        // serde's own position counts within the line; only the column is kept.
        let e = read_rows("{oops").unwrap_err().to_string();
        assert!(e.starts_with("line 1: ") && !e.contains("at line"), "{e}");
        assert!(matches!(read_rows("\n\n"), Err(ReadError::Empty)));
    }
}
