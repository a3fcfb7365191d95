//! The polars side of `reentry`: load a campaign's results directory (every part file of every
//! shard), summarize it (success rate with its confidence interval, error statistics,
//! violations, worst runs, what drives the misses) and gate CI on it.
//!
//! Reads what the simulation library writes through the schema both share
//! (`reentry-schema`: column names, manifest, shards, statuses, schema version); it depends on
//! neither the simulation library nor the command line, which brings the two together.

mod dataset;
pub mod drivers;
pub mod flight_plot;
pub mod gate;
pub mod plot;
pub mod stats;

pub use dataset::{Expected, MAX_SHARDS, Results, ShardGap};

use polars::prelude::*;
use reentry_schema::run as cols;
use reentry_schema::{ReplanPath, ReplanStatus, RunStatus};
use serde::Serialize;
use std::path::Path;

/// Errors of the analysis.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// A file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The file or directory.
        path: String,
        /// What happened.
        message: String,
    },
    /// A file of another results schema version.
    #[error(transparent)]
    Schema(#[from] reentry_schema::SchemaError),
    /// Polars refused the data.
    #[error("{path}: {source}")]
    Polars {
        /// The file or directory.
        path: String,
        /// The cause.
        source: PolarsError,
    },
}

pub(crate) fn io(path: &Path, e: impl std::fmt::Display) -> AnalysisError {
    AnalysisError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Percentiles of one quantity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Percentiles {
    /// Column.
    pub column: String,
    /// Finite values counted.
    pub n: usize,
    /// 50th percentile.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest value.
    pub max: f64,
}

impl Percentiles {
    /// The percentiles of `values` (NaN ignored) of `column`.
    fn of(column: &str, values: &[f64]) -> Self {
        let q = stats::percentiles(values, &[50.0, 90.0, 99.0, 100.0]);
        Self {
            column: column.to_string(),
            n: values.iter().filter(|x| x.is_finite()).count(),
            p50: q[0],
            p90: q[1],
            p99: q[2],
            max: q[3],
        }
    }
}

/// A one-sided distribution-free upper tolerance bound of one quantity (Wilks): with
/// probability `confidence`, at least `coverage` of the flights lie at or below `bound`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ToleranceBound {
    /// Column.
    pub column: String,
    /// Finite values counted.
    pub n: usize,
    /// Coverage γ (e.g. 0.9973).
    pub coverage: f64,
    /// Confidence β (e.g. 0.9).
    pub confidence: f64,
    /// Rank k (1-based, upwards) of the order statistic that is the bound; None when the
    /// campaign has too few runs.
    pub rank: Option<u64>,
    /// X_(k); None with too few runs.
    pub bound: Option<f64>,
    /// Runs the bound needs at least (the maximum is the bound from there).
    pub runs_needed: u64,
}

impl ToleranceBound {
    /// The bound of `values` (NaN ignored) of `column`.
    fn of(column: &str, values: &[f64], coverage: f64, confidence: f64) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let rank = stats::upper_tolerance_rank(v.len() as u64, coverage, confidence);
        Self {
            column: column.to_string(),
            n: v.len(),
            coverage,
            confidence,
            rank,
            bound: rank.map(|k| v[k as usize - 1]),
            runs_needed: stats::tolerance_runs_needed(coverage, confidence),
        }
    }
}

/// What `summarize` computes beyond the counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SummaryOptions {
    /// Confidence of the success-rate interval (two-sided).
    pub confidence: f64,
    /// Coverage of the tolerance bounds.
    pub tolerance_coverage: f64,
    /// Confidence of the tolerance bounds.
    pub tolerance_confidence: f64,
}

impl SummaryOptions {
    /// Interval at `confidence`, tolerance bounds at 99.73 % / 90 % (the "3σ" of a normal).
    pub fn at(confidence: f64) -> Self {
        Self {
            confidence,
            tolerance_coverage: 0.9973,
            tolerance_confidence: 0.9,
        }
    }
}

/// One of the worst runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorstRun {
    /// Run id.
    pub run_id: u64,
    /// Status.
    pub status: String,
    /// Terminal position error, m.
    pub final_position_error_m: f64,
    /// Its dispersed inputs (name, value).
    pub inputs: Vec<(String, f64)>,
}

/// How a dispersed quantity drives misses and failures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Driver {
    /// Quantity.
    pub quantity: String,
    /// Spearman rank correlation with the terminal position error (finite rows).
    pub rank_corr_position_error: f64,
    /// Spearman rank correlation with failure (1 = not a success).
    pub rank_corr_failure: f64,
}

