//! Paired comparison of two table rows on the same cases: how many episodes only one of them
//! won, and whether that split could be chance (the exact McNemar test).
//!
//! Two rows of a table run on the same cases, so their success rates are paired: an episode
//! that both win or both lose says nothing about which is better. Only the discordant cases
//! count. Under the hypothesis that both controllers are equally good, each discordant case
//! is won by either with probability 1/2, and the two-sided p-value is that of the observed
//! split under Binomial(b + c, 1/2).

use crate::episode::EpisodeOutcome;
use serde::Deserialize;
use std::collections::BTreeMap;

/// One row of a table: controller name and gamma (`None` where the controller has none).
#[derive(Clone, Debug, PartialEq)]
pub struct RowKey {
    /// Controller name as written in `cases.jsonl`.
    pub controller: String,
    /// Gamma, `None` where none.
    pub gamma: Option<f64>,
}

impl RowKey {
    fn matches(&self, controller: &str, gamma: Option<f64>) -> bool {
        self.controller.eq_ignore_ascii_case(controller)
            && match (self.gamma, gamma) {
                (None, None) => true,
                (Some(a), Some(b)) => (a - b).abs() < 1e-9,
                _ => false,
            }
    }

    /// `Ours 0.08`, or the name alone where there is no gamma.
    pub fn label(&self) -> String {
        match self.gamma {
            Some(g) => format!("{} {g:.2}", self.controller),
            None => self.controller.clone(),
        }
    }
}

/// The successes of one row, by case.
#[derive(Clone, Debug)]
pub struct RowOutcomes {
    /// Which row.
    pub key: RowKey,
    /// Case index -> the episode was a success.
    pub success: BTreeMap<u32, bool>,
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
    /// Two-sided exact McNemar p-value of the split `only_a` : `only_b`.
    pub p_value: f64,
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
        p_value: mcnemar_exact(only_a, only_b),
    }
}

/// Two-sided exact McNemar p-value for `b` and `c` discordant pairs:
/// `min(1, 2 P(X <= min(b, c)))` with `X ~ Binomial(b + c, 1/2)`; 1 when there are none.
pub fn mcnemar_exact(b: usize, c: usize) -> f64 {
    let n = b + c;
    let k = b.min(c);
    // log C(n, j) - n log 2, summed in probability space from j = 0 to k.
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    let mut ln_binom = 0.0f64;
    let mut tail = 0.0f64;
    for j in 0..=k {
        if j > 0 {
            ln_binom += ((n - j + 1) as f64).ln() - (j as f64).ln();
        }
        tail += (ln_binom + ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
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
    #[error("line {line}: case {case} of {row} appears twice")]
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
}

/// Reads the rows of a `cases.jsonl` text, in the order they first appear.
pub fn read_rows(text: &str) -> Result<Vec<RowOutcomes>, ReadError> {
    let mut rows: Vec<RowOutcomes> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        if raw.trim().is_empty() {
            continue;
        }
        let rec: Line = serde_json::from_str(raw).map_err(|e| ReadError::Line {
            line,
            message: e.to_string(),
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
                    message: format!("unknown outcome '{other}'"),
                })
            }
        };
        let idx = match rows
            .iter()
            .position(|r| r.key.matches(&rec.controller, rec.gamma))
        {
            Some(idx) => idx,
            None => {
                rows.push(RowOutcomes {
                    key: RowKey {
                        controller: rec.controller,
                        gamma: rec.gamma,
                    },
                    success: BTreeMap::new(),
                });
                rows.len() - 1
            }
        };
        let row = &mut rows[idx];
        if row.success.insert(rec.case, success).is_some() {
            return Err(ReadError::Duplicate {
                line,
                row: row.key.label(),
                case: rec.case,
            });
        }
    }
    if rows.is_empty() {
        return Err(ReadError::Empty);
    }
    Ok(rows)
}

/// The paper's claimed order of success, best first: each controller against the next.
/// Rows with a gamma are compared at the same gamma; MPC-D-CBF at every gamma against MPC-DC,
/// and MPC-DC against ORCA.
pub const PAPER_ORDER: [&str; 5] = ["Ours", "SCMPC-CBF", "MPC-D-CBF", "MPC-DC", "ORCA"];

/// The pairs of `rows` along [`PAPER_ORDER`]: `(better, worse)` as the paper claims.
pub fn paper_pairs(rows: &[RowOutcomes]) -> Vec<(&RowOutcomes, &RowOutcomes)> {
    let mut pairs = Vec::new();
    for w in PAPER_ORDER.windows(2) {
        let (hi, lo) = (w[0], w[1]);
        for a in rows
            .iter()
            .filter(|r| r.key.controller.eq_ignore_ascii_case(hi))
        {
            for b in rows
                .iter()
                .filter(|r| r.key.controller.eq_ignore_ascii_case(lo))
            {
                let same_gamma = match (a.key.gamma, b.key.gamma) {
                    (Some(x), Some(y)) => (x - y).abs() < 1e-9,
                    // A row with a gamma against one without (MPC-D-CBF against MPC-DC), or
                    // two without (MPC-DC against ORCA).
                    (_, None) => true,
                    (None, Some(_)) => false,
                };
                if same_gamma {
                    pairs.push((a, b));
                }
            }
        }
    }
    pairs
}

/// Three decimals, or two significant digits below 0.001.
fn p_text(p: f64) -> String {
    if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

/// The comparison table: one line per pair.
pub fn format_pairs(pairs: &[(&RowOutcomes, &RowOutcomes)]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<16} {:<16} {:>5} {:>6} {:>6} {:>7} {:>7} {:>8}",
        "A", "B", "cases", "S(A)", "S(B)", "A only", "B only", "p"
    );
    for (a, b) in pairs {
        let p = compare(a, b);
        let rate = |k: usize| {
            if p.cases == 0 {
                f64::NAN
            } else {
                k as f64 / p.cases as f64
            }
        };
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
            p_text(p.p_value)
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

    #[test]
    fn many_discordant_pairs_neither_underflow_nor_exceed_one() {
        // 2000 discordant pairs: (1/2)^2000 underflows f64, the log-space sum does not.
        let even = mcnemar_exact(1000, 1000);
        assert!(even > 0.9 && even <= 1.0, "{even}");
        let lopsided = mcnemar_exact(850, 1150);
        assert!(lopsided > 0.0 && lopsided < 1e-8, "{lopsided}");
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
        assert_eq!(p.p_value, 1.0);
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
        let want: Vec<(String, String)> = want
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        assert_eq!(labels, want);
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
        let outcome = line("Ours", Some(0.08), 0, "won");
        let e = read_rows(&outcome).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("won"), "{e}");
        assert!(matches!(read_rows("\n\n"), Err(ReadError::Empty)));
    }
}
