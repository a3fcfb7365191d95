//! Dispersions: distributions, the catalogue of dispersed quantities, and reproducible sampling.
//!
//! Every value is drawn by inverting its distribution's CDF at a uniform number u. u comes
//! from a generator seeded by (master seed, run id, quantity name) alone (docs/campaigns.md, reproducibility), so a
//! run's inputs do not depend on threads, shards, order, or on other quantities being added.
//! Latin hypercube sampling replaces u by (π(run) + u)/runs with π a permutation of the strata
//! drawn from (master seed, quantity name).

use crate::input::{Invalid, Validate};
use crate::simulation::{ActuatorFailure, FlightConfig};
use crate::vehicle::CoeffFactors;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};

/// A distribution of one dispersed quantity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Always `value`.
    Fixed {
        /// The value.
        value: f64,
    },
    /// Normal N(mean, sigma²).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (≥ 0).
        sigma: f64,
    },
    /// Normal N(mean, sigma²) restricted to [low, high].
    TruncatedNormal {
        /// Mean of the parent normal.
        mean: f64,
        /// Standard deviation of the parent normal (> 0).
        sigma: f64,
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// Uniform on [low, high].
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// Log-normal: exp(N(ln median, sigma_log²)).
    LogNormal {
        /// Median (> 0).
        median: f64,
        /// Standard deviation of the logarithm (≥ 0).
        sigma_log: f64,
    },
    /// 1 with probability p, else 0.
    Bernoulli {
        /// Probability of 1, in [0, 1].
        p: f64,
    },
    /// One of `values`, with `weights` (equal if absent).
    Choice {
        /// The values.
        values: Vec<f64>,
        /// Relative weights (≥ 0, not all 0), as many as values.
        #[serde(default)]
        weights: Option<Vec<f64>>,
    },
}

fn std_normal() -> Normal {
    Normal::standard()
}

/// Beyond any standard normal quantile of a u in (0, 1) at double precision (±8.3).
const DRAW_SIGMAS: f64 = 9.0;

/// The parameters of one distribution, checked where it is written: the campaign puts the
/// quantity's key in front (`dispersions.eta_l0.sigma`) with [`Validate::validate_at`].
impl Validate for Distribution {
    fn validate(&self) -> Result<(), Invalid> {
        match self {
            Distribution::Fixed { value } => require_finite_field("value", *value),
            Distribution::Normal { mean, sigma } => {
                require_finite_field("mean", *mean)?;
                require_finite_field("sigma", *sigma)?;
                if *sigma < 0.0 {
                    return refuse("sigma", "must be ≥ 0");
                }
                // A quantile of a double-precision u lies within ±8.3σ.
                if !(mean.abs() + DRAW_SIGMAS * sigma).is_finite() {
                    return refuse("sigma", "so large that a draw overflows");
                }
                Ok(())
            }
            Distribution::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            } => check_truncated_normal(*mean, *sigma, *low, *high),
            Distribution::Uniform { low, high } => {
                require_finite_field("low", *low)?;
                require_finite_field("high", *high)?;
                if low > high {
                    return refuse("low", "must not exceed high");
                }
                if !(high - low).is_finite() {
                    return refuse("high", "high − low overflows: the bounds are too far apart");
                }
                Ok(())
            }
            Distribution::LogNormal { median, sigma_log } => {
                require_finite_field("median", *median)?;
                require_finite_field("sigma_log", *sigma_log)?;
                if *median <= 0.0 {
                    return refuse("median", "must be > 0");
                }
                if *sigma_log < 0.0 {
                    return refuse("sigma_log", "must be ≥ 0");
                }
                if !(median * (DRAW_SIGMAS * sigma_log).exp()).is_finite() {
                    return refuse("sigma_log", "so large that a draw overflows");
                }
                Ok(())
            }
            Distribution::Bernoulli { p } => {
                if !(0.0..=1.0).contains(p) {
                    return refuse("p", "must lie in [0, 1]");
                }
                Ok(())
            }
            Distribution::Choice { values, weights } => check_choice(values, weights.as_deref()),
        }
    }
}

