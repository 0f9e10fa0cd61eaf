//! Sweeps: many runs of scenes from one file (`grainbox sweep SPEC --out
//! DIR`). The sweep file ([`spec`]) names base scenes, a grid and/or a list
//! of `--set` overrides, and seeds; [`points`] expands it into named
//! points; [`exec`] runs each point as a child `grainbox run` (a crash or
//! a kill of one never takes the others with it); [`table`] gathers the
//! runs' `summary.json` into `sweep.csv`.
//!
//! The sweep directory (CONTRACT): `DIR/sweep.ron` (the sweep as it ran,
//! scene paths absolute), `DIR/runs/<point>/` (each a run directory, plus
//! `run.log` and `sweep_point.json`), `DIR/sweep.csv`. The same command
//! run again finishes only what is missing.
pub mod exec;
pub mod points;
pub mod report;
pub mod slurm;
pub mod spec;
pub mod study;
pub mod study_figures;
pub mod study_html;
pub mod study_markdown;
pub mod table;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

pub use exec::{Event, ExecOptions, Executor, Outcome, Status};
pub use points::Point;
pub use spec::{LoadedSweep, SweepSpec};

/// How a sweep runs.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// The sweep directory.
    pub out: PathBuf,
    /// Runs at a time.
    pub jobs: usize,
    /// The `grainbox` binary that runs each point.
    pub exe: PathBuf,
    /// Where the points run.
    pub executor: Executor,
}

/// A sweep's end: each point's outcome and where the table is.
#[derive(Clone, Debug)]
pub struct SweepReport {
    pub points: Vec<Point>,
    pub outcomes: Vec<Outcome>,
    pub table: PathBuf,
}

impl SweepReport {
    pub fn count(&self, word: &str) -> usize {
        self.outcomes
            .iter()
            .filter(|o| o.status.word() == word)
            .count()
    }
}

/// Read a sweep file and expand it into its points (the base scenes are
/// read for their names and seeds).
pub fn plan(spec_path: &Path) -> Result<(LoadedSweep, Vec<Point>), String> {
    let loaded = spec::load(spec_path)?;
    let points = points::expand(&loaded)?;
    Ok((loaded, points))
}

/// Write `DIR/sweep.ron`; a different one from an earlier sweep in the
/// same folder is replaced with a note (its finished runs are kept).
fn write_spec(out: &Path, loaded: &LoadedSweep) -> Result<(), String> {
    let path = out.join("sweep.ron");
    let text = spec::to_ron(&loaded.resolved());
    if let Ok(old) = std::fs::read_to_string(&path)
        && old != text
    {
        eprintln!(
            "note: {} differs from {}; runs of the same name already finished are kept",
            path.display(),
            loaded.path.display()
        );
    }
    crate::core::output::write_atomic(&path, text.as_bytes())
}

/// Run a sweep: every point not yet finished in `opts.out`, the table
/// rewritten after each point. `stop` (set by a signal handler) stops
/// starting points and asks the running ones to checkpoint. `on_event`
/// sees each start and end (for progress).
pub fn run(
    spec_path: &Path,
    opts: &SweepOptions,
    stop: &AtomicBool,
    mut on_event: impl FnMut(Event<'_>, &[Outcome]),
) -> Result<SweepReport, String> {
    let (loaded, points) = plan(spec_path)?;
    let runs = opts.out.join("runs");
    std::fs::create_dir_all(&runs).map_err(|e| format!("cannot create {}: {e}", runs.display()))?;
    let lock = exec::lock_dir(&opts.out)?;
    write_spec(&opts.out, &loaded)?;
    let table = opts.out.join("sweep.csv");
    table::write(
        &table,
        &points,
        &vec![Outcome::pending(); points.len()],
        &runs,
    )?;
    #[cfg(target_os = "linux")]
    let lock_fd = lock.as_ref().map(std::os::unix::io::AsRawFd::as_raw_fd);
    #[cfg(not(target_os = "linux"))]
    let lock_fd = None;
    let exec_opts = ExecOptions {
        exe: opts.exe.clone(),
        jobs: opts.jobs.max(1),
        executor: opts.executor.clone(),
    };
    let mut table_error = None;
    let outcomes = exec::execute(&points, &runs, &exec_opts, lock_fd, stop, |ev, all| {
        if let Event::Finished(..) = ev
            && let Err(e) = table::write(&table, &points, all, &runs)
        {
            table_error = Some(e);
        }
        on_event(ev, all);
    });
    table::write(&table, &points, &outcomes, &runs)?;
    if let Err(e) = report::write(&opts.out, &loaded.resolved().name, &points, &outcomes) {
        eprintln!("warning: {}: {e}", opts.out.join("report.html").display());
    }
    drop(lock);
    if let Some(e) = table_error {
        eprintln!("warning: {e}");
    }
    Ok(SweepReport {
        points,
        outcomes,
        table,
    })
}
