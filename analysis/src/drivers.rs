//! Failure drivers that find rare causes: the failure rate per quantile bin of each dispersed
//! quantity with its Wilson interval and a permutation test of independence (Holm-corrected
//! over the quantities), and first-order sensitivity indices of continuous outputs from the
//! campaign's own sample (a binning estimator of Var(E[Y|Xᵢ]) / Var(Y)) with bootstrap
//! intervals and their own permutation test.
//!
//! A rank correlation over 1000 runs cannot see a cause that touches 20 of them: a failure rate
//! of 10 % in one fifth of the sample and 1 % elsewhere moves Spearman's ρ by a few hundredths.
//! The bin rates see it, and the permutation test says whether it could be chance.

use crate::stats::wilson;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Hypergeometric};
use serde::Serialize;

/// Quantile bins of the failure table (quintiles).
pub const FAILURE_BINS: usize = 5;
/// Permutations of each independence test: p-values down to 1/(R + 1) = 1e-4.
pub const PERMUTATIONS: usize = 9_999;
/// Bootstrap resamples of each sensitivity index.
pub const BOOTSTRAPS: usize = 200;
/// Most shuffles of a sensitivity index's permutation test: p down to 1/(R + 1) = 5e-4.
pub const SENSITIVITY_PERMUTATIONS: usize = 1_999;
/// Shuffles reaching the index that end its permutation test early.
pub const SEQUENTIAL_HITS: usize = 20;
/// Family-wise error level of the Holm-corrected tests.
pub const FAMILY_ALPHA: f64 = 0.05;

/// One bin of a dispersed quantity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BinRate {
    /// Smallest value in the bin.
    pub low: f64,
    /// Largest value in the bin.
    pub high: f64,
    /// Runs in the bin.
    pub runs: usize,
    /// Failures (not a success) among them.
    pub failures: usize,
    /// Wilson 95 % interval of the bin's failure rate.
    pub interval: (f64, f64),
}

/// How the failure rate depends on one dispersed quantity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureDriver {
    /// Quantity.
    pub quantity: String,
    /// Its bins, lowest values first (one per distinct value when it takes at most
    /// [`FAILURE_BINS`] values, e.g. `failure_axis`).
    pub bins: Vec<BinRate>,
    /// Pearson's χ² of the failures-by-bin table.
    pub chi2: f64,
    /// Permutation p-value of χ² ([`PERMUTATIONS`] relabellings of the failures).
    pub p_value: f64,
    /// Holm-adjusted p-value over every quantity of the table.
    pub p_holm: f64,
    /// p_holm < [`FAMILY_ALPHA`].
    pub significant: bool,
}

/// The first-order sensitivity index of one output to one dispersed quantity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensitivity {
    /// Output column.
    pub output: String,
    /// Quantity.
    pub quantity: String,
    /// Rows with both finite.
    pub n: usize,
    /// Estimate of Var(E[Y|X]) / Var(Y) (ω² of the binned one-way ANOVA; it can fall a little
    /// below 0 where the true index is 0).
    pub index: f64,
    /// Bootstrap 95 % percentile interval ([`BOOTSTRAPS`] resamples), shifted back by the
    /// bootstrap's bias (resampled rows' copies share a bin and lift the index).
    pub interval: (f64, f64),
    /// Permutation p-value of the index (Y relabelled, sequentially: [`permutation_p`]).
    pub p_value: f64,
    /// Holm-adjusted over the quantities for this output.
    pub p_holm: f64,
    /// p_holm < [`FAMILY_ALPHA`].
    pub significant: bool,
}

/// Bin of each value: equal-count bins by value (ties in one bin), or one bin per distinct
/// value when there are at most `bins` of them. Returns the bin index per value and the count
/// of bins.
pub fn quantile_bins(x: &[f64], bins: usize) -> (Vec<usize>, usize) {
    let mut sorted = x.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut distinct = sorted.clone();
    distinct.dedup();
    let edges: Vec<f64> = if distinct.len() <= bins {
        distinct[..distinct.len().saturating_sub(1)].to_vec()
    } else {
        let n = sorted.len();
        let mut e: Vec<f64> = (1..bins)
            .map(|k| sorted[(k * n).div_ceil(bins) - 1])
            .collect();
        e.dedup();
        e
    };
    // Bin b holds edges[b−1] < x ≤ edges[b].
    let idx = x.iter().map(|v| edges.partition_point(|e| e < v)).collect();
    (idx, edges.len() + 1)
}

