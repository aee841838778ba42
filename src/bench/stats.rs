//! Medians and distribution-free confidence intervals of the median.
//!
//! The interval is the classic order-statistic one: for a sample of `n`
//! independent draws of a continuous variable sorted as `x_(1) <= ... <=
//! x_(n)`, the probability that `[x_(k), x_(n+1-k)]` contains the true
//! median is `1 - 2 P(B <= k-1)` with `B ~ Binomial(n, 1/2)` (each draw
//! falls below the median with probability 1/2). We take the largest `k`
//! whose coverage is still at least the asked level, so the interval is as
//! narrow as the level allows; it assumes nothing about the shape of the
//! distribution (run times are skewed, with a long right tail).
//!
//! The binomial's distribution function is `statrs`'s (the regularized
//! incomplete beta function), built without its default features, which
//! keeps `nalgebra` and `rand` out of the build.
//!
//! Below some `n` no `k` reaches the level (for 95 %: `n <= 5`, where even
//! `[min, max]` covers only `1 - 2/2^n`); then the interval is `[min, max]`
//! and [`Interval::level`] says the coverage it really has, which the
//! reports print next to it.

/// A median with a confidence interval.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Interval {
    pub median: f64,
    pub low: f64,
    pub high: f64,
    /// The interval's actual coverage probability (at least the asked level
    /// unless the sample is too small for it).
    pub level: f64,
    /// Sample size.
    pub n: usize,
}

/// The median of `xs` (the mean of the two middle values for even sizes);
/// `None` for an empty sample.
pub fn median(xs: &[f64]) -> Option<f64> {
    let s = sorted(xs);
    let n = s.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(s[n / 2]),
        _ => Some(0.5 * (s[n / 2 - 1] + s[n / 2])),
    }
}

/// `P(B <= j)` for `B ~ Binomial(n, 1/2)`.
pub fn binomial_half_cdf(n: usize, j: usize) -> f64 {
    use statrs::distribution::{Binomial, DiscreteCDF};
    Binomial::new(0.5, n as u64).expect("1/2 is a probability").cdf(j as u64)
}

/// The 1-based ranks `(k, n + 1 - k)` of the order statistics that bound
/// the median's confidence interval at `level`, and the coverage of that
/// interval. `k` is the largest rank with coverage >= `level`, or 1 when
/// none reaches it. Panics if `n == 0`.
pub fn median_ci_ranks(n: usize, level: f64) -> (usize, usize, f64) {
    assert!(n > 0, "a confidence interval needs at least one value");
    let coverage = |k: usize| 1.0 - 2.0 * binomial_half_cdf(n, k - 1);
    let mut k = 1;
    while k < n.div_ceil(2) && coverage(k + 1) >= level {
        k += 1;
    }
    (k, n + 1 - k, coverage(k).max(0.0))
}

/// The median of `xs` and its confidence interval at `level` (such as
/// 0.95); `None` for an empty sample.
pub fn median_ci(xs: &[f64], level: f64) -> Option<Interval> {
    let s = sorted(xs);
    let median = median(&s)?;
    let (lo, hi, coverage) = median_ci_ranks(s.len(), level);
    Some(Interval { median, low: s[lo - 1], high: s[hi - 1], level: coverage, n: s.len() })
}

/// Whether paired times differ: the two-sided exact sign test of the pairs
/// `(a[i], b[i])`. Under "neither is faster" each pair is as likely to
/// have `a > b` as `a < b`, so the count of `a > b` among the `n` pairs
/// that are not tied is Binomial(n, 1/2); the p-value is the probability
/// of a count at least as far from n/2 (1 when no pair differs). Like the
/// interval, it assumes nothing about the times' distribution, only that
/// rounds are independent.
pub fn sign_test(a: &[f64], b: &[f64]) -> f64 {
    let (mut above, mut below) = (0, 0);
    for (x, y) in a.iter().zip(b) {
        match x.partial_cmp(y) {
            Some(std::cmp::Ordering::Greater) => above += 1,
            Some(std::cmp::Ordering::Less) => below += 1,
            _ => {}
        }
    }
    let n = above + below;
    if n == 0 {
        return 1.0;
    }
    (2.0 * binomial_half_cdf(n, above.min(below))).min(1.0)
}

