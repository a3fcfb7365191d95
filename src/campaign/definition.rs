//! Campaign files: what to fly, how many times, with which dispersions, judged how.
//! Every key is documented in docs/campaigns.md.

use super::dispersion::{
    CorrelatedGroup, Distribution, FailureDraw, apply, finish_failure, is_quantity,
    lhs_permutation, uniform,
};
use crate::input::{ConfigError, Invalid, Validate, parse_toml, require_positive, require_within};
use crate::simulation::FlightConfig;
use crate::trajectory::mission::Mission;
use crate::vehicle::Vehicle;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};
use std::collections::BTreeMap;

/// How the uniform numbers behind the dispersions are spread over the runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Independent draws per run.
    #[default]
    Random,
    /// Latin hypercube: each quantity's runs fill its probability strata once each.
    LatinHypercube,
}

/// Whether a limit exceedance fails a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LimitMode {
    /// Any excess beyond a limit (less what the campaign accepts) fails the run.
    #[default]
    Hard,
    /// Exceedances are recorded but do not fail the run.
    Soft,
}

/// Excess over each path limit that a campaign accepts under hard path limits, % of the
/// limit (0: none; the vehicle's limits are then judged exactly, at every integration step).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct AcceptedExcess {
    /// Over the heating-rate limit, %.
    pub heat_rate_pct: f64,
    /// Over the dynamic-pressure limit, %.
    pub dynamic_pressure_pct: f64,
    /// Over the load-factor limit, %.
    pub load_factor_pct: f64,
}

/// Largest excess a campaign may accept, % (beyond it the limit means nothing).
pub const MAX_ACCEPTED_EXCESS_PCT: f64 = 100.0;

/// What makes a run a success (besides completing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuccessCriteria {
    /// Largest |terminal altitude error|, m.
    pub max_altitude_error_m: f64,
    /// Largest terminal position error, m.
    pub max_position_error_m: f64,
    /// Largest |terminal speed error|, m/s.
    pub max_speed_error_mps: f64,
    /// Heating, dynamic pressure and load factor limits (eq. 5): hard by default, as the
    /// paper's "strong path constraints that must be satisfied".
    pub path_limits: LimitMode,
    /// Excess accepted over each path limit when they are hard.
    pub accepted_excess: AcceptedExcess,
    /// Flow-angle (α, β, σ) limits.
    pub flow_angle_limits: LimitMode,
    /// Largest distance of the final point from the replan target (altitude difference and
    /// great-circle distance), m; judged when the flight replans (`flight.replan.scheduled`
    /// or `event`). The terminal errors are against the *active* reference: a run whose
    /// replans all fail tracks the old reference and can end close to it and far from the
    /// mission's target. None: `max_position_error_m`.
    pub max_target_miss_m: Option<f64>,
}

impl SuccessCriteria {
    /// The target-miss tolerance in force, m.
    pub fn target_miss_tolerance_m(&self) -> f64 {
        self.max_target_miss_m.unwrap_or(self.max_position_error_m)
    }
}

impl Default for SuccessCriteria {
    fn default() -> Self {
        Self {
            max_altitude_error_m: 500.0,
            max_position_error_m: 1000.0,
            max_speed_error_mps: 5.0,
            path_limits: LimitMode::Hard,
            accepted_excess: AcceptedExcess::default(),
            flow_angle_limits: LimitMode::Hard,
            max_target_miss_m: None,
        }
    }
}

/// Most runs a campaign may have (the schema's bound, which readers walk shards by): the
/// Latin-hypercube strata hold one permutation of the runs per dispersed quantity (8 bytes a
/// run each), planned before the first run.
pub use reentry_schema::MAX_RUNS;

/// Longest campaign name, characters: it names the output directory and every part file.
pub const MAX_NAME_CHARS: usize = 64;
/// Most runs a part file may hold (its rows stay in memory until it is written).
pub const MAX_PART_RUNS: usize = 100_000;

/// Campaign output settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSettings {
    /// Runs per Parquet part file (each part is one row group).
    pub part_runs: usize,
}

impl Default for OutputSettings {
    fn default() -> Self {
        Self { part_runs: 64 }
    }
}

