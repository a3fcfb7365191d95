//! The anytime-valid success-rate gate: a sequential test that looks after every run and stops
//! as soon as the evidence allows, without the repeated looks inflating its error rate.
//!
//! Two one-sided tests of a Bernoulli success probability p against the threshold P, each a
//! mixture likelihood ratio (Robbins 1970; Ville's inequality bounds its crossing):
//! - PASS evidence, E⁺_n = ∫_P^1 Π (θ/P)^x (1−θ)/(1−P))^(1−x) dθ/(1−P): a nonnegative
//!   supermartingale under every p ≤ P (each factor's mean, p θ/P + (1−p)(1−θ)/(1−P), is at
//!   most 1 when θ ≥ P ≥ p), so P(E⁺_n ever ≥ 1/α) ≤ α. PASS when it crosses.
//! - FAIL evidence, E⁻_n, the same over θ ∈ [0, P]: a supermartingale under every p ≥ P. FAIL
//!   when it crosses 1/α.
//!
//! Both depend on the n runs only through the success count s, in closed form through the
//! incomplete beta function: ∫_P^1 θ^s (1−θ)^f dθ = B(s+1, f+1)·I_{1−P}(f+1, s+1). The gate
//! therefore reduces to two boundaries per n, the fewest successes that PASS and the most
//! that FAIL, found once by bisection on s (the evidence is monotone in s).
//!
//! With an indifference zone δ ([`Gate::with_indifference`]) the evidence is instead Wald's
//! likelihood ratio of p₁ = P + δ against P (Wald 1945), with the same Ville thresholds: PASS
//! when LR ≥ 1/α (error ≤ α for every p ≤ P), FAIL when 1/LR ≥ 1/α (error ≤ α for every
//! p ≥ P + δ; between P and P + δ a FAIL says only that p is not above P + δ).
//!
//! The two trade generality for speed (docs/analysis.md): the mixture needs no zone and its
//! FAIL means p < P, but it spreads its bet up to θ = 1, which one failure refutes; the SPRT
//! bets on P + δ and needs fewer runs where the rate lies near it (simulated at P = 0.8: at
//! p = 0.9 a median of 60 runs against 81, at 0.95 33 against 31).

use statrs::function::beta::ln_beta;

/// What the gate concluded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Decision {
    /// p ≥ P, with error ≤ α.
    Pass,
    /// p < P, with error ≤ α.
    Fail,
    /// Neither, after every run the campaign has.
    Undecided,
}

impl Decision {
    /// Upper-case word, as printed.
    pub fn word(self) -> &'static str {
        match self {
            Decision::Pass => "PASS",
            Decision::Fail => "FAIL",
            Decision::Undecided => "UNDECIDED",
        }
    }
}

/// A gate's parameters out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GateError {
    /// The threshold must lie strictly inside (0, 1): at 0 or 1 one side has no alternative.
    #[error("the gate's threshold must lie strictly between 0 and 1, got {0}")]
    Threshold(f64),
    /// α must lie strictly inside (0, 0.5].
    #[error("the gate's alpha must lie in (0, 0.5], got {0}")]
    Alpha(f64),
    /// δ must lie strictly inside (0, 1 − P): P + δ is a success probability below 1.
    #[error(
        "the gate's indifference zone must lie strictly between 0 and 1 − P (P = {threshold}), got {delta}"
    )]
    Indifference {
        /// The δ given.
        delta: f64,
        /// P.
        threshold: f64,
    },
}

/// The sequential gate: threshold P, error level α, and the evidence it weighs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gate {
    threshold: f64,
    alpha: f64,
    /// None: the uniform mixture; Some(δ): the SPRT of P + δ against P.
    indifference: Option<f64>,
}

/// The gate after some runs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GateState {
    /// Runs looked at (a prefix of run ids).
    pub runs: u64,
    /// Successes among them.
    pub successes: u64,
    /// ln E⁺ (evidence that p > P).
    pub ln_pass_evidence: f64,
    /// ln E⁻ (evidence that p < P).
    pub ln_fail_evidence: f64,
    /// Pass or Fail once decided; Undecided until then.
    pub decision: Decision,
}

impl Gate {
    /// A gate at threshold `threshold` (0 < P < 1) and error level `alpha` (0 < α ≤ 0.5).
    pub fn new(threshold: f64, alpha: f64) -> Result<Self, GateError> {
        if !(threshold.is_finite() && threshold > 0.0 && threshold < 1.0) {
            return Err(GateError::Threshold(threshold));
        }
        if !(alpha.is_finite() && alpha > 0.0 && alpha <= 0.5) {
            return Err(GateError::Alpha(alpha));
        }
        Ok(Self {
            threshold,
            alpha,
            indifference: None,
        })
    }

