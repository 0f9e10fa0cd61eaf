//! `history.csv`: macroscopic curves, read column by column; any column may be missing.
//! [`load_history_as`] also reads other codes' histories (aliases, units, derived columns).
use super::table::{Quantity, Table, Units, split_header};
use std::collections::BTreeMap;
use std::path::Path;

use crate::post::AnalysisError;

/// The numeric columns of a history file (non-numeric cells read as NaN) and the `phase` column.
#[derive(Clone, Debug, Default)]
pub struct History {
    /// Column names in file order.
    pub columns: Vec<String>,
    /// Numeric values per column (NaN where a cell is empty or not a number); with
    /// [`load_history_as`] also under grainbox's names, in grainbox's units.
    pub numeric: BTreeMap<String, Vec<f64>>,
    /// The `phase` column, when present.
    pub phase: Option<Vec<String>>,
    /// Number of rows.
    pub rows: usize,
    /// Line of each row in the file (1-based, the header is line 1 unless comments precede it).
    pub lines: Vec<u64>,
    /// Fields (0-based) a column under grainbox's name was read or derived from.
    pub sources: BTreeMap<String, Vec<usize>>,
    /// Text of the non-empty cells that are not numbers, by (field, row).
    pub unparsed: BTreeMap<(usize, usize), String>,
}

/// The `history.csv` columns grainbox reads, what they hold and the names they are also
/// found by (normalised headers, see [`split_header`]), in order of preference.
pub const HISTORY_ALIASES: &[(&str, Quantity, &[&str])] = &[
    (
        "deviatoric_strain",
        Quantity::Strain,
        &[
            "eps_s",
            "epsilon_s",
            "es",
            "eps_d",
            "epsilon_d",
            "shear_strain",
        ],
    ),
    (
        "volumetric_strain",
        Quantity::Strain,
        &[
            "eps_v",
            "epsilon_v",
            "ev",
            "eps_n",
            "epsilon_n",
            "vol_strain",
        ],
    ),
    (
        "axial_strain",
        Quantity::Strain,
        &[
            "eps1",
            "eps_1",
            "epsilon1",
            "epsilon_1",
            "e1",
            "eps_a",
            "eps_axial",
        ],
    ),
    (
        "lateral_strain",
        Quantity::Strain,
        &[
            "eps3",
            "eps_3",
            "epsilon3",
            "epsilon_3",
            "e3",
            "eps_r",
            "eps_lateral",
            "radial_strain",
        ],
    ),
    (
        "sigma1",
        Quantity::Stress,
        &["sigma_1", "s1", "sig1", "sig_1", "sigma_a", "axial_stress"],
    ),
    (
        "sigma3",
        Quantity::Stress,
        &[
            "sigma_3",
            "s3",
            "sig3",
            "sig_3",
            "sigma_r",
            "lateral_stress",
            "radial_stress",
            "confining_stress",
        ],
    ),
    (
        "deviator_stress",
        Quantity::Stress,
        &["q", "deviatoric_stress"],
    ),
    (
        "stress_ratio",
        Quantity::Number,
        &[
            "sigma1/sigma3",
            "s1/s3",
            "sig1/sig3",
            "sigma_ratio",
            "principal_stress_ratio",
        ],
    ),
    (
        "coordination",
        Quantity::Number,
        &["z", "coordination_number", "cn", "mean_coordination"],
    ),
];

/// Names the phase column is also found by.
pub const PHASE_ALIASES: &[&str] = &["phase", "stage", "test_phase", "state"];

/// Largest rise of εs above its first value still read as "not yet sheared" when a history
/// has no shear phase (see [`History::shear_rows`]).
pub const SHEAR_START_STRAIN: f64 = 1e-6;

/// Load `history.csv`. Never fails on missing columns; fails only when the file cannot be read
/// or is not CSV (message names file and line).
pub fn load_history(path: &Path) -> Result<History, AnalysisError> {
    let t = Table::read(path)?;
    Ok(from_table(&t, t.col("phase")))
}

/// The columns of `t` as read (`phase` = the phase column's index).
fn from_table(t: &Table, phase: Option<usize>) -> History {
    let mut h = History {
        columns: t.headers.clone(),
        rows: t.rows.len(),
        lines: t.rows.iter().map(|r| r.0).collect(),
        ..History::default()
    };
    for (c, name) in t.headers.iter().enumerate() {
        if Some(c) == phase {
            h.phase = Some(
                (0..t.rows.len())
                    .map(|r| t.cell(r, c).to_string())
                    .collect(),
            );
            continue;
        }
        let mut v = Vec::with_capacity(t.rows.len());
        for r in 0..t.rows.len() {
            let s = t.cell(r, c);
            v.push(s.parse::<f64>().unwrap_or_else(|_| {
                if !s.is_empty() {
                    h.unparsed.insert((c, r), s.to_string());
                }
                f64::NAN
            }));
        }
        h.numeric.insert(name.clone(), v);
    }
    h
}