/// The replans of a campaign, one entry per replan over all runs (from the list columns
/// `replan_status`, `replan_path` and `replan_each_wall_s`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplanStats {
    /// Replans asked of the planner (skipped ones excluded).
    pub asked: usize,
    /// Of those, converged.
    pub converged: usize,
    /// Not asked: the start lay outside the planner's domain, or further beyond a path limit
    /// than `replan.max_start_excess_pct`.
    pub skipped: usize,
    /// Asked replans whose target was out of reach and whose flight took the fallback's
    /// nearest reachable plan instead (`replan_path` = `fallback`; their status stays
    /// `stalled`).
    pub fallbacks: usize,
    /// Replans per status, most frequent first.
    pub status_counts: Vec<(String, usize)>,
    /// Wall time of one asked replan, s: 50th and 99th percentiles and the largest.
    pub wall_s: (f64, f64, f64),
}

/// Per-replan statistics, or None when no run replanned.
fn replan_stats(r: &Results) -> Result<Option<ReplanStats>, AnalysisError> {
    // Datasets written by hand (tests, other tools) may lack the per-replan columns.
    let has = |c: &str| r.frame.column(c).is_ok();
    if !has(cols::REPLAN_STATUS.name) || !has(cols::REPLAN_EACH_WALL_S.name) {
        return Ok(None);
    }
    let status = r.str_lists(cols::REPLAN_STATUS.name)?;
    let walls = r.f64_lists(cols::REPLAN_EACH_WALL_S.name)?;
    let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
    let mut asked_walls = Vec::new();
    let (mut asked, mut converged, mut skipped) = (0, 0, 0);
    for (st, ws) in status.iter().zip(&walls) {
        for (k, one) in st.iter().enumerate() {
            *counts.entry(one.clone()).or_default() += 1;
            // An entry this schema does not name is counted under its own name, not as
            // converged or skipped.
            let parsed = one.parse::<ReplanStatus>().ok();
            if parsed == Some(ReplanStatus::Skipped) {
                skipped += 1;
                continue;
            }
            asked += 1;
            if parsed == Some(ReplanStatus::Converged) {
                converged += 1;
            }
            asked_walls.push(ws.get(k).copied().unwrap_or(f64::NAN));
        }
    }
    if asked + skipped == 0 {
        return Ok(None);
    }
    // Datasets without the path column (hand-made tests) have no fallbacks.
    let fallbacks = if has(cols::REPLAN_PATH.name) {
        r.str_lists(cols::REPLAN_PATH.name)?
            .iter()
            .flatten()
            .filter(|p| p.parse::<ReplanPath>().ok() == Some(ReplanPath::Fallback))
            .count()
    } else {
        0
    };
    let mut status_counts: Vec<(String, usize)> = counts.into_iter().collect();
    status_counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let q = stats::percentiles(&asked_walls, &[50.0, 99.0, 100.0]);
    Ok(Some(ReplanStats {
        asked,
        converged,
        skipped,
        fallbacks,
        status_counts,
        wall_s: (q[0], q[1], q[2]),
    }))
}

/// Signed percentiles of each path-limit excess column and the runs inside all three limits
/// (a run without a value, one that never flew, counts as outside).
fn path_excess(r: &Results) -> Result<(Vec<Percentiles>, usize), AnalysisError> {
    let mut out = Vec::new();
    let mut inside = vec![true; r.frame.height()];
    for c in PATH_EXCESSES {
        let v = r.f64s(c)?;
        for (i, x) in v.iter().enumerate() {
            inside[i] &= *x <= 0.0;
        }
        out.push(Percentiles::of(c, &v));
    }
    Ok((out, inside.iter().filter(|x| **x).count()))
}

