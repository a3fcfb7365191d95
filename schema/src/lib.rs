//! The results schema of `reentry`, shared by the writer (the simulation library's campaign
//! runner and `results::dataset`) and the readers (`reentry-analysis`, Python and DuckDB
//! through docs/results.md): one place for every column name, unit and type, the schema
//! version, the manifest, the shard, the run and replan statuses, and the file layout of a
//! results directory.
//!
//! A column is named here once ([`run`] for the campaign's run table, [`flight`] for the
//! tables of one flight and of a planned reference); the writer and the reader refer to it by the same
//! constant, so renaming one breaks the build of both instead of a dataset at run time.

/// Column constants and their list in file order (each module of a table uses it). An entry
/// with only a name (`FINAL_POSITION_ERROR_M;`) is the run table's column of that name, taken
/// as it is: a quantity both tables hold is declared once.
macro_rules! columns {
    ($list:ident; $($id:ident $(: $kind:ident = $name:literal, $doc:literal)?;)+) => {
        $( column_item!($id $(: $kind = $name, $doc)?); )+
        /// These columns, in the order declared.
        pub const $list: &[Column] = &[$($id),+];
    };
}

/// One entry of [`columns!`]: a new column, or the run table's of that name.
macro_rules! column_item {
    ($id:ident : $kind:ident = $name:literal, $doc:literal) => {
        #[doc = $doc]
        pub const $id: Column = Column {
            name: $name,
            kind: Kind::$kind,
            doc: $doc,
        };
    };
    ($id:ident) => {
        pub use crate::run::$id;
    };
}

pub mod flight;
pub mod layout;
pub mod run;
pub mod shard;
pub mod status;

pub use layout::{Manifest, ManifestFile, PartEntry};
pub use shard::Shard;
pub use status::{ReplanPath, ReplanStatus, RunStatus};

/// Version of the run table: bumped whenever a column is added, removed, renamed or changes
/// meaning. Readers refuse any other ([`check_version`]); a writer refuses to add rows of one
/// version to a directory of another.
pub const SCHEMA_VERSION: u32 = 7;

/// Most runs a campaign may have (and so the largest shard count N): `runs` is validated
/// against it before any work, and readers walk at most this many shards.
pub const MAX_RUNS: u64 = 1_000_000;

/// Keys of the key-value metadata of every part file (Parquet footer and embedded Arrow
/// schema, docs/results.md).
pub mod meta {
    /// The campaign file's whole text.
    pub const CAMPAIGN: &str = "campaign";
    /// FNV-1a hash of that text (16 hex digits).
    pub const CAMPAIGN_HASH: &str = "campaign_hash";
    /// [`SCHEMA_VERSION`](crate::SCHEMA_VERSION) of the writer.
    pub const SCHEMA_VERSION: &str = "schema_version";
    /// Version of the `reentry` crate that wrote the part.
    pub const REENTRY_VERSION: &str = "reentry_version";
    /// The campaign's master seed.
    pub const MASTER_SEED: &str = "master_seed";
    /// The shard, "K/N".
    pub const SHARD: &str = "shard";
}

/// Errors of reading schema-defined data.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SchemaError {
    /// A file written with another schema version.
    #[error(
        "{file}: results schema version {found}, but this reentry reads version {SCHEMA_VERSION} only (written by another version of reentry; re-run the campaign or use that version)"
    )]
    Version {
        /// The file.
        file: String,
        /// The version it states ("" when it states none).
        found: String,
    },
    /// A value outside its type ("K/N", a status name, ...).
    #[error("{0}")]
    Value(String),
}

/// Whether `found` (a part's or manifest's stated version) is this schema's.
pub fn check_version(file: &str, found: &str) -> Result<(), SchemaError> {
    if found.trim() == SCHEMA_VERSION.to_string() {
        Ok(())
    } else {
        Err(SchemaError::Version {
            file: file.to_string(),
            found: found.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_this_version_is_read() {
        assert!(check_version("a", "7").is_ok());
        // Version 6 named a quantity differently in the run table and a flight's summary.
        let e = check_version("a", "6").unwrap_err().to_string();
        assert!(
            e.contains("version 6") && e.contains("version 7 only"),
            "{e}"
        );
        let e = check_version("dir/part-0-of-1-00000.parquet", "3").unwrap_err();
        assert!(e.to_string().contains("part-0-of-1-00000.parquet"));
        assert!(e.to_string().contains("version 3"));
        assert!(check_version("a", "").is_err());
        assert!(check_version("a", "40").is_err());
    }
}