/// Load a `history.csv` written by grainbox or by another code: every column as
/// [`load_history`] reads it, and the columns of [`HISTORY_ALIASES`] under grainbox's names
/// in grainbox's units (Pa, fraction): found by name or alias in any order, converted by the
/// unit of their header or else by `units`. Derived when missing: `deviatoric_strain` =
/// ε1 − ε3 and `volumetric_strain` = ε1 + ε3 from `axial_strain` and `lateral_strain`;
/// `sigma1` = q + σ3 from `deviator_stress`. The phase column is `phase` or one of
/// [`PHASE_ALIASES`]. A header unit that is not of its column's quantity is an error.
pub fn load_history_as(path: &Path, units: &Units) -> Result<History, AnalysisError> {
    let t = Table::read(path)?;
    let phase = t.col("phase").or_else(|| {
        t.headers
            .iter()
            .position(|h| PHASE_ALIASES.contains(&split_header(h).0.as_str()))
    });
    let mut h = from_table(&t, phase);
    for (name, q, aliases) in HISTORY_ALIASES {
        let Some(f) = t.find(name, aliases) else {
            continue;
        };
        if Some(f.index) == phase {
            continue;
        }
        let k = t.factor(&f, *q, units)?;
        let Some(raw) = h.numeric.get(&t.headers[f.index]) else {
            continue;
        };
        let v = if k == 1.0 {
            raw.clone()
        } else {
            raw.iter().map(|x| x * k).collect()
        };
        h.numeric.insert(name.to_string(), v);
        h.sources.insert(name.to_string(), vec![f.index]);
    }
    h.derive("deviatoric_strain", "axial_strain", "lateral_strain", -1.0);
    h.derive("volumetric_strain", "axial_strain", "lateral_strain", 1.0);
    h.derive("sigma1", "deviator_stress", "sigma3", 1.0);
    Ok(h)
}

impl History {
    /// A numeric column, if present.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.numeric.get(name).map(Vec::as_slice)
    }

    /// `name` = `a` + `sign`·`b` row by row when `name` is missing and `a`, `b` are present.
    fn derive(&mut self, name: &str, a: &str, b: &str, sign: f64) {
        if self.numeric.contains_key(name) {
            return;
        }
        let (Some(x), Some(y)) = (self.col(a), self.col(b)) else {
            return;
        };
        let v = x.iter().zip(y).map(|(p, q)| p + sign * q).collect();
        let src = [a, b]
            .iter()
            .flat_map(|c| self.sources.get(*c).cloned().unwrap_or_default())
            .collect();
        self.numeric.insert(name.to_string(), v);
        self.sources.insert(name.to_string(), src);
    }

    /// Field (0-based) of the column `name` holds, or of the one it was derived from whose
    /// cell at `row` is not a finite number.
    pub fn field_of(&self, name: &str, row: usize) -> Option<usize> {
        match self.sources.get(name) {
            Some(src) => src
                .iter()
                .copied()
                .find(|&f| {
                    self.numeric
                        .get(&self.columns[f])
                        .is_some_and(|c| !c[row].is_finite())
                })
                .or_else(|| src.first().copied()),
            None => self.columns.iter().position(|c| c == name),
        }
    }

    /// Line in the file of row `row` (row + 2 when the lines are not known).
    pub fn line(&self, row: usize) -> u64 {
        self.lines.get(row).copied().unwrap_or(row as u64 + 2)
    }

    /// Rows of the shear phase: those whose phase contains "shear" when a `phase` column has any
    /// such row; otherwise (no phase column, or none saying shear) the rows from the last one
    /// before `deviatoric_strain` first rises more than [`SHEAR_START_STRAIN`] above its first
    /// value (a consolidation at constant εs is left out, its last row kept as the origin);
    /// every row when there is no such column or no rise.
    pub fn shear_rows(&self) -> Vec<usize> {
        if let Some(p) = &self.phase {
            let rows: Vec<usize> = (0..self.rows)
                .filter(|&r| p[r].to_ascii_lowercase().contains("shear"))
                .collect();
            if !rows.is_empty() {
                return rows;
            }
        }
        let start = self
            .col("deviatoric_strain")
            .and_then(|es| {
                let e0 = es.iter().copied().find(|v| v.is_finite())?;
                let k = es.iter().position(|v| *v > e0 + SHEAR_START_STRAIN)?;
                Some(k.saturating_sub(1))
            })
            .unwrap_or(0);
        (start..self.rows).collect()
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
