//! The files of a results directory (docs/results.md): `part-K-of-N-SSSSS.parquet` (shard K
//! of N, part sequence number; written as `….parquet.tmp` and renamed when complete),
//! `manifest-K-of-N.json` (rewritten atomically after every part) and the writer's lock
//! `.lock-K-of-N`. Shards of one campaign may share a directory.

use crate::Shard;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Prefix of every part file.
pub const PART_PREFIX: &str = "part-";
/// Suffix of a complete part file.
pub const PART_SUFFIX: &str = ".parquet";
/// Suffix of a part or manifest being written.
pub const TMP_SUFFIX: &str = ".tmp";
/// Prefix of every manifest.
pub const MANIFEST_PREFIX: &str = "manifest-";
/// Suffix of a manifest.
pub const MANIFEST_SUFFIX: &str = ".json";

/// Prefix of the part files of `shard` ("part-K-of-N-").
pub fn part_prefix(shard: Shard) -> String {
    format!("{PART_PREFIX}{}-", shard.tag())
}

/// Name of part `seq` of `shard`.
pub fn part_file_name(shard: Shard, seq: usize) -> String {
    format!("{}{seq:05}{PART_SUFFIX}", part_prefix(shard))
}

/// The sequence number of a part file name of any shard (None if it is not one).
pub fn part_sequence(file_name: &str) -> Option<usize> {
    file_name
        .strip_prefix(PART_PREFIX)?
        .strip_suffix(PART_SUFFIX)?
        .rsplit('-')
        .next()?
        .parse()
        .ok()
}

/// Name of the manifest of `shard`.
pub fn manifest_file_name(shard: Shard) -> String {
    format!("{MANIFEST_PREFIX}{}{MANIFEST_SUFFIX}", shard.tag())
}

/// Name of the writer's lock of `shard`.
pub fn lock_file_name(shard: Shard) -> String {
    format!(".lock-{}", shard.tag())
}

/// The files of `dir` whose names start with `prefix` and end with `suffix`, sorted: how
/// the writer and the readers list a results directory. A matching name that is not a
/// regular file (a FIFO, a device, a directory; symbolic links are followed) is an error
/// naming it: opening a FIFO blocks until someone writes to it, so a reader would hang.
pub fn files_named(dir: &Path, prefix: &str, suffix: &str) -> std::io::Result<Vec<PathBuf>> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        if p.file_name()
            .map(|n| n.to_string_lossy())
            .is_some_and(|n| n.starts_with(prefix) && n.ends_with(suffix))
        {
            require_regular(&p)?;
            v.push(p);
        }
    }
    v.sort();
    Ok(v)
}

/// `p` must be a regular file (after symbolic links); the error names it.
pub fn require_regular(p: &Path) -> std::io::Result<()> {
    let kind = std::fs::metadata(p)?.file_type();
    if kind.is_file() {
        Ok(())
    } else {
        Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "{} is not a regular file ({}); a results directory holds only files it wrote",
                p.display(),
                if kind.is_dir() {
                    "a directory"
                } else {
                    "a FIFO, socket or device"
                }
            ),
        ))
    }
}

/// What identifies a campaign's results: the fields of every manifest.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// Campaign name.
    pub campaign: String,
    /// FNV-1a hash of the campaign text.
    pub campaign_hash: String,
    /// Schema version of the run table.
    pub schema_version: u32,
    /// Crate version that wrote it.
    pub crate_version: String,
    /// Master seed.
    pub master_seed: u64,
    /// Runs in the whole campaign.
    pub runs: u64,
    /// The shard this manifest describes.
    pub shard: Shard,
}

/// A manifest file: the manifest and the complete parts of its shard.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestFile {
    /// What identifies the campaign.
    #[serde(flatten)]
    pub manifest: Manifest,
    /// The parts written, in order.
    pub parts: Vec<PartEntry>,
}

/// One complete part of a shard.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PartEntry {
    /// File name (in the same directory).
    pub file: String,
    /// Rows it holds.
    pub rows: usize,
}

impl ManifestFile {
    /// Parse a manifest's text.
    pub fn parse(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }

    /// The text written (pretty JSON and a newline).
    pub fn to_text(&self) -> Result<String, serde_json::Error> {
        Ok(serde_json::to_string_pretty(self)? + "\n")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_manifests_round_trip() {
        let s = Shard { index: 2, count: 5 };
        assert_eq!(part_file_name(s, 7), "part-2-of-5-00007.parquet");
        assert_eq!(part_sequence(&part_file_name(s, 7)), Some(7));
        assert_eq!(part_sequence("manifest-2-of-5.json"), None);
        assert_eq!(manifest_file_name(s), "manifest-2-of-5.json");
        assert_eq!(lock_file_name(s), ".lock-2-of-5");
        let m = ManifestFile {
            manifest: Manifest {
                campaign: "c".into(),
                campaign_hash: "0123456789abcdef".into(),
                schema_version: crate::SCHEMA_VERSION,
                crate_version: "0.1.0".into(),
                master_seed: 7,
                runs: 10,
                shard: s,
            },
            parts: vec![PartEntry {
                file: part_file_name(s, 0),
                rows: 2,
            }],
        };
        let text = m.to_text().unwrap();
        assert!(text.contains("\"shard\": \"2/5\""), "{text}");
        assert_eq!(ManifestFile::parse(&text).unwrap(), m);
        // A manifest naming an impossible shard is refused where it is read.
        assert!(ManifestFile::parse(&text.replace("2/5", "5/5")).is_err());
    }
}
