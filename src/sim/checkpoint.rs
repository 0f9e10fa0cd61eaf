//! Checkpoints: the complete state of a run in one compact binary file, so
//! that `grainbox run --resume DIR` continues bit-identically (see
//! `systems_docs/checkpoint.md`).
//!
//! The file is `MAGIC`, the format version, a header (grainbox version,
//! scene name and hash, step, payload length), the payload and an FNV-1a
//! checksum of everything before it. Every number is little-endian; every
//! `f64` is stored as its bits, so values round-trip exactly (NaN payloads
//! included).
//!
//! The payload holds every entity's components (particles and contacts in
//! their table order, which fixes the order of every floating-point sum),
//! the Verlet list with the positions it was built from, the clock, energy,
//! the protocol's state machine, the laws' current friction, the
//! observables the protocol reads between samples, and the output writers'
//! progress (rows kept in memory, bytes written to each file). Nothing that
//! depends on the thread count is stored, so the payload of the same state
//! is the same bytes on 1 or 2 threads ([`state_hash`]).
use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicI32, Ordering};

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::law::Interactions;
use crate::model::*;
use crate::protocol::tracks::{TrackRow, TracksWriter};
use crate::protocol::{Expansion, Phase, ProtocolState};
use crate::scene::{ParticleSource, Scene};
use crate::shape::{ContactPoint, ConvexPolygon, OverlapMeasure, Shape};
use crate::stages::detect::BroadPhase;
use crate::stages::measure::history::Row;
use crate::stages::measure::observables::WallReading;
use crate::stages::measure::{HistoryWriter, Observables};

/// Name of the checkpoint in a run directory.
pub const FILE_NAME: &str = "checkpoint.bin";
/// Version of the binary layout; a file of another version is refused.
pub const FORMAT_VERSION: u32 = 4;
const MAGIC: &[u8; 12] = b"GRAINBOXCKPT";
/// Exit code of `grainbox run` stopped by SIGINT/SIGTERM after writing a
/// checkpoint (0 done, 2 bad input, 3 failed run).
pub const EXIT_INTERRUPTED: u8 = 4;

// ---------------------------------------------------------------- signals

/// The signal that asked the run to stop (0: none).
static INTERRUPT: AtomicI32 = AtomicI32::new(0);

/// Install handlers for SIGINT and SIGTERM that only set a flag: the run
/// loop writes a checkpoint after the current step and stops. A second
/// signal exits at once (code 128 + signal; the last checkpoint on disk is
/// intact since checkpoints are written to a temporary file and renamed).
/// No-op on non-Unix platforms.
pub fn install_signal_handlers() {
    #[cfg(unix)]
    unix::install();
}

