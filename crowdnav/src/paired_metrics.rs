//! Paired comparison of two table rows' continuous metrics (navigation time, path length,
//! minimum separation, jerk, discomfort, braking time) on the cases both rows succeeded in:
//! how many such cases, the median paired difference and the Wilcoxon signed-rank test
//! ([`crate::signed_rank`]).
//!
//! Only successes are compared, so that a collision's short time or a timeout's long path does
//! not stand for the controller's motion; the success split itself is [`crate::paired`]'s.

use crate::paired::{p_text, Comparison, RowOutcomes};
use crate::signed_rank::{median, signed_rank, SignedRank};
use serde::Deserialize;
use std::fmt::Write;

/// The metrics of one case record (`cases.jsonl`); `None` where the record has none.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
pub struct CaseMetrics {
    /// Navigation time (s).
    pub time: Option<f64>,
    /// Path length (m).
    pub path_length: Option<f64>,
    /// Minimum separation (m).
    pub min_dist: Option<f64>,
    /// Mean squared jerk (m^2/s^6).
    pub jerk: Option<f64>,
    /// Discomfort: share of dangerous steps.
    pub discomfort: Option<f64>,
    /// Braking time (s).
    pub brake_time: Option<f64>,
}

/// One of the compared metrics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// Navigation time.
    Time,
    /// Path length.
    PathLength,
    /// Minimum separation.
    MinSeparation,
    /// Mean squared jerk.
    Jerk,
    /// Discomfort.
    Discomfort,
    /// Braking time.
    BrakeTime,
}

/// Every compared metric, in the order `compare` prints them.
pub const METRICS: [Metric; 6] = [
    Metric::Time,
    Metric::PathLength,
    Metric::MinSeparation,
    Metric::Jerk,
    Metric::Discomfort,
    Metric::BrakeTime,
];

impl Metric {
    /// The name `compare` prints, the table's column with its unit.
    pub fn label(self) -> &'static str {
        match self {
            Metric::Time => "T (s)",
            Metric::PathLength => "path (m)",
            Metric::MinSeparation => "minsep (m)",
            Metric::Jerk => "jerk",
            Metric::Discomfort => "disc",
            Metric::BrakeTime => "brake (s)",
        }
    }

    /// This metric of a case, where it is recorded and finite.
    pub fn of(self, m: &CaseMetrics) -> Option<f64> {
        let v = match self {
            Metric::Time => m.time,
            Metric::PathLength => m.path_length,
            Metric::MinSeparation => m.min_dist,
            Metric::Jerk => m.jerk,
            Metric::Discomfort => m.discomfort,
            Metric::BrakeTime => m.brake_time,
        };
        v.filter(|v| v.is_finite())
    }
}

/// One metric of row `a` against row `b`.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricPaired {
    /// Which metric.
    pub metric: Metric,
    /// Cases both rows succeeded in, with the metric recorded for both.
    pub cases: usize,
    /// Median of `a - b` over those cases (zeros included), `None` without any.
    pub median: Option<f64>,
    /// The signed-rank test of the differences.
    pub test: SignedRank,
}

/// Relative size below which a difference is round-off and counts as zero: `|a - b| <=
/// ROUND_OFF * max(|a|, |b|)`. Two controllers that drive the same episode up to their
/// arithmetic (Ours where its D-GCBF never binds, and SCMPC-CBF) differ in their metrics by
/// 1e-16 of their size and upward, more the longer the episode amplifies them.
pub const ROUND_OFF: f64 = 1e-9;

/// `a - b`, or zero where that is round-off ([`ROUND_OFF`]).
pub fn difference(a: f64, b: f64) -> f64 {
    let d = a - b;
    if d.abs() <= ROUND_OFF * a.abs().max(b.abs()) {
        0.0
    } else {
        d
    }
}

/// The differences `a - b` of `metric` on the cases both rows succeeded in, in case order.
pub fn differences(a: &RowOutcomes, b: &RowOutcomes, metric: Metric) -> Vec<f64> {
    let mut d = Vec::new();
    for (case, &won_a) in &a.success {
        if !(won_a && b.success.get(case) == Some(&true)) {
            continue;
        }
        let value = |r: &RowOutcomes| r.metrics.get(case).and_then(|m| metric.of(m));
        if let (Some(x), Some(y)) = (value(a), value(b)) {
            d.push(difference(x, y));
        }
    }
    d
}

/// Compares `metric` of row `a` with row `b`.
pub fn compare_metric(a: &RowOutcomes, b: &RowOutcomes, metric: Metric) -> MetricPaired {
    let d = differences(a, b, metric);
    MetricPaired {
        metric,
        cases: d.len(),
        median: median(&d),
        test: signed_rank(&d),
    }
}

/// A median difference: three decimals, or two significant digits and an exponent below
/// 0.001 in size; zero without a sign.
pub fn median_text(v: Option<f64>) -> String {
    let Some(v) = v else {
        return "-".into();
    };
    if v == 0.0 {
        "0.000".into()
    } else if v.abs() < 0.0005 {
        format!("{v:.1e}")
    } else {
        format!("{v:.3}")
    }
}

