//! A small CSV table builder: rows of already formatted strings, written atomically.

use std::path::Path;

use crate::error::{Error, Result};
use crate::storage::write_atomic;

/// A CSV table with a header.
#[derive(Debug, Clone, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column names.
    pub fn new(header: &[&str]) -> Table {
        Table {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row; it must have one value per column.
    pub fn row(&mut self, values: Vec<String>) {
        assert_eq!(values.len(), self.header.len(), "row width");
        self.rows.push(values);
    }

    /// The rows.
    pub fn rows(&self) -> &[Vec<String>] {
        &self.rows
    }

    /// CSV bytes.
    pub fn to_csv(&self) -> Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.header)
            .map_err(|e| Error::Internal(e.to_string()))?;
        for r in &self.rows {
            w.write_record(r)
                .map_err(|e| Error::Internal(e.to_string()))?;
        }
        w.into_inner().map_err(|e| Error::Internal(e.to_string()))
    }

    /// Writes the table atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.to_csv()?)
    }
}

/// Fixed-precision formatting so that CSVs are byte-identical across runs.
pub fn f(v: f64, digits: usize) -> String {
    if v.is_nan() {
        "nan".to_string()
    } else {
        format!("{v:.digits$}")
    }
}
