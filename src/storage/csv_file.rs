//! A CSV file read whole, for the stages and `pietra report` that work from CSVs.

use std::path::Path;

use crate::error::{Error, Result};

/// A CSV file read whole (header and rows as strings), for the stages and `pietra report` that
/// work from CSVs; every error names the file.
#[derive(Debug, Clone)]
pub struct CsvFile {
    /// Where it was read from.
    pub path: std::path::PathBuf,
    /// Column names.
    pub header: Vec<String>,
    /// Rows, as read.
    pub rows: Vec<Vec<String>>,
}

impl CsvFile {
    /// Reads `path`; a missing or malformed file is bad input naming it.
    pub fn read(path: &Path) -> Result<CsvFile> {
        let mut r = csv::Reader::from_path(path)
            .map_err(|e| Error::bad_input(path, format!("cannot read: {e}")))?;
        let header = r
            .headers()
            .map_err(|e| Error::bad_input(path, e.to_string()))?
            .iter()
            .map(String::from)
            .collect();
        let mut rows = Vec::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| Error::bad_input(path, e.to_string()))?;
            rows.push(rec.iter().map(String::from).collect());
        }
        Ok(CsvFile {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    /// The index of column `name`.
    pub fn col(&self, name: &str) -> Result<usize> {
        self.header
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| Error::bad_input(&self.path, format!("column '{name}' is missing")))
    }

    /// `v` (a cell of this file) as a number.
    pub fn num(&self, v: &str) -> Result<f64> {
        v.parse()
            .map_err(|_| Error::bad_input(&self.path, format!("'{v}' is not a number")))
    }
}
