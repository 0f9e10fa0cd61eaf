//! The serialisable state of a run: plain structs with serde derives,
//! encoded by `postcard` into the checkpoint's payload.
//!
//! The model's components and resources carry no serde derives of their
//! own; they are serialised through serde "remote" definitions (the
//! `…Def` types below), which list every field: a field added to a
//! component and not here makes this module fail to compile (the remote
//! `Deserialize` builds the component with a struct literal).
//!
//! `postcard` writes every `f64` as its 8 little-endian bytes, so values
//! (NaN payloads and −0.0 included) round-trip bit for bit; integers and
//! lengths are varints.
use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::CheckpointError;
use crate::model::*;
use crate::protocol::Phase;
use crate::protocol::tracks::TrackRow;
use crate::shape::{ContactPoint, Shape};
use crate::stages::measure::Observables;
use crate::stages::measure::history::Row;
use crate::stages::measure::observables::WallReading;

/// Everything that changes over a run. Particles and contacts are in their
/// table order (which fixes the order of every floating-point sum), walls
/// by index; nothing depends on the thread count.
#[derive(Serialize, Deserialize)]
pub struct State {
    #[serde(with = "ClockDef")]
    pub(super) clock: Clock,
    #[serde(with = "EnergyDef")]
    pub(super) energy: Energy,
    #[serde(with = "RunControlDef")]
    pub(super) control: RunControl,
    pub(super) gravity: DVec2,
    /// Current friction of each law (generation runs with its own).
    pub(super) friction: Vec<f64>,
    pub(super) particles: Vec<ParticleState>,
    pub(super) walls: Vec<WallState>,
    pub(super) contacts: Vec<ContactState>,
    pub(super) broad: BroadState,
    pub(super) protocol: ProtocolSaved,
    #[serde(with = "ObservablesDef")]
    pub(super) observables: Observables,
    pub(super) history: HistorySaved,
    pub(super) tracks: TracksSaved,
}

impl State {
    /// The payload bytes.
    pub fn encode(&self) -> Vec<u8> {
        self.encode_into(Vec::new())
    }

    /// The payload bytes appended to `out`.
    pub(super) fn encode_into(&self, out: Vec<u8>) -> Vec<u8> {
        // postcard fails only on sequences of unknown length or a full
        // fixed buffer; a State has neither.
        postcard::to_extend(self, out).expect("postcard encodes every State")
    }

    /// Read a payload (structure only; [`State::check`] checks indices).
    pub fn decode(bytes: &[u8]) -> Result<State, CheckpointError> {
        let (state, rest) = postcard::take_from_bytes::<State>(bytes).map_err(|source| {
            CheckpointError::Decode {
                part: "state",
                source,
            }
        })?;
        if !rest.is_empty() {
            return Err(CheckpointError::Trailing { extra: rest.len() });
        }
        Ok(state)
    }

    /// The clock of the saved state.
    pub fn clock(&self) -> Clock {
        self.clock
    }

    /// Take the particles out (to spawn them when the world is built).
    pub fn take_particles(&mut self) -> Vec<ParticleBundle> {
        std::mem::take(&mut self.particles)
            .into_iter()
            .map(ParticleBundle::from)
            .collect()
    }
}

/// One particle: every component of its [`ParticleBundle`].
#[derive(Serialize, Deserialize)]
pub(super) struct ParticleState {
    #[serde(with = "ParticleDef")]
    pub(super) particle: Particle,
    pub(super) shape: Shape,
    #[serde(with = "PoseDef")]
    pose: Pose,
    #[serde(with = "VelocityDef")]
    velocity: Velocity,
    #[serde(with = "LoadDef")]
    load: Load,
    #[serde(with = "MassPropsDef")]
    mass: MassProps,
    #[serde(with = "MaterialIdDef")]
    pub(super) material: MaterialId,
    #[serde(with = "SizeClassDef")]
    class: SizeClass,
    #[serde(with = "RotationDef")]
    rotation: Rotation,
}

impl From<ParticleBundle> for ParticleState {
    fn from(
        (particle, shape, pose, velocity, load, mass, material, class, rotation): ParticleBundle,
    ) -> Self {
        Self {
            particle,
            shape: shape.0,
            pose,
            velocity,
            load,
            mass,
            material,
            class,
            rotation,
        }
    }
}

impl From<ParticleState> for ParticleBundle {
    fn from(p: ParticleState) -> Self {
        (
            p.particle,
            ShapeComp(p.shape),
            p.pose,
            p.velocity,
            p.load,
            p.mass,
            p.material,
            p.class,
            p.rotation,
        )
    }
}

