//! The polars side of `reentry`: load a campaign's results directory (every part file of every
//! shard), summarize it (success rate with its confidence interval, error statistics,
//! violations, worst runs, what drives the misses) and gate CI on it.
//!
//! Reads what the simulation library writes through the schema both share
//! (`reentry-schema`: column names, manifest, shards, statuses, schema version); it depends on
//! neither the simulation library nor the command line, which brings the two together.

pub mod flight_plot;
pub mod plot;
pub mod stats;

use polars::prelude::*;
use reentry_schema::run as cols;
use reentry_schema::status::split_list;
use reentry_schema::{ManifestFile, ReplanStatus, RunStatus, layout, meta};
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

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

fn io(path: &Path, e: impl std::fmt::Display) -> AnalysisError {
    AnalysisError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Largest shard count a manifest may name: a campaign's largest run count.
pub const MAX_SHARDS: u64 = reentry_schema::MAX_RUNS;

/// What the manifests say the dataset should hold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Expected {
    /// Campaign name.
    pub campaign: String,
    /// Runs in the whole campaign.
    pub runs: u64,
    /// Shards "K/N" whose manifest is present.
    pub shards: Vec<String>,
    /// The shard counts N seen in the manifests: every K of each N belongs to the campaign,
    /// started or not.
    pub shard_counts: BTreeSet<u64>,
}

/// A shard of the campaign that is not complete.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShardGap {
    /// "K/N".
    pub shard: String,
    /// Whether its manifest is present (false: the shard never started here).
    pub started: bool,
    /// Runs of the shard that no part holds.
    pub missing_runs: u64,
    /// Runs the shard should hold.
    pub runs: u64,
}

impl std::fmt::Display for ShardGap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.started {
            write!(
                f,
                "shard {} is missing {} of its {} runs",
                self.shard, self.missing_runs, self.runs
            )
        } else {
            write!(
                f,
                "shard {} never started (no manifest; {} runs)",
                self.shard, self.runs
            )
        }
    }
}
/// A loaded results directory.
pub struct Results {
    /// All rows of all part files, sorted by run id.
    pub frame: DataFrame,
    /// The manifests' expectations (None without a manifest).
    pub expected: Option<Expected>,
    /// Dispersed-quantity columns: every column the schema does not fix.
    pub quantities: Vec<String>,
    /// The directory.
    pub dir: PathBuf,
}

/// The files of `dir` whose names start with `prefix` and end with `suffix`, sorted.
fn files_named(dir: &Path, prefix: &str, suffix: &str) -> std::io::Result<Vec<PathBuf>> {
    layout::files_named(dir, prefix, suffix)
}

/// What identifies the campaign a file belongs to: the hash of its campaign text, its schema
/// version and master seed (a part's footer metadata, a manifest's fields).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Identity {
    campaign_hash: String,
    schema_version: String,
    master_seed: String,
}

impl std::fmt::Display for Identity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "campaign_hash {}, schema {}, seed {}",
            self.campaign_hash, self.schema_version, self.master_seed
        )
    }
}

/// Every file with its identity must agree: one directory, one campaign (a copied shard of
/// another seed, a part written by an older schema). The error names the odd files.
fn one_identity(dir: &Path, files: &[(PathBuf, Identity)]) -> Result<(), AnalysisError> {
    let mut groups: std::collections::BTreeMap<&Identity, Vec<&Path>> = Default::default();
    for (p, id) in files {
        groups.entry(id).or_default().push(p);
    }
    if groups.len() <= 1 {
        return Ok(());
    }
    // The largest group is taken for the campaign; the others are named.
    let mut by_size: Vec<(&Identity, Vec<&Path>)> = groups.into_iter().collect();
    by_size.sort_by_key(|(_, v)| std::cmp::Reverse(v.len()));
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    let odd: Vec<String> = by_size[1..]
        .iter()
        .map(|(id, files)| {
            let shown: Vec<String> = files.iter().take(3).map(|p| name(p)).collect();
            let more = files.len().saturating_sub(3);
            format!(
                "{}{} ({id})",
                shown.join(", "),
                if more > 0 {
                    format!(" and {more} more")
                } else {
                    String::new()
                }
            )
        })
        .collect();
    Err(io(
        dir,
        format!(
            "mixes the results of different campaigns: {} differ from the other {} files ({}); keep one campaign per directory",
            odd.join("; "),
            by_size[0].1.len(),
            by_size[0].0
        ),
    ))
}

/// A manifest's identity and the parts it lists, with their row counts.
type ManifestParts = (Identity, Vec<(String, u64)>);

