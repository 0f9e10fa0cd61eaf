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

/// What a column holds, for the units its header or the dataset may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Pa.
    Stress,
    /// Fraction.
    Strain,
    /// m (pixels accepted as they are: nothing computed depends on the length scale).
    Length,
    /// rad.
    Angle,
    /// A pure number (ratio, count, label): no unit.
    Number,
}

impl Quantity {
    /// The units accepted for this quantity, as a message lists them.
    pub fn accepted(self) -> &'static str {
        match self {
            Quantity::Stress => "a stress unit (Pa, kPa, MPa, GPa, psi)",
            Quantity::Strain => "a strain unit (fraction, %)",
            Quantity::Length => "a length unit (m, mm, cm, um, px)",
            Quantity::Angle => "an angle unit (rad, deg)",
            Quantity::Number => "a plain number (no unit)",
        }
    }

    /// Factor from `unit` (case-insensitive) to grainbox's unit of this quantity; None when
    /// `unit` is not one of it.
    pub fn factor(self, unit: &str) -> Option<f64> {
        let u = unit.trim().to_lowercase();
        let f = match (self, u.as_str()) {
            (Quantity::Stress, "pa" | "n/m2" | "n/m^2") => 1.0,
            (Quantity::Stress, "kpa") => 1e3,
            (Quantity::Stress, "mpa") => 1e6,
            (Quantity::Stress, "gpa") => 1e9,
            (Quantity::Stress, "psi") => 6894.757293168361,
            (Quantity::Strain, "" | "1" | "-" | "fraction") => 1.0,
            (Quantity::Strain, "%" | "pct" | "percent") => 0.01,
            (Quantity::Length, "m") => 1.0,
            (Quantity::Length, "mm") => 1e-3,
            (Quantity::Length, "cm") => 1e-2,
            (Quantity::Length, "um" | "µm" | "μm" | "micron") => 1e-6,
            (Quantity::Length, "px" | "pixel" | "pixels") => 1.0,
            (Quantity::Angle, "rad" | "radian" | "radians") => 1.0,
            (Quantity::Angle, "deg" | "degree" | "degrees" | "°") => std::f64::consts::PI / 180.0,
            (Quantity::Number, "" | "1" | "-") => 1.0,
            _ => return None,
        };
        Some(f)
    }
}

/// Factors to grainbox's units (Pa, fraction, rad) for the columns whose header names no
/// unit of its own (the dataset's `stress_unit`, `strain_unit`, `angle_unit`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    pub stress: f64,
    pub strain: f64,
    pub angle: f64,
}

impl Default for Units {
    fn default() -> Self {
        Units {
            stress: 1.0,
            strain: 1.0,
            angle: 1.0,
        }
    }
}

impl Units {
    /// The factor for a column of quantity `q` whose header names no unit.
    pub fn of(&self, q: Quantity) -> f64 {
        match q {
            Quantity::Stress => self.stress,
            Quantity::Strain => self.strain,
            Quantity::Angle => self.angle,
            Quantity::Length | Quantity::Number => 1.0,
        }
    }
}

/// Unit suffixes recognised after a last `_` of a header (`x_mm`, `sigma1_kpa`, `theta_deg`).
const SUFFIX_UNITS: &[&str] = &[
    "m", "mm", "cm", "um", "px", "pa", "kpa", "mpa", "gpa", "rad", "deg", "pct", "percent",
];

/// A header split into its normalised name and the unit it names, if any: lower case, Greek
/// σ ε θ φ spelled out (`sigma`, `eps`, `theta`, `phi`), every run of characters other than
/// letters, digits and `/` made one `_`; the unit is the text of a trailing `[…]` or `(…)`,
/// a trailing `%`, or a last `_` part among `m, mm, cm, um, px, pa, kpa, mpa, gpa, rad, deg,
/// pct, percent`. `"Sigma1 [kPa]"` → (`sigma1`, `kPa`); `"x_m"` → (`x`, `m`).
pub fn split_header(header: &str) -> (String, Option<String>) {
    let h = header.trim();
    let mut unit = None;
    let mut base = h;
    for (open, close) in [('[', ']'), ('(', ')')] {
        if h.ends_with(close)
            && let Some(i) = h.rfind(open)
        {
            unit = Some(h[i + 1..h.len() - close.len_utf8()].trim().to_string());
            base = h[..i].trim();
            break;
        }
    }
    if unit.is_none()
        && let Some(b) = base.strip_suffix('%')
    {
        unit = Some("%".to_string());
        base = b;
    }
    let mut name = String::new();
    for ch in base.to_lowercase().chars() {
        let spelled = match ch {
            'σ' | 'ς' => Some("sigma"),
            'ε' | 'ϵ' => Some("eps"),
            'θ' => Some("theta"),
            'φ' | 'ϕ' => Some("phi"),
            _ => None,
        };
        if let Some(s) = spelled {
            name.push_str(s);
        } else if ch.is_ascii_alphanumeric() || ch == '/' {
            name.push(ch);
        } else if !name.ends_with('_') {
            name.push('_');
        }
    }
    let mut name = name.trim_matches('_').to_string();
    if unit.is_none()
        && let Some(i) = name.rfind('_')
        && SUFFIX_UNITS.contains(&&name[i + 1..])
        && i > 0
    {
        unit = Some(name[i + 1..].to_string());
        name.truncate(i);
        name = name.trim_end_matches('_').to_string();
    }
    (name, unit)
}

/// A column found by [`Table::find`]: its index and the unit its header names, if any.
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    pub index: usize,
    pub unit: Option<String>,
}

impl Table {
    /// The column `name` (exactly, as grainbox writes it), else the first header whose
    /// normalised name ([`split_header`]) is `name` or one of `aliases`, in that order.
    pub fn find(&self, name: &str, aliases: &[&str]) -> Option<Found> {
        if let Some(index) = self.col(name) {
            return Some(Found { index, unit: None });
        }
        let split: Vec<(String, Option<String>)> =
            self.headers.iter().map(|h| split_header(h)).collect();
        std::iter::once(name)
            .chain(aliases.iter().copied())
            .find_map(|want| {
                split
                    .iter()
                    .position(|(n, _)| n == want)
                    .map(|index| Found {
                        index,
                        unit: split[index].1.clone(),
                    })
            })
    }

    /// The factor to grainbox's unit of found column `f` holding `q`: from the unit its header
    /// names, else `units`. A unit of another quantity is an error at line 1, that field.
    pub fn factor(&self, f: &Found, q: Quantity, units: &Units) -> Result<f64, AnalysisError> {
        match &f.unit {
            None => Ok(units.of(q)),
            Some(u) => q.factor(u).ok_or_else(|| AnalysisError::Invalid {
                path: self.path.clone(),
                line: 1,
                field: f.index + 1,
                message: format!(
                    "unit '{u}' of column '{}' is not {}",
                    self.headers[f.index],
                    q.accepted()
                ),
            }),
        }
    }

    /// Line number of data row `row` in the file.
    pub fn line(&self, row: usize) -> u64 {
        self.rows[row].0
    }

    /// An [`AnalysisError::Invalid`] at data row `row`, column `col`.
    pub fn invalid(&self, row: usize, col: usize, message: impl Into<String>) -> AnalysisError {
        AnalysisError::Invalid {
            path: self.path.clone(),
            line: self.rows[row].0,
            field: col + 1,
            message: message.into(),
        }
    }
}