    /// The SPRT form: P + `delta` against P, with an indifference zone of width δ (0 < δ < 1 − P).
    pub fn with_indifference(self, delta: f64) -> Result<Self, GateError> {
        if !(delta.is_finite() && delta > 0.0 && self.threshold + delta < 1.0) {
            return Err(GateError::Indifference {
                delta,
                threshold: self.threshold,
            });
        }
        Ok(Self {
            indifference: Some(delta),
            ..self
        })
    }

    /// The indifference zone δ of the SPRT form (None for the mixture).
    pub fn indifference(&self) -> Option<f64> {
        self.indifference
    }

    /// The threshold P.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// The error level α.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// ln E⁺ (`above`: evidence that p > P) or ln E⁻ (that p < P, or p < P + δ for the SPRT)
    /// after s successes and f failures.
    pub fn ln_evidence(&self, successes: u64, failures: u64, above: bool) -> f64 {
        let p = self.threshold;
        let (s, f) = (successes as f64, failures as f64);
        if let Some(delta) = self.indifference {
            let p1 = p + delta;
            let ln_lr = s * (p1 / p).ln() + f * ((1.0 - p1) / (1.0 - p)).ln();
            return if above { ln_lr } else { -ln_lr };
        }
        // The mixture: ln of ∫ over θ ∈ [P, 1] (above) or [0, P] of θ^s (1−θ)^f dθ, divided by
        // the interval's length and by P^s (1−P)^f. The integral over [P, 1] is, with θ → 1 − θ,
        // the lower integral of the swapped exponents up to 1 − P.
        let ln_integral = if above {
            ln_lower_integral(f + 1.0, s + 1.0, 1.0 - p)
        } else {
            ln_lower_integral(s + 1.0, f + 1.0, p)
        };
        let width = if above { 1.0 - p } else { p };
        ln_integral - width.ln() - s * p.ln() - f * (1.0 - p).ln()
    }

    /// The decision after `successes` of `runs`, looking at this point only (the sequential
    /// decision is the first of these along the prefix, [`Gate::run`]).
    pub fn decide_at(&self, runs: u64, successes: u64) -> GateState {
        let failures = runs - successes.min(runs);
        let successes = successes.min(runs);
        let ln_pass = self.ln_evidence(successes, failures, true);
        let ln_fail = self.ln_evidence(successes, failures, false);
        let bar = -self.alpha.ln();
        let decision = if ln_pass >= bar {
            Decision::Pass
        } else if ln_fail >= bar {
            Decision::Fail
        } else {
            Decision::Undecided
        };
        GateState {
            runs,
            successes,
            ln_pass_evidence: ln_pass,
            ln_fail_evidence: ln_fail,
            decision,
        }
    }

    /// The gate over `outcomes` in run-id order: the state at the first run where it decides,
    /// or after the last outcome (Undecided) when it never does.
    pub fn run(&self, outcomes: impl IntoIterator<Item = bool>) -> GateState {
        let mut state = self.decide_at(0, 0);
        let (mut n, mut s) = (0u64, 0u64);
        for ok in outcomes {
            n += 1;
            s += ok as u64;
            state = self.decide_at(n, s);
            if state.decision != Decision::Undecided {
                break;
            }
        }
        state
    }

    /// The boundaries after `runs` runs: the fewest successes that PASS and the most that FAIL
    /// (None when no count does). The evidence for PASS grows with s and that for FAIL falls.
    pub fn boundaries(&self, runs: u64) -> (Option<u64>, Option<u64>) {
        let pass = |s: u64| self.decide_at(runs, s).decision == Decision::Pass;
        let fail = |s: u64| self.decide_at(runs, s).decision == Decision::Fail;
        let fewest_pass = pass(runs).then(|| first_true(0, runs, &pass));
        let most_fail = fail(0).then(|| {
            // The first s that no longer FAILs, less one.
            first_true(0, runs + 1, &|s| s > runs || !fail(s)) - 1
        });
        (fewest_pass, most_fail)
    }
}

/// ln ∫_0^x θ^(a−1) (1−θ)^(b−1) dθ, the unregularized lower incomplete beta function, in
/// log space throughout. statrs gives the regularized I_x(a, b) only, whose value underflows to
/// 0 long before its logarithm leaves the range of f64 (at a million runs the integral is
/// e^−325 000 and the evidence still e^−13), so the continued fraction is evaluated here:
/// below the mode-side split x < (a+1)/(a+b+2) as x^a (1−x)^b / a · cf(a, b, x) (Numerical
/// Recipes §6.4), above it as B(a, b) less the upper part by the same formula with a and b
/// swapped, where the remainder is a small share of B(a, b) and cannot cancel badly.
fn ln_lower_integral(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if x >= 1.0 {
        return ln_beta(a, b);
    }
    let direct = |a: f64, b: f64, x: f64| {
        a * x.ln() + b * (1.0 - x).ln() - a.ln() + beta_continued_fraction(a, b, x).ln()
    };
    if x < (a + 1.0) / (a + b + 2.0) {
        direct(a, b, x)
    } else {
        let total = ln_beta(a, b);
        let upper = direct(b, a, 1.0 - x);
        total + (-(upper - total).exp()).ln_1p()
    }
}