/// Pearson's χ² of failures by bin: Σ over bins and outcomes of (O − E)² / E.
fn chi2(failures_per_bin: &[usize], runs_per_bin: &[usize], failures: usize) -> f64 {
    let n: usize = runs_per_bin.iter().sum();
    let rate = failures as f64 / n as f64;
    if rate == 0.0 || rate == 1.0 {
        return 0.0;
    }
    failures_per_bin
        .iter()
        .zip(runs_per_bin)
        .filter(|(_, m)| **m > 0)
        .map(|(&f, &m)| {
            let (ef, es) = (m as f64 * rate, m as f64 * (1.0 - rate));
            let d = f as f64 - ef;
            d * d / ef + d * d / es
        })
        .sum()
}

/// Holm's step-down adjustment of `p` (same order out as in).
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut out = vec![0.0; m];
    let mut running: f64 = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        out[i] = running;
    }
    out
}

/// Random relabellings of which runs failed, as failures per bin.
struct Relabel<'a> {
    bin: &'a [usize],
    runs: &'a [usize],
    total: usize,
    order: Vec<usize>,
    /// Shuffle (few failures) rather than draw per bin.
    shuffle: bool,
}

impl<'a> Relabel<'a> {
    fn new(bin: &'a [usize], runs: &'a [usize], total: usize) -> Self {
        Self {
            bin,
            runs,
            total,
            order: (0..bin.len()).collect(),
            shuffle: total <= 8 * runs.len(),
        }
    }

    /// Failures per bin of one uniformly drawn set of `total` failing runs: by a partial
    /// Fisher–Yates shuffle when the failures are few (O(failures)), else bin after bin from
    /// the hypergeometric law of what is left (O(bins), exact too).
    fn draw(&mut self, counts: &mut [usize], rng: &mut ChaCha8Rng) {
        counts.iter_mut().for_each(|c| *c = 0);
        if self.shuffle {
            for i in 0..self.total {
                let j = rng.random_range(i..self.order.len());
                self.order.swap(i, j);
                counts[self.bin[self.order[i]]] += 1;
            }
            return;
        }
        let (mut left, mut fails_left) = (self.bin.len() as u64, self.total as u64);
        for (c, &m) in counts.iter_mut().zip(self.runs) {
            *c = Hypergeometric::new(left, fails_left, m as u64)
                .map_or(0, |h| h.sample(rng) as usize);
            left -= m as u64;
            fails_left -= *c as u64;
        }
    }
}

/// The failure table of one quantity: bins, χ² and its permutation p-value (Holm fields left
/// for [`failure_drivers`]).
fn failure_driver(
    quantity: &str,
    x: &[f64],
    failed: &[bool],
    rng: &mut ChaCha8Rng,
) -> FailureDriver {
    let (xs, fs): (Vec<f64>, Vec<bool>) = x
        .iter()
        .zip(failed)
        .filter(|(v, _)| v.is_finite())
        .map(|(v, f)| (*v, *f))
        .unzip();
    let (bin, nb) = quantile_bins(&xs, FAILURE_BINS);
    let mut runs = vec![0usize; nb];
    let mut fails = vec![0usize; nb];
    let (mut low, mut high) = (vec![f64::INFINITY; nb], vec![f64::NEG_INFINITY; nb]);
    for ((&b, &v), &f) in bin.iter().zip(&xs).zip(&fs) {
        runs[b] += 1;
        fails[b] += f as usize;
        low[b] = low[b].min(v);
        high[b] = high[b].max(v);
    }
    let total: usize = fails.iter().sum();
    let observed = chi2(&fails, &runs, total);
    // Under independence every choice of `total` failing runs is equally likely: count how
    // often such a choice gives a χ² at least the observed one.
    let mut relabel = Relabel::new(&bin, &runs, total);
    let mut counts = vec![0usize; nb];
    let mut at_least = 0usize;
    for _ in 0..PERMUTATIONS {
        relabel.draw(&mut counts, rng);
        at_least += (chi2(&counts, &runs, total) >= observed - 1e-9) as usize;
    }
    FailureDriver {
        quantity: quantity.to_string(),
        bins: (0..nb)
            .map(|b| BinRate {
                low: low[b],
                high: high[b],
                runs: runs[b],
                failures: fails[b],
                interval: wilson(fails[b] as u64, runs[b] as u64, 0.95),
            })
            .collect(),
        chi2: observed,
        p_value: (1 + at_least) as f64 / (1 + PERMUTATIONS) as f64,
        p_holm: f64::NAN,
        significant: false,
    }
}

