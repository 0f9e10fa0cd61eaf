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
    /// A checkpoint cannot be read, decoded, captured, applied or written.
    #[error(transparent)]
    Checkpoint(#[from] crate::sim::checkpoint::CheckpointError),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::registry::NameKind;
    use crate::scene::LoadedScene;

    #[test]
    fn a_bad_scene_gives_a_matchable_sim_error() {
        let text = r#"(
    name: "t",
    materials: [(name: "grain", density: 2700.0)],
    interactions: [(materials: ("grain", "grain"), law: "linear", params: {"emod": 1e7})],
    particles: List([(pos: (0.5, 0.5), shape: Disk(radius: 0.1), material: "sand")]),
    walls: Box((width: 1.0, height: 1.0, material: "grain")),
)"#;
        let loaded = LoadedScene {
            scene: crate::scene::parse(text, "t").unwrap(),
            base_dir: PathBuf::from("."),
        };
        let Err(e) = crate::Simulation::new(&loaded, &crate::Registry::default()) else {
            panic!("accepted")
        };
        let SimError::Invalid(errs) = &e else {
            panic!("{e:?}")
        };
        assert!(matches!(
            errs.errors(),
            [SceneError::UnknownName { kind: NameKind::Material, name, known, .. }]
                if name == "sand" && known == &["grain"]
        ));
        assert_eq!(
            String::from(e),
            "particles[0].material: unknown material `sand`; known materials: grain"
        );
        let e = crate::Simulation::from_file(
            std::path::Path::new("no/such.ron"),
            &[],
            &Default::default(),
        );
        assert!(matches!(e, Err(SimError::Scene(SceneError::Read { .. }))));
    }
}
