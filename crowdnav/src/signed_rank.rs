//! The Wilcoxon signed-rank test of paired differences, and their median.
//!
//! Differences of exactly zero are dropped (Wilcoxon's method). The others are ranked by size,
//! sizes within a relative [`TIE_TOLERANCE`] of each other sharing their mean rank, and `W+` is
//! the sum of the ranks of the positive ones. Under the hypothesis that the differences are
//! symmetric about zero, every difference is positive or negative with probability 1/2,
//! whatever its size; the two-sided p-value is `min(1, 2 min(P(W <= W+), P(W >= W+)))`.
//!
//! Up to [`EXACT_MAX`] nonzero differences that distribution is counted exactly, tied ranks as
//! they are (twice every rank is an integer). Above, it is approximated by the normal
//! distribution with mean `n(n+1)/4` and the tie-corrected variance
//! `n(n+1)(2n+1)/24 - sum(t^3 - t)/48` (`t` the size of each group of ties), with a continuity
//! correction of 1/2. No normality of the differences is assumed either way.

/// Relative difference below which two sizes count as tied (round-off of equal values).
pub const TIE_TOLERANCE: f64 = 1e-9;

/// Largest number of nonzero differences whose p-value is computed exactly.
pub const EXACT_MAX: usize = 50;

/// The result of [`signed_rank`].
#[derive(Clone, Debug, PartialEq)]
pub struct SignedRank {
    /// Positive differences.
    pub positive: usize,
    /// Negative differences.
    pub negative: usize,
    /// Sum of the ranks of the positive differences.
    pub w_plus: f64,
    /// `log10` of the two-sided p-value (0 without nonzero differences).
    pub log10_p: f64,
}

impl SignedRank {
    /// The p-value itself (0 where it is below `f64`'s range; see `log10_p`).
    pub fn p_value(&self) -> f64 {
        10f64.powf(self.log10_p)
    }
}

/// The median of `values` (the mean of the middle two for an even count), `None` for none.
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(v[n / 2]),
        _ => Some((v[n / 2 - 1] + v[n / 2]) / 2.0),
    }
}

/// The sizes of the nonzero differences with twice their (mean) ranks, smallest first, and the
/// size of every group of ties.
fn doubled_ranks(differences: &[f64]) -> (Vec<(f64, u64)>, Vec<u64>) {
    let mut d: Vec<f64> = differences.iter().copied().filter(|&x| x != 0.0).collect();
    d.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let mut ranked = Vec::with_capacity(d.len());
    let mut ties = Vec::new();
    let mut start = 0;
    while start < d.len() {
        let first = d[start].abs();
        let mut end = start + 1;
        while end < d.len() && d[end].abs() - first <= TIE_TOLERANCE * d[end].abs() {
            end += 1;
        }
        // Ranks start + 1 ..= end; twice their mean is start + 1 + end.
        let twice = (start + 1 + end) as u64;
        ranked.extend(d[start..end].iter().map(|&x| (x, twice)));
        ties.push((end - start) as u64);
        start = end;
    }
    (ranked, ties)
}

/// The Wilcoxon signed-rank test of `differences` (non-finite ones are the caller's to leave out).
pub fn signed_rank(differences: &[f64]) -> SignedRank {
    let (ranked, ties) = doubled_ranks(differences);
    let positive = ranked.iter().filter(|(x, _)| *x > 0.0).count();
    let twice_w: u64 = ranked
        .iter()
        .filter(|(x, _)| *x > 0.0)
        .map(|(_, r)| r)
        .sum();
    let log10_p = match ranked.len() {
        0 => 0.0,
        n if n <= EXACT_MAX => exact_log10_p(&ranked, twice_w),
        n => normal_log10_p(n, &ties, twice_w as f64 / 2.0),
    };
    SignedRank {
        positive,
        negative: ranked.len() - positive,
        w_plus: twice_w as f64 / 2.0,
        log10_p,
    }
}

/// Exact two-sided p-value: the distribution of twice `W+` over every choice of signs.
fn exact_log10_p(ranked: &[(f64, u64)], twice_w: u64) -> f64 {
    let total: u64 = ranked.iter().map(|(_, r)| r).sum();
    let mut prob = vec![0.0f64; total as usize + 1];
    prob[0] = 1.0;
    let mut reach = 0usize;
    for &(_, r) in ranked {
        let r = r as usize;
        reach += r;
        for s in (0..=reach).rev() {
            let with = if s >= r { prob[s - r] } else { 0.0 };
            prob[s] = 0.5 * (prob[s] + with);
        }
    }
    let w = twice_w as usize;
    let lower: f64 = prob[..=w].iter().sum();
    let upper: f64 = prob[w..].iter().sum();
    (2.0 * lower.min(upper)).min(1.0).log10()
}

/// Normal approximation of the two-sided p-value, tie-corrected, with continuity correction.
fn normal_log10_p(n: usize, ties: &[u64], w_plus: f64) -> f64 {
    let n = n as f64;
    let mean = n * (n + 1.0) / 4.0;
    let tie_sum: f64 = ties.iter().map(|&t| (t * t * t - t) as f64).sum();
    let var = n * (n + 1.0) * (2.0 * n + 1.0) / 24.0 - tie_sum / 48.0;
    let z = ((w_plus - mean).abs() - 0.5).max(0.0) / var.sqrt();
    // 2 P(Z >= z) = erfc(z / sqrt 2).
    ln_erfc(z / std::f64::consts::SQRT_2).min(0.0) / std::f64::consts::LN_10
}