impl Distribution {
    /// The value at cumulative probability `u` ∈ (0, 1) (the inverse CDF).
    pub fn quantile(&self, u: f64) -> f64 {
        let n = std_normal();
        match self {
            Distribution::Fixed { value } => *value,
            Distribution::Normal { mean, sigma } => mean + sigma * n.inverse_cdf(u),
            Distribution::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            } => {
                let (a, b) = (n.cdf((low - mean) / sigma), n.cdf((high - mean) / sigma));
                (mean + sigma * n.inverse_cdf(a + u * (b - a))).clamp(*low, *high)
            }
            Distribution::Uniform { low, high } => low + u * (high - low),
            Distribution::LogNormal { median, sigma_log } => {
                median * (sigma_log * n.inverse_cdf(u)).exp()
            }
            Distribution::Bernoulli { p } => {
                if u < *p {
                    1.0
                } else {
                    0.0
                }
            }
            Distribution::Choice { values, weights } => {
                let w: Vec<f64> = match weights {
                    Some(w) => w.clone(),
                    None => vec![1.0; values.len()],
                };
                let total: f64 = w.iter().sum();
                let mut acc = 0.0;
                for (v, wi) in values.iter().zip(&w) {
                    acc += wi / total;
                    if u < acc {
                        return *v;
                    }
                }
                *values.last().expect("validated non-empty")
            }
        }
    }
}

/// Correlated normal quantities: x = mean + L z, L the Cholesky factor of `covariance`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrelatedGroup {
    /// Quantity names (from the catalogue).
    pub quantities: Vec<String>,
    /// Means.
    pub mean: Vec<f64>,
    /// Covariance, row by row (symmetric positive definite).
    pub covariance: Vec<Vec<f64>>,
}

impl CorrelatedGroup {
    /// Check shapes and definiteness; returns the Cholesky factor.
    pub fn factor(&self, path: &str) -> Result<nalgebra::DMatrix<f64>, Invalid> {
        let n = self.quantities.len();
        if n == 0 {
            return Err(Invalid::new(
                format!("{path}.quantities"),
                "must not be empty",
            ));
        }
        if self.mean.len() != n || self.mean.iter().any(|m| !m.is_finite()) {
            return Err(Invalid::new(
                format!("{path}.mean"),
                format!("must hold {n} finite numbers, one per quantity"),
            ));
        }
        if self.covariance.len() != n || self.covariance.iter().any(|r| r.len() != n) {
            return Err(Invalid::new(
                format!("{path}.covariance"),
                format!("must be a {n}×{n} matrix"),
            ));
        }
        let c = nalgebra::DMatrix::from_fn(n, n, |i, j| self.covariance[i][j]);
        if c.iter().any(|v| !v.is_finite()) || (&c - c.transpose()).amax() > 1e-12 * c.amax() {
            return Err(Invalid::new(
                format!("{path}.covariance"),
                "must be finite and symmetric",
            ));
        }
        c.cholesky()
            .map(|ch| ch.l())
            .ok_or_else(|| Invalid::new(format!("{path}.covariance"), "must be positive definite"))
    }
}

/// The dispersible quantities, with what they set. Sorted by name (the column order).
pub const QUANTITIES: &[(&str, &str)] = &[
    (
        "attitude_angle_sigma_deg",
        "attitude sensor noise on α, β, σ, deg",
    ),
    (
        "attitude_rate_sigma_deg_s",
        "attitude sensor noise on body rates, deg/s",
    ),
    ("density_factor", "truth air density / model air density"),
    ("eta_d0", "truth factor of C_D0"),
    ("eta_d1", "truth factor of C_D1"),
    ("eta_d2", "truth factor of C_D2"),
    ("eta_l0", "truth factor of C_L0"),
    ("eta_l1", "truth factor of C_L1"),
    ("eta_l2", "truth factor of C_L2"),
    ("failure_axis", "failed axis: 0 roll, 1 pitch, 2 yaw"),
    (
        "failure_effectiveness",
        "remaining effectiveness of the failed axis, 0…1",
    ),
    (
        "failure_occurs",
        "1 if the run has an actuator failure, else 0",
    ),
    ("failure_time_s", "onset of the failure, s"),
    ("initial_altitude_m", "offset of the initial altitude, m"),
    (
        "initial_flight_path_deg",
        "offset of the initial flight-path angle, deg",
    ),
    ("initial_heading_deg", "offset of the initial heading, deg"),
    (
        "initial_latitude_deg",
        "offset of the initial latitude, deg",
    ),
    (
        "initial_longitude_deg",
        "offset of the initial longitude, deg",
    ),
    ("initial_speed_mps", "offset of the initial speed, m/s"),
    (
        "nav_position_sigma_m",
        "navigation position noise per axis, m",
    ),
    ("nav_speed_sigma_mps", "navigation speed noise, m/s"),
];