/// One wall: every component of its [`WallBundle`].
#[derive(Serialize, Deserialize)]
pub(super) struct WallState {
    #[serde(with = "WallDef")]
    pub(super) wall: Wall,
    #[serde(with = "WallDriveDef")]
    pub(super) drive: WallDrive,
    #[serde(with = "WallMotionDef")]
    pub(super) motion: WallMotion,
    #[serde(with = "WallLoadDef")]
    pub(super) load: WallLoad,
    #[serde(with = "MaterialIdDef")]
    pub(super) material: MaterialId,
}

impl From<WallBundle> for WallState {
    fn from((wall, drive, motion, load, material): WallBundle) -> Self {
        Self {
            wall,
            drive,
            motion,
            load,
            material,
        }
    }
}

/// One contact: every component of its [`ContactBundle`] (its `RowLoad`
/// is rewritten by the law every step before anything reads it).
#[derive(Serialize, Deserialize)]
pub(super) struct ContactState {
    #[serde(with = "ContactPairDef")]
    pub(super) pair: ContactPair,
    #[serde(with = "ContactGeometryDef")]
    geometry: ContactGeometry,
    #[serde(with = "ContactHistoryDef")]
    history: ContactHistory,
    #[serde(with = "ContactForceDef")]
    force: ContactForce,
}

impl From<ContactBundle> for ContactState {
    fn from((pair, geometry, history, force): ContactBundle) -> Self {
        Self {
            pair,
            geometry,
            history,
            force,
        }
    }
}

impl From<ContactState> for ContactBundle {
    fn from(c: ContactState) -> Self {
        (c.pair, c.geometry, c.history, c.force)
    }
}

/// The saved Verlet list (contacts by their row in the contact table).
#[derive(Serialize, Deserialize)]
pub(super) struct BroadState {
    pub(super) skin: f64,
    pub(super) dirty: bool,
    pub(super) rebuilds: u64,
    pub(super) candidates: Vec<CandidateState>,
    pub(super) built_pos: Vec<DVec2>,
    pub(super) built_walls: Vec<DVec2>,
    pub(super) built_bound: Vec<f64>,
}

/// A Verlet-list pair; `contact` is the row of its contact, if any.
#[derive(Serialize, Deserialize)]
pub(super) struct CandidateState {
    pub(super) a: u32,
    #[serde(with = "OtherDef")]
    pub(super) b: Other,
    pub(super) contact: Option<u32>,
}

/// A radius expansion in progress: full-size shapes and densities, the
/// current scale and the growth steps done (the plan comes from the scene).
#[derive(Serialize, Deserialize)]
pub(super) struct ExpansionSaved {
    pub(super) full: Vec<(Shape, f64)>,
    pub(super) scale: f64,
    pub(super) steps_done: u64,
}

/// The saved protocol state (walls by index; the spec comes from the scene).
#[derive(Serialize, Deserialize)]
pub(super) struct ProtocolSaved {
    #[serde(with = "PhaseDef")]
    pub(super) phase: Phase,
    pub(super) phase_start: u64,
    pub(super) entered: bool,
    pub(super) log: Vec<(u64, String)>,
    pub(super) friction: Vec<f64>,
    pub(super) expansion: Option<ExpansionSaved>,
    /// The biaxial wall roles, by wall index.
    pub(super) walls: Option<[u32; 4]>,
    pub(super) h0: f64,
    pub(super) w0: f64,
    pub(super) axial_rate: f64,
    pub(super) mean_diameter: f64,
    pub(super) density: f64,
    pub(super) last: Option<(f64, f64)>,
    pub(super) peak_ratio: f64,
    /// A registered protocol's own state (`ProtocolKind::save_state`).
    pub(super) custom: Vec<u8>,
}

/// The history writer's progress: rows kept in memory, bytes written.
#[derive(Serialize, Deserialize)]
pub(super) struct HistorySaved {
    pub(super) header: Vec<String>,
    #[serde(with = "rows")]
    pub(super) rows: Vec<Row>,
    pub(super) written: u64,
    pub(super) error: Option<String>,
}

/// The tracks writer's progress: rows kept in memory, bytes and contact
/// lines written.
#[derive(Serialize, Deserialize)]
pub(super) struct TracksSaved {
    pub(super) enabled: bool,
    #[serde(with = "track_rows")]
    pub(super) rows: Vec<TrackRow>,
    pub(super) next_frame: u32,
    pub(super) written: u64,
    pub(super) contacts_written: u64,
    pub(super) contact_lines: u64,
    pub(super) error: Option<String>,
}

// ------------------------------------------------ remote definitions

#[derive(Serialize, Deserialize)]
#[serde(remote = "Clock")]
struct ClockDef {
    dt: f64,
    time: f64,
    step: u64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Energy")]
struct EnergyDef {
    kinetic: f64,
    damped: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "RunControl")]