/// The failure table of every quantity, most significant first (seeded: the same campaign
/// gives the same p-values).
pub fn failure_drivers(quantities: &[(String, Vec<f64>)], failed: &[bool]) -> Vec<FailureDriver> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_d21e);
    let mut out: Vec<FailureDriver> = quantities
        .iter()
        .map(|(q, x)| failure_driver(q, x, failed, &mut rng))
        .collect();
    let adjusted = holm(&out.iter().map(|d| d.p_value).collect::<Vec<_>>());
    for (d, p) in out.iter_mut().zip(adjusted) {
        d.p_holm = p;
        d.significant = p < FAMILY_ALPHA;
    }
    out.sort_by(|a, b| {
        a.p_value
            .total_cmp(&b.p_value)
            .then(b.chi2.total_cmp(&a.chi2))
            .then(a.quantity.cmp(&b.quantity))
    });
    out
}

/// ω² of y binned by `bin` (nb bins) over the rows `rows` (indices, repeats allowed):
/// (SSB − (B−1)·MSW) / (SST + MSW), the one-way ANOVA's bias-corrected share of variance.
fn omega_squared(y: &[f64], bin: &[usize], nb: usize, rows: &[usize]) -> f64 {
    let mut sum = vec![0.0; nb];
    let mut cnt = vec![0usize; nb];
    let mut total = 0.0;
    for &i in rows {
        sum[bin[i]] += y[i];
        cnt[bin[i]] += 1;
        total += y[i];
    }
    let n = rows.len() as f64;
    let mean = total / n;
    let (mut sst, mut ssw) = (0.0, 0.0);
    for &i in rows {
        let mb = sum[bin[i]] / cnt[bin[i]] as f64;
        sst += (y[i] - mean) * (y[i] - mean);
        ssw += (y[i] - mb) * (y[i] - mb);
    }
    let used = cnt.iter().filter(|c| **c > 0).count();
    if sst == 0.0 || rows.len() <= used {
        return f64::NAN;
    }
    let msw = ssw / (n - used as f64);
    (sst - ssw - (used as f64 - 1.0) * msw) / (sst + msw)
}

/// Bins of the sensitivity estimator for n rows: about √n, each of about √n rows, within
/// 2…100 (the within-bin variation of E[Y|X] and the estimator's variance balance there).
pub fn sensitivity_bins(n: usize) -> usize {
    ((n as f64).sqrt().round() as usize).clamp(2, 100)
}

/// The first-order index of `y` to `x` with its bootstrap interval and permutation p-value
/// (Holm fields left for [`sensitivities`]).
pub fn sensitivity(
    output: &str,
    quantity: &str,
    x: &[f64],
    y: &[f64],
    rng: &mut ChaCha8Rng,
) -> Sensitivity {
    let (xs, ys) = crate::stats::finite_pairs(x, y);
    let n = xs.len();
    let (bin, nb) = quantile_bins(&xs, sensitivity_bins(n));
    let all: Vec<usize> = (0..n).collect();
    let index = if n >= 4 {
        omega_squared(&ys, &bin, nb, &all)
    } else {
        f64::NAN
    };
    let mut boot = Vec::with_capacity(BOOTSTRAPS);
    let mut rows = vec![0usize; n];
    let mut p_value = f64::NAN;
    if index.is_finite() {
        for _ in 0..BOOTSTRAPS {
            rows.iter_mut().for_each(|r| *r = rng.random_range(0..n));
            boot.push(omega_squared(&ys, &bin, nb, &rows));
        }
        p_value = permutation_p(&ys, &bin, nb, index, rng);
    }
    // Resampling with replacement puts a row's copies in one bin, which shrinks the within-bin
    // variance and lifts every resampled index (by about 0.01 at n = 10 000, B = 100): the
    // percentile interval is shifted back by that bootstrap bias, mean(boot) − index.
    let q = crate::stats::percentiles(&boot, &[2.5, 97.5]);
    let bias = if boot.is_empty() {
        0.0
    } else {
        boot.iter().sum::<f64>() / boot.len() as f64 - index
    };
    let q = [q[0] - bias, q[1] - bias];
    Sensitivity {
        output: output.to_string(),
        quantity: quantity.to_string(),
        n,
        index,
        interval: (q[0], q[1]),
        p_value,
        p_holm: f64::NAN,
        significant: false,
    }
}

