//! Writing results to Parquet (arrow + parquet crates, zstd).
//!
//! A table is written to a temporary name in the destination directory and renamed when
//! complete, so a reader never sees a partial file under the final name.

pub mod dataset;
pub mod plot;

use arrow::array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::path::Path;
use std::sync::Arc;

/// Errors writing results.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// File-system error, with the path.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Arrow or Parquet refused the data.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// The cause.
        message: String,
    },
}

/// One column's values.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// 64-bit floats.
    F64(Vec<f64>),
    /// Booleans.
    Bool(Vec<bool>),
    /// UTF-8 strings.
    Str(Vec<String>),
    /// Nullable UTF-8 strings.
    OptStr(Vec<Option<String>>),
    /// Unsigned 64-bit integers.
    U64(Vec<u64>),
}

impl Column {
    fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Str(v) => v.len(),
            Column::OptStr(v) => v.len(),
            Column::U64(v) => v.len(),
        }
    }
}

/// A table of named columns of equal length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    columns: Vec<(String, Column)>,
}

impl Table {
    /// Append a float column.
    pub fn f64(&mut self, name: &str, values: Vec<f64>) -> &mut Self {
        self.columns.push((name.to_string(), Column::F64(values)));
        self
    }

    /// Append a boolean column.
    pub fn bool(&mut self, name: &str, values: Vec<bool>) -> &mut Self {
        self.columns.push((name.to_string(), Column::Bool(values)));
        self
    }

    /// Append a string column.
    pub fn str(&mut self, name: &str, values: Vec<String>) -> &mut Self {
        self.columns.push((name.to_string(), Column::Str(values)));
        self
    }

    /// Append a nullable string column.
    pub fn opt_str(&mut self, name: &str, values: Vec<Option<String>>) -> &mut Self {
        self.columns
            .push((name.to_string(), Column::OptStr(values)));
        self
    }

    /// Append an unsigned integer column.
    pub fn u64(&mut self, name: &str, values: Vec<u64>) -> &mut Self {
        self.columns.push((name.to_string(), Column::U64(values)));
        self
    }

    /// A float column by name.
    pub fn f64_column(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().find_map(|(n, c)| match c {
            Column::F64(v) if n == name => Some(v.as_slice()),
            _ => None,
        })
    }

    /// The columns in order, with their names.
    pub fn columns(&self) -> &[(String, Column)] {
        &self.columns
    }

    /// Number of rows (of the first column).
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.1.len())
    }

    /// Write to `path` (zstd), with `metadata` as Parquet key-value metadata.
    pub fn write_parquet(
        &self,
        path: &Path,
        metadata: &[(&str, String)],
    ) -> Result<(), ResultsError> {
        let name = path.display().to_string();
        let fmt = |e: &dyn std::fmt::Display| ResultsError::Format {
            path: name.clone(),
            message: e.to_string(),
        };
        let n = self.rows();
        if let Some((col, _)) = self.columns.iter().find(|c| c.1.len() != n) {
            return Err(fmt(&format!("column {col} has a different length")));
        }
        let fields: Vec<Field> = self
            .columns
            .iter()
            .map(|(n, c)| {
                let dt = match c {
                    Column::F64(_) => DataType::Float64,
                    Column::Bool(_) => DataType::Boolean,
                    Column::Str(_) | Column::OptStr(_) => DataType::Utf8,
                    Column::U64(_) => DataType::UInt64,
                };
                Field::new(n, dt, matches!(c, Column::OptStr(_)))
            })
            .collect();
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter()
            .map(|(_, c)| -> ArrayRef {
                match c {
                    Column::F64(v) => Arc::new(Float64Array::from(v.clone())),
                    Column::Bool(v) => Arc::new(BooleanArray::from(v.clone())),
                    Column::Str(v) => Arc::new(StringArray::from(v.clone())),
                    Column::OptStr(v) => Arc::new(StringArray::from(v.clone())),
                    Column::U64(v) => Arc::new(UInt64Array::from(v.clone())),
                }
            })
            .collect();
        // The metadata goes both into the footer (parquet readers, `reentry` itself) and into
        // the embedded Arrow schema (what pyarrow's `read_table(f).schema.metadata` shows).
        let schema = Arc::new(Schema::new_with_metadata(
            fields,
            metadata
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect::<std::collections::HashMap<String, String>>(),
        ));
        let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| fmt(&e))?;
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::default()))
            .set_key_value_metadata(Some(
                metadata
                    .iter()
                    .map(|(k, v)| KeyValue::new(k.to_string(), v.clone()))
                    .collect(),
            ))
            .build();
        let tmp = path.with_extension("parquet.tmp");
        let io = |e: std::io::Error| ResultsError::Io {
            path: name.clone(),
            source: e,
        };
        let file = std::fs::File::create(&tmp).map_err(io)?;
        let mut w = ArrowWriter::try_new(file, schema, Some(props)).map_err(|e| fmt(&e))?;
        w.write(&batch).map_err(|e| fmt(&e))?;
        w.close().map_err(|e| fmt(&e))?;
        std::fs::rename(&tmp, path).map_err(io)?;
        Ok(())
    }
}