/// The signal received since the handlers were installed, if any.
pub fn interrupt_requested() -> Option<i32> {
    match INTERRUPT.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Name of a signal number (for messages).
pub fn signal_name(sig: i32) -> String {
    match sig {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        s => format!("signal {s}"),
    }
}

#[cfg(unix)]
mod unix {
    use super::INTERRUPT;
    use std::sync::atomic::Ordering;

    const SIGINT: i32 = 2;
    const SIGTERM: i32 = 15;
    const SIG_ERR: usize = usize::MAX;

    // The C library std links anyway; no crate needed.
    unsafe extern "C" {
        fn signal(signum: i32, handler: usize) -> usize;
        fn _exit(status: i32) -> !;
    }

    /// Async-signal-safe: an atomic swap, or `_exit` on the second signal.
    extern "C" fn on_signal(sig: i32) {
        if INTERRUPT.swap(sig, Ordering::SeqCst) != 0 {
            // SAFETY: `_exit` is async-signal-safe.
            unsafe { _exit(128 + sig) }
        }
    }

    pub fn install() {
        let handler = on_signal as extern "C" fn(i32) as usize;
        for sig in [SIGINT, SIGTERM] {
            // SAFETY: installs a handler that only touches an atomic.
            let old = unsafe { signal(sig, handler) };
            if old == SIG_ERR {
                eprintln!("warning: cannot install a handler for signal {sig}");
            }
        }
    }
}

// ---------------------------------------------------------------- encoding

/// FNV-1a 64 of `bytes` (checksum and state hash).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Hash of the scene as a run directory's `scene.ron` holds it.
pub fn scene_hash(scene: &Scene) -> u64 {
    fnv1a(crate::scene::to_ron(scene).as_bytes())
}

#[derive(Default)]
struct Enc(Vec<u8>);

impl Enc {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn bool(&mut self, v: bool) {
        self.u8(v as u8);
    }
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn v2(&mut self, v: DVec2) {
        self.f64(v.x);
        self.f64(v.y);
    }
    fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    fn str(&mut self, s: &str) {
        self.len(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }
    fn opt_str(&mut self, s: &Option<String>) {
        match s {
            None => self.u8(0),
            Some(s) => {
                self.u8(1);
                self.str(s);
            }
        }
    }
    fn f64s(&mut self, v: &[f64]) {
        self.len(v.len());
        for &x in v {
            self.f64(x);
        }
    }
    fn v2s(&mut self, v: &[DVec2]) {
        self.len(v.len());
        for &x in v {
            self.v2(x);
        }
    }
    fn shape(&mut self, s: &Shape) {
        match s {
            Shape::Disk { radius } => {
                self.u8(0);
                self.f64(*radius);
            }
            Shape::Polygon(p) => {
                let (vertices, overlap) = (&p.vertices, &p.overlap);
                self.u8(1);
                self.u8(match overlap {
                    OverlapMeasure::Deepest => 0,
                    OverlapMeasure::Mean => 1,
                    OverlapMeasure::Chord => 2,
                    OverlapMeasure::Conservative => 3,
                    OverlapMeasure::Winkler => 4,
                });
                self.v2s(vertices);
            }
        }
    }
    fn other(&mut self, o: Other) {
        match o {
            Other::Particle(j) => {
                self.u8(0);
                self.u32(j);
            }
            Other::Wall(k) => {
                self.u8(1);
                self.u32(k);
            }
        }
    }
    fn point(&mut self, c: &ContactPoint) {
        let ContactPoint {
            normal,
            overlap,
            point,
            curvature_a,
            curvature_b,
            force_scale,
        } = *c;
        self.v2(normal);
        self.f64(overlap);
        self.v2(point);
        self.f64(curvature_a);
        self.f64(curvature_b);
        self.f64(force_scale);
    }
}

type R<T> = Result<T, String>;

struct Dec<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Dec<'a> {
    fn new(b: &'a [u8]) -> Self {
        Self { b, at: 0 }
    }
    fn take(&mut self, n: usize) -> R<&'a [u8]> {
        if self.b.len() - self.at < n {
            return Err(format!(
                "checkpoint payload ends early (at byte {} of {})",
                self.at,
                self.b.len()
            ));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn arr<const N: usize>(&mut self) -> R<[u8; N]> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }
    fn u8(&mut self) -> R<u8> {
        Ok(self.take(1)?[0])
    }
    fn bool(&mut self) -> R<bool> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(format!("checkpoint: bad boolean {v}")),
        }
    }
    fn u16(&mut self) -> R<u16> {
        Ok(u16::from_le_bytes(self.arr()?))
    }
    fn u32(&mut self) -> R<u32> {
        Ok(u32::from_le_bytes(self.arr()?))
    }
    fn u64(&mut self) -> R<u64> {
        Ok(u64::from_le_bytes(self.arr()?))
    }
    fn f64(&mut self) -> R<f64> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn v2(&mut self) -> R<DVec2> {
        Ok(DVec2::new(self.f64()?, self.f64()?))
    }
    /// A length of items of at least `item` bytes each (so that a corrupt
    /// length cannot ask for more memory than the file could hold).
    fn len(&mut self, item: usize) -> R<usize> {
        let n = self.u64()?;
        let left = (self.b.len() - self.at) as u64;
        if n.saturating_mul(item.max(1) as u64) > left {
            return Err(format!(
                "checkpoint: a list of {n} items does not fit in the {left} bytes left"
            ));
        }
        Ok(n as usize)
    }
    fn str(&mut self) -> R<String> {
        let n = self.len(1)?;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| "checkpoint: bad text".to_string())
    }
    fn opt_str(&mut self) -> R<Option<String>> {
        Ok(if self.bool()? {
            Some(self.str()?)
        } else {
            None
        })
    }
    fn f64s(&mut self) -> R<Vec<f64>> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn v2s(&mut self) -> R<Vec<DVec2>> {
        let n = self.len(16)?;
        (0..n).map(|_| self.v2()).collect()
    }
    fn shape(&mut self) -> R<Shape> {
        match self.u8()? {
            0 => Ok(Shape::Disk {
                radius: self.f64()?,
            }),
            1 => {
                let overlap = match self.u8()? {
                    0 => OverlapMeasure::Deepest,
                    1 => OverlapMeasure::Mean,
                    2 => OverlapMeasure::Chord,
                    3 => OverlapMeasure::Conservative,
                    4 => OverlapMeasure::Winkler,
                    v => return Err(format!("checkpoint: bad overlap measure {v}")),
                };
                let vertices = self.v2s()?;
                if vertices.len() < 3 {
                    return Err("checkpoint: a polygon with fewer than 3 vertices".into());
                }
                Ok(Shape::Polygon(Box::new(ConvexPolygon::from_parts(
                    vertices, overlap,
                ))))
            }
            v => Err(format!("checkpoint: bad shape tag {v}")),
        }
    }
    fn other(&mut self) -> R<Other> {
        match self.u8()? {
            0 => Ok(Other::Particle(self.u32()?)),
            1 => Ok(Other::Wall(self.u32()?)),
            v => Err(format!("checkpoint: bad contact partner tag {v}")),
        }
    }
    fn point(&mut self) -> R<ContactPoint> {
        Ok(ContactPoint {
            normal: self.v2()?,
            overlap: self.f64()?,
            point: self.v2()?,
            curvature_a: self.f64()?,
            curvature_b: self.f64()?,
            force_scale: self.f64()?,
        })
    }
}

fn phase_code(p: Phase) -> u8 {
    match p {
        Phase::Generate => 0,
        Phase::Settle => 1,
        Phase::Isotropic => 2,
        Phase::Friction => 3,
        Phase::Shear => 4,
        Phase::Run => 5,
        Phase::Done => 6,
    }
}

fn phase_of(c: u8) -> R<Phase> {
    Ok(match c {
        0 => Phase::Generate,
        1 => Phase::Settle,
        2 => Phase::Isotropic,
        3 => Phase::Friction,
        4 => Phase::Shear,
        5 => Phase::Run,
        6 => Phase::Done,
        v => return Err(format!("checkpoint: bad phase {v}")),
    })
}

// ---------------------------------------------------------------- state

/// The saved Verlet list (contacts by their row in the contact table).
struct BroadSaved {
    skin: f64,
    dirty: bool,
    rebuilds: u64,
    candidates: Vec<(u32, Other, Option<u32>)>,
    built_pos: Vec<DVec2>,
    built_walls: Vec<DVec2>,
    built_bound: Vec<f64>,
}

type ExpansionSaved = (Vec<(Shape, f64)>, f64, u64);