/// The continued fraction of the incomplete beta function by the modified Lentz method
/// (Numerical Recipes §6.4, `betacf`): converges in O(√max(a, b)) terms where x lies below
/// (a+1)/(a+b+2).
fn beta_continued_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    const EPS: f64 = 1e-15;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    // Enough for a, b up to 10⁷ (the terms needed grow like √max(a, b)).
    for m in 1..=100_000 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        for aa in [
            m * (b - m) * x / ((qam + m2) * (a + m2)),
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
        ] {
            d = 1.0 + aa * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + aa / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            h *= d * c;
            if (d * c - 1.0).abs() < EPS && aa < 0.0 {
                return h;
            }
        }
    }
    h
}

/// The least s in [lo, hi] with `pred(s)`, for a predicate false then true (pred(hi) holds).
fn first_true(mut lo: u64, mut hi: u64, pred: &dyn Fn(u64) -> bool) -> u64 {
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if pred(mid) { hi = mid } else { lo = mid + 1 }
    }
    lo
}

/// The incremental gate of a campaign in flight: outcomes arrive in any order and are taken in
/// run-id order, so its decision and the runs it used are those of [`Gate::run`] on the prefix,
/// whatever the thread count.
#[derive(Debug, Clone)]
pub struct SequentialGate {
    gate: Gate,
    pending: std::collections::BTreeMap<u64, bool>,
    next_id: u64,
    state: GateState,
}

impl SequentialGate {
    /// A gate that has seen nothing yet.
    pub fn new(gate: Gate) -> Self {
        Self {
            gate,
            pending: Default::default(),
            next_id: 0,
            state: gate.decide_at(0, 0),
        }
    }

    /// Run `run_id` ended with `success`; the state after the longest prefix seen so far. Once
    /// decided, later outcomes change nothing.
    pub fn push(&mut self, run_id: u64, success: bool) -> GateState {
        if self.state.decision != Decision::Undecided || run_id < self.next_id {
            return self.state;
        }
        self.pending.insert(run_id, success);
        while let Some(ok) = self.pending.remove(&self.next_id) {
            self.next_id += 1;
            self.state = self
                .gate
                .decide_at(self.state.runs + 1, self.state.successes + ok as u64);
            if self.state.decision != Decision::Undecided {
                self.pending.clear();
                break;
            }
        }
        self.state
    }

