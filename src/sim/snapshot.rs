//! VTK snapshots of the world: the particles as outlines and the contacts as force lines
//! ([`crate::post::vtk`]), at the end of a run and at every tracks frame of a biaxial shear.
//!
//! The frame series lives in `DIR/snapshots/`: `frame_NNNN.vtp` (particles) and
//! `contacts_NNNN.vtp` (force lines) for tracks frame NNNN, listed in `particles.pvd` and
//! `contacts.pvd` with εs as the time value. Every file is written to a temporary name and
//! renamed, and both collections are rewritten after each frame, so an interrupted run leaves
//! valid ones. A resumed run lists again the frames its checkpoint has in `tracks.csv` whose
//! files are there, and goes on from them.
use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;

use super::{SimError, Simulation};
use crate::model::*;
use crate::post::vtk::{self, BodySnapshot, ForceLine, PvdEntry};
use crate::protocol::tracks::TracksWriter;
use crate::shape::Shape;

/// The particle collection's file name in `snapshots/`.
pub const PARTICLES_PVD: &str = "particles.pvd";
/// The contact collection's file name in `snapshots/`.
pub const CONTACTS_PVD: &str = "contacts.pvd";

/// The frame series being written: what the collections list and the first tracks frame not
/// yet looked at.
#[derive(Resource, Clone, Debug, Default)]
pub struct SnapshotSeries {
    pub dir: PathBuf,
    pub particles: Vec<PvdEntry>,
    pub contacts: Vec<PvdEntry>,
    pub next_frame: u32,
    warned: bool,
}

impl SnapshotSeries {
    /// Write both collections (temp file + rename).
    fn write_collections(&self) -> Result<(), String> {
        vtk::write_pvd(&self.dir.join(PARTICLES_PVD), &self.particles)?;
        vtk::write_pvd(&self.dir.join(CONTACTS_PVD), &self.contacts)?;
        Ok(())
    }
}

/// The tracks frames recorded so far (below `next_frame`) and their εs (the first row of each
/// frame).
fn frame_strains(t: &TracksWriter) -> Vec<(u32, f64)> {
    let mut out: Vec<(u32, f64)> = Vec::new();
    for r in &t.rows {
        if r.frame < t.next_frame && out.last().is_none_or(|l| l.0 != r.frame) {
            out.push((r.frame, r.deviatoric_strain));
        }
    }
    out
}

