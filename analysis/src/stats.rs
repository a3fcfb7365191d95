//! Small statistics: Wilson interval (normal quantile from statrs), percentiles, Spearman rank
//! correlation. Each is a few lines and its exact definition is part of the documented output
//! (docs/analysis.md), so they are spelled out here rather than left to an engine's defaults.

use statrs::distribution::{ContinuousCDF, Normal};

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

/// Spearman rank correlation over the pairs where both values are finite (NaN with fewer than
/// three pairs or a constant side).
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let (xs, ys): (Vec<f64>, Vec<f64>) = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .unzip();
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
}
