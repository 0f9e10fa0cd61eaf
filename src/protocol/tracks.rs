//! `tracks.csv`: every particle at each `track_interval` of εs during shear
//! (frame 0 at the start of shear): `frame,deviatoric_strain,id,size_class,
//! x,y,radius,rotation,sides,angle` (rotation cumulative since the start of
//! shear; `sides` 0 for disks; radius = bounding radius).
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use bevy_ecs::prelude::*;

use super::spec::Protocol;
use super::{Phase, ProtocolState};
use crate::model::*;
use crate::shape::Shape;
use crate::stages::measure::Observables;

/// One particle in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackRow {
    pub frame: u32,
    pub deviatoric_strain: f64,
    pub id: u32,
    pub size_class: u8,
    pub x: f64,
    pub y: f64,
    pub radius: f64,
    pub rotation: f64,
    pub sides: u32,
    pub angle: f64,
}

#[derive(Resource, Default)]
pub struct TracksWriter {
    pub enabled: bool,
    file: Option<BufWriter<File>>,
    /// `contacts.csv`: particle–particle contact normals and normal forces
    /// at the same frames (for fabric).
    contacts: Option<BufWriter<File>>,
    pub rows: Vec<TrackRow>,
    pub next_frame: u32,
    pub error: Option<String>,
    /// Bytes written to `tracks.csv` and `contacts.csv`, and the lines of
    /// `contacts.csv` (headers included): a checkpoint records them and a
    /// resume cuts the files back to them.
    pub(crate) written: u64,
    pub(crate) contacts_written: u64,
    pub(crate) contact_lines: u64,
}

pub const CONTACT_HEADER: &str = "frame,deviatoric_strain,i,j,nx,ny,fn";

pub const HEADER: &str = "frame,deviatoric_strain,id,size_class,x,y,radius,rotation,sides,angle";

impl TracksWriter {
    pub fn new(enabled: bool) -> Self {
        Self {
            enabled,
            ..Default::default()
        }
    }
    pub fn open(&mut self, path: &Path) -> Result<(), String> {
        let mut f = BufWriter::new(
            File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?,
        );
        writeln!(f, "{HEADER}")
            .and_then(|_| f.flush())
            .map_err(|e| e.to_string())?;
        self.file = Some(f);
        self.written = HEADER.len() as u64 + 1;
        let cpath = path.with_file_name("contacts.csv");
        let mut c = BufWriter::new(
            File::create(&cpath).map_err(|e| format!("cannot create {}: {e}", cpath.display()))?,
        );
        writeln!(c, "{CONTACT_HEADER}")
            .and_then(|_| c.flush())
            .map_err(|e| e.to_string())?;
        self.contacts = Some(c);
        self.contacts_written = CONTACT_HEADER.len() as u64 + 1;
        self.contact_lines = 1;
        Ok(())
    }

    /// Continue `tracks.csv` (at `path`) and `contacts.csv` after a
    /// checkpoint: cut both back to what the checkpoint recorded and append.
    pub fn open_append(&mut self, path: &Path) -> Result<(), String> {
        let f =
            crate::core::output::reopen_truncated(path, self.written, self.rows.len() as u64 + 1)?;
        let cpath = path.with_file_name("contacts.csv");
        let c = crate::core::output::reopen_truncated(
            &cpath,
            self.contacts_written,
            self.contact_lines,
        )?;
        self.file = Some(BufWriter::new(f));
        self.contacts = Some(BufWriter::new(c));
        Ok(())
    }

    /// Flush and sync both files (before a checkpoint refers to them).
    pub fn sync(&mut self) -> Result<(), String> {
        for f in [self.file.as_mut(), self.contacts.as_mut()]
            .into_iter()
            .flatten()
        {
            f.flush()
                .and_then(|_| f.get_ref().sync_data())
                .map_err(|e| format!("tracks.csv/contacts.csv: {e}"))?;
        }
        Ok(())
    }
}

/// Reads [`ProtocolState`], [`Observables`], particle components; appends
/// frames to [`TracksWriter`].
pub fn record_tracks(
    state: Option<Res<ProtocolState>>,
    obs: Res<Observables>,
    mut w: ResMut<TracksWriter>,
    q: Query<(&Particle, &SizeClass, &Pose, &ShapeComp, &Rotation)>,
    contacts: Query<(&ContactPair, &ContactGeometry, &ContactForce)>,
) {
    let Some(state) = state else { return };
    if !w.enabled || !matches!(state.phase, Phase::Shear | Phase::Done) {
        return;
    }
    let Protocol::Biaxial(b) = &state.protocol else {
        return;
    };
    let es = obs.deviatoric_strain();
    let due = w.next_frame as f64 * b.track_interval;
    let last = state.phase == Phase::Done;
    if es + 1e-12 < due && !last {
        return;
    }
    if last && w.next_frame > 0 && w.rows.last().is_some_and(|r| r.deviatoric_strain >= es) {
        return;
    }
    let frame = w.next_frame;
    let mut rows: Vec<TrackRow> = q
        .iter()
        .map(|(p, c, pose, s, r)| TrackRow {
            frame,
            deviatoric_strain: es,
            id: p.id,
            size_class: c.0,
            x: pose.pos.x,
            y: pose.pos.y,
            radius: s.0.bounding_radius(),
            rotation: r.cumulative,
            sides: match &s.0 {
                Shape::Disk { .. } => 0,
                Shape::Polygon(p) => p.vertices.len() as u32,
            },
            angle: pose.angle,
        })
        .collect();
    rows.sort_by_key(|r| r.id);
    if let Some(f) = w.file.as_mut() {
        let mut text = String::with_capacity(rows.len() * 96);
        for r in &rows {
            text.push_str(&format!(
                "{},{:e},{},{},{:e},{:e},{:e},{:e},{},{:e}\n",
                r.frame,
                r.deviatoric_strain,
                r.id,
                r.size_class,
                r.x,
                r.y,
                r.radius,
                r.rotation,
                r.sides,
                r.angle
            ));
        }
        match f.write_all(text.as_bytes()).and_then(|_| f.flush()) {
            Ok(()) => w.written += text.len() as u64,
            Err(e) => w.error = Some(format!("tracks.csv: {e}")),
        }
    }
    if let Some(f) = w.contacts.as_mut() {
        let mut list: Vec<(u32, u32, f64, f64, f64)> = contacts
            .iter()
            .filter_map(|(pair, g, force)| match pair.b {
                Other::Particle(j) => Some((pair.a, j, g.0.normal.x, g.0.normal.y, force.normal)),
                Other::Wall(_) => None,
            })
            .collect();
        list.sort_by_key(|c| (c.0, c.1));
        let n = list.len() as u64;
        let mut text = String::with_capacity(list.len() * 64);
        for (i, j, nx, ny, fnorm) in list {
            text.push_str(&format!("{frame},{es:e},{i},{j},{nx:e},{ny:e},{fnorm:e}\n"));
        }
        match f.write_all(text.as_bytes()).and_then(|_| f.flush()) {
            Ok(()) => {
                w.contacts_written += text.len() as u64;
                w.contact_lines += n;
            }
            Err(e) => w.error = Some(format!("contacts.csv: {e}")),
        }
    }
    w.rows.extend(rows);
    w.next_frame += 1;
}
