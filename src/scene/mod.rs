//! Scenes as pure data: the RON schema, loading with line:column errors,
//! `--set` overrides (`interactions[1].params.friction=0`, or the same
//! path with dots: `interactions.1.params.friction=0`) and validation.
//! Errors are [`SceneError`]s (every problem of a validation:
//! [`ValidationErrors`]). Building a world from a scene is [`crate::setup`].

pub mod error;
pub mod overrides;
pub mod schema;
pub mod validate;

use std::path::{Path, PathBuf};

pub use error::{Bound, OverrideProblem, SceneError, ShapeError, ValidationErrors};
pub use schema::*;

use crate::shape::{ConvexPolygon, Shape};
use glam::DVec2;

/// A scene with the folder its relative paths are resolved against.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    pub scene: Scene,
    pub base_dir: PathBuf,
}

/// Parse RON text; errors ([`SceneError::Syntax`]) carry `line:column` and
/// the offending field.
pub fn parse(text: &str, origin: &str) -> Result<Scene, SceneError> {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str::<Scene>(text)
        .map_err(|e| SceneError::Syntax {
            origin: origin.to_string(),
            line: e.span.start.line,
            column: e.span.start.col,
            error: e.code,
        })
}

/// Read, parse and override a scene file (no validation).
pub fn load(path: &Path, sets: &[String]) -> Result<LoadedScene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
        path: path.to_path_buf(),
        source,
    })?;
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

/// The shape a spec describes.
pub fn shape_of(s: &ShapeSpec) -> Result<Shape, ShapeError> {
    match s {
        ShapeSpec::Disk { radius } => {
            if radius.is_finite() && *radius > 0.0 {
                Ok(Shape::Disk { radius: *radius })
            } else {
                Err(ShapeError::NotPositive {
                    name: "radius",
                    value: *radius,
                })
            }
        }
        ShapeSpec::Regular {
            sides,
            inscribed_radius,
            overlap,
        } => {
            if !(inscribed_radius.is_finite() && *inscribed_radius > 0.0) {
                return Err(ShapeError::NotPositive {
                    name: "inscribed_radius",
                    value: *inscribed_radius,
                });
            }
            ConvexPolygon::regular(*sides, *inscribed_radius)
                .map(|p| Shape::Polygon(Box::new(p.with_overlap(*overlap))))
                .map_err(|e| ShapeError::Polygon(e.to_string()))
        }
        ShapeSpec::Vertices(v) => {
            ConvexPolygon::from_vertices(v.iter().map(|&(x, y)| DVec2::new(x, y)).collect())
                .map(|p| Shape::Polygon(Box::new(p.with_overlap(schema::scene_overlap()))))
                .map_err(|e| ShapeError::Polygon(e.to_string()))
        }
    }
}
