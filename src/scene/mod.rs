//! Scenes as pure data: the RON schema, loading with line:column errors,
//! `--set` overrides and validation. Building a world from a scene is
//! [`crate::setup`].

pub mod overrides;
pub mod schema;
pub mod validate;

use std::path::{Path, PathBuf};

pub use schema::*;

use crate::shape::{ConvexPolygon, Shape};
use glam::DVec2;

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

/// The shape a spec describes.
pub fn shape_of(s: &ShapeSpec) -> Result<Shape, String> {
    match s {
        ShapeSpec::Disk { radius } => {
            if radius.is_finite() && *radius > 0.0 {
                Ok(Shape::Disk { radius: *radius })
            } else {
                Err(format!("radius must be > 0, got {radius}"))
            }
        }
        ShapeSpec::Regular {
            sides,
            inscribed_radius,
            overlap,
        } => {
            if !(inscribed_radius.is_finite() && *inscribed_radius > 0.0) {
                return Err(format!(
                    "inscribed_radius must be > 0, got {inscribed_radius}"
                ));
            }
            ConvexPolygon::regular(*sides, *inscribed_radius)
                .map(|p| Shape::Polygon(Box::new(p.with_overlap(*overlap))))
        }
        ShapeSpec::Vertices(v) => {
            ConvexPolygon::from_vertices(v.iter().map(|&(x, y)| DVec2::new(x, y)).collect())
                .map(|p| Shape::Polygon(Box::new(p.with_overlap(schema::scene_overlap()))))
        }
    }
}