/// Whether `name` is in the catalogue.
pub fn is_quantity(name: &str) -> bool {
    QUANTITIES.iter().any(|q| q.0 == name)
}

/// Failure quantities applied with defaults when only some are dispersed.
const FAILURE_DEFAULT: ActuatorFailure = ActuatorFailure {
    axis: 0,
    from_s: 300.0,
    effectiveness: 0.5,
};

/// Set the quantity `name` to `value` in `cfg`. Failure quantities are gathered in
/// `failure` and applied by [`finish_failure`].
pub fn apply(name: &str, value: f64, cfg: &mut FlightConfig, failure: &mut FailureDraw) {
    if let Some(i) = CoeffFactors::NAMES.iter().position(|n| *n == name) {
        let mut eta = cfg.truth_eta.to_array();
        eta[i] = value;
        cfg.truth_eta = CoeffFactors::from_array(eta);
        return;
    }
    let o = &mut cfg.initial_offset;
    match name {
        "attitude_angle_sigma_deg" => cfg.attitude_sensor.angle_sigma_deg = value,
        "attitude_rate_sigma_deg_s" => cfg.attitude_sensor.rate_sigma_deg_s = value,
        "density_factor" => cfg.truth_density_factor = value,
        "failure_axis" => failure.axis = Some(value),
        "failure_effectiveness" => failure.effectiveness = Some(value),
        "failure_occurs" => failure.occurs = Some(value),
        "failure_time_s" => failure.time_s = Some(value),
        "initial_altitude_m" => o.altitude_m = value,
        "initial_flight_path_deg" => o.flight_path_deg = value,
        "initial_heading_deg" => o.heading_deg = value,
        "initial_latitude_deg" => o.latitude_deg = value,
        "initial_longitude_deg" => o.longitude_deg = value,
        "initial_speed_mps" => o.speed_mps = value,
        "nav_position_sigma_m" => cfg.estimator.position_sigma_m = value,
        "nav_speed_sigma_mps" => cfg.estimator.speed_sigma_mps = value,
        _ => unreachable!("quantity names are validated against the catalogue"),
    }
}

/// The failure quantities drawn for one run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FailureDraw {
    /// `failure_occurs`.
    pub occurs: Option<f64>,
    /// `failure_axis`.
    pub axis: Option<f64>,
    /// `failure_time_s`.
    pub time_s: Option<f64>,
    /// `failure_effectiveness`.
    pub effectiveness: Option<f64>,
}

/// Apply the failure draws: a failure exists if `failure_occurs` drew 1, or, when it is not
/// dispersed, if the base flight has one or any other failure quantity is dispersed; missing
/// fields come from the base failure or the defaults (roll, 300 s, 0.5).
pub fn finish_failure(draw: &FailureDraw, cfg: &mut FlightConfig) {
    let any_other = draw.axis.is_some() || draw.time_s.is_some() || draw.effectiveness.is_some();
    let exists = match draw.occurs {
        Some(o) => o >= 0.5,
        None => cfg.failure.is_some() || any_other,
    };
    if !exists {
        cfg.failure = None;
        return;
    }
    let base = cfg.failure.unwrap_or(FAILURE_DEFAULT);
    cfg.failure = Some(ActuatorFailure {
        axis: draw
            .axis
            .map_or(base.axis, |a| a.round().clamp(0.0, 2.0) as usize),
        from_s: draw.time_s.unwrap_or(base.from_s),
        effectiveness: draw
            .effectiveness
            .map_or(base.effectiveness, |e| e.clamp(0.0, 1.0)),
    });
}

/// 64-bit FNV-1a of a string: a stable name hash (std's hasher is not stable across
/// releases, and the seeds must be).
pub fn fnv1a(s: &str) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in s.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// SplitMix64 finalizer: decorrelates nearby integers.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed of the stream of (master seed, run id, name).
pub fn stream_seed(master: u64, run_id: u64, name: &str) -> u64 {
    mix(mix(mix(master) ^ fnv1a(name)) ^ run_id)
}

/// A uniform number in (0, 1) from the stream of (master, run, name).
pub fn uniform(master: u64, run_id: u64, name: &str) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(master, run_id, name));
    // Open interval: the inverse CDFs are infinite at 0 and 1.
    loop {
        let u: f64 = rng.random();
        if u > 0.0 {
            return u;
        }
    }
}

