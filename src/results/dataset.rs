//! A campaign's results directory: Parquet part files written as runs finish, and a manifest.
//!
//! Layout (docs/results.md): `part-K-of-N-SSSSS.parquet` (shard K of N, part sequence number),
//! each written to `….parquet.tmp` and renamed when complete, so an interrupted campaign
//! leaves only complete parts under the final names; `manifest-K-of-N.json`, rewritten
//! atomically after every part. Shards of one campaign may share a directory. Resume is by the
//! set of run ids found in the complete parts, never by a count.

use super::{ResultsError, Table};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

pub use reentry_schema::{Manifest, ManifestFile, PartEntry};
use reentry_schema::{layout, meta};

/// Errors of the results directory.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The directory holds results and resume was not asked for.
    #[error(
        "{0} already holds results of this shard; give --resume to continue them or another --out"
    )]
    Exists(String),
    /// The directory holds results of a different campaign (or campaign text).
    #[error(
        "{dir} holds results of a different campaign file ({found} vs {expected}); refusing to resume into it"
    )]
    Changed {
        /// The directory.
        dir: String,
        /// Hash found.
        found: String,
        /// Hash of the campaign given.
        expected: String,
    },
    /// The directory holds shards of another shard count (their run sets would overlap).
    #[error(
        "{dir} holds shard {found} of this campaign; every shard in one directory must have the same count N (run with --shard K/{n_found} or another --out)"
    )]
    ShardCount {
        /// The directory.
        dir: String,
        /// A shard found, "K/N".
        found: String,
        /// Its N.
        n_found: String,
    },
    /// A part file of the directory was written by another campaign (file text).
    #[error(
        "{file} holds results of a different campaign file ({found} vs {expected}); give another --out"
    )]
    Foreign {
        /// The part file.
        file: String,
        /// Its campaign hash.
        found: String,
        /// Hash of the campaign given.
        expected: String,
    },
    /// A file of the directory was written with another results schema (another version of
    /// `reentry`): its rows and this version's cannot be one dataset.
    #[error(
        "{file} was written with results schema version {found}, this campaign writes {expected}; give another --out"
    )]
    Schema {
        /// The part file or manifest.
        file: String,
        /// Its schema version.
        found: String,
        /// This writer's.
        expected: u32,
    },
    /// Another process is writing this shard into the directory.
    #[error(
        "{dir}: shard {shard} is being written by another process (lock {lock} held); wait for it or cancel it before resuming"
    )]
    Locked {
        /// The directory.
        dir: String,
        /// "K/N".
        shard: String,
        /// The lock file.
        lock: String,
    },
    /// The parts of a shard and its manifest disagree, or two parts hold the same run: the
    /// directory was edited or damaged, and resuming into it would make the damage data.
    #[error("{file}: {message}; refusing to resume (restore the directory or give another --out)")]
    Damaged {
        /// The part file or manifest at fault.
        file: String,
        /// What disagrees.
        message: String,
    },
    /// Writing or reading failed.
    #[error(transparent)]
    Results(#[from] ResultsError),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What happened.
        message: String,
    },
}