/// The saved protocol state (walls by index; the spec comes from the scene).
struct ProtocolSaved {
    phase: Phase,
    phase_start: u64,
    entered: bool,
    log: Vec<(u64, String)>,
    friction: Vec<f64>,
    /// Radius expansion: full-size shapes and densities, scale, steps done.
    expansion: Option<ExpansionSaved>,
    walls: Option<[u32; 4]>,
    h0: f64,
    w0: f64,
    axial_rate: f64,
    mean_diameter: f64,
    density: f64,
    last: Option<(f64, f64)>,
    peak_ratio: f64,
}

struct HistorySaved {
    header: Vec<String>,
    rows: Vec<Row>,
    written: u64,
    error: Option<String>,
}

struct TracksSaved {
    enabled: bool,
    rows: Vec<TrackRow>,
    next_frame: u32,
    written: u64,
    contacts_written: u64,
    contact_lines: u64,
    error: Option<String>,
}

/// Everything that changes over a run.
pub struct State {
    clock: Clock,
    energy: Energy,
    control: RunControl,
    gravity: DVec2,
    /// Current friction of each law (generation runs with its own).
    friction: Vec<f64>,
    /// Particles in table order.
    particles: Vec<ParticleBundle>,
    /// Walls by index.
    walls: Vec<WallBundle>,
    /// Contacts in table order.
    contacts: Vec<ContactBundle>,
    broad: BroadSaved,
    protocol: ProtocolSaved,
    observables: Observables,
    history: HistorySaved,
    tracks: TracksSaved,
}

/// What a checkpoint file says about itself.
#[derive(Clone, Debug)]
pub struct Header {
    pub format: u32,
    pub version: String,
    pub scene_name: String,
    pub scene_hash: u64,
    pub step: u64,
}

impl State {
    /// Copy the state out of `world`. Errors if the world holds entities
    /// the checkpoint cannot represent (a particle or contact missing part
    /// of its bundle, or carrying extra components).
    pub fn capture(world: &mut World) -> R<State> {
        check_archetypes(world)?;
        let clock = *world.resource::<Clock>();
        let energy = *world.resource::<Energy>();
        let control = world.resource::<RunControl>().clone();
        let gravity = world
            .get_resource::<Gravity>()
            .map(|g| g.0)
            .unwrap_or_default();
        let friction = world
            .resource::<Interactions>()
            .laws
            .iter()
            .map(|l| l.friction())
            .collect();
        let mut pq = world.query::<(
            &Particle,
            &ShapeComp,
            &Pose,
            &Velocity,
            &Load,
            &MassProps,
            &MaterialId,
            &SizeClass,
            &Rotation,
        )>();
        let particles: Vec<ParticleBundle> = pq
            .iter(world)
            .map(|(p, s, pose, v, l, m, mat, c, r)| {
                (*p, s.clone(), *pose, *v, *l, *m, *mat, *c, *r)
            })
            .collect();
        let mut wq = world.query::<(
            Entity,
            &Wall,
            &WallDrive,
            &WallMotion,
            &WallLoad,
            &MaterialId,
        )>();
        let mut walls: Vec<(Entity, WallBundle)> = wq
            .iter(world)
            .map(|(e, w, d, m, l, mat)| (e, (w.clone(), d.clone(), *m, *l, *mat)))
            .collect();
        walls.sort_by_key(|w| w.1.0.index);
        let wall_index: HashMap<Entity, u32> = walls.iter().map(|w| (w.0, w.1.0.index)).collect();
        let walls: Vec<WallBundle> = walls.into_iter().map(|w| w.1).collect();
        let mut cq = world.query::<(
            Entity,
            &ContactPair,
            &ContactGeometry,
            &ContactHistory,
            &ContactForce,
        )>();
        let mut row_of: HashMap<Entity, u32> = HashMap::new();
        let mut contacts: Vec<ContactBundle> = Vec::new();
        for (e, p, g, h, f) in cq.iter(world) {
            row_of.insert(e, contacts.len() as u32);
            contacts.push((*p, *g, *h, *f));
        }
        let bp = world.resource::<BroadPhase>();
        let mut candidates = Vec::with_capacity(bp.candidates.len());
        for c in &bp.candidates {
            let row = match c.contact {
                None => None,
                Some(e) => Some(*row_of.get(&e).ok_or_else(|| {
                    format!(
                        "cannot checkpoint: the Verlet list refers to a contact entity {e:?} that does not exist"
                    )
                })?),
            };
            candidates.push((c.a, c.b, row));
        }
        let broad = BroadSaved {
            skin: bp.skin,
            dirty: bp.dirty,
            rebuilds: bp.rebuilds,
            candidates,
            built_pos: bp.built_pos.clone(),
            built_walls: bp.built_walls.clone(),
            built_bound: bp.built_bound.clone(),
        };
        let st = world.resource::<ProtocolState>();
        let walls4 = match st.biaxial.walls {
            None => None,
            Some(ws) => {
                let mut out = [0u32; 4];
                for (o, e) in out.iter_mut().zip(ws) {
                    *o = *wall_index
                        .get(&e)
                        .ok_or("cannot checkpoint: the protocol refers to a missing wall")?;
                }
                Some(out)
            }
        };
        let b = &st.biaxial;
        let protocol = ProtocolSaved {
            phase: st.phase,
            phase_start: st.phase_start,
            entered: st.entered,
            log: st.log.clone(),
            friction: st.friction.clone(),
            expansion: st
                .expansion
                .as_ref()
                .map(|e| (e.full.clone(), e.scale, e.steps_done)),
            walls: walls4,
            h0: b.h0,
            w0: b.w0,
            axial_rate: b.axial_rate,
            mean_diameter: b.mean_diameter,
            density: b.density,
            last: b.last,
            peak_ratio: b.peak_ratio,
        };
        let observables = world.resource::<Observables>().clone();
        let h = world.resource::<HistoryWriter>();
        let history = HistorySaved {
            header: h.header.clone(),
            rows: h.rows.clone(),
            written: h.written,
            error: h.error.clone(),
        };
        let t = world.resource::<TracksWriter>();
        let tracks = TracksSaved {
            enabled: t.enabled,
            rows: t.rows.clone(),
            next_frame: t.next_frame,
            written: t.written,
            contacts_written: t.contacts_written,
            contact_lines: t.contact_lines,
            error: t.error.clone(),
        };
        Ok(State {
            clock,
            energy,
            control,
            gravity,
            friction,
            particles,
            walls,
            contacts,
            broad,
            protocol,
            observables,
            history,
            tracks,
        })
    }