/// A campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Campaign {
    /// Name (the default output directory is `results/<name>`).
    pub name: String,
    /// Number of runs.
    pub runs: u64,
    /// Master seed.
    pub seed: u64,
    /// Sampling of the dispersions.
    #[serde(default)]
    pub sampling: Sampling,
    /// Vehicle overrides (the model everything believes; the truth differs by its factors).
    #[serde(default)]
    pub vehicle: Vehicle,
    /// The offline reference problem (its `vehicle` is the campaign's).
    #[serde(default)]
    pub mission: Mission,
    /// The closed-loop flight every run starts from (its `vehicle` is the campaign's).
    #[serde(default)]
    pub flight: FlightConfig,
    /// Success criteria.
    #[serde(default)]
    pub success: SuccessCriteria,
    /// Dispersed quantities.
    #[serde(default)]
    pub dispersions: BTreeMap<String, Distribution>,
    /// Correlated normal groups.
    #[serde(default)]
    pub correlated: Vec<CorrelatedGroup>,
    /// Output settings.
    #[serde(default)]
    pub output: OutputSettings,
}

/// One run's inputs as applied.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInputs {
    /// Run id.
    pub run_id: u64,
    /// Seed of the run's sensor noise.
    pub seed: u64,
    /// The flight to fly.
    pub flight: FlightConfig,
    /// Dispersed quantities, in [`Campaign::quantities`] order, as applied.
    pub values: Vec<f64>,
}

impl Campaign {
    /// Read and validate a campaign file; errors name file, line and key.
    pub fn from_toml(file: &str, text: &str) -> Result<Self, ConfigError> {
        let mut c: Campaign = parse_toml(file, text)?;
        for key in ["mission.vehicle", "flight.vehicle"] {
            if crate::input::locate_key(text, key).is_some() {
                return Err(ConfigError::from_invalid(
                    file,
                    text,
                    Invalid::new(
                        key,
                        "give the vehicle once, as the top-level [vehicle] table",
                    ),
                ));
            }
        }
        c.mission.vehicle = c.vehicle;
        c.flight.vehicle = c.vehicle;
        c.validate()
            .map_err(|e| ConfigError::from_invalid(file, text, e))?;
        Ok(c)
    }

    /// The dispersed quantity names in column order (sorted).
    pub fn quantities(&self) -> Vec<String> {
        let mut q: Vec<String> = self.dispersions.keys().cloned().collect();
        for g in &self.correlated {
            q.extend(g.quantities.iter().cloned());
        }
        q.sort();
        q
    }

    fn u(&self, run_id: u64, name: &str, strata: Option<&BTreeMap<String, Vec<u64>>>) -> f64 {
        let u = uniform(self.seed, run_id, name);
        match (self.sampling, strata) {
            (Sampling::LatinHypercube, Some(s)) => {
                let k = s[name][run_id as usize];
                (k as f64 + u) / self.runs as f64
            }
            _ => u,
        }
    }

    /// Latin hypercube strata of every quantity (None for random sampling).
    pub fn strata(&self) -> Option<BTreeMap<String, Vec<u64>>> {
        (self.sampling == Sampling::LatinHypercube).then(|| {
            self.quantities()
                .into_iter()
                .map(|q| {
                    let perm = lhs_permutation(self.seed, self.runs, &q);
                    (q, perm)
                })
                .collect()
        })
    }

    /// The inputs of run `run_id`, from (master seed, run id, quantity name) alone.
    pub fn inputs(&self, run_id: u64, strata: Option<&BTreeMap<String, Vec<u64>>>) -> RunInputs {
        let mut flight = self.flight.clone();
        let mut failure = FailureDraw::default();
        let mut drawn: BTreeMap<String, f64> = BTreeMap::new();
        for (name, d) in &self.dispersions {
            drawn.insert(name.clone(), d.quantile(self.u(run_id, name, strata)));
        }
        let n = Normal::standard();
        for g in &self.correlated {
            let l = g.factor("correlated").expect("validated");
            let z: Vec<f64> = g
                .quantities
                .iter()
                .map(|q| n.inverse_cdf(self.u(run_id, q, strata)))
                .collect();
            for (i, q) in g.quantities.iter().enumerate() {
                let x = g.mean[i] + (0..=i).map(|j| l[(i, j)] * z[j]).sum::<f64>();
                drawn.insert(q.clone(), x);
            }
        }
        for (name, v) in &drawn {
            apply(name, *v, &mut flight, &mut failure);
        }
        finish_failure(&failure, &mut flight);
        let seed = super::dispersion::stream_seed(self.seed, run_id, "noise");
        flight.seed = seed;
        flight.history_hz = 0.0;
        // Record what the flight uses: failure fields as applied (NaN when the run has no
        // failure), the rest as drawn (they are applied unchanged).
        let values = drawn
            .iter()
            .map(|(name, v)| match (name.as_str(), &flight.failure) {
                ("failure_axis", Some(f)) => f.axis as f64,
                ("failure_time_s", Some(f)) => f.from_s,
                ("failure_effectiveness", Some(f)) => f.effectiveness,
                ("failure_axis" | "failure_time_s" | "failure_effectiveness", None) => f64::NAN,
                _ => *v,
            })
            .collect();
        RunInputs {
            run_id,
            seed,
            flight,
            values,
        }
    }

