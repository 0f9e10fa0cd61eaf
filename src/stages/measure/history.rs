//! `history.csv`: one row every `output.history_every` steps, appended and
//! flushed at once so that a crash leaves a readable file. Rows are kept in
//! memory too (for summaries and tests).
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use bevy_ecs::prelude::*;

use super::Observables;
use crate::model::{Clock, RunControl};

/// The fixed leading columns (CONTRACT); every wall's columns follow.
pub const COLUMNS: &[&str] = &[
    "step",
    "time",
    "phase",
    "axial_strain",
    "lateral_strain",
    "deviatoric_strain",
    "volumetric_strain",
    "sigma1",
    "sigma3",
    "stress_ratio",
    "rm_deg",
    "coordination",
    "mech_coordination",
    "inertial_number",
    "unbalanced_ratio",
    "porosity",
    "kinetic_energy",
    "contacts",
];

/// One history row in memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub step: u64,
    pub time: f64,
    pub phase: String,
    pub values: Vec<f64>,
}

impl Row {
    /// Value of a numeric column by name (not `step`, `time`, `phase`).
    pub fn get(&self, header: &[String], name: &str) -> Option<f64> {
        header
            .iter()
            .position(|h| h == name)
            .and_then(|i| i.checked_sub(3))
            .map(|i| self.values[i])
    }
}

#[derive(Resource, Default)]
pub struct HistoryWriter {
    pub every: u64,
    file: Option<BufWriter<File>>,
    pub header: Vec<String>,
    pub rows: Vec<Row>,
    pub error: Option<String>,
    /// Bytes written to the file so far (header included): a checkpoint
    /// records it and a resume truncates the file back to it.
    pub(crate) written: u64,
}

impl HistoryWriter {
    pub fn new(every: u64) -> Self {
        Self {
            every: every.max(1),
            ..Default::default()
        }
    }

    /// Write rows to `path` from now on (the header is written with the first row).
    pub fn open(&mut self, path: &Path) -> Result<(), String> {
        let f = File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        self.file = Some(BufWriter::new(f));
        self.written = 0;
        Ok(())
    }

    /// Continue `path` after a checkpoint: cut it back to the `written`
    /// bytes the checkpoint recorded (rows written after the checkpoint are
    /// dropped; they will be computed again) and append from there.
    pub fn open_append(&mut self, path: &Path) -> Result<(), String> {
        let lines = self.rows.len() as u64 + u64::from(!self.header.is_empty());
        self.file = Some(BufWriter::new(crate::core::output::reopen_truncated(
            path,
            self.written,
            lines,
        )?));
        Ok(())
    }

    /// Flush and sync the file to disk (before a checkpoint refers to it).
    pub fn sync(&mut self) -> Result<(), String> {
        if let Some(f) = self.file.as_mut() {
            f.flush()
                .and_then(|_| f.get_ref().sync_data())
                .map_err(|e| format!("history.csv: {e}"))?;
        }
        Ok(())
    }

    fn write_line(&mut self, line: &str) {
        if let Some(f) = self.file.as_mut() {
            let res = f
                .write_all(line.as_bytes())
                .and_then(|_| f.write_all(b"\n"))
                .and_then(|_| f.flush());
            match res {
                Ok(()) => self.written += line.len() as u64 + 1,
                Err(e) => self.error = Some(format!("history.csv: {e}")),
            }
        }
    }

    pub fn record(&mut self, clock: &Clock, obs: &Observables) {
        if self.header.is_empty() {
            self.header = COLUMNS.iter().map(|s| s.to_string()).collect();
            for w in &obs.walls {
                for s in ["pos", "sn", "st", "fn", "ft"] {
                    self.header.push(format!("{}_{s}", w.name));
                }
            }
            let line = self.header.join(",");
            self.write_line(&line);
        }
        let mut values = vec![
            obs.axial_strain,
            obs.lateral_strain,
            obs.deviatoric_strain(),
            obs.volumetric_strain(),
            obs.sigma1,
            obs.sigma3,
            obs.stress_ratio(),
            obs.rm_deg,
            obs.coordination,
            obs.mech_coordination,
            obs.inertial_number,
            obs.unbalanced_ratio,
            obs.porosity,
            obs.kinetic_energy,
            obs.contacts as f64,
        ];
        for w in &obs.walls {
            values.extend([
                w.position,
                w.normal_stress,
                w.shear_stress,
                w.normal_force,
                w.tangential_force,
            ]);
        }
        let phase = if obs.phase.is_empty() {
            "run".to_string()
        } else {
            obs.phase.clone()
        };
        if self.file.is_some() {
            let mut line = format!("{},{:e},{}", clock.step, clock.time, phase);
            for v in &values {
                line.push(',');
                line.push_str(&format!("{v:e}"));
            }
            self.write_line(&line);
        }
        self.rows.push(Row {
            step: clock.step,
            time: clock.time,
            phase,
            values,
        });
    }

    /// Index of a numeric column in `Row::values`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header
            .iter()
            .position(|h| h == name)
            .and_then(|i| i.checked_sub(3))
    }
}

/// Reads [`Clock`], [`Observables`]; appends to [`HistoryWriter`] every
/// `every` steps and at the last step of the run.
pub fn write_history(
    clock: Res<Clock>,
    obs: Res<Observables>,
    control: Res<RunControl>,
    mut w: ResMut<HistoryWriter>,
) {
    if clock.step.is_multiple_of(w.every) || control.stop.is_some() {
        w.record(&clock, &obs);
    }
}
