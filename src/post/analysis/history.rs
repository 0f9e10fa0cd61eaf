//! `history.csv`: macroscopic curves, read column by column; any column may be missing.
use super::table::Table;
use std::collections::BTreeMap;
use std::path::Path;

use crate::post::AnalysisError;

/// The numeric columns of a history file (non-numeric cells read as NaN) and the `phase` column.
#[derive(Clone, Debug, Default)]
pub struct History {
    /// Column names in file order.
    pub columns: Vec<String>,
    /// Numeric values per column (NaN where a cell is empty or not a number).
    pub numeric: BTreeMap<String, Vec<f64>>,
    /// The `phase` column, when present.
    pub phase: Option<Vec<String>>,
    /// Number of rows.
    pub rows: usize,
}

/// Load `history.csv`. Never fails on missing columns; fails only when the file cannot be read
/// or is not CSV (message names file and line).
pub fn load_history(path: &Path) -> Result<History, AnalysisError> {
    let t = Table::read(path)?;
    let mut h = History {
        columns: t.headers.clone(),
        rows: t.rows.len(),
        ..History::default()
    };
    for (c, name) in t.headers.iter().enumerate() {
        if name == "phase" {
            h.phase = Some(
                (0..t.rows.len())
                    .map(|r| t.cell(r, c).to_string())
                    .collect(),
            );
            continue;
        }
        let v = (0..t.rows.len())
            .map(|r| t.cell(r, c).parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        h.numeric.insert(name.clone(), v);
    }
    Ok(h)
}

impl History {
    /// A numeric column, if present.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.numeric.get(name).map(Vec::as_slice)
    }

    /// Rows of the shear phase: those whose phase contains "shear" when a `phase` column has any
    /// such row; otherwise every row (a measured dataset may have no phase column).
    pub fn shear_rows(&self) -> Vec<usize> {
        if let Some(p) = &self.phase {
            let rows: Vec<usize> = (0..self.rows)
                .filter(|&r| p[r].to_ascii_lowercase().contains("shear"))
                .collect();
            if !rows.is_empty() {
                return rows;
            }
        }
        (0..self.rows).collect()
    }

    /// The stress ratio σ1/σ3 per row: the `stress_ratio` column, or sigma1/sigma3 if absent.
    pub fn stress_ratio(&self) -> Option<Vec<f64>> {
        if let Some(c) = self.col("stress_ratio")
            && c.iter().any(|v| v.is_finite())
        {
            return Some(c.to_vec());
        }
        let (s1, s3) = (self.col("sigma1")?, self.col("sigma3")?);
        Some(
            s1.iter()
                .zip(s3)
                .map(|(a, b)| if *b != 0.0 { a / b } else { f64::NAN })
                .collect(),
        )
    }

    /// Pairs (x, y) over the shear rows where both are finite; `y` may be a derived series.
    pub fn xy(&self, x: &str, y: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let xs = self.col(x)?;
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for r in self.shear_rows() {
            if r < xs.len() && r < y.len() && xs[r].is_finite() && y[r].is_finite() {
                a.push(xs[r]);
                b.push(y[r]);
            }
        }
        (!a.is_empty()).then_some((a, b))
    }

    /// Pairs (x, y) of two named columns over the shear rows.
    pub fn xy_cols(&self, x: &str, y: &str) -> Option<(Vec<f64>, Vec<f64>)> {
        let y = self.col(y)?.to_vec();
        self.xy(x, &y)
    }
}
