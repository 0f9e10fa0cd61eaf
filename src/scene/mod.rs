//! Scenes: the RON schema, loading with line:column errors, `--set`
//! overrides, validation, and building a world from a scene.

pub mod build;
pub mod cell_order;
pub mod overrides;
pub mod schema;
pub mod validate;

use std::path::{Path, PathBuf};

pub use schema::*;

/// A scene with the folder its relative paths are resolved against.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    pub scene: Scene,
    pub base_dir: PathBuf,
}

/// Parse RON text; errors carry `line:column` and the offending field.
pub fn parse(text: &str, origin: &str) -> Result<Scene, String> {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str::<Scene>(text)
        .map_err(|e| {
            format!(
                "{origin}:{}:{}: {}",
                e.span.start.line, e.span.start.col, e.code
            )
        })
}

/// Read, parse and override a scene file (no validation).
pub fn load(path: &Path, sets: &[String]) -> Result<LoadedScene, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read scene {}: {e}", path.display()))?;
    let mut scene = parse(&text, &path.display().to_string())?;
    for s in sets {
        scene = overrides::apply(&scene, s)?;
    }
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Ok(LoadedScene { scene, base_dir })
}

/// The scene as RON text (what `scene.ron` in a run directory holds).
pub fn to_ron(scene: &Scene) -> String {
    ron::ser::to_string_pretty(scene, ron::ser::PrettyConfig::default().struct_names(false))
        .unwrap_or_else(|e| format!("// could not serialise the scene: {e}"))
}