    /// The payload bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut e = Enc::default();
        let Clock { dt, time, step } = self.clock;
        e.f64(dt);
        e.f64(time);
        e.u64(step);
        let Energy { kinetic, damped } = self.energy;
        e.f64(kinetic);
        e.f64(damped);
        e.opt_str(&self.control.stop);
        e.bool(self.control.failed);
        e.v2(self.gravity);
        e.f64s(&self.friction);

        e.len(self.particles.len());
        for (p, s, pose, v, l, m, mat, c, r) in &self.particles {
            e.u32(p.index);
            e.u32(p.id);
            e.shape(&s.0);
            e.v2(pose.pos);
            e.f64(pose.angle);
            e.v2(v.lin);
            e.f64(v.ang);
            e.v2(l.force);
            e.f64(l.torque);
            let MassProps {
                mass,
                inertia,
                inv_mass,
                inv_inertia,
            } = *m;
            e.f64(mass);
            e.f64(inertia);
            e.f64(inv_mass);
            e.f64(inv_inertia);
            e.u16(mat.0);
            e.u8(c.0);
            e.f64(r.cumulative);
            e.v2(r.origin);
        }

        e.len(self.walls.len());
        for (w, d, m, l, mat) in &self.walls {
            let Wall {
                name,
                index,
                center,
                normal,
                half_length,
            } = w;
            e.str(name);
            e.u32(*index);
            e.v2(*center);
            e.v2(*normal);
            e.f64(*half_length);
            match *d {
                WallDrive::Fixed => e.u8(0),
                WallDrive::Velocity(v) => {
                    e.u8(1);
                    e.v2(v);
                }
                WallDrive::Servo {
                    stress,
                    gain,
                    max_speed,
                } => {
                    e.u8(2);
                    e.f64(stress);
                    e.f64(gain);
                    e.f64(max_speed);
                }
            }
            let WallMotion {
                velocity,
                displacement,
                servo_integral,
            } = *m;
            e.v2(velocity);
            e.v2(displacement);
            e.f64(servo_integral);
            let WallLoad {
                force,
                normal_force,
                tangential_force,
                stiffness,
                contacts,
                loaded_length,
                sum_normal,
                sum_tangential,
                samples,
            } = *l;
            e.v2(force);
            e.f64(normal_force);
            e.f64(tangential_force);
            e.f64(stiffness);
            e.u32(contacts);
            e.f64(loaded_length);
            e.f64(sum_normal);
            e.f64(sum_tangential);
            e.u32(samples);
            e.u16(mat.0);
        }

        e.len(self.contacts.len());
        for (p, g, h, f) in &self.contacts {
            let ContactPair { a, b, law, hint } = *p;
            e.u32(a);
            e.other(b);
            e.u16(law);
            e.u8(hint);
            e.point(&g.0);
            let ContactHistory {
                shear,
                rolling,
                extra,
            } = *h;
            e.f64(shear);
            e.f64(rolling);
            e.f64(extra[0]);
            e.f64(extra[1]);
            let ContactForce {
                normal,
                tangential,
                rolling,
                stiffness,
                force,
                sliding,
            } = *f;
            e.f64(normal);
            e.f64(tangential);
            e.f64(rolling);
            e.f64(stiffness);
            e.v2(force);
            e.bool(sliding);
        }

        let b = &self.broad;
        e.f64(b.skin);
        e.bool(b.dirty);
        e.u64(b.rebuilds);
        e.len(b.candidates.len());
        for &(a, other, row) in &b.candidates {
            e.u32(a);
            e.other(other);
            e.u32(row.unwrap_or(u32::MAX));
        }
        e.v2s(&b.built_pos);
        e.v2s(&b.built_walls);
        e.f64s(&b.built_bound);

        let p = &self.protocol;
        e.u8(phase_code(p.phase));
        e.u64(p.phase_start);
        e.bool(p.entered);
        e.len(p.log.len());
        for (s, m) in &p.log {
            e.u64(*s);
            e.str(m);
        }
        e.f64s(&p.friction);
        match &p.expansion {
            None => e.u8(0),
            Some((full, scale, steps)) => {
                e.u8(1);
                e.len(full.len());
                for (s, d) in full {
                    e.shape(s);
                    e.f64(*d);
                }
                e.f64(*scale);
                e.u64(*steps);
            }
        }
        match p.walls {
            None => e.u8(0),
            Some(ws) => {
                e.u8(1);
                for w in ws {
                    e.u32(w);
                }
            }
        }
        for x in [p.h0, p.w0, p.axial_rate, p.mean_diameter, p.density] {
            e.f64(x);
        }
        match p.last {
            None => e.u8(0),
            Some((t, s)) => {
                e.u8(1);
                e.f64(t);
                e.f64(s);
            }
        }
        e.f64(p.peak_ratio);