    /// The state after the prefix seen so far.
    pub fn state(&self) -> GateState {
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ln E by a midpoint rule in log space (where the series does not apply), independent of the
    /// incomplete beta function.
    /// ln E by the power series of the incomplete beta function where it converges fast
    /// (x (a + b)/(a + 1) < 0.95 for the lower integral up to x of θ^(a−1) (1−θ)^(b−1)), else
    /// None: Σ t_n with t_0 = 1, t_(n+1) = t_n x (a + b + n)/(a + 1 + n) (Abramowitz & Stegun
    /// 26.5.4), independent of the continued fraction.
    fn ln_evidence_by_series(p: f64, s: u64, f: u64, above: bool) -> Option<f64> {
        let (s, f) = (s as f64, f as f64);
        let (a, b, x) = if above {
            (f + 1.0, s + 1.0, 1.0 - p)
        } else {
            (s + 1.0, f + 1.0, p)
        };
        if x * (a + b) / (a + 1.0) >= 0.95 {
            return None;
        }
        let (mut t, mut sum, mut n) = (1.0f64, 1.0f64, 0.0);
        while t > 1e-18 * sum {
            t *= x * (a + b + n) / (a + 1.0 + n);
            sum += t;
            n += 1.0;
        }
        let width = if above { 1.0 - p } else { p };
        let ln_integral = a * x.ln() + b * (1.0 - x).ln() - a.ln() + sum.ln();
        Some(ln_integral - width.ln() - s * p.ln() - f * (1.0 - p).ln())
    }

    fn ln_evidence_by_quadrature(p: f64, s: u64, f: u64, above: bool) -> f64 {
        if let Some(v) = ln_evidence_by_series(p, s, f, above) {
            return v;
        }
        let (a, b) = if above { (p, 1.0) } else { (0.0, p) };
        let m = 200_000;
        let h = (b - a) / m as f64;
        let terms: Vec<f64> = (0..m)
            .map(|i| {
                let t = a + (i as f64 + 0.5) * h;
                s as f64 * (t / p).ln() + f as f64 * ((1.0 - t) / (1.0 - p)).ln()
            })
            .collect();
        let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = terms.iter().map(|x| (x - top).exp()).sum();
        top + (sum * h).ln() - (b - a).ln()
    }

    #[test]
    fn the_evidence_equals_an_independent_series_or_quadrature() {
        let g = Gate::new(0.8, 0.05).unwrap();
        // Up to a campaign of a million runs (reentry_schema::MAX_RUNS).
        for (s, f) in [
            (0, 0),
            (20, 0),
            (35, 2),
            (70, 10),
            (950, 50),
            (100, 60),
            (900_000, 100_000),
            (799_000, 201_000),
        ] {
            for above in [true, false] {
                let a = g.ln_evidence(s, f, above);
                let b = ln_evidence_by_quadrature(0.8, s, f, above);
                assert!(
                    (a - b).abs() < 1e-6 * (1.0 + b.abs()),
                    "{s} {f} {above}: {a} {b}"
                );
            }
        }
        // Nothing seen is no evidence either way.
        assert!(g.ln_evidence(0, 0, true).abs() < 1e-12);
        // All n successes, by hand: (1 − P^(n+1)) / ((n+1) P^n (1−P)).
        let n = 20;
        let by_hand = ((1.0 - 0.8f64.powi(n + 1)) / ((n + 1) as f64 * 0.8f64.powi(n) * 0.2)).ln();
        assert!((g.ln_evidence(n as u64, 0, true) - by_hand).abs() < 1e-10);
    }

    #[test]
    fn the_boundaries_agree_with_the_decisions() {
        let g = Gate::new(0.8, 0.05).unwrap();
        // All successes: 20.5 ≥ 20 at n = 20, 17.1 < 20 at n = 19 (by hand above).
        assert_eq!(g.boundaries(19).0, None);
        assert_eq!(g.boundaries(20).0, Some(20));
        for n in [1, 5, 30, 80, 300] {
            let (pass, fail) = g.boundaries(n);
            for s in 0..=n {
                let d = g.decide_at(n, s).decision;
                assert_eq!(d == Decision::Pass, pass.is_some_and(|k| s >= k), "{n} {s}");
                assert_eq!(d == Decision::Fail, fail.is_some_and(|k| s <= k), "{n} {s}");
            }
        }
    }

    #[test]
    fn outcomes_in_any_order_give_the_prefix_decision() {
        let g = Gate::new(0.8, 0.05).unwrap();
        let outcomes: Vec<bool> = (0..80).map(|i| i % 17 != 3).collect();
        let direct = g.run(outcomes.iter().copied());
        assert_eq!(direct.decision, Decision::Pass);
        // Arrival order of two interleaved halves (two threads), then reversed blocks.
        let order: Vec<u64> = (0..40).flat_map(|i| [i, i + 40]).collect();
        for chunk in [
            order.clone(),
            order.chunks(7).rev().flatten().copied().collect(),
        ] {
            let mut sg = SequentialGate::new(g);
            for id in chunk {
                sg.push(id, outcomes[id as usize]);
            }
            assert_eq!(sg.state(), direct);
        }
    }

    #[test]
    fn the_sprt_form_is_wald_s_ratio() {
        let g = Gate::new(0.8, 0.05)
            .unwrap()
            .with_indifference(0.1)
            .unwrap();
        // ln LR = s ln(0.9/0.8) + f ln(0.1/0.2): PASS at ln 20 = 2.996.
        let lr = |s: f64, f: f64| s * (0.9f64 / 0.8).ln() + f * 0.5f64.ln();
        assert!((g.ln_evidence(38, 2, true) - lr(38.0, 2.0)).abs() < 1e-12);
        assert!((g.ln_evidence(3, 9, false) + lr(3.0, 9.0)).abs() < 1e-12);
        assert_eq!(g.decide_at(40, 38).decision, Decision::Pass);
        assert_eq!(g.decide_at(39, 37).decision, Decision::Undecided);
        // 26 successes in a row: 26 · 0.1178 = 3.06 ≥ 2.996; 25: 2.94.
        assert_eq!(g.boundaries(26).0, Some(26));
        assert_eq!(g.boundaries(25).0, None);
        assert!(
            Gate::new(0.8, 0.05)
                .unwrap()
                .with_indifference(0.2)
                .is_err()
        );
        assert!(
            Gate::new(0.8, 0.05)
                .unwrap()
                .with_indifference(0.0)
                .is_err()
        );
    }

    #[test]
    fn parameters_out_of_range_are_refused() {
        assert!(Gate::new(0.0, 0.05).is_err());
        assert!(Gate::new(1.0, 0.05).is_err());
        assert!(Gate::new(f64::NAN, 0.05).is_err());
        assert!(Gate::new(0.8, 0.0).is_err());
        assert!(Gate::new(0.8, 0.6).is_err());
    }
}