impl Simulation {
    /// Start the frame series in `dir/snapshots/` (written at each new tracks frame by
    /// [`Simulation::write_due_frame`]): empty collections for a new run; for a resumed one,
    /// the frames the checkpoint has whose files are present. Reads [`TracksWriter`]; inserts
    /// [`SnapshotSeries`]. A collection that cannot be written is a warning, not an error.
    pub(super) fn open_snapshot_series(&mut self, dir: &Path) {
        let dir = dir.join("snapshots");
        let mut s = SnapshotSeries {
            dir: dir.clone(),
            ..Default::default()
        };
        let tracks = self.world.resource::<TracksWriter>();
        s.next_frame = tracks.next_frame;
        for (frame, es) in frame_strains(tracks) {
            for (list, file) in [
                (&mut s.particles, vtk::frame_file(frame)),
                (&mut s.contacts, vtk::contacts_file(frame)),
            ] {
                if dir.join(&file).is_file() {
                    list.push(PvdEntry { time: es, file });
                }
            }
        }
        if let Err(e) = std::fs::create_dir_all(&dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))
            .and_then(|_| s.write_collections())
        {
            eprintln!("warning: snapshot collections not written: {e}");
            s.warned = true;
        }
        self.world.insert_resource(s);
    }

    /// After a step that recorded a tracks frame, write its snapshots and rewrite the
    /// collections. Reads [`TracksWriter`] and the particles and contacts; writes
    /// [`SnapshotSeries`]. A failure is a warning (once), the run goes on.
    pub(super) fn write_due_frame(&mut self) {
        let Some(done) = self
            .world
            .get_resource::<SnapshotSeries>()
            .map(|s| s.next_frame)
        else {
            return;
        };
        let tracks = self.world.resource::<TracksWriter>();
        let next = tracks.next_frame;
        if next <= done {
            return;
        }
        let frame = next - 1;
        let es = tracks.rows.last().map_or(0.0, |r| r.deviatoric_strain);
        let (bodies, lines) = self.snapshot_data();
        let Some(mut s) = self.world.remove_resource::<SnapshotSeries>() else {
            return;
        };
        let result = (|| -> Result<(), String> {
            let file = vtk::frame_file(frame);
            let text = vtk::bodies_vtp_string(&bodies)?;
            crate::core::output::write_atomic(&s.dir.join(&file), text.as_bytes())?;
            s.particles.push(PvdEntry { time: es, file });
            let file = vtk::contacts_file(frame);
            let text = vtk::force_lines_vtp_string(&bodies.id, &bodies.x, &bodies.y, &lines)?;
            crate::core::output::write_atomic(&s.dir.join(&file), text.as_bytes())?;
            s.contacts.push(PvdEntry { time: es, file });
            s.write_collections()
        })();
        if let Err(e) = result
            && !s.warned
        {
            eprintln!("warning: tracks frame {frame}: snapshot not written: {e}");
            s.warned = true;
        }
        s.next_frame = next;
        self.world.insert_resource(s);
    }

    /// The particles (by slot, polygons with their world vertices) and the particle–particle
    /// contacts (normal and tangential force, ends as slot indices). Reads particle and contact
    /// components.
    pub fn snapshot_data(&mut self) -> (BodySnapshot, Vec<ForceLine>) {
        let mut q = self.world.query::<(
            &Particle,
            &Pose,
            &Velocity,
            &ShapeComp,
            &Rotation,
            &SizeClass,
        )>();
        let mut rows: Vec<_> = q.iter(&self.world).collect();
        rows.sort_by_key(|r| r.0.index);
        let mut b = BodySnapshot::default();
        for (p, pose, v, s, r, c) in rows {
            b.id.push(p.id as u64);
            b.x.push(pose.pos.x);
            b.y.push(pose.pos.y);
            b.radius.push(s.0.bounding_radius());
            b.rotation.push(r.cumulative);
            b.angle.push(pose.angle);
            b.velocity.push([v.lin.x, v.lin.y]);
            b.spin.push(v.ang);
            b.size_class.push(c.0);
            match &s.0 {
                Shape::Disk { .. } => b.sides.push(0),
                Shape::Polygon(poly) => {
                    b.sides.push(poly.vertices.len() as u32);
                    let at = poly.world_vertices_iter(pose.pos, pose.angle);
                    b.vertices.extend(at.map(|w| [w.x, w.y]));
                }
            }
        }
        let n = b.len();
        let mut cq = self.world.query::<(&ContactPair, &ContactForce)>();
        let mut lines: Vec<ForceLine> = cq
            .iter(&self.world)
            .filter_map(|(pair, f)| match pair.b {
                Other::Particle(j) => Some(ForceLine {
                    i: pair.a as usize,
                    j: j as usize,
                    normal: f.normal,
                    tangential: f.tangential,
                }),
                Other::Wall(_) => None,
            })
            .filter(|c| c.i < n && c.j < n)
            .collect();
        lines.sort_by_key(|c| (c.i, c.j));
        (b, lines)
    }

    /// Write a VTK snapshot of the current state: the particles as outlines to `path` and the
    /// particle contacts as force lines beside it (`NAME_contacts.vtp` for `NAME.vtp`).
    pub fn write_snapshot(&mut self, path: &Path) -> Result<(), SimError> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|source| SimError::CreateDir {
                path: dir.to_path_buf(),
                source,
            })?;
        }
        let (b, lines) = self.snapshot_data();
        let text = vtk::bodies_vtp_string(&b).map_err(SimError::output)?;
        crate::core::output::write_atomic(path, text.as_bytes()).map_err(SimError::output)?;
        let stem = path
            .file_stem()
            .map_or("snapshot".into(), |s| s.to_string_lossy().into_owned());
        let text =
            vtk::force_lines_vtp_string(&b.id, &b.x, &b.y, &lines).map_err(SimError::output)?;
        let beside = path.with_file_name(format!("{stem}_contacts.vtp"));
        crate::core::output::write_atomic(&beside, text.as_bytes()).map_err(SimError::output)
    }
}