/// The permutation p-value of an index: y shuffled against the bins, up to
/// [`SENSITIVITY_PERMUTATIONS`] times, stopped after [`SEQUENTIAL_HITS`] shuffles reach the
/// index (Besag & Clifford 1991: p = h/L then, (h + 1)/(R + 1) otherwise). A quantity with no
/// effect costs some tens of shuffles; one with an effect the full R, whose p can then reach
/// 1/(R + 1), small enough to survive Holm over 20 quantities.
fn permutation_p(y: &[f64], bin: &[usize], nb: usize, index: f64, rng: &mut ChaCha8Rng) -> f64 {
    let all: Vec<usize> = (0..y.len()).collect();
    let mut shuffled = y.to_vec();
    let mut hits = 0usize;
    for done in 1..=SENSITIVITY_PERMUTATIONS {
        for i in (1..shuffled.len()).rev() {
            shuffled.swap(i, rng.random_range(0..=i));
        }
        hits += (omega_squared(&shuffled, bin, nb, &all) >= index) as usize;
        if hits == SEQUENTIAL_HITS {
            return hits as f64 / done as f64;
        }
    }
    (hits + 1) as f64 / (SENSITIVITY_PERMUTATIONS + 1) as f64
}

/// The indices of each output to each quantity, per output largest first, Holm-corrected over
/// the quantities of each output (seeded).
pub fn sensitivities(
    outputs: &[(String, Vec<f64>)],
    quantities: &[(String, Vec<f64>)],
) -> Vec<Sensitivity> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_5e75);
    let mut out = Vec::new();
    for (o, y) in outputs {
        let mut one: Vec<Sensitivity> = quantities
            .iter()
            .map(|(q, x)| sensitivity(o, q, x, y, &mut rng))
            .collect();
        let ps: Vec<f64> = one
            .iter()
            .map(|s| if s.p_value.is_nan() { 1.0 } else { s.p_value })
            .collect();
        for (s, p) in one.iter_mut().zip(holm(&ps)) {
            s.p_holm = p;
            s.significant = p < FAMILY_ALPHA;
        }
        one.sort_by(|a, b| {
            let key = |x: f64| if x.is_nan() { f64::NEG_INFINITY } else { x };
            key(b.index)
                .total_cmp(&key(a.index))
                .then(a.quantity.cmp(&b.quantity))
        });
        out.extend(one);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_relabellings_give_the_hypergeometric_moments() {
        // Bins of 50, 50 and 100 runs, 100 failures: per bin mean 100·m/200 and variance
        // 100·(m/200)·(1 − m/200)·(200 − 100)/(200 − 1).
        let runs = [50usize, 50, 100];
        let bin: Vec<usize> = (0..200)
            .map(|i| {
                if i < 50 {
                    0
                } else if i < 100 {
                    1
                } else {
                    2
                }
            })
            .collect();
        for shuffle in [true, false] {
            let mut r = Relabel::new(&bin, &runs, 100);
            r.shuffle = shuffle;
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let mut counts = [0usize; 3];
            let (mut sum, mut sq) = ([0.0; 3], [0.0; 3]);
            let draws = 20_000;
            for _ in 0..draws {
                r.draw(&mut counts, &mut rng);
                assert_eq!(counts.iter().sum::<usize>(), 100);
                for b in 0..3 {
                    sum[b] += counts[b] as f64;
                    sq[b] += (counts[b] * counts[b]) as f64;
                }
            }
            for (b, &m) in runs.iter().enumerate() {
                let f = m as f64 / 200.0;
                let mean = sum[b] / draws as f64;
                let var = sq[b] / draws as f64 - mean * mean;
                let want = 100.0 * f * (1.0 - f) * 100.0 / 199.0;
                assert!(
                    (mean - 100.0 * f).abs() < 0.1,
                    "{shuffle} bin {b}: mean {mean}"
                );
                assert!(
                    (var / want - 1.0).abs() < 0.05,
                    "{shuffle} bin {b}: var {var} vs {want}"
                );
            }
        }
    }

    #[test]
    fn an_effect_among_twenty_quantities_survives_holm() {
        // Y = x + noise on 1000 runs (index 0.5), beside 19 quantities of noise: with Holm over
        // 20, a p-value floor of 1/201 would name nothing; the sequential test reaches 5e-4.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut quantities: Vec<(String, Vec<f64>)> = (0..20)
            .map(|k| {
                (
                    format!("q{k}"),
                    (0..1000).map(|_| rng.random::<f64>()).collect(),
                )
            })
            .collect();
        quantities[7].0 = "x".into();
        let y: Vec<f64> = quantities[7]
            .1
            .iter()
            .map(|x| x + 0.29 * rng.random::<f64>())
            .collect();
        let s = sensitivities(&[("y".into(), y)], &quantities);
        assert_eq!(s[0].quantity, "x");
        assert!(s[0].significant && s[0].p_holm < 0.05, "{:?}", s[0]);
        assert!(s[1..].iter().all(|e| !e.significant), "{:?}", s[1]);
    }

    #[test]
    fn holm_by_hand() {
        // Sorted 0.01, 0.02, 0.04 → 3·0.01, max(2·0.02, 0.03), max(0.04, 0.04).
        let a = holm(&[0.04, 0.01, 0.02]);
        assert!(
            (a[1] - 0.03).abs() < 1e-15
                && (a[2] - 0.04).abs() < 1e-15
                && (a[0] - 0.04).abs() < 1e-15
        );
    }

    #[test]
    fn bins_keep_ties_together_and_count_distinct_values() {
        let (b, n) = quantile_bins(&[0.0, 1.0, 2.0, 1.0, 0.0], 5);
        assert_eq!((b, n), (vec![0, 1, 2, 1, 0], 3));
        let x: Vec<f64> = (0..100).map(f64::from).collect();
        let (b, n) = quantile_bins(&x, 5);
        assert_eq!(n, 5);
        for k in 0..5 {
            assert_eq!(b.iter().filter(|v| **v == k).count(), 20);
        }
    }

    #[test]
    fn a_rare_cause_is_found_and_noise_is_not() {
        // 1000 runs: failures at 12 % in the lowest fifth of x, 1 % elsewhere; 19 quantities
        // of noise beside it, as in a campaign of 20 dispersed quantities. Holm keeps the
        // chance of naming any of the noise at 5 % (one of them has p ≈ 0.01 on this draw,
        // which an uncorrected test would name).
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let x: Vec<f64> = (0..1000).map(|_| rng.random::<f64>()).collect();
        let mut quantities: Vec<(String, Vec<f64>)> = (0..19)
            .map(|k| {
                (
                    format!("noise{k}"),
                    (0..1000).map(|_| rng.random::<f64>()).collect(),
                )
            })
            .collect();
        let failed: Vec<bool> = x
            .iter()
            .map(|v| rng.random::<f64>() < if *v < 0.2 { 0.12 } else { 0.01 })
            .collect();
        quantities.push(("x".into(), x));
        let d = failure_drivers(&quantities, &failed);
        assert_eq!(d[0].quantity, "x");
        assert!(d[0].significant && d[0].p_value < 1e-3, "{:?}", d[0]);
        assert!(d[1..].iter().all(|e| !e.significant), "{:?}", d[1]);
        assert!(d[0].bins[0].failures > 3 * d[0].bins[4].failures.max(1));
        // Uncorrected, the noise's p-values are spread as chance spreads them: of 19 uniform
        // p-values, more than 3 fall below 0.05 with probability 1 − BinomCDF(3; 19, 0.05) =
        // 0.013 (scipy).
        let small = d[1..].iter().filter(|e| e.p_value < 0.05).count();
        assert!(small <= 3, "{small} of 19 noise quantities below 0.05");
    }
}