        let Observables {
            phase,
            kinetic_energy,
            contacts,
            particle_contacts,
            coordination,
            mech_coordination,
            unbalanced_ratio,
            max_overlap_ratio,
            walls,
            axial_strain,
            lateral_strain,
            sigma1,
            sigma3,
            rm_deg,
            inertial_number,
            porosity,
        } = &self.observables;
        e.str(phase);
        e.f64(*kinetic_energy);
        e.u64(*contacts as u64);
        e.u64(*particle_contacts as u64);
        for x in [
            *coordination,
            *mech_coordination,
            *unbalanced_ratio,
            *max_overlap_ratio,
        ] {
            e.f64(x);
        }
        e.len(walls.len());
        for w in walls {
            let WallReading {
                name,
                position,
                normal_stress,
                shear_stress,
                normal_force,
                tangential_force,
            } = w;
            e.str(name);
            for x in [
                *position,
                *normal_stress,
                *shear_stress,
                *normal_force,
                *tangential_force,
            ] {
                e.f64(x);
            }
        }
        for x in [
            *axial_strain,
            *lateral_strain,
            *sigma1,
            *sigma3,
            *rm_deg,
            *inertial_number,
            *porosity,
        ] {
            e.f64(x);
        }

        let h = &self.history;
        e.len(h.header.len());
        for s in &h.header {
            e.str(s);
        }
        e.len(h.rows.len());
        for r in &h.rows {
            e.u64(r.step);
            e.f64(r.time);
            e.str(&r.phase);
            e.f64s(&r.values);
        }
        e.u64(h.written);
        e.opt_str(&h.error);