/// The summary of a results directory (`reentry summarize --json`, docs/analysis.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Campaign name (from the manifests).
    pub campaign: String,
    /// Rows.
    pub runs: usize,
    /// Runs of the campaign (every shard, started or not) that no part holds.
    pub missing_runs: usize,
    /// The incomplete shards, e.g. "shard 1/3 never started (no manifest; 3 runs)".
    pub missing_shards: Vec<String>,
    /// Run ids stored more than once.
    pub duplicate_runs: Vec<u64>,
    /// Parts a manifest lists that are gone, one sentence each.
    pub absent_parts: Vec<String>,
    /// Successes.
    pub successes: usize,
    /// Success rate.
    pub success_rate: f64,
    /// Wilson score interval of the success rate at `confidence`.
    pub success_interval: (f64, f64),
    /// Confidence of the interval.
    pub confidence: f64,
    /// Rows per status (ok, failed, error).
    pub status_counts: Vec<(String, usize)>,
    /// Percentiles of terminal errors (absolute values) and replan wall time.
    pub percentiles: Vec<Percentiles>,
    /// Runs with any time beyond each limit.
    pub violation_counts: Vec<(String, usize)>,
    /// The largest excess over each path limit, % of the limit (signed: negative is the
    /// margin left), percentiles over the runs.
    pub path_excess: Vec<Percentiles>,
    /// Runs inside all three path limits (every excess ≤ 0).
    pub inside_path_limits: usize,
    /// The ten worst runs by terminal position error.
    pub worst: Vec<WorstRun>,
    /// Dispersed quantities by |rank correlation| with the position error, largest first.
    pub drivers: Vec<Driver>,
    /// Upper tolerance bounds of the terminal errors (magnitudes) and path-limit excesses.
    pub tolerance_bounds: Vec<ToleranceBound>,
    /// Failure rate per quantile bin of each dispersed quantity, with its permutation test,
    /// most significant first.
    pub failure_drivers: Vec<drivers::FailureDriver>,
    /// First-order sensitivity indices of the terminal errors and path excesses, per output
    /// largest first.
    pub sensitivities: Vec<drivers::Sensitivity>,
    /// The replans, if any run replanned.
    pub replans: Option<ReplanStats>,
}

/// Summarize `r` at `confidence` (e.g. 0.95), tolerance bounds at 99.73 % / 90 %.
pub fn summarize(r: &Results, confidence: f64) -> Result<Summary, AnalysisError> {
    summarize_with(r, &SummaryOptions::at(confidence))
}

/// The terminal errors the summary reports, as magnitudes.
const TERMINAL_ERRORS: [&str; 5] = [
    cols::FINAL_ALTITUDE_ERROR_M.name,
    cols::FINAL_POSITION_ERROR_M.name,
    cols::FINAL_SPEED_ERROR_MPS.name,
    cols::FINAL_FLIGHT_PATH_ERROR_DEG.name,
    cols::FINAL_HEADING_ERROR_DEG.name,
];

/// Each run's largest excess over each path limit, % (signed).
const PATH_EXCESSES: [&str; 3] = [
    cols::HEAT_RATE_EXCESS_PCT.name,
    cols::DYNAMIC_PRESSURE_EXCESS_PCT.name,
    cols::LOAD_FACTOR_EXCESS_PCT.name,
];

/// The outputs of the tolerance bounds and sensitivity indices: terminal errors as magnitudes,
/// path excesses signed.
fn continuous_outputs(r: &Results) -> Result<Vec<(String, Vec<f64>)>, AnalysisError> {
    let mut out = Vec::new();
    for c in TERMINAL_ERRORS {
        out.push((
            c.to_string(),
            r.f64s(c)?.into_iter().map(f64::abs).collect(),
        ));
    }
    for c in PATH_EXCESSES {
        out.push((c.to_string(), r.f64s(c)?));
    }
    Ok(out)
}