    /// A stable 64-bit hash of the campaign text (FNV-1a), recorded with the results.
    pub fn text_hash(text: &str) -> String {
        format!("{:016x}", super::dispersion::fnv1a(text))
    }
}

impl Validate for Campaign {
    /// Check everything; the error names the offending key by its dotted path.
    fn validate(&self) -> Result<(), Invalid> {
        if self.name.is_empty()
            || self.name.len() > MAX_NAME_CHARS
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(Invalid::new(
                "name",
                format!(
                    "must be 1…{MAX_NAME_CHARS} letters, digits, '_' or '-' (it names the output directory)"
                ),
            ));
        }
        if self.runs == 0 || self.runs > MAX_RUNS {
            return Err(Invalid::new(
                "runs",
                format!(
                    "must lie within 1…{MAX_RUNS} (shard a larger study into campaigns of other seeds)"
                ),
            ));
        }
        self.vehicle.validate_at("vehicle")?;
        self.mission.validate_at("mission")?;
        self.flight.validate_at("flight")?;
        self.flight
            .validate_against(&self.mission)
            .map_err(|e| e.within("flight"))?;
        let s = &self.success;
        for (k, v) in [
            ("max_altitude_error_m", s.max_altitude_error_m),
            ("max_position_error_m", s.max_position_error_m),
            ("max_speed_error_mps", s.max_speed_error_mps),
            ("max_target_miss_m", s.target_miss_tolerance_m()),
        ] {
            require_positive(k, v).map_err(|e| e.within("success"))?;
        }
        let a = &s.accepted_excess;
        for (k, v) in [
            ("heat_rate_pct", a.heat_rate_pct),
            ("dynamic_pressure_pct", a.dynamic_pressure_pct),
            ("load_factor_pct", a.load_factor_pct),
        ] {
            require_within(k, v, 0.0, MAX_ACCEPTED_EXCESS_PCT)
                .map_err(|e| e.within("success.accepted_excess"))?;
        }
        if self.output.part_runs == 0 || self.output.part_runs > MAX_PART_RUNS {
            return Err(Invalid::new(
                "output.part_runs",
                format!(
                    "must lie within 1…{MAX_PART_RUNS} (a part's rows are held in memory until written)"
                ),
            ));
        }
        for (name, d) in &self.dispersions {
            let path = format!("dispersions.{name}");
            if !is_quantity(name) {
                return Err(Invalid::new(
                    path,
                    "is not a dispersible quantity (docs/campaigns.md lists them)",
                ));
            }
            d.validate_at(&path)?;
            check_range(name, d, &path)?;
        }
        let mut seen: Vec<&str> = Vec::new();
        for (k, g) in self.correlated.iter().enumerate() {
            let path = format!("correlated.{k}");
            g.factor(&path)?;
            for (i, q) in g.quantities.iter().enumerate() {
                if is_quantity(q) {
                    check_group_range(
                        q,
                        g.mean[i],
                        g.covariance[i][i].sqrt(),
                        &format!("{path}.mean"),
                    )?;
                }
                if !is_quantity(q) {
                    return Err(Invalid::new(
                        format!("{path}.quantities"),
                        format!("`{q}` is not a dispersible quantity"),
                    ));
                }
                if self.dispersions.contains_key(q) || seen.contains(&q.as_str()) {
                    return Err(Invalid::new(
                        format!("{path}.quantities"),
                        format!("`{q}` is dispersed twice"),
                    ));
                }
                seen.push(q);
            }
        }
        Ok(())
    }
}