struct RunControlDef {
    stop: Option<String>,
    failed: bool,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Particle")]
struct ParticleDef {
    index: u32,
    id: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Pose")]
struct PoseDef {
    pos: DVec2,
    angle: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Velocity")]
struct VelocityDef {
    lin: DVec2,
    ang: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Load")]
struct LoadDef {
    force: DVec2,
    torque: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "MassProps")]
struct MassPropsDef {
    mass: f64,
    inertia: f64,
    inv_mass: f64,
    inv_inertia: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "MaterialId")]
struct MaterialIdDef(u16);

#[derive(Serialize, Deserialize)]
#[serde(remote = "SizeClass")]
struct SizeClassDef(u8);

#[derive(Serialize, Deserialize)]
#[serde(remote = "Rotation")]
struct RotationDef {
    cumulative: f64,
    origin: DVec2,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Wall")]
struct WallDef {
    name: String,
    index: u32,
    center: DVec2,
    normal: DVec2,
    half_length: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "WallDrive")]
enum WallDriveDef {
    Fixed,
    Velocity(DVec2),
    Servo {
        stress: f64,
        gain: f64,
        max_speed: f64,
    },
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "WallMotion")]
struct WallMotionDef {
    velocity: DVec2,
    displacement: DVec2,
    servo_integral: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "WallLoad")]
struct WallLoadDef {
    force: DVec2,
    normal_force: f64,
    tangential_force: f64,
    stiffness: f64,
    contacts: u32,
    loaded_length: f64,
    sum_normal: f64,
    sum_tangential: f64,
    samples: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Other")]
enum OtherDef {
    Particle(u32),
    Wall(u32),
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "ContactPair")]
struct ContactPairDef {
    a: u32,
    #[serde(with = "OtherDef")]
    b: Other,
    law: u16,
    hint: u8,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "ContactGeometry")]
struct ContactGeometryDef(ContactPoint);

#[derive(Serialize, Deserialize)]
#[serde(remote = "ContactHistory")]
struct ContactHistoryDef {
    shear: f64,
    rolling: f64,
    extra: [f64; 2],
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "ContactForce")]
struct ContactForceDef {
    normal: f64,
    tangential: f64,
    rolling: f64,
    stiffness: f64,
    force: DVec2,
    sliding: bool,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Phase")]
enum PhaseDef {
    Generate,
    Settle,
    Isotropic,
    Friction,
    Shear,
    Run,
    Done,
    Custom(u8),
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "WallReading")]
struct WallReadingDef {
    name: String,
    position: f64,
    normal_stress: f64,
    shear_stress: f64,
    normal_force: f64,
    tangential_force: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Observables")]
struct ObservablesDef {
    phase: String,
    kinetic_energy: f64,
    contacts: usize,
    particle_contacts: usize,
    coordination: f64,
    mech_coordination: f64,
    unbalanced_ratio: f64,
    max_overlap_ratio: f64,
    #[serde(with = "wall_readings")]
    walls: Vec<WallReading>,
    axial_strain: f64,
    lateral_strain: f64,
    sigma1: f64,
    sigma3: f64,
    rm_deg: f64,
    inertial_number: f64,
    porosity: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Row")]
struct RowDef {
    step: u64,
    time: f64,
    phase: String,
    values: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "TrackRow")]
struct TrackRowDef {
    frame: u32,
    deviatoric_strain: f64,
    id: u32,
    size_class: u8,
    x: f64,
    y: f64,
    radius: f64,
    rotation: f64,
    sides: u32,
    angle: f64,
}

/// A module for `#[serde(with = …)]` on a `Vec` of a type serialised
/// through its remote definition (`with` applies to one value, not to the
/// items of a list).
macro_rules! list_with {
    ($module:ident, $ty:ty, $def:tt) => {
        mod $module {
            use super::*;

            #[derive(Serialize, Deserialize)]
            struct Item(#[serde(with = $def)] $ty);

            pub fn serialize<S: serde::Serializer>(v: &[$ty], s: S) -> Result<S::Ok, S::Error> {
                s.collect_seq(v.iter().cloned().map(Item))
            }

            pub fn deserialize<'de, D: serde::Deserializer<'de>>(
                d: D,
            ) -> Result<Vec<$ty>, D::Error> {
                let items = Vec::<Item>::deserialize(d)?;
                Ok(items.into_iter().map(|i| i.0).collect())
            }
        }
    };
}

list_with!(wall_readings, WallReading, "WallReadingDef");
list_with!(rows, Row, "RowDef");
list_with!(track_rows, TrackRow, "TrackRowDef");