/// Summarize `r` with `opts`.
pub fn summarize_with(r: &Results, opts: &SummaryOptions) -> Result<Summary, AnalysisError> {
    let confidence = opts.confidence;
    let n = r.frame.height();
    // A summary of nothing would print NaN rates under an unknown name and exit 0.
    let Some(expected) = &r.expected else {
        return Err(io(
            &r.dir,
            "has no manifest: it is not a campaign's results directory",
        ));
    };
    if n == 0 {
        return Err(io(
            &r.dir,
            format!(
                "holds no runs yet (campaign {}, {} runs expected)",
                expected.campaign, expected.runs
            ),
        ));
    }
    // n > 0 from here on.
    let (success, status, ids) = (
        r.bools(cols::SUCCESS.name)?,
        r.strs(cols::STATUS.name)?,
        r.run_ids()?,
    );
    let k = success.iter().filter(|s| **s).count();
    let mut status_counts = Vec::new();
    for s in RunStatus::ALL {
        status_counts.push((s.as_str().to_string(), r.count_status(*s)?));
    }
    let mut percentiles = Vec::new();
    let mut violation_counts = Vec::new();
    let mut worst = Vec::new();
    let mut drivers = Vec::new();
    let replans = replan_stats(r)?;
    for c in TERMINAL_ERRORS.iter().chain(&[cols::REPLAN_WALL_S.name]) {
        let v: Vec<f64> = r.f64s(c)?.into_iter().map(f64::abs).collect();
        percentiles.push(Percentiles::of(c, &v));
    }
    for c in [
        cols::HEAT_RATE_VIOLATION_S.name,
        cols::DYNAMIC_PRESSURE_VIOLATION_S.name,
        cols::LOAD_FACTOR_VIOLATION_S.name,
        cols::FLOW_ANGLE_VIOLATION_S.name,
    ] {
        let v = r.f64s(c)?;
        violation_counts.push((c.to_string(), v.iter().filter(|x| **x > 0.0).count()));
    }
    let (path_excess, inside_path_limits) = path_excess(r)?;
    let pos = r.f64s(cols::FINAL_POSITION_ERROR_M.name)?;
    let inputs: Vec<Vec<f64>> = r
        .quantities
        .iter()
        .map(|q| r.f64s(q))
        .collect::<Result<_, _>>()?;
    let mut order: Vec<usize> = (0..n).collect();
    // Worst first; a run without a position error (it never finished) counts as worst.
    order.sort_by(|&a, &b| {
        let key = |x: f64| if x.is_finite() { x } else { f64::INFINITY };
        key(pos[b])
            .total_cmp(&key(pos[a]))
            .then(ids[a].cmp(&ids[b]))
    });
    for &i in order.iter().take(10) {
        worst.push(WorstRun {
            run_id: ids[i],
            status: status[i].clone().unwrap_or_default(),
            final_position_error_m: pos[i],
            inputs: r
                .quantities
                .iter()
                .zip(&inputs)
                .map(|(q, v)| (q.clone(), v[i]))
                .collect(),
        });
    }
    let outputs = continuous_outputs(r)?;
    let tolerance_bounds = outputs
        .iter()
        .map(|(c, v)| ToleranceBound::of(c, v, opts.tolerance_coverage, opts.tolerance_confidence))
        .collect();
    let named: Vec<(String, Vec<f64>)> = r.quantities.iter().cloned().zip(inputs.clone()).collect();
    let failed: Vec<bool> = success.iter().map(|s| !s).collect();
    let failure_drivers = drivers::failure_drivers(&named, &failed);
    let sensitivities = drivers::sensitivities(&outputs, &named);
    let failure: Vec<f64> = success.iter().map(|s| if *s { 0.0 } else { 1.0 }).collect();
    for (q, v) in r.quantities.iter().zip(&inputs) {
        drivers.push(Driver {
            quantity: q.clone(),
            rank_corr_position_error: stats::spearman(v, &pos),
            rank_corr_failure: stats::spearman(v, &failure),
        });
    }
    drivers.sort_by(|a, b| {
        let m = |d: &Driver| {
            d.rank_corr_position_error
                .abs()
                .max(d.rank_corr_failure.abs())
        };
        let (ma, mb) = (m(a), m(b));
        let key = |x: f64| if x.is_nan() { -1.0 } else { x };
        key(mb)
            .total_cmp(&key(ma))
            .then(a.quantity.cmp(&b.quantity))
    });
    Ok(Summary {
        campaign: expected.campaign.clone(),
        runs: n,
        missing_runs: r.missing_runs()?.len(),
        missing_shards: r
            .missing_shards()?
            .iter()
            .map(ToString::to_string)
            .collect(),
        duplicate_runs: r.duplicate_runs()?,
        absent_parts: r.absent_parts.clone(),
        successes: k,
        success_rate: k as f64 / n as f64,
        success_interval: stats::wilson(k as u64, n as u64, confidence),
        confidence,
        status_counts,
        percentiles,
        violation_counts,
        path_excess,
        inside_path_limits,
        worst,
        drivers,
        tolerance_bounds,
        failure_drivers,
        sensitivities,
        replans,
    })
}

