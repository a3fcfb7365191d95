//! Writing results to Parquet (arrow + parquet crates, zstd).
//!
//! A table is written to a temporary name in the destination directory and renamed when
//! complete, so a reader never sees a partial file under the final name.

pub mod dataset;

use arrow::array::{
    ArrayRef, BooleanArray, Float64Array, Float64Builder, ListArray, ListBuilder, StringArray,
    StringBuilder, UInt64Array,
};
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
    /// A list of UTF-8 strings per row (Arrow List<Utf8>, never null; empty for none).
    StrList(Vec<Vec<String>>),
    /// A list of 64-bit floats per row (Arrow List<Float64>, never null; empty for none).
    F64List(Vec<Vec<f64>>),
}

impl Column {
    fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Str(v) => v.len(),
            Column::OptStr(v) => v.len(),
            Column::StrList(v) => v.len(),
            Column::F64List(v) => v.len(),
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

    /// Append a column of string lists.
    pub fn str_list(&mut self, name: &str, values: Vec<Vec<String>>) -> &mut Self {
        self.columns
            .push((name.to_string(), Column::StrList(values)));
        self
    }

    /// Append a column of float lists.
    pub fn f64_list(&mut self, name: &str, values: Vec<Vec<f64>>) -> &mut Self {
        self.columns
            .push((name.to_string(), Column::F64List(values)));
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
                    Column::StrList(_) => list_type(DataType::Utf8),
                    Column::F64List(_) => list_type(DataType::Float64),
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
                    Column::StrList(v) => {
                        let mut b = ListBuilder::new(StringBuilder::new())
                            .with_field(Arc::new(list_item(DataType::Utf8)));
                        for row in v {
                            row.iter().for_each(|x| b.values().append_value(x));
                            b.append(true);
                        }
                        Arc::new(b.finish())
                    }
                    Column::F64List(v) => {
                        let mut b = ListBuilder::new(Float64Builder::new())
                            .with_field(Arc::new(list_item(DataType::Float64)));
                        for row in v {
                            b.values().append_slice(row);
                            b.append(true);
                        }
                        Arc::new(b.finish())
                    }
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

/// The item field of this module's list columns: "item", never null (the name pyarrow and
/// polars give a list's items).
fn list_item(item: DataType) -> Field {
    Field::new("item", item, false)
}

/// Arrow List of `item`.
fn list_type(item: DataType) -> DataType {
    DataType::List(Arc::new(list_item(item)))
}

/// Floats equal as stored: bit for bit, with any NaN equal to any NaN.
fn same_f64(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// One stored value of a table row.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A float.
    F64(f64),
    /// An unsigned integer.
    U64(u64),
    /// A boolean.
    Bool(bool),
    /// A string (None for null).
    Str(Option<String>),
    /// A list of strings.
    StrList(Vec<String>),
    /// A list of floats.
    F64List(Vec<f64>),
}

impl Value {
    /// Equal as stored: floats bit for bit, with any NaN equal to any NaN.
    pub fn same(&self, other: &Value) -> bool {
        match (self, other) {
            (Value::F64(a), Value::F64(b)) => same_f64(*a, *b),
            (Value::F64List(a), Value::F64List(b)) => {
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same_f64(*x, *y))
            }
            _ => self == other,
        }
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            // Shortest representation that round-trips, so a one-ulp difference shows.
            Value::F64(v) => write!(f, "{v:?}"),
            Value::U64(v) => write!(f, "{v}"),
            Value::Bool(v) => write!(f, "{v}"),
            Value::Str(Some(v)) => write!(f, "{v}"),
            Value::Str(None) => write!(f, "null"),
            Value::StrList(v) => write!(f, "[{}]", v.join(", ")),
            Value::F64List(v) => {
                let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
                write!(f, "[{}]", items.join(", "))
            }
        }
    }
}

/// A column whose values differ between two rows ([`compare_rows`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    /// Column.
    pub column: String,
    /// The first row's value (None: it has no such column).
    pub stored: Option<Value>,
    /// The second row's value (None: it has no such column).
    pub replayed: Option<Value>,
}

/// Compare two rows column by column (every column of either), skipping `ignore`.
pub fn compare_rows(
    stored: &[(String, Value)],
    replayed: &[(String, Value)],
    ignore: &[&str],
) -> Vec<Mismatch> {
    let find = |row: &[(String, Value)], name: &str| {
        row.iter().find(|(n, _)| n == name).map(|(_, c)| c.clone())
    };
    let mut names: Vec<&str> = stored.iter().map(|(n, _)| n.as_str()).collect();
    for (n, _) in replayed {
        if !names.contains(&n.as_str()) {
            names.push(n);
        }
    }
    names
        .into_iter()
        .filter(|n| !ignore.contains(n))
        .filter_map(|n| {
            let (s, r) = (find(stored, n), find(replayed, n));
            let same = matches!((&s, &r), (Some(a), Some(b)) if a.same(b));
            (!same).then(|| Mismatch {
                column: n.to_string(),
                stored: s,
                replayed: r,
            })
        })
        .collect()
}

impl Table {
    /// An unsigned integer column by name.
    pub fn u64_column(&self, name: &str) -> Option<&[u64]> {
        self.columns.iter().find_map(|(n, c)| match c {
            Column::U64(v) if n == name => Some(v.as_slice()),
            _ => None,
        })
    }