/// The range rule of a dispersed quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RangeRule {
    /// A factor: must stay > 0.
    Positive,
    /// A noise level: must stay ≥ 0.
    NonNegative,
    /// A fraction or a probability-like draw: within [0, 1].
    Unit,
    /// An actuator axis: 0, 1 or 2.
    Axis,
    /// Anything else (offsets, times).
    Free,
}

fn range_rule(name: &str) -> RangeRule {
    if name.starts_with("eta_") || name == "density_factor" {
        RangeRule::Positive
    } else if name.ends_with("_sigma_m")
        || name.ends_with("_sigma_mps")
        || name.ends_with("_sigma_deg")
        || name.ends_with("_sigma_deg_s")
    {
        RangeRule::NonNegative
    } else if matches!(name, "failure_effectiveness" | "failure_occurs") {
        RangeRule::Unit
    } else if name == "failure_axis" {
        RangeRule::Axis
    } else {
        RangeRule::Free
    }
}

/// Ranges a quantity's distribution must respect (a factor must stay > 0, a noise ≥ 0, a
/// probability-like value in [0, 1]).
fn check_range(name: &str, d: &Distribution, path: &str) -> Result<(), Invalid> {
    let (lo, hi) = support(d);
    match range_rule(name) {
        RangeRule::Positive if lo <= 0.0 => Err(Invalid::new(
            path,
            "a factor must stay > 0: use a truncated_normal, uniform or log_normal bounded above 0",
        )),
        RangeRule::NonNegative if lo < 0.0 => Err(Invalid::new(
            path,
            "a noise level must stay ≥ 0: use a distribution bounded below by 0",
        )),
        RangeRule::Unit if lo < 0.0 || hi > 1.0 => {
            Err(Invalid::new(path, "must stay within [0, 1]"))
        }
        RangeRule::Axis if lo < 0.0 || hi > 2.0 => {
            Err(Invalid::new(path, "axes are 0 (roll), 1 (pitch), 2 (yaw)"))
        }
        _ => Ok(()),
    }
}

/// Standard deviations a correlated (normal) quantity's mean must keep from a bound: beyond
/// 6σ a draw falls with probability 1e-9, i.e. never in a campaign of at most a million runs.
const GROUP_BOUND_SIGMAS: f64 = 6.0;

/// The range rules for quantity `name` drawn by a correlated group, normal with `mean` and
/// standard deviation `sigma`: a bounded quantity's mean must lie 6σ inside its bounds, and
/// a discrete draw (a failure's occurrence or axis) is no normal variable at all.
fn check_group_range(name: &str, mean: f64, sigma: f64, path: &str) -> Result<(), Invalid> {
    let (lo, hi) = (
        mean - GROUP_BOUND_SIGMAS * sigma,
        mean + GROUP_BOUND_SIGMAS * sigma,
    );
    let why = match range_rule(name) {
        RangeRule::Positive if lo <= 0.0 => "a factor must stay > 0: its mean must lie 6σ above 0",
        RangeRule::NonNegative if lo < 0.0 => {
            "a noise level must stay ≥ 0: its mean must lie 6σ above 0"
        }
        RangeRule::Unit if name == "failure_occurs" => {
            "is a Bernoulli draw, not a normal one: disperse it alone"
        }
        RangeRule::Unit if lo < 0.0 || hi > 1.0 => {
            "must stay within [0, 1]: its mean must lie 6σ inside"
        }
        RangeRule::Axis => "is a choice of axis, not a normal draw: disperse it alone",
        _ => return Ok(()),
    };
    Err(Invalid::new(path, format!("`{name}` {why}")))
}

/// The support [lo, hi] of a distribution.
fn support(d: &Distribution) -> (f64, f64) {
    match d {
        Distribution::Fixed { value } => (*value, *value),
        Distribution::Normal { mean, sigma } => {
            if *sigma == 0.0 {
                (*mean, *mean)
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            }
        }
        Distribution::TruncatedNormal { low, high, .. } | Distribution::Uniform { low, high } => {
            (*low, *high)
        }
        Distribution::LogNormal { .. } => (f64::MIN_POSITIVE, f64::INFINITY),
        Distribution::Bernoulli { .. } => (0.0, 1.0),
        Distribution::Choice { values, .. } => (
            values.iter().copied().fold(f64::INFINITY, f64::min),
            values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ),
    }
}