        let t = &self.tracks;
        e.bool(t.enabled);
        e.len(t.rows.len());
        for r in &t.rows {
            let TrackRow {
                frame,
                deviatoric_strain,
                id,
                size_class,
                x,
                y,
                radius,
                rotation,
                sides,
                angle,
            } = *r;
            e.u32(frame);
            e.f64(deviatoric_strain);
            e.u32(id);
            e.u8(size_class);
            for v in [x, y, radius, rotation] {
                e.f64(v);
            }
            e.u32(sides);
            e.f64(angle);
        }
        e.u32(t.next_frame);
        e.u64(t.written);
        e.u64(t.contacts_written);
        e.u64(t.contact_lines);
        e.opt_str(&t.error);
        e.0
    }

    /// Read a payload (structure only; [`State::check`] checks indices).
    pub fn decode(bytes: &[u8]) -> R<State> {
        let mut d = Dec::new(bytes);
        let clock = Clock {
            dt: d.f64()?,
            time: d.f64()?,
            step: d.u64()?,
        };
        let energy = Energy {
            kinetic: d.f64()?,
            damped: d.f64()?,
        };
        let control = RunControl {
            stop: d.opt_str()?,
            failed: d.bool()?,
        };
        let gravity = d.v2()?;
        let friction = d.f64s()?;

        let n = d.len(100)?;
        let mut particles = Vec::with_capacity(n);
        for _ in 0..n {
            let index = d.u32()?;
            let id = d.u32()?;
            let shape = d.shape()?;
            let pose = Pose {
                pos: d.v2()?,
                angle: d.f64()?,
            };
            let vel = Velocity {
                lin: d.v2()?,
                ang: d.f64()?,
            };
            let load = Load {
                force: d.v2()?,
                torque: d.f64()?,
            };
            let mass = MassProps {
                mass: d.f64()?,
                inertia: d.f64()?,
                inv_mass: d.f64()?,
                inv_inertia: d.f64()?,
            };
            let mat = MaterialId(d.u16()?);
            let class = SizeClass(d.u8()?);
            let rot = Rotation {
                cumulative: d.f64()?,
                origin: d.v2()?,
            };
            particles.push((
                Particle { index, id },
                ShapeComp(shape),
                pose,
                vel,
                load,
                mass,
                mat,
                class,
                rot,
            ));
        }

        let nw = d.len(100)?;
        let mut walls = Vec::with_capacity(nw);
        for _ in 0..nw {
            let wall = Wall {
                name: d.str()?,
                index: d.u32()?,
                center: d.v2()?,
                normal: d.v2()?,
                half_length: d.f64()?,
            };
            let drive = match d.u8()? {
                0 => WallDrive::Fixed,
                1 => WallDrive::Velocity(d.v2()?),
                2 => WallDrive::Servo {
                    stress: d.f64()?,
                    gain: d.f64()?,
                    max_speed: d.f64()?,
                },
                v => return Err(format!("checkpoint: bad wall drive {v}")),
            };
            let motion = WallMotion {
                velocity: d.v2()?,
                displacement: d.v2()?,
                servo_integral: d.f64()?,
            };
            let load = WallLoad {
                force: d.v2()?,
                normal_force: d.f64()?,
                tangential_force: d.f64()?,
                stiffness: d.f64()?,
                contacts: d.u32()?,
                loaded_length: d.f64()?,
                sum_normal: d.f64()?,
                sum_tangential: d.f64()?,
                samples: d.u32()?,
            };
            walls.push((wall, drive, motion, load, MaterialId(d.u16()?)));
        }

        let nc = d.len(100)?;
        let mut contacts = Vec::with_capacity(nc);
        for _ in 0..nc {
            let pair = ContactPair {
                a: d.u32()?,
                b: d.other()?,
                law: d.u16()?,
                hint: d.u8()?,
            };
            let geom = ContactGeometry(d.point()?);
            let hist = ContactHistory {
                shear: d.f64()?,
                rolling: d.f64()?,
                extra: [d.f64()?, d.f64()?],
            };
            let force = ContactForce {
                normal: d.f64()?,
                tangential: d.f64()?,
                rolling: d.f64()?,
                stiffness: d.f64()?,
                force: d.v2()?,
                sliding: d.bool()?,
            };
            contacts.push((pair, geom, hist, force));
        }

        let skin = d.f64()?;
        let dirty = d.bool()?;
        let rebuilds = d.u64()?;
        let ncand = d.len(13)?;
        let mut candidates = Vec::with_capacity(ncand);
        for _ in 0..ncand {
            let a = d.u32()?;
            let b = d.other()?;
            let row = d.u32()?;
            candidates.push((a, b, (row != u32::MAX).then_some(row)));
        }
        let broad = BroadSaved {
            skin,
            dirty,
            rebuilds,
            candidates,
            built_pos: d.v2s()?,
            built_walls: d.v2s()?,
            built_bound: d.f64s()?,
        };

        let phase = phase_of(d.u8()?)?;
        let phase_start = d.u64()?;
        let entered = d.bool()?;
        let nlog = d.len(16)?;
        let mut log = Vec::with_capacity(nlog);
        for _ in 0..nlog {
            log.push((d.u64()?, d.str()?));
        }
        let pfriction = d.f64s()?;
        let expansion = match d.u8()? {
            0 => None,
            1 => {
                let n = d.len(17)?;
                let mut full = Vec::with_capacity(n);
                for _ in 0..n {
                    full.push((d.shape()?, d.f64()?));
                }
                Some((full, d.f64()?, d.u64()?))
            }
            v => return Err(format!("checkpoint: bad expansion tag {v}")),
        };
        let pwalls = match d.u8()? {
            0 => None,
            1 => Some([d.u32()?, d.u32()?, d.u32()?, d.u32()?]),
            v => return Err(format!("checkpoint: bad wall-role tag {v}")),
        };
        let (h0, w0, axial_rate, mean_diameter, density) =
            (d.f64()?, d.f64()?, d.f64()?, d.f64()?, d.f64()?);
        let last = match d.u8()? {
            0 => None,
            1 => Some((d.f64()?, d.f64()?)),
            v => return Err(format!("checkpoint: bad sample tag {v}")),
        };
        let protocol = ProtocolSaved {
            phase,
            phase_start,
            entered,
            log,
            friction: pfriction,
            expansion,
            walls: pwalls,
            h0,
            w0,
            axial_rate,
            mean_diameter,
            density,
            last,
            peak_ratio: d.f64()?,
        };

        let ophase = d.str()?;
        let kinetic_energy = d.f64()?;
        let ocontacts = d.u64()? as usize;
        let particle_contacts = d.u64()? as usize;
        let (coordination, mech_coordination, unbalanced_ratio, max_overlap_ratio) =
            (d.f64()?, d.f64()?, d.f64()?, d.f64()?);
        let nr = d.len(48)?;
        let mut readings = Vec::with_capacity(nr);
        for _ in 0..nr {
            readings.push(WallReading {
                name: d.str()?,
                position: d.f64()?,
                normal_stress: d.f64()?,
                shear_stress: d.f64()?,
                normal_force: d.f64()?,
                tangential_force: d.f64()?,
            });
        }
        let observables = Observables {
            phase: ophase,
            kinetic_energy,
            contacts: ocontacts,
            particle_contacts,
            coordination,
            mech_coordination,
            unbalanced_ratio,
            max_overlap_ratio,
            walls: readings,
            axial_strain: d.f64()?,
            lateral_strain: d.f64()?,
            sigma1: d.f64()?,
            sigma3: d.f64()?,
            rm_deg: d.f64()?,
            inertial_number: d.f64()?,
            porosity: d.f64()?,
        };

        let nh = d.len(8)?;
        let mut header = Vec::with_capacity(nh);
        for _ in 0..nh {
            header.push(d.str()?);
        }
        let nrows = d.len(32)?;
        let mut rows = Vec::with_capacity(nrows);
        for _ in 0..nrows {
            rows.push(Row {
                step: d.u64()?,
                time: d.f64()?,
                phase: d.str()?,
                values: d.f64s()?,
            });
        }
        let history = HistorySaved {
            header,
            rows,
            written: d.u64()?,
            error: d.opt_str()?,
        };

        let enabled = d.bool()?;
        let nt = d.len(61)?;
        let mut trows = Vec::with_capacity(nt);
        for _ in 0..nt {
            let frame = d.u32()?;
            let deviatoric_strain = d.f64()?;
            let id = d.u32()?;
            let size_class = d.u8()?;
            let (x, y, radius, rotation) = (d.f64()?, d.f64()?, d.f64()?, d.f64()?);
            trows.push(TrackRow {
                frame,
                deviatoric_strain,
                id,
                size_class,
                x,
                y,
                radius,
                rotation,
                sides: d.u32()?,
                angle: d.f64()?,
            });
        }
        let tracks = TracksSaved {
            enabled,
            rows: trows,
            next_frame: d.u32()?,
            written: d.u64()?,
            contacts_written: d.u64()?,
            contact_lines: d.u64()?,
            error: d.opt_str()?,
        };
        if d.at != bytes.len() {
            return Err(format!(
                "checkpoint: {} unexpected bytes after the state",
                bytes.len() - d.at
            ));
        }
        Ok(State {
            clock,
            energy,
            control,
            gravity,
            friction,
            particles,
            walls,
            contacts,
            broad,
            protocol,
            observables,
            history,
            tracks,
        })
    }

    /// The clock of the saved state.
    pub fn clock(&self) -> Clock {
        self.clock
    }

    /// Check every index against the scene (materials) so that restoring
    /// cannot make a system index out of bounds.
    pub fn check(&self, scene: &Scene) -> R<()> {
        let n = self.particles.len();
        let nm = scene.materials.len();
        let bad = |what: &str| Err(format!("checkpoint does not fit the scene: {what}"));
        let mut seen = vec![false; n];
        for (p, _, _, _, _, _, mat, _, _) in &self.particles {
            let i = p.index as usize;
            if i >= n || seen[i] {
                return bad(&format!("particle index {i} repeated or out of range"));
            }
            seen[i] = true;
            if mat.0 as usize >= nm {
                return bad(&format!("particle material {} out of range", mat.0));
            }
        }
        let nw = self.walls.len();
        for (k, (w, _, _, _, mat)) in self.walls.iter().enumerate() {
            if w.index as usize != k || mat.0 as usize >= nm {
                return bad(&format!("wall `{}` index or material out of range", w.name));
            }
        }
        let nl = self.friction.len();
        let ok_other = |o: Other| match o {
            Other::Particle(j) => (j as usize) < n,
            Other::Wall(k) => (k as usize) < nw,
        };
        for (p, _, _, _) in &self.contacts {
            if p.a as usize >= n || !ok_other(p.b) || p.law as usize >= nl {
                return bad("a contact refers to a missing body or law");
            }
        }
        let nc = self.contacts.len();
        for &(a, b, row) in &self.broad.candidates {
            if a as usize >= n || !ok_other(b) || row.is_some_and(|r| r as usize >= nc) {
                return bad("a Verlet-list pair refers to a missing body or contact");
            }
        }
        if let Some((full, _, _)) = &self.protocol.expansion {
            if full.len() != n {
                return bad("the expansion does not cover every particle");
            }
            if !matches!(scene.particles, ParticleSource::Generate(_)) {
                return bad("a radius expansion, but the scene does not generate its particles");
            }
        }
        if let Some(ws) = self.protocol.walls
            && ws.iter().any(|&w| w as usize >= nw)
        {
            return bad("a wall role refers to a missing wall");
        }
        Ok(())
    }

    /// Take the particles out (to spawn them when the world is built).
    pub fn take_particles(&mut self) -> Vec<ParticleBundle> {
        std::mem::take(&mut self.particles)
    }

    /// Put the state into `world`, built from the same scene with the
    /// particles from [`State::take_particles`].
    pub fn apply(self, world: &mut World) -> R<()> {
        let mismatch = |what: String| Err(format!("checkpoint does not fit the scene: {what}"));
        *world.resource_mut::<Clock>() = self.clock;
        *world.resource_mut::<Energy>() = self.energy;
        *world.resource_mut::<RunControl>() = self.control;
        world.insert_resource(Gravity(self.gravity));
        {
            let mut inter = world.resource_mut::<Interactions>();
            if inter.laws.len() != self.friction.len() {
                return mismatch(format!(
                    "{} laws saved, the scene has {}",
                    self.friction.len(),
                    inter.laws.len()
                ));
            }
            for (law, &mu) in inter.laws.iter_mut().zip(&self.friction) {
                law.set_friction(mu);
            }
        }

        // Walls: overwrite the scene's walls by index.
        let mut wall_entity = vec![Entity::PLACEHOLDER; self.walls.len()];
        {
            let mut q = world.query::<(
                Entity,
                &mut Wall,
                &mut WallDrive,
                &mut WallMotion,
                &mut WallLoad,
                &mut MaterialId,
            )>();
            let mut count = 0usize;
            for (e, mut w, mut d, mut m, mut l, mut mat) in q.iter_mut(world) {
                count += 1;
                let Some(saved) = self.walls.get(w.index as usize) else {
                    return mismatch(format!("wall `{}` is not in the checkpoint", w.name));
                };
                if saved.0.name != w.name {
                    return mismatch(format!(
                        "wall {} is `{}` in the checkpoint, `{}` in the scene",
                        w.index, saved.0.name, w.name
                    ));
                }
                wall_entity[w.index as usize] = e;
                *w = saved.0.clone();
                *d = saved.1.clone();
                *m = saved.2;
                *l = saved.3;
                *mat = saved.4;
            }
            if count != self.walls.len() {
                return mismatch(format!(
                    "{} walls saved, the scene has {count}",
                    self.walls.len()
                ));
            }
        }

        // Contacts, in their table order.
        let entities: Vec<Entity> = world.spawn_batch(self.contacts).collect();

        // The packed shapes as the last `Detect` left them (so that the
        // first step after the restore keeps the saved Verlet list).
        {
            let mut q = world.query::<(&Particle, &ShapeComp)>();
            let shapes: Vec<(usize, Shape)> = q
                .iter(world)
                .map(|(p, s)| (p.index as usize, s.0.clone()))
                .collect();
            let mut bodies = world.resource_mut::<Bodies>();
            bodies.resize(shapes.len());
            for (i, s) in shapes {
                bodies.set_shape(i, &s);
            }
            let nw = self.walls.len();
            world.resource_mut::<WallBodies>().resize(nw);
        }
        {
            let b = self.broad;
            let mut bp = world.resource_mut::<BroadPhase>();
            bp.skin = b.skin;
            bp.dirty = b.dirty;
            bp.rebuilds = b.rebuilds;
            bp.candidates = b
                .candidates
                .into_iter()
                .map(|(a, b, row)| crate::stages::detect::Candidate {
                    a,
                    b,
                    contact: row.map(|r| entities[r as usize]),
                })
                .collect();
            bp.built_pos = b.built_pos;
            bp.built_walls = b.built_walls;
            bp.built_bound = b.built_bound;
        }
        {
            let p = self.protocol;
            let mut st = world.resource_mut::<ProtocolState>();
            let spec = st.expansion.as_ref().map(|e| e.spec.clone());
            st.expansion = match (p.expansion, spec) {
                (None, _) => None,
                (Some((full, scale, steps_done)), Some(spec)) => Some(Expansion {
                    spec,
                    full,
                    scale,
                    steps_done,
                }),
                (Some(_), None) => {
                    return mismatch("a radius expansion the scene does not have".into());
                }
            };
            st.phase = p.phase;
            st.phase_start = p.phase_start;
            st.entered = p.entered;
            st.log = p.log;
            st.friction = p.friction;
            let b = &mut st.biaxial;
            b.walls = p.walls.map(|ws| ws.map(|w| wall_entity[w as usize]));
            b.h0 = p.h0;
            b.w0 = p.w0;
            b.axial_rate = p.axial_rate;
            b.mean_diameter = p.mean_diameter;
            b.density = p.density;
            b.last = p.last;
            b.peak_ratio = p.peak_ratio;
        }
        world.insert_resource(self.observables);
        {
            let h = self.history;
            let mut w = world.resource_mut::<HistoryWriter>();
            w.header = h.header;
            w.rows = h.rows;
            w.written = h.written;
            w.error = h.error;
        }
        {
            let t = self.tracks;
            let mut w = world.resource_mut::<TracksWriter>();
            w.enabled = t.enabled;
            w.rows = t.rows;
            w.next_frame = t.next_frame;
            w.written = t.written;
            w.contacts_written = t.contacts_written;
            w.contact_lines = t.contact_lines;
            w.error = t.error;
        }
        Ok(())
    }
}

