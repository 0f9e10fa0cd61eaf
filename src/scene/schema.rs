//! The user-facing scene schema (CONTRACT: RON). Every struct refuses
//! unknown fields so a typo is an error with its line and column.
use serde::{Deserialize, Serialize};

use crate::core::Executor;
use crate::law::LawParams;
pub use crate::protocol::spec::{BiaxialSpec, Protocol, StressSource};

fn one() -> f64 {
    1.0
}
fn default_skin() -> f64 {
    0.1
}
fn default_on() -> bool {
    true
}
fn default_threads() -> usize {
    1
}

/// A whole scene.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Seed of every random choice (generation).
    #[serde(default)]
    pub seed: u64,
    /// Out-of-plane thickness of the bodies (m); PFC2D's default 1 m.
    #[serde(default = "one")]
    pub thickness: f64,
    pub materials: Vec<MaterialSpec>,
    pub interactions: Vec<InteractionSpec>,
    pub particles: ParticleSource,
    pub walls: WallsSpec,
    #[serde(default)]
    pub damping: DampingSpec,
    #[serde(default)]
    pub time_step: TimeStep,
    #[serde(default)]
    pub protocol: Protocol,
    #[serde(default)]
    pub output: OutputSpec,
    #[serde(default)]
    pub schedule: ScheduleSpec,
    /// Extra systems added into stages by registered name.
    #[serde(default)]
    pub systems: Vec<SystemSpec>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    pub name: String,
    /// kg/m³
    pub density: f64,
}

/// The law that governs contacts between two materials (either order).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InteractionSpec {
    pub materials: (String, String),
    pub law: String,
    #[serde(default)]
    pub params: LawParams,
}

/// A particle shape as a scene gives it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum ShapeSpec {
    Disk {
        radius: f64,
    },
    /// Regular polygon by number of sides and inscribed radius.
    Regular {
        sides: usize,
        inscribed_radius: f64,
        /// `Winkler` (elastic foundation along the chord, energy
        /// conserving; the default in scenes), `Conservative` (area
        /// potential), `Deepest` (separating-axis depth), `Mean` (area over
        /// contact length) or `Chord` (chord normal and midpoint, area over
        /// chord length); see [`crate::shape::OverlapMeasure`].
        #[serde(default = "scene_overlap")]
        overlap: crate::shape::OverlapMeasure,
    },
    /// Convex polygon, vertices counter-clockwise in the body frame (overlap
    /// measure: the scene default, `Winkler`).
    Vertices(Vec<(f64, f64)>),
}

/// The polygon overlap measure of a scene that does not name one:
/// `Winkler`, the energy-conserving contact (systems_docs/shapes.md). The
/// Rust constructors (`ConvexPolygon::regular`, `from_vertices`) keep
/// `Deepest`, the enum default.
pub fn scene_overlap() -> crate::shape::OverlapMeasure {
    crate::shape::OverlapMeasure::Winkler
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    pub pos: (f64, f64),
    pub shape: ShapeSpec,
    pub material: String,
    #[serde(default)]
    pub angle: f64,
    #[serde(default)]
    pub velocity: (f64, f64),
    #[serde(default)]
    pub spin: f64,
    #[serde(default)]
    pub size_class: u8,
}

/// Where the particles come from.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum ParticleSource {
    List(Vec<ParticleSpec>),
    /// A CSV file `id,x,y,radius` (path relative to the scene file); disks.
    Packing {
        file: String,
        material: String,
        /// Radii below this are size class 0, above class 1 (m); default:
        /// the mean of the smallest and largest radius.
        #[serde(default)]
        size_split: Option<f64>,
    },
    /// Radius expansion: species by mass fraction in the wall box.
    Generate(GenerateSpec),
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SpeciesSpec {
    pub shape: ShapeSpec,
    pub material: String,
    pub mass_fraction: f64,
}

fn default_initial_scale() -> f64 {
    0.6
}
fn default_expand_steps() -> u64 {
    2000
}
fn default_equilibrium() -> f64 {
    1e-3
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GenerateSpec {
    pub species: Vec<SpeciesSpec>,
    /// Target porosity of the sample in the box at the end of expansion.
    pub porosity: f64,
    /// Radii at placement, as a fraction of the final ones.
    #[serde(default = "default_initial_scale")]
    pub initial_scale: f64,
    /// Steps over which radii grow to full size.
    #[serde(default = "default_expand_steps")]
    pub expand_steps: u64,
    /// Equilibrium when the unbalanced-force ratio is below this.
    #[serde(default = "default_equilibrium")]
    pub equilibrium_ratio: f64,
    /// Random initial orientation of polygons.
    #[serde(default = "yes")]
    pub random_orientation: bool,
}

fn yes() -> bool {
    true
}

/// How a wall moves.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub enum DriveSpec {
    #[default]
    Fixed,
    Velocity((f64, f64)),
    Servo {
        stress: f64,
        #[serde(default = "default_gain")]
        gain: f64,
        #[serde(default = "default_max_speed")]
        max_speed: f64,
    },
}