fn sorted(xs: &[f64]) -> Vec<f64> {
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} != {b}");
    }

    #[test]
    fn medians() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[3.0]), Some(3.0));
        assert_eq!(median(&[5.0, 1.0, 3.0]), Some(3.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }

    #[test]
    fn binomial_against_hand_counts() {
        // C(5, 0) / 32, (C(10, 0) + C(10, 1)) / 1024.
        close(binomial_half_cdf(5, 0), 1.0 / 32.0);
        close(binomial_half_cdf(10, 1), 11.0 / 1024.0);
        close(binomial_half_cdf(10, 2), 56.0 / 1024.0);
        // Sum of C(30, i) for i = 0..=9: 1 + 30 + 435 + 4060 + 27405 +
        // 142506 + 593775 + 2035800 + 5852925 + 14307150.
        close(binomial_half_cdf(30, 9), 22_964_087.0 / 1_073_741_824.0);
        close(binomial_half_cdf(30, 30), 1.0);
        // Symmetry: P(B <= n/2 - 1) + P(B = n/2) + P(B >= n/2 + 1) = 1.
        close(2.0 * binomial_half_cdf(1000, 499) + (binomial_half_cdf(1000, 500) - binomial_half_cdf(1000, 499)), 1.0);
    }

    #[test]
    fn ranks_for_small_and_usual_sizes() {
        // n = 5: even [x1, x5] covers only 1 - 2/32 = 93.75 %.
        let (lo, hi, c) = median_ci_ranks(5, 0.95);
        assert_eq!((lo, hi), (1, 5));
        close(c, 1.0 - 2.0 / 32.0);
        // n = 6: [x1, x6] covers 1 - 2/64.
        let (lo, hi, c) = median_ci_ranks(6, 0.95);
        assert_eq!((lo, hi), (1, 6));
        close(c, 1.0 - 2.0 / 64.0);
        // n = 10: [x2, x9] covers 1 - 2 * 11/1024 = 97.9 %; [x3, x8] only 89 %.
        let (lo, hi, c) = median_ci_ranks(10, 0.95);
        assert_eq!((lo, hi), (2, 9));
        close(c, 1.0 - 2.0 * 11.0 / 1024.0);
        // n = 30: [x10, x21] covers 95.7 %; [x11, x20] would cover 90.1 %.
        let (lo, hi, c) = median_ci_ranks(30, 0.95);
        assert_eq!((lo, hi), (10, 21));
        close(c, 1.0 - 2.0 * 22_964_087.0 / 1_073_741_824.0);
        // Degenerate sizes (statrs's incomplete beta gives P(B <= 0) for
        // n = 1 as 0.5 less 4.4e-16: a coverage of 8.9e-16, not 0).
        let (lo, hi, c) = median_ci_ranks(1, 0.95);
        assert_eq!((lo, hi), (1, 1));
        close(c, 0.0);
        let (lo, hi, c) = median_ci_ranks(2, 0.95);
        assert_eq!((lo, hi), (1, 2));
        close(c, 0.5);
    }

    #[test]
    fn interval_picks_the_order_statistics() {
        // 10 values, shuffled: the interval is [x_(2), x_(9)] = [2, 9].
        let xs = [7.0, 3.0, 10.0, 1.0, 5.0, 9.0, 2.0, 8.0, 4.0, 6.0];
        let ci = median_ci(&xs, 0.95).unwrap();
        assert_eq!((ci.median, ci.low, ci.high, ci.n), (5.5, 2.0, 9.0, 10));
        assert!(ci.level >= 0.95);
        assert_eq!(median_ci(&[], 0.95), None);
        let one = median_ci(&[2.0], 0.95).unwrap();
        assert_eq!((one.median, one.low, one.high), (2.0, 2.0, 2.0));
    }

    #[test]
    fn sign_test_against_hand_counts() {
        // 10 pairs, all a > b: 2 / 2^10.
        let a: Vec<f64> = (0..10).map(|i| 2.0 + i as f64).collect();
        let b: Vec<f64> = (0..10).map(|i| 1.0 + i as f64).collect();
        close(sign_test(&a, &b), 2.0 / 1024.0);
        close(sign_test(&b, &a), 2.0 / 1024.0);
        // 8 above, 2 below: 2 (C(10,0) + C(10,1) + C(10,2)) / 2^10 = 112/1024.
        let mut c = b.clone();
        c[0] = 5.0;
        c[1] = 7.0;
        close(sign_test(&a, &c), 112.0 / 1024.0);
        // Ties do not count; five each way is no evidence at all.
        close(sign_test(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]), 1.0);
        let up_down: Vec<f64> = (0..10).map(|i| if i % 2 == 0 { 3.0 } else { 1.0 }).collect();
        close(sign_test(&up_down, &[2.0; 10]), 1.0);
    }

    #[test]
    fn coverage_never_below_level_once_reachable() {
        for n in 6..200 {
            let (lo, hi, c) = median_ci_ranks(n, 0.95);
            assert!(c >= 0.95, "n = {n}: coverage {c}");
            assert_eq!(lo + hi, n + 1);
            // One rank narrower would fall below the level.
            if lo < n.div_ceil(2) {
                assert!(1.0 - 2.0 * binomial_half_cdf(n, lo) < 0.95, "n = {n}: k = {lo} is not the largest");
            }
        }
    }
}