/// What makes a dataset unfit for any gate, in one sentence (None when fit): no manifest, no
/// runs, a run stored twice, a run with status error, and with `whole` also runs missing for
/// the shards present or a listed part gone (the sequential gate reads a prefix and needs
/// neither).
pub fn dataset_faults(r: &Results, whole: bool) -> Result<Option<String>, AnalysisError> {
    let dir = r.dir.display();
    if r.expected.is_none() {
        return Ok(Some(format!(
            "{dir} has no manifest: it is not a campaign's results"
        )));
    }
    let n = r.frame.height();
    if n == 0 {
        return Ok(Some(format!("{dir} holds no runs")));
    }
    let missing = if whole { r.missing_runs()? } else { Vec::new() };
    if !missing.is_empty() {
        let gaps: Vec<String> = r
            .missing_shards()?
            .iter()
            .map(ToString::to_string)
            .collect();
        return Ok(Some(format!(
            "{dir} is incomplete: {} of its campaign's {} runs are missing (first: run {}){}",
            missing.len(),
            r.expected.as_ref().map_or(0, |e| e.runs),
            missing[0],
            if gaps.is_empty() {
                String::new()
            } else {
                format!(": {}", gaps.join(", "))
            }
        )));
    }
    // Every run present, and still a listed part gone: the manifest and the parts disagree.
    if let Some(first) = r.absent_parts.first().filter(|_| whole) {
        return Ok(Some(format!(
            "{dir} is damaged: {first}{}",
            match r.absent_parts.len() {
                1 => String::new(),
                k => format!(" ({} more listed parts are gone)", k - 1),
            }
        )));
    }
    let dup = r.duplicate_runs()?;
    if !dup.is_empty() {
        return Ok(Some(format!(
            "{dir} holds {} run(s) more than once (first: run {}): shards of different runs were mixed into one directory",
            dup.len(),
            dup[0]
        )));
    }
    let errors = r.count_status(RunStatus::Error)?;
    if errors > 0 {
        return Ok(Some(format!(
            "{errors} of {n} runs ended with status error"
        )));
    }
    Ok(None)
}

/// Successes, runs and the lower bound of the two-sided Wilson interval at `confidence`.
pub fn success_bound(r: &Results, confidence: f64) -> Result<(usize, usize, f64), AnalysisError> {
    let success = r.bools(cols::SUCCESS.name)?;
    let k = success.iter().filter(|s| **s).count();
    let n = success.len();
    Ok((k, n, stats::wilson(k as u64, n as u64, confidence).0))
}

/// The fixed-n CI gate: None if the dataset passes, else the one-sentence reason. Only the
/// success count is needed, not a whole summary (whose permutation tests cost a second).
pub fn check(
    r: &Results,
    min_success: f64,
    confidence: f64,
) -> Result<Option<String>, AnalysisError> {
    if let Some(why) = dataset_faults(r, true)? {
        return Ok(Some(why));
    }
    let (k, n, low) = success_bound(r, confidence)?;
    if low < min_success {
        return Ok(Some(format!(
            "success rate {k}/{n} = {:.3}: its {:.0} % lower confidence bound {low:.3} is below the required {min_success}",
            k as f64 / n as f64,
            100.0 * confidence,
        )));
    }
    Ok(None)
}

/// The sequential gate over a dataset: its runs' outcomes in run-id order from run 0, up to the
/// first id it does not hold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GateReport {
    /// The gate after the prefix (decided at its `runs`, or Undecided after all of it).
    pub state: gate::GateState,
    /// Runs of the prefix (0…n−1 all present).
    pub prefix_runs: u64,
    /// The campaign's runs.
    pub campaign_runs: u64,
    /// The first run id the dataset lacks, if the prefix ends before the campaign does.
    pub first_missing: Option<u64>,
}

/// Run the sequential `gate` over `r`'s prefix of run ids.
pub fn gate_report(r: &Results, g: gate::Gate) -> Result<GateReport, AnalysisError> {
    let campaign_runs = r.expected.as_ref().map_or(0, |e| e.runs);
    let (ids, success) = (r.run_ids()?, r.bools(cols::SUCCESS.name)?);
    let mut by_id: Vec<(u64, bool)> = ids.into_iter().zip(success).collect();
    by_id.sort_by_key(|p| p.0);
    by_id.dedup_by_key(|p| p.0);
    let prefix: Vec<bool> = by_id
        .iter()
        .enumerate()
        .take_while(|(k, (id, _))| *id == *k as u64)
        .map(|(_, (_, ok))| *ok)
        .collect();
    let prefix_runs = prefix.len() as u64;
    Ok(GateReport {
        state: g.run(prefix),
        prefix_runs,
        campaign_runs,
        first_missing: (prefix_runs < campaign_runs).then_some(prefix_runs),
    })
}