    /// Row `i`, every column by name (None past the end).
    pub fn row(&self, i: usize) -> Option<Vec<(String, Value)>> {
        if i >= self.rows() {
            return None;
        }
        Some(
            self.columns
                .iter()
                .map(|(n, c)| {
                    let v = match c {
                        Column::F64(v) => Value::F64(v[i]),
                        Column::U64(v) => Value::U64(v[i]),
                        Column::Bool(v) => Value::Bool(v[i]),
                        Column::Str(v) => Value::Str(Some(v[i].clone())),
                        Column::OptStr(v) => Value::Str(v[i].clone()),
                        Column::StrList(v) => Value::StrList(v[i].clone()),
                        Column::F64List(v) => Value::F64List(v[i].clone()),
                    };
                    (n.clone(), v)
                })
                .collect(),
        )
    }

    /// Read a Parquet file of the types this module writes (f64, u64, bool, strings; a
    /// nullable string column as [`Column::OptStr`]).
    pub fn read_parquet(path: &Path) -> Result<Table, ResultsError> {
        use arrow::array::Array;
        use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
        let name = path.display().to_string();
        let fmt = |e: &dyn std::fmt::Display| ResultsError::Format {
            path: name.clone(),
            message: e.to_string(),
        };
        let file = std::fs::File::open(path).map_err(|e| ResultsError::Io {
            path: name.clone(),
            source: e,
        })?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| fmt(&e))?;
        let schema = builder.schema().clone();
        let mut t = Table::default();
        for f in schema.fields() {
            let empty = match f.data_type() {
                DataType::Float64 => Column::F64(Vec::new()),
                DataType::UInt64 => Column::U64(Vec::new()),
                DataType::Boolean => Column::Bool(Vec::new()),
                DataType::Utf8 if f.is_nullable() => Column::OptStr(Vec::new()),
                DataType::Utf8 => Column::Str(Vec::new()),
                DataType::List(item) if item.data_type() == &DataType::Utf8 => {
                    Column::StrList(Vec::new())
                }
                DataType::List(item) if item.data_type() == &DataType::Float64 => {
                    Column::F64List(Vec::new())
                }
                other => return Err(fmt(&format!("column {}: unread type {other}", f.name()))),
            };
            t.columns.push((f.name().clone(), empty));
        }
        for batch in builder.build().map_err(|e| fmt(&e))? {
            let batch = batch.map_err(|e| fmt(&e))?;
            for (k, (n, col)) in t.columns.iter_mut().enumerate() {
                let a = batch.column(k).as_any();
                let bad = || fmt(&format!("column {n}: not of its schema type"));
                match col {
                    Column::F64(v) => v.extend(
                        a.downcast_ref::<Float64Array>()
                            .ok_or_else(bad)?
                            .values()
                            .iter(),
                    ),
                    Column::U64(v) => v.extend(
                        a.downcast_ref::<UInt64Array>()
                            .ok_or_else(bad)?
                            .values()
                            .iter(),
                    ),
                    Column::Bool(v) => {
                        let b = a.downcast_ref::<BooleanArray>().ok_or_else(bad)?;
                        v.extend((0..b.len()).map(|i| b.value(i)));
                    }
                    Column::Str(v) => {
                        let s = a.downcast_ref::<StringArray>().ok_or_else(bad)?;
                        v.extend((0..s.len()).map(|i| s.value(i).to_string()));
                    }
                    Column::OptStr(v) => {
                        let s = a.downcast_ref::<StringArray>().ok_or_else(bad)?;
                        v.extend(
                            (0..s.len()).map(|i| (!s.is_null(i)).then(|| s.value(i).to_string())),
                        );
                    }
                    Column::StrList(v) => {
                        let l = a.downcast_ref::<ListArray>().ok_or_else(bad)?;
                        for i in 0..l.len() {
                            let item = l.value(i);
                            let s = item
                                .as_any()
                                .downcast_ref::<StringArray>()
                                .ok_or_else(bad)?;
                            v.push((0..s.len()).map(|j| s.value(j).to_string()).collect());
                        }
                    }
                    Column::F64List(v) => {
                        let l = a.downcast_ref::<ListArray>().ok_or_else(bad)?;
                        for i in 0..l.len() {
                            let item = l.value(i);
                            let x = item
                                .as_any()
                                .downcast_ref::<Float64Array>()
                                .ok_or_else(bad)?;
                            v.push(x.values().to_vec());
                        }
                    }
                }
            }
        }
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_reads_back_as_written_and_rows_compare_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("reentry-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut t = Table::default();
        t.u64("id", vec![3, 4])
            .f64("x", vec![f64::NAN, -0.0])
            .bool("ok", vec![true, false])
            .str("s", vec!["a".into(), "b".into()])
            .opt_str("o", vec![None, Some("c".into())]);
        let p = dir.join("t.parquet");
        t.write_parquet(&p, &[("k", "v".into())]).unwrap();
        let back = Table::read_parquet(&p).unwrap();
        assert_eq!(back.rows(), 2);
        assert_eq!(back.u64_column("id"), Some(&[3u64, 4][..]));
        let (a, b) = (t.row(0).unwrap(), back.row(0).unwrap());
        assert!(compare_rows(&a, &b, &[]).is_empty(), "NaN equals NaN");
        assert_eq!(b[4].1, Value::Str(None));
        // -0.0 and 0.0 differ bit for bit; a missing column is a mismatch too.
        let mut c = back.row(1).unwrap();
        c[1].1 = Value::F64(0.0);
        c.pop();
        let m = compare_rows(&t.row(1).unwrap(), &c, &["s"]);
        assert_eq!(
            m.iter().map(|m| m.column.as_str()).collect::<Vec<_>>(),
            ["x", "o"]
        );
        assert!(m[1].replayed.is_none());
        assert!(t.row(2).is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