/// The strata of quantity `name` under Latin hypercube sampling: entry r is run r's stratum
/// among `runs`, a permutation of 0..runs drawn from (master, name) by Fisher–Yates.
pub fn lhs_permutation(master: u64, runs: u64, name: &str) -> Vec<u64> {
    let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(master, u64::MAX, name));
    let mut perm: Vec<u64> = (0..runs).collect();
    for i in (1..perm.len()).rev() {
        let j = rng.random_range(0..=i);
        perm.swap(i, j);
    }
    perm
}

/// The error of `field`: `msg`.
fn refuse(field: &str, msg: &str) -> Result<(), Invalid> {
    Err(Invalid::new(field, msg))
}

/// `v` finite, else the error of `field`.
fn require_finite_field(field: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() {
        Ok(())
    } else {
        refuse(field, "must be a finite number")
    }
}

/// A truncated normal: finite parameters, σ > 0, low < high, and an interval that holds a
/// probability the draws can see.
fn check_truncated_normal(mean: f64, sigma: f64, low: f64, high: f64) -> Result<(), Invalid> {
    for (f, v) in [
        ("mean", mean),
        ("sigma", sigma),
        ("low", low),
        ("high", high),
    ] {
        require_finite_field(f, v)?;
    }
    if sigma <= 0.0 {
        return refuse("sigma", "must be > 0");
    }
    if low >= high {
        return refuse("low", "must be below high");
    }
    // The kept mass must not vanish numerically.
    let n = std_normal();
    let mass = n.cdf((high - mean) / sigma) - n.cdf((low - mean) / sigma);
    if mass < 1e-9 {
        return refuse("low", "the interval [low, high] holds no probability");
    }
    Ok(())
}

/// A choice: some finite values, and weights (if any) one per value, finite, ≥ 0, not all 0.
fn check_choice(values: &[f64], weights: Option<&[f64]>) -> Result<(), Invalid> {
    if values.is_empty() {
        return refuse("values", "must not be empty");
    }
    for v in values {
        require_finite_field("values", *v)?;
    }
    if let Some(w) = weights {
        if w.len() != values.len() {
            return refuse("weights", "must have as many entries as values");
        }
        if w.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
            return refuse("weights", "must be finite and ≥ 0");
        }
        if w.iter().sum::<f64>() <= 0.0 {
            return refuse("weights", "must not all be 0");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(d: Distribution) -> (String, String) {
        let e = d.validate_at("dispersions.x").unwrap_err();
        (e.path, e.message)
    }

    #[test]
    fn a_bad_distribution_is_refused_naming_its_field() {
        let tn = |mean, sigma, low, high| Distribution::TruncatedNormal {
            mean,
            sigma,
            low,
            high,
        };
        assert!(tn(1.0, 0.05, 0.7, 1.3).validate_at("d").is_ok());
        assert_eq!(
            refused(tn(1.0, f64::NAN, 0.7, 1.3)).0,
            "dispersions.x.sigma"
        );
        assert_eq!(refused(tn(1.0, 0.0, 0.7, 1.3)).0, "dispersions.x.sigma");
        assert_eq!(refused(tn(1.0, 0.05, 1.3, 0.7)).0, "dispersions.x.low");
        // 20σ above the mean the interval holds no probability a draw can see.
        let (path, message) = refused(tn(0.0, 0.05, 1.0, 2.0));
        assert_eq!(path, "dispersions.x.low");
        assert!(message.contains("no probability"), "{message}");
        let choice =
            |values: Vec<f64>, weights: Option<Vec<f64>>| Distribution::Choice { values, weights };
        assert!(
            choice(vec![1.0, 2.0], Some(vec![1.0, 3.0]))
                .validate_at("d")
                .is_ok()
        );
        assert_eq!(refused(choice(vec![], None)).0, "dispersions.x.values");
        assert_eq!(
            refused(choice(vec![1.0, f64::INFINITY], None)).0,
            "dispersions.x.values"
        );
        assert_eq!(
            refused(choice(vec![1.0], Some(vec![1.0, 2.0]))).0,
            "dispersions.x.weights"
        );
        assert_eq!(
            refused(choice(vec![1.0, 2.0], Some(vec![0.0, 0.0]))).0,
            "dispersions.x.weights"
        );
        assert_eq!(
            refused(Distribution::Bernoulli { p: 1.5 }).0,
            "dispersions.x.p"
        );
    }
}