pub fn default_gain() -> f64 {
    crate::protocol::spec::DEFAULT_SERVO_GAIN
}
pub fn default_max_speed() -> f64 {
    0.05
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    pub name: String,
    /// Centre of the segment (m).
    pub center: (f64, f64),
    /// Inward normal (normalised on load).
    pub normal: (f64, f64),
    pub length: f64,
    pub material: String,
    #[serde(default)]
    pub drive: DriveSpec,
}

/// The walls: a rectangular box (walls `left`, `right`, `bottom`, `top`, each
/// with its own material), or an explicit list.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub enum WallsSpec {
    Box(BoxSpec),
    List(Vec<WallSpec>),
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub width: f64,
    pub height: f64,
    /// Material of every wall unless given per wall below.
    pub material: String,
    #[serde(default)]
    pub left: Option<String>,
    #[serde(default)]
    pub right: Option<String>,
    #[serde(default)]
    pub bottom: Option<String>,
    #[serde(default)]
    pub top: Option<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DampingSpec {
    /// Cundall local damping coefficient α (PFC default 0.7; the study 0.2).
    pub local: f64,
}

impl Default for DampingSpec {
    fn default() -> Self {
        Self { local: 0.0 }
    }
}

/// The time step: estimated from the stiffest contact with a safety factor
/// on √(m/k), or fixed (checked against that estimate).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum TimeStep {
    Auto { safety: f64 },
    Fixed(f64),
}

impl Default for TimeStep {
    fn default() -> Self {
        TimeStep::Auto { safety: 0.2 }
    }
}

fn default_every() -> u64 {
    100
}

/// Default checkpoint interval (steps): a few seconds of a full-size run.
pub const DEFAULT_CHECKPOINT_EVERY: u64 = 10_000;

fn default_checkpoint_every() -> Option<u64> {
    Some(DEFAULT_CHECKPOINT_EVERY)
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// A `history.csv` row every this many steps.
    #[serde(default = "default_every")]
    pub history_every: u64,
    /// Write `tracks.csv` frames (biaxial shear).
    #[serde(default = "yes")]
    pub tracks: bool,
    /// Make plots and the HTML report at the end.
    #[serde(default = "yes")]
    pub report: bool,
    /// Write `checkpoint.bin` (the complete state, for `grainbox run
    /// --resume DIR`) every this many steps; `None` turns periodic
    /// checkpoints off (SIGINT/SIGTERM still write one). Default 10 000.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: Option<u64>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            history_every: default_every(),
            tracks: true,
            report: true,
            checkpoint_every: default_checkpoint_every(),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScheduleSpec {
    #[serde(default)]
    pub executor: Executor,
    /// Worker threads of the data-parallel systems.
    #[serde(default = "default_threads")]
    pub threads: usize,
    /// Verlet skin as a fraction of the mean particle radius.
    #[serde(default = "default_skin")]
    pub skin: f64,
    /// Evaluate the laws of continuing contacts inside `Detect`'s narrow-phase
    /// pass ([`crate::stages::contact_law::FusedLaw`]; the same numbers). Scenes whose
    /// `systems` sit in `Detect` or `ContactLaw` run unfused anyway.
    #[serde(default = "default_on")]
    pub fuse_contact_passes: bool,
    /// Skip the narrow phase of a candidate pair of polygons while its two
    /// bodies have moved less than 0.9 of the gap it was last found apart by
    /// ([`crate::stages::detect::BroadPhase`]'s separation certificates; the same
    /// numbers). No effect on disk-only samples.
    #[serde(default = "default_on")]
    pub separation_certificates: bool,
    /// Evaluate the noted contacts of hexagon pairs four at a time in vector
    /// lanes ([`crate::shape::noted4`]; the same numbers). Off: every pair by
    /// the scalar narrow phase (for comparing the two).
    #[serde(default = "default_on")]
    pub contact_lanes: bool,
    /// When `ContactForce` (and in disk samples `ContactGeometry`) are
    /// written: `Auto` (the default: `SampleSteps` in samples of 16 384
    /// bodies and more without `systems`, else `EveryStep`), `EveryStep`,
    /// `SampleSteps` ([`crate::stages::contact_law::records`]; the same numbers).
    #[serde(default)]
    pub contact_records: crate::stages::contact_law::records::RecordPolicy,
}

impl Default for ScheduleSpec {
    fn default() -> Self {
        Self {
            executor: Executor::SingleThreaded,
            threads: 1,
            skin: default_skin(),
            fuse_contact_passes: default_on(),
            separation_certificates: default_on(),
            contact_lanes: default_on(),
            contact_records: Default::default(),
        }
    }
}

/// A registered extra system placed into a stage.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    pub name: String,
    pub stage: String,
    #[serde(default)]
    pub params: LawParams,
}