fn io(path: &Path, e: impl std::fmt::Display) -> DatasetError {
    DatasetError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The files of `dir` whose names start with `prefix` and end with `suffix`, sorted (the
/// schema's listing, the readers' too).
fn files_named(dir: &Path, prefix: &str, suffix: &str) -> Result<Vec<PathBuf>, DatasetError> {
    layout::files_named(dir, prefix, suffix).map_err(|e| io(dir, e))
}

/// An open results directory for one shard.
#[derive(Debug)]
pub struct Dataset {
    /// Held (locked) for as long as the shard is being written.
    _lock: std::fs::File,
    dir: PathBuf,
    prefix: String,
    file: ManifestFile,
    next_part: usize,
    metadata: Vec<(String, String)>,
    /// Run ids in the shard's complete parts when it was opened (checked for damage then).
    done: BTreeSet<u64>,
}

impl Dataset {
    /// The checks of [`Dataset::open`] that need no writing, for a caller to make before
    /// anything costly (the offline solve): `dir` is a directory or absent; every manifest in
    /// it is of the same campaign text and shard count; this shard's manifest exists only on
    /// `resume`.
    pub fn preflight(dir: &Path, manifest: &Manifest, resume: bool) -> Result<(), DatasetError> {
        if dir.exists() && !dir.is_dir() {
            return Err(io(dir, "exists and is not a directory; give another --out"));
        }
        let mpath = dir.join(layout::manifest_file_name(manifest.shard));
        // Any manifest in the directory must be of the same campaign text.
        if dir.is_dir() {
            for p in files_named(dir, layout::MANIFEST_PREFIX, layout::MANIFEST_SUFFIX)? {
                let text = std::fs::read_to_string(&p).map_err(|e| io(&p, e))?;
                let m = ManifestFile::parse(&text).map_err(|e| io(&p, e))?;
                if m.manifest.campaign_hash != manifest.campaign_hash {
                    return Err(DatasetError::Changed {
                        dir: dir.display().to_string(),
                        found: m.manifest.campaign_hash,
                        expected: manifest.campaign_hash.clone(),
                    });
                }
                if m.manifest.schema_version != manifest.schema_version {
                    return Err(DatasetError::Schema {
                        file: p.display().to_string(),
                        found: m.manifest.schema_version.to_string(),
                        expected: manifest.schema_version,
                    });
                }
                if m.manifest.shard.count != manifest.shard.count {
                    return Err(DatasetError::ShardCount {
                        dir: dir.display().to_string(),
                        n_found: m.manifest.shard.count.to_string(),
                        found: m.manifest.shard.to_string(),
                    });
                }
            }
        }
        if mpath.exists() && !resume {
            return Err(DatasetError::Exists(dir.display().to_string()));
        }
        if mpath.exists() {
            layout::require_regular(&mpath).map_err(|e| io(&mpath, e))?;
        }
        if dir.is_dir() {
            // The parts are the data, manifest or not: a directory whose manifest was lost
            // still holds another campaign's rows, and resume counts runs from the parts.
            let prefix = layout::part_prefix(manifest.shard);
            for p in files_named(dir, layout::PART_PREFIX, layout::PART_SUFFIX)? {
                let meta = part_metadata(&p)?;
                let get = |key: &str| {
                    meta.iter()
                        .find(|(k, _)| k == key)
                        .map(|(_, v)| v.clone())
                        .unwrap_or_default()
                };
                let hash = get(meta::CAMPAIGN_HASH);
                if hash != manifest.campaign_hash {
                    return Err(DatasetError::Foreign {
                        file: p.display().to_string(),
                        found: hash,
                        expected: manifest.campaign_hash.clone(),
                    });
                }
                let schema = get(meta::SCHEMA_VERSION);
                if schema != manifest.schema_version.to_string() {
                    return Err(DatasetError::Schema {
                        file: p.display().to_string(),
                        found: schema,
                        expected: manifest.schema_version,
                    });
                }
                let mine = p
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with(&prefix));
                if mine && !resume {
                    return Err(DatasetError::Exists(dir.display().to_string()));
                }
            }
        }
        Ok(())
    }

    /// Make `dir` (if it is absent) and check that a file can be written in it, before
    /// anything costly: a full disk, a read-only parent or a path through a device fails
    /// here, not after the offline solve. The probe is a temporary file of the shard's,
    /// removed at once (and as a leftover by [`Dataset::open`]).
    pub fn probe_writable(dir: &Path, manifest: &Manifest) -> Result<(), DatasetError> {
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let probe = dir.join(format!(
            "{}probe{}",
            layout::part_prefix(manifest.shard),
            layout::TMP_SUFFIX
        ));
        let written = std::fs::File::create(&probe).and_then(|mut f| {
            use std::io::Write;
            f.write_all(b"probe")?;
            f.sync_all()
        });
        let removed = std::fs::remove_file(&probe);
        written.map_err(|e| io(dir, format!("cannot write a file here: {e}")))?;
        // Another process of the shard that takes the lock removes leftovers like this one.
        match removed {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io(&probe, e)),
            _ => Ok(()),
        }
    }

    /// Open (create, or on `resume` continue) the directory `dir` for `manifest`'s shard.
    pub fn open(
        dir: &Path,
        manifest: &Manifest,
        campaign_text: &str,
        resume: bool,
    ) -> Result<Self, DatasetError> {
        Self::preflight(dir, manifest, resume)?;
        let prefix = layout::part_prefix(manifest.shard);
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        // One writer per shard: a scheduler that retries a task while the first attempt still
        // runs (or a user starting the same shard twice) must not interleave parts. The lock
        // is advisory (flock) and dies with the process, so a killed task leaves none behind.
        let lock_path = dir.join(layout::lock_file_name(manifest.shard));
        if lock_path.exists() {
            layout::require_regular(&lock_path).map_err(|e| io(&lock_path, e))?;
        }
        let lock = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(|e| io(&lock_path, e))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(DatasetError::Locked {
                    dir: dir.display().to_string(),
                    shard: manifest.shard.to_string(),
                    lock: lock_path.display().to_string(),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(&lock_path, e)),
        }
        // Leftovers of an interrupted write are not data.
        for p in files_named(dir, &prefix, layout::TMP_SUFFIX)? {
            std::fs::remove_file(&p).map_err(|e| io(&p, e))?;
        }
        check_listed_parts(&dir.join(layout::manifest_file_name(manifest.shard)), dir)?;
        let mut ds = Self {
            _lock: lock,
            dir: dir.to_path_buf(),
            prefix,
            file: ManifestFile {
                manifest: manifest.clone(),
                parts: Vec::new(),
            },
            next_part: 0,
            done: BTreeSet::new(),
            metadata: vec![
                (meta::CAMPAIGN.into(), campaign_text.to_string()),
                (meta::CAMPAIGN_HASH.into(), manifest.campaign_hash.clone()),
                (
                    meta::SCHEMA_VERSION.into(),
                    manifest.schema_version.to_string(),
                ),
                (meta::REENTRY_VERSION.into(), manifest.crate_version.clone()),
                (meta::MASTER_SEED.into(), manifest.master_seed.to_string()),
                (meta::SHARD.into(), manifest.shard.to_string()),
            ],
        };
        // The parts on disk are the truth (a kill between a rename and the manifest update
        // leaves a part the manifest does not list).
        let parts = ds.part_files()?;
        ds.next_part = parts
            .iter()
            .filter_map(|p| layout::part_sequence(&p.file_name()?.to_string_lossy()))
            .max()
            .map_or(0, |m| m + 1);
        ds.file.parts = parts
            .iter()
            .map(|p| {
                Ok(PartEntry {
                    file: p
                        .file_name()
                        .unwrap_or_default()
                        .to_string_lossy()
                        .to_string(),
                    rows: part_rows(p)?,
                })
            })
            .collect::<Result<_, DatasetError>>()?;
        // Damage is refused before the manifest is rewritten from the parts on disk.
        ds.done = ds.read_run_ids()?;
        ds.write_manifest()?;
        Ok(ds)
    }

    fn part_files(&self) -> Result<Vec<PathBuf>, DatasetError> {
        files_named(&self.dir, &self.prefix, layout::PART_SUFFIX)
    }

    /// Run ids in the complete part files of this shard when it was opened (what resume
    /// skips).
    pub fn completed_run_ids(&self) -> Result<BTreeSet<u64>, DatasetError> {
        Ok(self.done.clone())
    }

    /// Read the run ids of the shard's complete parts. A run held by two parts (a part copied
    /// under another name) or a run of another shard is damage, refused by name.
    fn read_run_ids(&self) -> Result<BTreeSet<u64>, DatasetError> {
        let shard = self.file.manifest.shard;
        let mut ids = BTreeSet::new();
        let mut holder: std::collections::BTreeMap<u64, PathBuf> = Default::default();
        for p in self.part_files()? {
            for id in part_run_ids(&p)? {
                if !shard.contains(id) {
                    return Err(DatasetError::Damaged {
                        file: p.display().to_string(),
                        message: format!("holds run {id}, which is not of shard {shard}"),
                    });
                }
                if let Some(first) = holder.insert(id, p.clone()) {
                    return Err(DatasetError::Damaged {
                        file: p.display().to_string(),
                        message: format!(
                            "holds run {id}, which {} holds too (a copy of a part?)",
                            first.display()
                        ),
                    });
                }
                ids.insert(id);
            }
        }
        Ok(ids)
    }

    /// Write `table` as the next part (temporary name, then rename), then the manifest.
    pub fn write_part(&mut self, table: &Table) -> Result<(), DatasetError> {
        let name = layout::part_file_name(self.file.manifest.shard, self.next_part);
        let path = self.dir.join(&name);
        let meta: Vec<(&str, String)> = self
            .metadata
            .iter()
            .map(|(k, v)| (k.as_str(), v.clone()))
            .collect();
        table.write_parquet(&path, &meta)?;
        self.next_part += 1;
        self.file.parts.push(PartEntry {
            file: name,
            rows: table.rows(),
        });
        self.write_manifest()
    }

    fn write_manifest(&self) -> Result<(), DatasetError> {
        let name = layout::manifest_file_name(self.file.manifest.shard);
        let path = self.dir.join(&name);
        let tmp = self.dir.join(name + layout::TMP_SUFFIX);
        let text = self.file.to_text().map_err(|e| io(&path, e))?;
        std::fs::write(&tmp, text).map_err(|e| io(&tmp, e))?;
        std::fs::rename(&tmp, &path).map_err(|e| io(&path, e))
    }
}