/// Particles and contacts must each sit in archetypes of exactly their
/// bundle (a restore spawns the bundle; anything else would be lost). A
/// contact also has the `RowLoad` that `ContactPair` requires: the law
/// rewrites it every step before anything reads it, so it is not saved.
fn check_archetypes(world: &World) -> R<()> {
    let particle = world.component_id::<Particle>();
    let pair = world.component_id::<ContactPair>();
    let row_load = world.component_id::<crate::model::accumulate::RowLoad>();
    for arch in world.archetypes().iter() {
        if arch.is_empty() {
            continue;
        }
        if let (Some(pair), Some(row_load)) = (pair, row_load)
            && arch.contains(pair)
            && !arch.contains(row_load)
        {
            return Err(
                "cannot checkpoint: contact entities without their RowLoad component".to_string(),
            );
        }
        for (cid, name, size) in [(particle, "Particle", 9usize), (pair, "ContactPair", 5)] {
            if let Some(cid) = cid
                && arch.contains(cid)
                && arch.component_count() != size
            {
                return Err(format!(
                    "cannot checkpoint: entities with {name} carry {} components, the checkpoint knows {size}",
                    arch.component_count()
                ));
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------- files

/// The whole file for `state` of `scene`.
pub fn file_bytes(scene: &Scene, state: &State) -> Vec<u8> {
    let payload = state.encode();
    let mut e = Enc::default();
    e.0.extend_from_slice(MAGIC);
    e.u32(FORMAT_VERSION);
    e.str(env!("CARGO_PKG_VERSION"));
    e.str(&scene.name);
    e.u64(scene_hash(scene));
    e.u64(state.clock.step);
    e.len(payload.len());
    e.0.extend_from_slice(&payload);
    let sum = fnv1a(&e.0);
    e.u64(sum);
    e.0
}

/// Check a checkpoint file's framing (magic, format, length, checksum,
/// grainbox version) and return its header and payload.
pub fn parse(bytes: &[u8]) -> R<(Header, &[u8])> {
    if bytes.len() < MAGIC.len() + 4 || &bytes[..MAGIC.len()] != MAGIC {
        return Err(if bytes.len() < MAGIC.len() && MAGIC.starts_with(bytes) {
            format!(
                "truncated ({} bytes): not a complete checkpoint",
                bytes.len()
            )
        } else {
            "not a grainbox checkpoint (wrong magic bytes)".into()
        });
    }
    let mut d = Dec::new(bytes);
    d.take(MAGIC.len())?;
    let format = d.u32()?;
    if format != FORMAT_VERSION {
        return Err(format!(
            "checkpoint format version {format}; this grainbox reads version {FORMAT_VERSION}"
        ));
    }
    let truncated = |_| {
        format!(
            "truncated ({} bytes): the header is incomplete",
            bytes.len()
        )
    };
    let version = d.str().map_err(truncated)?;
    let scene_name = d.str().map_err(truncated)?;
    let scene_hash = d.u64().map_err(truncated)?;
    let step = d.u64().map_err(truncated)?;
    let len = d.u64().map_err(truncated)?;
    let expected = (d.at as u64).saturating_add(len).saturating_add(8);
    if (bytes.len() as u64) < expected {
        return Err(format!(
            "truncated: {} bytes, the header announces {expected}",
            bytes.len()
        ));
    }
    if (bytes.len() as u64) > expected {
        return Err(format!(
            "corrupted: {} bytes, the header announces {expected}",
            bytes.len()
        ));
    }
    let body_end = bytes.len() - 8;
    let mut sum = [0u8; 8];
    sum.copy_from_slice(&bytes[body_end..]);
    if fnv1a(&bytes[..body_end]) != u64::from_le_bytes(sum) {
        return Err("corrupted: checksum mismatch".into());
    }
    let this = env!("CARGO_PKG_VERSION");
    if version != this {
        return Err(format!(
            "written by grainbox {version}; this is grainbox {this} (a checkpoint only resumes with the version that wrote it)"
        ));
    }
    Ok((
        Header {
            format,
            version,
            scene_name,
            scene_hash,
            step,
        },
        &bytes[d.at..body_end],
    ))
}

/// Read `dir/checkpoint.bin` with a clear error when there is none.
pub fn read(dir: &Path) -> R<Vec<u8>> {
    let path = dir.join(FILE_NAME);
    match std::fs::read(&path) {
        Ok(b) => Ok(b),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(format!(
            "no checkpoint in {}: {} does not exist (the run wrote none yet: see output.checkpoint_every; or it finished, which removes it)",
            dir.display(),
            path.display()
        )),
        Err(e) => Err(format!("cannot read {}: {e}", path.display())),
    }
}

/// FNV-1a of the state payload of `world`: equal hashes mean equal state
/// (every component, contact, counter and output row, as bits).
pub fn state_hash(world: &mut World) -> R<u64> {
    Ok(fnv1a(&State::capture(world)?.encode()))
}
