//! The errors of building a world from a scene: what validation of the
//! scene alone cannot see (the packing file, generation, where particles
//! start, the time step).
use std::fmt;
use std::path::PathBuf;

use crate::registry::RegistryError;
use crate::scene::ShapeError;

/// Why a world cannot be built from a (validated) scene.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// A law of `interactions` cannot be built.
    #[error(transparent)]
    Registry(#[from] RegistryError),
    /// A shape of the scene cannot be made.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// A material name the scene does not define; `field` where it was
    /// named.
    #[error("{}unknown material `{name}`", .field.map(|f| format!("{f}: ")).unwrap_or_default())]
    UnknownMaterial {
        field: Option<&'static str>,
        name: String,
    },
    /// The packing file cannot be opened.
    #[error("particles.file: cannot read {}: {source}", .path.display())]
    PackingRead { path: PathBuf, source: csv::Error },
    /// What is wrong in the packing file, at data `line` (1-based, the
    /// header is line 1) if at one.
    #[error("{}{}: {problem}", .path.display(), .line.map(|l| format!(":{l}")).unwrap_or_default())]
    Packing {
        path: PathBuf,
        line: Option<usize>,
        problem: PackingProblem,
    },
    /// `particles: Generate` needs a wall box to fill.
    #[error("particles: Generate needs walls: Box(...)")]
    GenerateNeedsBox,
    /// The box, porosity and species imply more than `limit` particles.
    #[error(
        "particles: the box ({width} × {height} m) and porosity {porosity} imply {count} particles, more than the limit {limit}"
    )]
    TooManyParticles {
        width: f64,
        height: f64,
        porosity: f64,
        count: usize,
        limit: usize,
    },
    #[error("particles: the box, porosity and species imply no particle at all")]
    NoParticles,
    /// Random placement found no room for all `count` particles.
    #[error(
        "particles: could not place {count} particles at initial_scale {initial_scale} (box too full); lower initial_scale"
    )]
    CannotPlace { count: usize, initial_scale: f64 },
    /// A particle starts outside a wall.
    #[error("particles: particle {id} at ({x:.4}, {y:.4}) lies outside wall `{wall}`")]
    OutsideWall {
        id: u32,
        x: f64,
        y: f64,
        wall: String,
    },
    /// Two materials that can meet have no law.
    #[error("interactions: no law for materials ({a}, {b}); add an interaction for them")]
    NoLaw { a: String, b: String },
    /// `Auto` time step without any contact stiffness to estimate it from.
    #[error("time_step: cannot estimate a critical step (no contact stiffness); give Fixed(dt)")]
    NoStiffness,
    /// A `Fixed` time step above the critical one (s).
    #[error("time_step: Fixed({dt:e}) s is above the critical step {critical:.3e} s (√(m/k) of the most critical body); use at most {:.3e} s, or Auto(safety: 0.2)", 0.2 * .critical)]
    AboveCritical { dt: f64, critical: f64 },
}

/// What is wrong in a packing file.
#[derive(Debug)]
pub enum PackingProblem {
    /// The CSV reader's error.
    Csv(csv::Error),
    /// A column of `id,x,y,radius` is missing.
    MissingColumn(&'static str),
    /// The value in that column is not a number.
    NotANumber(&'static str),
    /// The value in that column is not finite.
    NotFinite(&'static str),
    /// A radius ≤ 0.
    RadiusNotPositive,
    /// No rows.
    Empty,
}

impl fmt::Display for PackingProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PackingProblem::Csv(e) => write!(f, "{e}"),
            PackingProblem::MissingColumn(c) => {
                write!(f, "missing column `{c}` (need id,x,y,radius)")
            }
            PackingProblem::NotANumber(c) => write!(f, "`{c}` is not a number"),
            PackingProblem::NotFinite(c) => write!(f, "`{c}` is not finite"),
            PackingProblem::RadiusNotPositive => write!(f, "radius must be > 0"),
            PackingProblem::Empty => write!(f, "no particles"),
        }
    }
}

impl From<SetupError> for String {
    fn from(e: SetupError) -> String {
        e.to_string()
    }
}
