//! Loading a results directory: every part of every shard into one polars frame, with the
//! checks that it is one campaign's (one identity across parts and manifests, this schema's
//! version, manifests that agree with the parts) and what its manifests expect.

use crate::{AnalysisError, io};
use polars::prelude::*;
use reentry_schema::run as cols;
use reentry_schema::{ManifestFile, RunStatus, layout, meta};
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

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
    /// Parts a manifest lists that are not in the directory, one sentence each: damage
    /// (the writer never removes a part), which `check` refuses.
    pub absent_parts: Vec<String>,
    /// The directory.
    pub dir: PathBuf,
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
    for p in layout::files_named(dir, layout::MANIFEST_PREFIX, layout::MANIFEST_SUFFIX)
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
        for p in layout::files_named(dir, layout::PART_PREFIX, layout::PART_SUFFIX)
            .map_err(|e| io(dir, e))?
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
        // rows was replaced or edited, and a listed part that is gone was removed (the writer
        // never removes one; its runs may be elsewhere, so the count of missing runs alone
        // does not tell). A part the manifest does not list is one written just before a
        // kill, and is data.
        let mut absent_parts = Vec::new();
        for (m, (_, parts)) in &listed {
            for (file, rows) in parts {
                match rows_of.get(file) {
                    Some(&found) if found != *rows => {
                        return Err(io(
                            m,
                            format!("lists {file} with {rows} rows, the file holds {found}"),
                        ));
                    }
                    Some(_) => {}
                    None => absent_parts.push(format!(
                        "{} lists {file} ({rows} rows), which is gone",
                        m.display()
                    )),
                }
            }
        }
        let results = Self {
            frame,
            expected,
            quantities,
            absent_parts,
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

    /// A list-of-strings column, one list per row (empty for a null row).
    pub fn str_lists(&self, name: &str) -> Result<Vec<Vec<String>>, AnalysisError> {
        self.lists(name, |s| {
            Ok(s.str()?
                .iter()
                .map(|v| v.unwrap_or_default().to_string())
                .collect())
        })
    }

    /// A list-of-floats column, one list per row (empty for a null row, NaN for a null item).
    pub fn f64_lists(&self, name: &str) -> Result<Vec<Vec<f64>>, AnalysisError> {
        self.lists(name, |s| {
            let s = s.cast(&DataType::Float64)?;
            Ok(s.f64()?.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
        })
    }

    /// A list column, each row's items by `items` (an empty list for a null row).
    fn lists<T>(
        &self,
        name: &str,
        items: impl Fn(&Series) -> PolarsResult<Vec<T>>,
    ) -> Result<Vec<Vec<T>>, AnalysisError> {
        let ca = self.series(name)?.list().map_err(|e| self.pol(e))?;
        ca.amortized_iter()
            .map(|row| match row {
                Some(s) => items(s.as_ref()).map_err(|e| self.pol(e)),
                None => Ok(Vec::new()),
            })
            .collect()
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