/// The metrics table: one line per pair and metric.
pub fn format_metric_pairs(cmp: &Comparison<'_>) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<16} {:<16} {:<10} {:>5} {:>5} {:>5} {:>9} {:>8}",
        "A", "B", "metric", "cases", "A<B", "A>B", "median d", "p"
    );
    for (a, b) in &cmp.pairs {
        for metric in METRICS {
            let m = compare_metric(a, b, metric);
            let p = if m.cases == 0 {
                "-".into()
            } else {
                p_text(m.test.log10_p)
            };
            let _ = writeln!(
                s,
                "{:<16} {:<16} {:<10} {:>5} {:>5} {:>5} {:>9} {:>8}",
                a.key.label(),
                b.key.label(),
                metric.label(),
                m.cases,
                m.test.negative,
                m.test.positive,
                median_text(m.median),
                p
            );
        }
    }
    s
}

/// What the columns of [`format_metric_pairs`] mean.
pub const METRIC_LEGEND: &str = "cases: those both rows succeeded in; d = A - B on each, zero \
     within 1e-9 of the values (round-off); A<B / A>B: cases where A's value is smaller / \
     larger; median d: over all those cases; p: two-sided Wilcoxon signed-rank test (zero \
     differences dropped, exact up to 50 nonzero ones, normal approximation with tie \
     correction above)";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paired::read_rows;

    fn line(controller: &str, case: u32, outcome: &str, time: f64, jerk: &str) -> String {
        format!(
            r#"{{"controller":"{controller}","gamma":0.08,"case":{case},"outcome":"{outcome}","time":{time},"path_length":1.0,"jerk":{jerk}}}"#
        )
    }

    #[test]
    fn only_cases_both_rows_won_are_differenced() {
        let text = [
            line("Ours", 0, "success", 10.0, "2.0"),
            line("Ours", 1, "success", 12.0, "null"),
            line("Ours", 2, "collision", 3.0, "1.0"),
            line("Ours", 3, "success", 11.0, "1.0"),
            line("Ours", 4, "success", 9.0, "1.0"),
            line("SCMPC-CBF", 0, "success", 10.5, "1.0"),
            line("SCMPC-CBF", 1, "success", 11.0, "1.0"),
            line("SCMPC-CBF", 2, "success", 13.0, "1.0"),
            line("SCMPC-CBF", 3, "timeout", 25.0, "1.0"),
        ]
        .join("\n");
        let rows = read_rows(&text).unwrap();
        let (a, b) = (&rows[0], &rows[1]);
        // Both won cases 0 and 1 (case 4 SCMPC-CBF did not run).
        assert_eq!(differences(a, b, Metric::Time), [-0.5, 1.0]);
        // Case 1's jerk is null for Ours.
        assert_eq!(differences(a, b, Metric::Jerk), [1.0]);
        // No record holds a minimum separation.
        let m = compare_metric(a, b, Metric::MinSeparation);
        assert_eq!((m.cases, m.median), (0, None));
        let t = compare_metric(a, b, Metric::Time);
        assert_eq!((t.cases, t.test.negative, t.test.positive), (2, 1, 1));
        assert_eq!(t.median, Some(0.25));
        // Path lengths are equal: every difference is zero, p = 1.
        let p = compare_metric(a, b, Metric::PathLength);
        assert_eq!((p.cases, p.median, p.test.p_value()), (2, Some(0.0), 1.0));
    }

    #[test]
    fn round_off_is_no_difference() {
        assert_eq!(difference(8.0 + 1e-11, 8.0), 0.0);
        assert_eq!(difference(0.3, 0.3 - 1e-16), 0.0);
        assert_eq!(difference(0.0, 0.0), 0.0);
        assert_eq!(difference(8.0 + 1e-6, 8.0), 8.0 + 1e-6 - 8.0);
        assert_eq!(difference(1e-12, 0.0), 1e-12);
    }

    #[test]
    fn small_medians_keep_two_digits() {
        assert_eq!(median_text(None), "-");
        assert_eq!(median_text(Some(-0.0)), "0.000");
        assert_eq!(median_text(Some(-4.2344)), "-4.234");
        assert_eq!(median_text(Some(0.0005)), "0.001");
        assert_eq!(median_text(Some(-2.34e-5)), "-2.3e-5");
    }

    #[test]
    fn the_table_has_a_line_per_pair_and_metric() {
        let text = [
            line("Ours", 0, "success", 10.0, "2.0"),
            line("SCMPC-CBF", 0, "success", 10.0, "1.0"),
        ]
        .join("\n");
        let rows = read_rows(&text).unwrap();
        let cmp = crate::paired::paper_pairs(&rows);
        let out = format_metric_pairs(&cmp);
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines.len(), 1 + METRICS.len(), "{out}");
        let jerk: Vec<&str> = lines[4].split_whitespace().collect();
        // A, B, metric, cases, A<B, A>B, median, p.
        assert_eq!(
            jerk.join(" "),
            "Ours 0.08 SCMPC-CBF 0.08 jerk 1 0 1 1.000 1.000"
        );
        let minsep: Vec<&str> = lines[3].split_whitespace().collect();
        assert_eq!(&minsep[6..], ["0", "0", "0", "-", "-"], "{out}");
    }
}
