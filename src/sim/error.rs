//! The errors of making, resuming and writing out a simulation.
use std::path::PathBuf;

use crate::registry::RegistryError;
use crate::scene::{SceneError, ValidationErrors};
use crate::setup::SetupError;

/// Why a simulation cannot be made, resumed or written out.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scene cannot be read, parsed or overridden, or names a stage
    /// that does not exist.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The scene's every problem.
    #[error(transparent)]
    Invalid(#[from] ValidationErrors),
    /// The world cannot be built.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// An extra system of `systems` refused its parameters or stage.
    #[error(transparent)]
    Registry(#[from] RegistryError),
    /// A checkpoint cannot be read, decoded, captured or applied (its
    /// message).
    #[error("{0}")]
    Checkpoint(String),
    /// The checkpoint was written by another scene (or other settings).
    #[error(
        "the checkpoint was written by scene `{checkpoint_scene}` with other settings than this scene `{scene}` (scene hash differs)"
    )]
    OtherScene {
        checkpoint_scene: String,
        scene: String,
    },
    /// `dir` holds no `scene.ron`.
    #[error("cannot resume: {} has no scene.ron (not a run directory)", .dir.display())]
    NotARunDirectory { dir: PathBuf },
    /// The run directory's checkpoint cannot be read (its message).
    #[error("cannot resume: {0}")]
    NoCheckpoint(String),
    /// The checkpoint at `path` cannot be continued from.
    #[error("cannot resume from {}: {source}", .path.display())]
    Resume {
        path: PathBuf,
        source: Box<SimError>,
    },
    /// No run directory is attached.
    #[error("no run directory attached: nowhere to write a checkpoint")]
    NoRunDirectory,
    /// A folder cannot be created.
    #[error("cannot create {}: {source}", .path.display())]
    CreateDir {
        path: PathBuf,
        source: std::io::Error,
    },
    /// An output file (history, tracks, snapshot, summary) cannot be
    /// written (its message).
    #[error("{0}")]
    Output(String),
}

impl SimError {
    /// A checkpoint error from its message.
    pub(crate) fn checkpoint(e: impl std::fmt::Display) -> Self {
        SimError::Checkpoint(e.to_string())
    }

    /// An output error from its message.
    pub(crate) fn output(e: impl std::fmt::Display) -> Self {
        SimError::Output(e.to_string())
    }
}

impl From<SimError> for String {
    fn from(e: SimError) -> String {
        e.to_string()
    }
}
