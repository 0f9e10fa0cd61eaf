//! A CSV table with a header row and error messages that name the file, line and column.
use std::path::{Path, PathBuf};

use crate::post::AnalysisError;

/// A whole CSV file held as string records, with its header.
pub struct Table {
    /// The file it was read from (for messages).
    pub path: PathBuf,
    /// Column names, trimmed.
    pub headers: Vec<String>,
    /// Data rows with the 1-based line number of each in the file.
    pub rows: Vec<(u64, csv::StringRecord)>,
}

impl Table {
    /// Read a CSV file with a header row. Rows may have fewer fields than the header (missing
    /// trailing cells read as empty).
    pub fn read(path: &Path) -> Result<Table, AnalysisError> {
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_path(path)
            .map_err(|e| AnalysisError::io(path, e))?;
        let headers = rdr
            .headers()
            .map_err(|e| AnalysisError::Csv {
                path: path.to_path_buf(),
                line: 1,
                message: format!("cannot read header: {e}"),
            })?
            .iter()
            .map(|h| h.trim().to_string())
            .collect::<Vec<_>>();
        if headers.iter().all(|h| h.is_empty()) {
            return Err(AnalysisError::Csv {
                path: path.to_path_buf(),
                line: 1,
                message: "empty header row".into(),
            });
        }
        let mut rows = Vec::new();
        for rec in rdr.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map(|p| p.line()).unwrap_or(0);
                AnalysisError::Csv {
                    path: path.to_path_buf(),
                    line,
                    message: e.to_string(),
                }
            })?;
            let line = rec.position().map(|p| p.line()).unwrap_or(0);
            rows.push((line, rec));
        }
        Ok(Table {
            path: path.to_path_buf(),
            headers,
            rows,
        })
    }

    /// Index of a column by (case-sensitive) name.
    pub fn col(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h == name)
    }

    /// Index of a column that must exist.
    pub fn require(&self, name: &str) -> Result<usize, AnalysisError> {
        self.col(name).ok_or_else(|| AnalysisError::MissingColumn {
            path: self.path.clone(),
            column: name.to_string(),
            columns: self.headers.clone(),
        })
    }

    /// Raw cell text (empty when the row is short).
    pub fn cell(&self, row: usize, col: usize) -> &str {
        self.rows[row].1.get(col).unwrap_or("")
    }

    /// Parse a cell as f64; empty cells and `nan` give NaN.
    pub fn f64(&self, row: usize, col: usize) -> Result<f64, AnalysisError> {
        let s = self.cell(row, col);
        if s.is_empty() {
            return Ok(f64::NAN);
        }
        s.parse::<f64>()
            .map_err(|_| self.bad(row, col, s, "a number"))
    }

    /// Parse a cell as a finite f64 (required data).
    pub fn finite(&self, row: usize, col: usize) -> Result<f64, AnalysisError> {
        let v = self.f64(row, col)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.bad(row, col, self.cell(row, col), "a finite number"))
        }
    }

    /// Parse a cell as an integer (also accepts `3.0`).
    pub fn int(&self, row: usize, col: usize) -> Result<i64, AnalysisError> {
        let s = self.cell(row, col);
        if let Ok(v) = s.parse::<i64>() {
            return Ok(v);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15 => Ok(v as i64),
            _ => Err(self.bad(row, col, s, "an integer")),
        }
    }

    fn bad(&self, row: usize, col: usize, s: &str, what: &'static str) -> AnalysisError {
        AnalysisError::BadCell {
            path: self.path.clone(),
            line: self.rows[row].0,
            field: col + 1,
            text: s.to_string(),
            expected: what,
            column: self
                .headers
                .get(col)
                .map(String::as_str)
                .unwrap_or("?")
                .to_string(),
        }
    }
}