/// `ln erfc(x)` for `x >= 0`, with a relative error of `erfc` below 1.2e-7 (the Chebyshev fit
/// of Numerical Recipes' `erfcc`), in log space so that no tail underflows.
pub fn ln_erfc(x: f64) -> f64 {
    let x = x.max(0.0);
    let t = 1.0 / (1.0 + 0.5 * x);
    let c = [
        -1.265_512_23,
        1.000_023_68,
        0.374_091_96,
        0.096_784_18,
        -0.186_288_06,
        0.278_868_07,
        -1.135_203_98,
        1.488_515_87,
        -0.822_152_23,
        0.170_872_77,
    ];
    let poly = c.iter().rev().fold(0.0, |acc, &ci| acc * t + ci);
    t.ln() - x * x + poly
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(got: f64, want: f64, rel: f64) -> bool {
        ((got - want) / want).abs() < rel
    }

    #[test]
    fn the_median_takes_the_middle_two_of_an_even_count() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[3.0, -1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, -1.0, 2.0]), Some(1.5));
    }

    #[test]
    fn erfc_matches_reference_values() {
        // Python's math.erfc, and for 30 its asymptotic series
        // exp(-x^2) / (x sqrt(pi)) (1 - 1/(2x^2) + 3/(4x^4) - 15/(8x^6)).
        for (x, want) in [
            (0.0, 1.0),
            (0.5, 0.4795001221869535),
            (1.0, 0.15729920705028513),
            (3.0, 2.2090496998585438e-05),
            (10.0, 2.088487583762545e-45),
            (20.0, 5.3958656116079005e-176),
        ] {
            assert!(close(ln_erfc(x).exp(), want, 2e-7), "erfc({x})");
        }
        let log10 = ln_erfc(30.0) / std::f64::consts::LN_10;
        assert!((log10 - -392.5909708445209).abs() < 1e-6, "{log10}");
    }

    #[test]
    fn exact_small_sample_worked_by_hand() {
        // |d| ranks 1..5, only rank 2 negative: W+ = 13, W- = 2. Of the 32 sign patterns,
        // W- <= 2 for the negative sets {}, {1}, {2}: p = 2 * 3/32. The zero is dropped.
        let r = signed_rank(&[0.0, 1.0, -2.0, 3.0, 4.0, 5.0]);
        assert_eq!((r.positive, r.negative, r.w_plus), (4, 1, 13.0));
        assert!((r.p_value() - 0.1875).abs() < 1e-12, "{r:?}");
        // The mirror image has the same p-value.
        let m = signed_rank(&[-1.0, 2.0, -3.0, -4.0, -5.0]);
        assert_eq!(m.w_plus, 2.0);
        assert!((m.p_value() - 0.1875).abs() < 1e-12, "{m:?}");
        // All five positive: 2 / 32.
        let all = signed_rank(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!((all.p_value() - 0.0625).abs() < 1e-12, "{all:?}");
    }

    #[test]
    fn exact_with_ties_worked_by_hand() {
        // |d| = 1, 1, 1, 2: ranks 2, 2, 2, 4, W+ = 2 + 2 + 4 = 8 (two of the ones and the two
        // positive). W+ = 2k + 4m with k ~ Binomial(3, 1/2), m ~ Bernoulli(1/2):
        // P(W+ >= 8) = P(m = 1, k >= 2) = 4/8 * 1/2 = 1/4, so p = 1/2. Round-off of equal
        // values is a tie.
        let r = signed_rank(&[1.0, 0.1 + 0.2 + 0.7, -1.0, 2.0]);
        assert_eq!(r.w_plus, 8.0);
        assert!((r.p_value() - 0.5).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn nothing_to_test_is_p_one() {
        assert_eq!(signed_rank(&[]).p_value(), 1.0);
        assert_eq!(signed_rank(&[0.0, 0.0]).p_value(), 1.0);
        // One difference: either sign is as likely, p = 1.
        assert_eq!(signed_rank(&[0.3]).p_value(), 1.0);
    }

    #[test]
    fn normal_approximation_worked_by_hand() {
        // d = -1..-20, 21..60: W+ = 1830 - 210 = 1620, mean 915, variance 60*61*121/24,
        // z = (1620 - 915 - 0.5) / 135.83997938751315; p = erfc(z / sqrt 2) by Python.
        let d: Vec<f64> = (1..=60)
            .map(|i| if i <= 20 { -(i as f64) } else { i as f64 })
            .collect();
        let r = signed_rank(&d);
        assert_eq!(r.w_plus, 1620.0);
        assert!(close(r.p_value(), 2.1457151868636098e-07, 1e-6), "{r:?}");
    }

    #[test]
    fn normal_approximation_with_ties_worked_by_hand() {
        // 30 of +1, 10 of -1, 20 of +2: ranks 20.5 for the 40 ones, 50.5 for the twos,
        // W+ = 30*20.5 + 20*50.5 = 1625; variance 18452.5 - ((40^3-40) + (20^3-20))/48 =
        // 16953.75; z = 709.5 / sqrt(16953.75); p = erfc(z / sqrt 2) by Python.
        let mut d = vec![1.0; 30];
        d.extend([-1.0; 10]);
        d.extend([2.0; 20]);
        d.extend([0.0; 7]);
        let r = signed_rank(&d);
        assert_eq!((r.positive, r.negative, r.w_plus), (50, 10, 1625.0));
        assert!(close(r.p_value(), 5.0644151253473185e-08, 1e-6), "{r:?}");
    }
}
