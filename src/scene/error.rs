//! The errors of reading, overriding and validating a scene. Each carries
//! what its message names (file and `line:column`, field path, the unknown
//! name and the known ones, the value and its bound) so that a caller can
//! match on it; `Display` is the message a user sees.
use std::fmt;
use std::path::PathBuf;

pub use crate::registry::{NameKind, RegistryError};

/// What is wrong with a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file could not be read.
    #[error("cannot read scene {}: {source}", .path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// RON syntax, or a field the schema does not have, at `line:column`
    /// (1-based) of `origin` (the file name).
    #[error("{origin}:{line}:{column}: {error}")]
    Syntax {
        origin: String,
        line: usize,
        column: usize,
        error: ron::Error,
    },
    /// A name not defined: `known` lists those that are.
    #[error("{field}: unknown {} `{name}`; known {}: {}", .kind.noun(), .kind.plural(), .known.join(", "))]
    UnknownName {
        field: String,
        kind: NameKind,
        name: String,
        known: Vec<String>,
    },
    /// A number outside its bound.
    #[error("{field}: must {bound}, got {value}")]
    OutOfRange {
        field: String,
        value: f64,
        bound: Bound,
    },
    /// A name given twice.
    #[error("{field}: `{name}` is defined twice")]
    Duplicate { field: String, name: String },
    /// A shape that cannot be made.
    #[error("{field}: {source}")]
    Shape { field: String, source: ShapeError },
    /// Any other problem of a field (`message` says which).
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
    /// A `--set` override that cannot be applied. `path` is the assignment's
    /// field path (the whole assignment when it has no `=`); `at`, the part
    /// of the path where it failed.
    #[error("--set `{path}`: {problem}{}", .at.as_ref().map(|a| format!(" (at `{a}`)")).unwrap_or_default())]
    Override {
        path: String,
        at: Option<String>,
        problem: OverrideProblem,
    },
}

impl SceneError {
    /// [`SceneError::Invalid`] of `field`.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        SceneError::Invalid {
            field: field.into(),
            message: message.into(),
        }
    }

    /// [`SceneError::OutOfRange`] of `field`.
    pub fn out_of_range(field: impl Into<String>, value: f64, bound: Bound) -> Self {
        SceneError::OutOfRange {
            field: field.into(),
            value,
            bound,
        }
    }

    /// The field path the error names, if it names one.
    pub fn field(&self) -> Option<&str> {
        match self {
            SceneError::UnknownName { field, .. }
            | SceneError::OutOfRange { field, .. }
            | SceneError::Duplicate { field, .. }
            | SceneError::Shape { field, .. }
            | SceneError::Invalid { field, .. } => Some(field),
            SceneError::Override { path, .. } => Some(path),
            SceneError::Read { .. } | SceneError::Syntax { .. } => None,
        }
    }
}

/// The bound a number must keep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// `> x`
    Above(f64),
    /// `≥ x`
    AtLeast(f64),
    /// Between `lo` and `hi`, each end in or out.
    Interval {
        lo: f64,
        hi: f64,
        lo_closed: bool,
        hi_closed: bool,
    },
}

impl Bound {
    /// The open interval (lo, hi).
    pub fn open(lo: f64, hi: f64) -> Self {
        Bound::Interval {
            lo,
            hi,
            lo_closed: false,
            hi_closed: false,
        }
    }

    /// (lo, hi]
    pub fn open_closed(lo: f64, hi: f64) -> Self {
        Bound::Interval {
            lo,
            hi,
            lo_closed: false,
            hi_closed: true,
        }
    }

    /// [lo, hi)
    pub fn closed_open(lo: f64, hi: f64) -> Self {
        Bound::Interval {
            lo,
            hi,
            lo_closed: true,
            hi_closed: false,
        }
    }
}

/// As the rest of "must …": `be > 0`, `lie in (0, 1]`.
impl fmt::Display for Bound {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Bound::Above(x) => write!(f, "be > {x}"),
            Bound::AtLeast(x) => write!(f, "be ≥ {x}"),
            Bound::Interval {
                lo,
                hi,
                lo_closed,
                hi_closed,
            } => write!(
                f,
                "lie in {}{lo}, {hi}{}",
                if lo_closed { '[' } else { '(' },
                if hi_closed { ']' } else { ')' }
            ),
        }
    }
}

/// Why a shape spec gives no shape.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// `name` (`radius`, `inscribed_radius`) is not a positive number.
    #[error("{name} must be > 0, got {value}")]
    NotPositive { name: &'static str, value: f64 },
    /// The polygon cannot be built (its message).
    #[error("{0}")]
    Polygon(String),
}

/// Why a `--set` override cannot be applied.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OverrideProblem {
    /// No `=` in the assignment.
    #[error("expected path.to.field=value")]
    NoValue,
    #[error("empty field path")]
    EmptyPath,
    /// A `[` without its `]`, or text after a `]` that is not `.` or `[`.
    #[error("bad list index `{part}`: expected name[N]")]
    Brackets { part: String },
    /// The object at this point has no fields at all.
    #[error("no field `{name}`")]
    NoField { name: String },
    /// A list was reached and `part` is not a number.
    #[error("`{part}` is not a list index")]
    NotAnIndex { part: String },
    /// The list has `len` items.
    #[error("index {index} out of range (list has {len} items)")]
    IndexOutOfRange { index: usize, len: usize },
    /// `[N]` on a value that is not a list.
    #[error("not a list: cannot take item `[{part}]`")]
    NotAList { part: String },
    /// A number, text or `true`/`false` has no fields.
    #[error("cannot descend into a value with `{part}`")]
    NotAContainer { part: String },
    /// The scene with the new value does not fit the schema (serde's
    /// message: unknown field, wrong type).
    #[error("{0}")]
    Rejected(String),
}

/// Every problem [`super::validate::validate`] found, in the order found.
#[derive(Debug, thiserror::Error)]
pub struct ValidationErrors(pub Vec<SceneError>);

/// One problem a line.
impl fmt::Display for ValidationErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.join("\n"))
    }
}

impl ValidationErrors {
    /// The problems.
    pub fn errors(&self) -> &[SceneError] {
        &self.0
    }

    /// The messages joined by `sep`.
    pub fn join(&self, sep: &str) -> String {
        let lines: Vec<String> = self.0.iter().map(ToString::to_string).collect();
        lines.join(sep)
    }
}

impl IntoIterator for ValidationErrors {
    type Item = SceneError;
    type IntoIter = std::vec::IntoIter<SceneError>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.into_iter()
    }
}

impl From<SceneError> for String {
    fn from(e: SceneError) -> String {
        e.to_string()
    }
}

impl From<ValidationErrors> for String {
    fn from(e: ValidationErrors) -> String {
        e.to_string()
    }
}

impl From<ShapeError> for String {
    fn from(e: ShapeError) -> String {
        e.to_string()
    }
}