/// The manifest at `mpath` (if any) must agree with the parts of `dir`: every part it lists
/// is there with the rows it lists. (A part it does not list is one written just before a
/// kill, and is data.)
fn check_listed_parts(mpath: &Path, dir: &Path) -> Result<(), DatasetError> {
    if !mpath.exists() {
        return Ok(());
    }
    layout::require_regular(mpath).map_err(|e| io(mpath, e))?;
    let text = std::fs::read_to_string(mpath).map_err(|e| io(mpath, e))?;
    let listed = ManifestFile::parse(&text).map_err(|e| io(mpath, e))?;
    for entry in &listed.parts {
        let part = dir.join(&entry.file);
        let damaged = |message: String| DatasetError::Damaged {
            file: mpath.display().to_string(),
            message,
        };
        if !part.exists() {
            return Err(damaged(format!(
                "lists {} ({} rows), which is gone",
                entry.file, entry.rows
            )));
        }
        layout::require_regular(&part).map_err(|e| io(&part, e))?;
        let rows = part_rows(&part)?;
        if rows != entry.rows {
            return Err(damaged(format!(
                "lists {} with {} rows, the file holds {rows}",
                entry.file, entry.rows
            )));
        }
    }
    Ok(())
}

/// Run ids of one part file.
fn part_run_ids(p: &Path) -> Result<BTreeSet<u64>, DatasetError> {
    use arrow::array::UInt64Array;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let f = std::fs::File::open(p).map_err(|e| io(p, e))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(f)
        .and_then(|b| b.build())
        .map_err(|e| io(p, e))?;
    let mut ids = BTreeSet::new();
    for batch in reader {
        let batch = batch.map_err(|e| io(p, e))?;
        let col = batch
            .column_by_name(reentry_schema::run::RUN_ID.name)
            .and_then(|c| c.as_any().downcast_ref::<UInt64Array>())
            .ok_or_else(|| io(p, "no run_id column"))?;
        ids.extend(col.values().iter().copied());
    }
    Ok(ids)
}

