//! The sequential gate's error rates, by simulation over 10 000 Bernoulli streams per case
//! (docs/analysis.md): at p = P it passes at most α of them, at p = P + 0.1 it fails at most α,
//! and on the same streams a Wilson bound checked after every run passes more than α at p = P,
//! which is why a fixed-n interval cannot be looked at repeatedly.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reentry_analysis::gate::{Decision, Gate};
use reentry_analysis::stats::wilson;

const STREAMS: usize = 10_000;
const RUNS: u64 = 400;

/// Per n in 1…RUNS: the fewest successes that PASS and the most that FAIL.
fn boundaries(g: &Gate) -> Vec<(Option<u64>, Option<u64>)> {
    (1..=RUNS).map(|n| g.boundaries(n)).collect()
}

/// The decision of each of `STREAMS` streams at success probability `p`, and whether a
/// two-sided 95 % Wilson lower bound ≥ P was seen at any look from run 10 on.
fn simulate(g: &Gate, p: f64, seed: u64) -> (Vec<Decision>, usize) {
    let b = boundaries(g);
    let wilson_pass: Vec<Option<u64>> = (1..=RUNS)
        .map(|n| (0..=n).find(|&s| n >= 10 && wilson(s, n, 0.95).0 >= g.threshold()))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut decisions = Vec::with_capacity(STREAMS);
    let mut wilson_passed = 0;
    for _ in 0..STREAMS {
        let (mut s, mut decision, mut looked_pass) = (0u64, Decision::Undecided, false);
        for n in 1..=RUNS {
            s += (rng.random::<f64>() < p) as u64;
            let k = (n - 1) as usize;
            looked_pass |= wilson_pass[k].is_some_and(|m| s >= m);
            if decision == Decision::Undecided {
                if b[k].0.is_some_and(|m| s >= m) {
                    decision = Decision::Pass;
                } else if b[k].1.is_some_and(|m| s <= m) {
                    decision = Decision::Fail;
                }
            }
        }
        decisions.push(decision);
        wilson_passed += looked_pass as usize;
    }
    (decisions, wilson_passed)
}

fn rate(d: &[Decision], which: Decision) -> f64 {
    d.iter().filter(|x| **x == which).count() as f64 / d.len() as f64
}

#[test]
fn the_gate_errs_at_most_alpha_where_repeated_wilson_checks_do_not() {
    let cases = [
        (0.8, 0.05, None, 1),
        (0.9, 0.05, None, 2),
        (0.8, 0.01, None, 3),
        (0.6, 0.1, None, 4),
        (0.8, 0.05, Some(0.1), 5),
        (0.85, 0.05, Some(0.1), 6),
        (0.8, 0.01, Some(0.1), 7),
    ];
    for (threshold, alpha, indifference, seed) in cases {
        let mut g = Gate::new(threshold, alpha).unwrap();
        if let Some(d) = indifference {
            g = g.with_indifference(d).unwrap();
        }
        let (at_p, wilson_at_p) = simulate(&g, threshold, seed);
        let pass_at_p = rate(&at_p, Decision::Pass);
        let (above, _) = simulate(&g, threshold + 0.1, seed + 100);
        let fail_above = rate(&above, Decision::Fail);
        let pass_above = rate(&above, Decision::Pass);
        let wilson_rate = wilson_passed_rate(wilson_at_p);
        println!(
            "P {threshold}, α {alpha}, indifference {indifference:?}: PASS at p = P {pass_at_p:.4}; at p = P + 0.1 FAIL {fail_above:.4}, PASS {pass_above:.4}; Wilson 95 % looked at every run, PASS at p = P {wilson_rate:.4}"
        );
        assert!(pass_at_p <= alpha, "PASS at p = P: {pass_at_p} > {alpha}");
        assert!(
            fail_above <= alpha,
            "FAIL at p = P + 0.1: {fail_above} > {alpha}"
        );
        // The gate has power where it should: most streams 0.1 above P pass within 400 runs.
        assert!(pass_above > 0.9, "PASS at p = P + 0.1: {pass_above}");
        if alpha >= 0.05 {
            // The Wilson bound's one-sided level is 2.5 %; looked at 391 times it passes
            // more streams at p = P than the gate's whole α.
            assert!(
                wilson_rate > alpha,
                "repeated Wilson {wilson_rate} ≤ {alpha}"
            );
        }
    }
}

fn wilson_passed_rate(k: usize) -> f64 {
    k as f64 / STREAMS as f64
}