/// Every manifest of a directory: what they expect, and each one's file, identity and parts.
type Manifests = (Option<Expected>, Vec<(PathBuf, ManifestParts)>);

fn manifests(dir: &Path) -> Result<Manifests, AnalysisError> {
    let mut exp: Option<Expected> = None;
    let mut listed = Vec::new();
    for p in files_named(dir, layout::MANIFEST_PREFIX, layout::MANIFEST_SUFFIX)
        .map_err(|e| io(dir, e))?
    {
        let text = std::fs::read_to_string(&p).map_err(|e| io(&p, e))?;
        // The shard is checked as it is parsed (0 ≤ K < N ≤ MAX_RUNS: the readers walk every
        // shard of the count, and a count no campaign can have is damage).
        let file = ManifestFile::parse(&text).map_err(|e| io(&p, e))?;
        let m = &file.manifest;
        let identity = Identity {
            campaign_hash: m.campaign_hash.clone(),
            schema_version: m.schema_version.to_string(),
            master_seed: m.master_seed.to_string(),
        };
        let parts: Vec<(String, u64)> = file
            .parts
            .iter()
            .map(|e| (e.file.clone(), e.rows as u64))
            .collect();
        listed.push((p.clone(), (identity, parts)));
        let (runs, campaign, shard) = (m.runs, m.campaign.clone(), m.shard);
        let n = shard.count;
        let e = exp.get_or_insert_with(|| Expected {
            campaign: campaign.clone(),
            runs,
            shards: Vec::new(),
            shard_counts: BTreeSet::new(),
        });
        if e.runs != runs || e.campaign != campaign {
            return Err(io(
                &p,
                format!(
                    "belongs to campaign {campaign} of {runs} runs, another manifest to {} of {} runs",
                    e.campaign, e.runs
                ),
            ));
        }
        e.shards.push(shard.to_string());
        e.shard_counts.insert(n);
    }
    if let Some(e) = exp.as_mut() {
        e.shards.sort();
    }
    Ok((exp, listed))
}

impl Results {
    /// Load every part file in `dir` (all shards) with polars.
    pub fn load(dir: &Path) -> Result<Self, AnalysisError> {
        let pol = |e: PolarsError| AnalysisError::Polars {
            path: dir.display().to_string(),
            source: e,
        };
        if !dir.is_dir() {
            return Err(io(dir, "no such results directory"));
        }
        let mut frame: Option<DataFrame> = None;
        let (expected, listed) = manifests(dir)?;
        let mut identities: Vec<(PathBuf, Identity)> = listed
            .iter()
            .map(|(p, (id, _))| (p.clone(), id.clone()))
            .collect();
        let mut rows_of: std::collections::BTreeMap<String, u64> = Default::default();
        for p in
            files_named(dir, layout::PART_PREFIX, layout::PART_SUFFIX).map_err(|e| io(dir, e))?
        {
            let f = std::fs::File::open(&p).map_err(|e| io(&p, e))?;
            let pol_p = |e: PolarsError| AnalysisError::Polars {
                path: p.display().to_string(),
                source: e,
            };
            let mut reader = ParquetReader::new(f);
            let kv: Vec<(String, String)> = reader
                .get_metadata()
                .map_err(pol_p)?
                .key_value_metadata
                .iter()
                .flatten()
                .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
                .collect();
            let get = |k: &str| {
                kv.iter()
                    .find(|(key, _)| key == k)
                    .map(|(_, v)| v.clone())
                    .unwrap_or_default()
            };
            identities.push((
                p.clone(),
                Identity {
                    campaign_hash: get(meta::CAMPAIGN_HASH),
                    schema_version: get(meta::SCHEMA_VERSION),
                    master_seed: get(meta::MASTER_SEED),
                },
            ));
            let df = reader.finish().map_err(pol_p)?;
            if let Some(n) = p.file_name() {
                rows_of.insert(n.to_string_lossy().to_string(), df.height() as u64);
            }
            match frame.as_mut() {
                None => frame = Some(df),
                Some(all) => {
                    all.vstack_mut(&df).map_err(pol)?;
                }
            }
        }
        let frame = match frame {
            Some(f) => f
                .sort([cols::RUN_ID.name], SortMultipleOptions::default())
                .map_err(pol)?,
            None => DataFrame::empty(),
        };
        let names: Vec<String> = frame
            .get_column_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let quantities = cols::dispersed(names.iter().map(String::as_str));
        one_identity(dir, &identities)?;
        // One identity, so one version: it must be this schema's (another reentry's rows are
        // laid out otherwise).
        if let Some((p, id)) = identities.first() {
            reentry_schema::check_version(&p.display().to_string(), &id.schema_version)?;
        }
        // A manifest lists each part it saw written with its rows; a part on disk with other
        // rows was replaced or edited. (A listed part that is gone is a missing shard's runs,
        // reported as such; a part the manifest does not list is one written just before a
        // kill, and is data.)
        for (m, (_, parts)) in &listed {
            for (file, rows) in parts {
                if let Some(&found) = rows_of.get(file)
                    && found != *rows
                {
                    return Err(io(
                        m,
                        format!("lists {file} with {rows} rows, the file holds {found}"),
                    ));
                }
            }
        }
        let results = Self {
            frame,
            expected,
            quantities,
            dir: dir.to_path_buf(),
        };
        if let Some(e) = &results.expected
            && results.frame.height() > 0
        {
            let ids = results.run_ids()?;
            let beyond: Vec<&u64> = ids.iter().filter(|&&id| id >= e.runs).collect();
            if let Some(first) = beyond.first() {
                return Err(io(
                    dir,
                    format!(
                        "{} rows hold run ids beyond the {} runs its manifests name (first: run {first})",
                        beyond.len(),
                        e.runs
                    ),
                ));
            }
        }
        Ok(results)
    }

