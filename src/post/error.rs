//! What can go wrong reading and writing run directories: [`AnalysisError`] for the files
//! and the analyses on them (file, line, column), [`ReportError`] for the report on top.
use std::path::PathBuf;

/// A file of a run directory that cannot be read or written, or data an analysis
/// cannot use. Messages name the file, the line and the column (field number).
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// A file or folder that cannot be opened, created, written or renamed.
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    /// A line of a CSV file that is not CSV (`line` 0 when unknown).
    #[error("{}:{line}: {message}", path.display())]
    Csv {
        path: PathBuf,
        line: u64,
        message: String,
    },
    /// A required column missing from the header.
    #[error("{}:1: missing column '{column}' (columns: {})", path.display(), columns.join(","))]
    MissingColumn {
        path: PathBuf,
        column: String,
        columns: Vec<String>,
    },
    /// A cell that cannot be read as what its column holds.
    #[error(
        "{}:{line}:{field}: cannot read '{text}' as {expected} (column '{column}')",
        path.display()
    )]
    BadCell {
        path: PathBuf,
        line: u64,
        /// 1-based field number.
        field: usize,
        text: String,
        expected: &'static str,
        column: String,
    },
    /// A cell or a header that reads but cannot be used (what was expected in `message`).
    #[error("{}:{line}:{field}: {message}", path.display())]
    Invalid {
        path: PathBuf,
        line: u64,
        /// 1-based field number.
        field: usize,
        message: String,
    },
    /// A negative particle id in `tracks.csv`.
    #[error("{}:{line}:{field}: negative particle id {id}", path.display())]
    NegativeId {
        path: PathBuf,
        line: u64,
        field: usize,
        id: i64,
    },
    /// A contact normal of zero length in `contacts.csv`.
    #[error("{}:{line}: zero contact normal", path.display())]
    ZeroNormal { path: PathBuf, line: u64 },
    /// A table with a header and no data row.
    #[error("{}: no data rows", path.display())]
    NoData { path: PathBuf },
    /// An analysis given no frame at all.
    #[error("analysis: no frame")]
    NoFrame,
    /// Too few frames, shared particles or points for a micro-strain or a shear band,
    /// or positions it cannot use (what and why in the message).
    #[error("{0}")]
    Frames(String),
    /// Arrays of a VTK file whose lengths or indices do not match the particles.
    #[error("vtk: {0}")]
    Vtk(String),
    /// A file written in a format that cannot encode the data.
    #[error("{name}: {message}")]
    Encode { name: String, message: String },
}

impl AnalysisError {
    /// An [`AnalysisError::Io`] on `path`.
    pub fn io(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        AnalysisError::Io {
            path: path.into(),
            message: message.to_string(),
        }
    }
}

/// Why a report (plots, `analysis.json`, `report.html`) was not written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The report's directory is not a folder.
    #[error("{}: not a directory", .0.display())]
    NotADirectory(PathBuf),
    /// A file of the directory that cannot be read, analysed or written.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// A JSON file that is not JSON, at `line:column`.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Json {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    /// A plot that cannot be drawn or written.
    #[error(transparent)]
    Plot(#[from] crate::post::plot::PlotError),
}

impl From<AnalysisError> for String {
    fn from(e: AnalysisError) -> Self {
        e.to_string()
    }
}

impl From<ReportError> for String {
    fn from(e: ReportError) -> Self {
        e.to_string()
    }
}