/// A part file's key-value metadata, (key, value) in file order.
pub type PartMetadata = Vec<(String, String)>;

/// The part file of `dir` holding run `run_id` and its key-value metadata (the campaign text
/// under `campaign`, docs/results.md); None when no part holds it.
pub fn part_with_run(
    dir: &Path,
    run_id: u64,
) -> Result<Option<(PathBuf, PartMetadata)>, DatasetError> {
    let parts = files_named(dir, layout::PART_PREFIX, layout::PART_SUFFIX)?;
    for p in parts {
        if !part_run_ids(&p)?.contains(&run_id) {
            continue;
        }
        let meta = part_metadata(&p)?;
        return Ok(Some((p, meta)));
    }
    Ok(None)
}

/// A part file's key-value metadata (from its footer).
fn part_metadata(p: &Path) -> Result<PartMetadata, DatasetError> {
    let f = std::fs::File::open(p).map_err(|e| io(p, e))?;
    let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .map_err(|e| io(p, e))?;
    Ok(b.metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default())
}

/// Rows of a complete part file (from its footer).
fn part_rows(p: &Path) -> Result<usize, DatasetError> {
    let f = std::fs::File::open(p).map_err(|e| io(p, e))?;
    let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .map_err(|e| io(p, e))?;
    Ok(b.metadata().file_metadata().num_rows() as usize)
}