    fn pol(&self, e: PolarsError) -> AnalysisError {
        AnalysisError::Polars {
            path: self.dir.display().to_string(),
            source: e,
        }
    }

    /// A float column as values (NaN for nulls).
    pub fn f64s(&self, name: &str) -> Result<Vec<f64>, AnalysisError> {
        let s = self
            .series(name)?
            .cast(&DataType::Float64)
            .map_err(|e| self.pol(e))?;
        let ca = s.f64().map_err(|e| self.pol(e))?;
        Ok(ca.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
    }

    /// A string column (None for nulls).
    pub fn strs(&self, name: &str) -> Result<Vec<Option<String>>, AnalysisError> {
        let ca = self.series(name)?.str().map_err(|e| self.pol(e))?;
        Ok(ca.iter().map(|v| v.map(str::to_string)).collect())
    }

    /// A boolean column.
    pub fn bools(&self, name: &str) -> Result<Vec<bool>, AnalysisError> {
        let ca = self.series(name)?.bool().map_err(|e| self.pol(e))?;
        Ok(ca.iter().map(|v| v.unwrap_or(false)).collect())
    }

    /// Run ids, in row order (none for a dataset without rows, which has no columns).
    pub fn run_ids(&self) -> Result<Vec<u64>, AnalysisError> {
        if self.frame.height() == 0 {
            return Ok(Vec::new());
        }
        let ca = self
            .series(cols::RUN_ID.name)?
            .u64()
            .map_err(|e| self.pol(e))?;
        Ok(ca.iter().map(|v| v.unwrap_or(u64::MAX)).collect())
    }

    fn series(&self, name: &str) -> Result<&Series, AnalysisError> {
        Ok(self
            .frame
            .column(name)
            .map_err(|e| self.pol(e))?
            .as_materialized_series())
    }

    /// Rows whose `status` is `status` (a polars filter).
    pub fn count_status(&self, status: RunStatus) -> Result<usize, AnalysisError> {
        if self.frame.height() == 0 {
            return Ok(0);
        }
        let df = self
            .frame
            .clone()
            .lazy()
            .filter(col(cols::STATUS.name).eq(lit(status.as_str())))
            .collect()
            .map_err(|e| self.pol(e))?;
        Ok(df.height())
    }

    fn present(&self) -> Result<BTreeSet<u64>, AnalysisError> {
        Ok(self.run_ids()?.into_iter().collect())
    }

    /// Runs of the campaign (all its shards, started or not) that no part holds.
    pub fn missing_runs(&self) -> Result<Vec<u64>, AnalysisError> {
        let have = self.present()?;
        Ok(match &self.expected {
            Some(e) => (0..e.runs).filter(|id| !have.contains(id)).collect(),
            None => Vec::new(),
        })
    }

    /// The shards K/N (every K of every N the manifests name) with runs that no part holds.
    pub fn missing_shards(&self) -> Result<Vec<ShardGap>, AnalysisError> {
        let have = self.present()?;
        let Some(e) = &self.expected else {
            return Ok(Vec::new());
        };
        let mut gaps = Vec::new();
        for &n in &e.shard_counts {
            for k in 0..n {
                let shard = format!("{k}/{n}");
                let runs = (0..e.runs).filter(|id| id % n == k);
                let total = runs.clone().count() as u64;
                let missing = runs.filter(|id| !have.contains(id)).count() as u64;
                if missing > 0 {
                    gaps.push(ShardGap {
                        started: e.shards.contains(&shard),
                        shard,
                        missing_runs: missing,
                        runs: total,
                    });
                }
            }
        }
        Ok(gaps)
    }

    /// Run ids that appear in more than one row.
    pub fn duplicate_runs(&self) -> Result<Vec<u64>, AnalysisError> {
        // Rows are sorted by run id, so duplicates are neighbours.
        let ids = self.run_ids()?;
        let mut d: Vec<u64> = ids
            .windows(2)
            .filter(|w| w[0] == w[1])
            .map(|w| w[0])
            .collect();
        d.dedup();
        Ok(d)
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

/// The replans of a campaign, one entry per replan over all runs (from the comma-separated
/// `replan_status`, `replan_path` and `replan_each_wall_s` columns).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplanStats {
    /// Replans asked of the planner (skipped ones excluded).
    pub asked: usize,
    /// Of those, converged.
    pub converged: usize,
    /// Not asked: the start lay outside the planner's domain.
    pub skipped: usize,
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
    let status = r.strs(cols::REPLAN_STATUS.name)?;
    let walls = r.strs(cols::REPLAN_EACH_WALL_S.name)?;
    let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
    let mut asked_walls = Vec::new();
    let (mut asked, mut converged, mut skipped) = (0, 0, 0);
    for (st, w) in status.iter().zip(&walls) {
        let Some(st) = st else { continue };
        let ws: Vec<f64> = split_list(w.as_deref())
            .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        for (k, one) in split_list(Some(st)).enumerate() {
            *counts.entry(one.to_string()).or_default() += 1;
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
    let mut status_counts: Vec<(String, usize)> = counts.into_iter().collect();
    status_counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let q = stats::percentiles(&asked_walls, &[50.0, 99.0, 100.0]);
    Ok(Some(ReplanStats {
        asked,
        converged,
        skipped,
        status_counts,
        wall_s: (q[0], q[1], q[2]),
    }))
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
    /// The ten worst runs by terminal position error.
    pub worst: Vec<WorstRun>,
    /// Dispersed quantities by |rank correlation| with the position error, largest first.
    pub drivers: Vec<Driver>,
    /// The replans, if any run replanned.
    pub replans: Option<ReplanStats>,
}

/// Summarize `r` at `confidence` (e.g. 0.95).
pub fn summarize(r: &Results, confidence: f64) -> Result<Summary, AnalysisError> {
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
    for c in [
        cols::FINAL_ALTITUDE_ERROR_M.name,
        cols::FINAL_POSITION_ERROR_M.name,
        cols::FINAL_SPEED_ERROR_MPS.name,
        cols::FINAL_GAMMA_ERROR_DEG.name,
        cols::FINAL_HEADING_ERROR_DEG.name,
        cols::REPLAN_WALL_S.name,
    ] {
        let v: Vec<f64> = r.f64s(c)?.into_iter().map(f64::abs).collect();
        let q = stats::percentiles(&v, &[50.0, 90.0, 99.0, 100.0]);
        percentiles.push(Percentiles {
            column: c.to_string(),
            n: v.iter().filter(|x| x.is_finite()).count(),
            p50: q[0],
            p90: q[1],
            p99: q[2],
            max: q[3],
        });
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
        campaign: r
            .expected
            .as_ref()
            .map(|e| e.campaign.clone())
            .unwrap_or_default(),
        runs: n,
        missing_runs: r.missing_runs()?.len(),
        missing_shards: r
            .missing_shards()?
            .iter()
            .map(ToString::to_string)
            .collect(),
        duplicate_runs: r.duplicate_runs()?,
        successes: k,
        success_rate: if n == 0 {
            f64::NAN
        } else {
            k as f64 / n as f64
        },
        success_interval: stats::wilson(k as u64, n as u64, confidence),
        confidence,
        status_counts,
        percentiles,
        violation_counts,
        worst,
        drivers,
        replans,
    })
}

/// The CI gate: None if the dataset passes, else the one-sentence reason.
pub fn check(
    r: &Results,
    min_success: f64,
    confidence: f64,
) -> Result<Option<String>, AnalysisError> {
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
    let missing = r.missing_runs()?;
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
    let s = summarize(r, confidence)?;
    if s.success_interval.0 < min_success {
        return Ok(Some(format!(
            "success rate {}/{} = {:.3}: its {:.0} % lower confidence bound {:.3} is below the required {min_success}",
            s.successes,
            s.runs,
            s.success_rate,
            100.0 * confidence,
            s.success_interval.0
        )));
    }
    Ok(None)
}
