//! What can go wrong in a diagnosis: the measured dataset ([`DatasetError`], naming the
//! file and the field) and the diagnosis itself ([`DiagnoseError`]). Both print the
//! messages the command line shows after `error: `.
use std::path::PathBuf;

use crate::post::{AnalysisError, ReportError};

/// A measured dataset (or a run directory read as one) that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The path is not a folder.
    #[error(
        "dataset {}: not a directory (expected dataset.ron or a run directory)",
        .0.display()
    )]
    NotADirectory(PathBuf),
    /// The folder has neither `dataset.ron` nor `history.csv`.
    #[error("dataset {}: has neither dataset.ron nor history.csv", .0.display())]
    Empty(PathBuf),
    /// A file cannot be read.
    #[error("{}: {message}", path.display())]
    Read { path: PathBuf, message: String },
    /// `dataset.ron` (or `scene.ron`, `summary.json`…) is not valid at `line:column`.
    #[error("{origin}:{line}:{column}: {message}")]
    Syntax {
        origin: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// A field of `dataset.ron` or a column of `history.csv` has a value it cannot have;
    /// `origin` names the file (and the test or line), `message` the field and the rule.
    #[error("{origin}: {message}")]
    Field { origin: String, message: String },
    /// `tracks.csv` or `history.csv` cannot be read as a table.
    #[error(transparent)]
    Table(#[from] AnalysisError),
    /// The scene of a run directory read as a dataset (the scene layer's message).
    #[error("{0}")]
    Scene(String),
}

impl DatasetError {
    /// A [`DatasetError::Field`] of `origin`.
    pub fn field(origin: impl Into<String>, message: impl Into<String>) -> Self {
        DatasetError::Field {
            origin: origin.into(),
            message: message.into(),
        }
    }
}

/// Why a diagnosis stopped.
#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    /// The measured dataset cannot be used.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// The model scene cannot be loaded or fails validation (the scene layer's messages).
    #[error("{0}")]
    Scene(String),
    /// The model scene's protocol is not a biaxial test.
    #[error("{}: diagnose needs a Biaxial protocol in the model scene", .0.display())]
    NotBiaxial(PathBuf),
    /// The output folder cannot be created.
    #[error("cannot create {}: {message}", path.display())]
    CreateDir { path: PathBuf, message: String },
    /// Neither the tests nor the dataset give an observable.
    #[error("dataset {}: no observable to compare", .0.display())]
    NoObservable(PathBuf),
    /// A calibration test index past the dataset's tests.
    #[error("calibration test {index} out of range ({tests} tests)")]
    CalibrationTest { index: usize, tests: usize },
    /// A candidate name no registered extension has.
    #[error("unknown extension `{name}`; known extensions: {}", known.join(", "))]
    UnknownCandidate { name: String, known: Vec<String> },
    /// An extension given the wrong number of parameter values.
    #[error("extension `{name}` takes {expected} parameters, got {got}")]
    ParameterCount {
        name: String,
        expected: usize,
        got: usize,
    },
    /// An extension that cannot transform the model scene.
    #[error("extension `{name}`: {message}")]
    Extension { name: String, message: String },
    /// A model run that cannot be built, written or read back.
    #[error("{0}")]
    Run(String),
    /// A model run stopped before the end of its protocol.
    #[error("run {} did not finish: {stop}", dir.display())]
    Unfinished { dir: PathBuf, stop: String },
    /// A calibration where no evaluation was made.
    #[error("calibration: no evaluation")]
    NoEvaluation,
    /// A calibration where every evaluation failed without an error of its own.
    #[error("calibration: every run failed")]
    EveryRunFailed,
    /// `diagnosis.json` cannot be encoded.
    #[error("diagnosis.json: {0}")]
    Json(String),
    /// The plots, `diagnosis.json` or `report.html` cannot be written.
    #[error(transparent)]
    Report(#[from] ReportError),
}

impl From<AnalysisError> for DiagnoseError {
    fn from(e: AnalysisError) -> Self {
        DiagnoseError::Report(e.into())
    }
}

impl From<DatasetError> for String {
    fn from(e: DatasetError) -> Self {
        e.to_string()
    }
}

impl From<DiagnoseError> for String {
    fn from(e: DiagnoseError) -> Self {
        e.to_string()
    }
}
