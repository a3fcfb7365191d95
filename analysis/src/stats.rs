//! Small statistics: Wilson interval (normal quantile from statrs), percentiles, Spearman rank
//! correlation, distribution-free tolerance bounds. Each is a few lines and its exact definition
//! is part of the documented output (docs/analysis.md), so they are spelled out here rather than
//! left to an engine's defaults.

use statrs::distribution::{ContinuousCDF, Normal};
use statrs::function::beta::checked_beta_reg;

/// Wilson score interval of k successes in n trials at `confidence` (two-sided). (NaN, NaN)
/// for n = 0.
pub fn wilson(k: u64, n: u64, confidence: f64) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let z = Normal::standard().inverse_cdf(0.5 + confidence / 2.0);
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Percentiles (0…100) of the finite values by linear interpolation between order statistics
/// (the "linear" method of numpy and polars); NaN when there is none.
pub fn percentiles(values: &[f64], ps: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return vec![f64::NAN; ps.len()];
    }
    v.sort_by(f64::total_cmp);
    ps.iter()
        .map(|p| {
            let h = (v.len() - 1) as f64 * p / 100.0;
            let lo = h.floor() as usize;
            let hi = h.ceil() as usize;
            v[lo] + (h - lo as f64) * (v[hi] - v[lo])
        })
        .collect()
}

/// Average ranks (ties share their mean rank).
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// The pairs of `x` and `y` where both values are finite.
pub fn finite_pairs(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    x.iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .unzip()
}

/// Spearman rank correlation over the pairs where both values are finite (NaN with fewer than
/// three pairs or a constant side).
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let (xs, ys) = finite_pairs(x, y);
    if xs.len() < 3 {
        return f64::NAN;
    }
    let (rx, ry) = (ranks(&xs), ranks(&ys));
    let n = rx.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx == 0.0 || syy == 0.0 {
        return f64::NAN;
    }
    sxy / (sxx * syy).sqrt()
}

/// P(Bin(n, p) ≤ k), through the incomplete beta function: I_{1−p}(n − k, k + 1).
fn binomial_cdf(k: u64, n: u64, p: f64) -> f64 {
    if k >= n {
        return 1.0;
    }
    checked_beta_reg((n - k) as f64, (k + 1) as f64, 1.0 - p).unwrap_or(f64::NAN)
}

/// The one-sided distribution-free upper tolerance bound of n values (Wilks 1941): the rank k
/// (1-based, of the values sorted upwards) of the smallest order statistic X_(k) that exceeds
/// the `coverage` quantile with probability at least `confidence`, i.e. the least k with
/// P(Bin(n, coverage) ≤ k − 1) ≥ confidence. None when even the maximum is not enough
/// (n < [`tolerance_runs_needed`]).
pub fn upper_tolerance_rank(n: u64, coverage: f64, confidence: f64) -> Option<u64> {
    if n == 0 || binomial_cdf(n - 1, n, coverage) < confidence {
        return None;
    }
    // The CDF grows with k: bisect for the least k that reaches the confidence.
    let (mut lo, mut hi) = (1u64, n);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if binomial_cdf(mid - 1, n, coverage) >= confidence {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Some(lo)
}

/// The fewest values whose maximum is an upper tolerance bound at `coverage` and
/// `confidence`: the least n with 1 − coverageⁿ ≥ confidence (852 for 99.73 % / 90 %).
pub fn tolerance_runs_needed(coverage: f64, confidence: f64) -> u64 {
    let guess = ((1.0 - confidence).ln() / coverage.ln()).ceil().max(1.0) as u64;
    // The closed form's rounding, settled on the binomial CDF the rank uses.
    let enough = |n: u64| upper_tolerance_rank(n, coverage, confidence).is_some();
    let mut n = guess.saturating_sub(2).max(1);
    while !enough(n) {
        n += 1;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_a_hand_computation() {
        // 5 of 8 at 95 %: centre (0.625 + 1.92/8)/(1 + 3.84/8), from the formula by hand.
        let (lo, hi) = wilson(5, 8, 0.95);
        assert!(
            (lo - 0.30574).abs() < 1e-4 && (hi - 0.86319).abs() < 1e-4,
            "{lo} {hi}"
        );
        assert!(wilson(0, 10, 0.95).0.abs() < 1e-15);
        assert!(wilson(0, 0, 0.95).0.is_nan());
    }

    #[test]
    fn percentiles_and_ranks() {
        let v = [1.0, 2.0, 3.0, 4.0, f64::NAN];
        assert_eq!(percentiles(&v, &[50.0, 100.0, 0.0]), vec![2.5, 4.0, 1.0]);
        assert!((spearman(&[1.0, 2.0, 3.0, 4.0], &[10.0, 20.0, 25.0, 100.0]) - 1.0).abs() < 1e-15);
        assert!((spearman(&[1.0, 2.0, 3.0, 4.0], &[4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-15);
        assert_eq!(ranks(&[3.0, 1.0, 3.0]), vec![2.5, 1.0, 2.5]);
    }

    #[test]
    fn tolerance_ranks_equal_scipy() {
        // From scipy 1.x: the least k with scipy.stats.binom.cdf(k - 1, n, coverage) >= conf,
        // and the least n with a rank at all.
        let cases = [
            (100, 0.9973, 0.9, None),
            (852, 0.9973, 0.9, Some(852)),
            (1000, 0.9973, 0.9, Some(1000)),
            (10000, 0.9973, 0.9, Some(9981)),
            (100, 0.99, 0.95, None),
            (852, 0.99, 0.95, Some(849)),
            (1000, 0.99, 0.95, Some(996)),
            (10000, 0.99, 0.95, Some(9917)),
            (100, 0.9, 0.9, Some(95)),
            (852, 0.9, 0.9, Some(779)),
            (1000, 0.9, 0.9, Some(913)),
            (10000, 0.9, 0.9, Some(9039)),
        ];
        for (n, coverage, confidence, rank) in cases {
            assert_eq!(
                upper_tolerance_rank(n, coverage, confidence),
                rank,
                "{n} {coverage} {confidence}"
            );
        }
        assert_eq!(tolerance_runs_needed(0.9973, 0.9), 852);
        assert_eq!(tolerance_runs_needed(0.99, 0.95), 299);
        assert_eq!(tolerance_runs_needed(0.9, 0.9), 22);
        assert_eq!(upper_tolerance_rank(0, 0.9, 0.9), None);
    }
}
