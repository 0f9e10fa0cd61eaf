//! The Slurm executor: the points not finished yet go to Slurm as one job
//! array per batch (`sbatch --array=0-N`, script and task list in
//! `DIR/slurm/`, see [`batch`]); task i runs `grainbox run` on its own run
//! directory, with `--resume` when a checkpoint is there. The driver polls
//! `scontrol -o show job` (no accounting database needed) until every task
//! is over, then reads each run directory exactly as the local executor
//! does, so `sweep.csv` is the same.
//!
//! Faults: tasks cut short by the cluster (time limit, preemption, node
//! failure, a kill by signal) are resubmitted in a new batch and resume
//! from their checkpoints (`--requeue` lets Slurm itself requeue on node
//! failure and preemption); a task cancelled by hand is left unfinished.
//! When `stop` turns true (Ctrl-C) the driver cancels its jobs, waits for
//! the runs to checkpoint and returns. Every submitted job is recorded in
//! `DIR/slurm/jobs.tsv`; the next driver on the same folder adopts the
//! recorded jobs that still have tasks in the queue (`squeue --me`, the
//! same id and batch script) instead of submitting their runs again.
pub mod batch;
pub mod query;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::exec::{self, EXIT_INTERRUPTED, Event, Found, Outcome, Status};
use super::points::Point;
use super::spec::ExecutorSpec;
use batch::{Files, TaskLine};
use query::TaskState;

/// The options each job array is submitted with.
#[derive(Clone, Debug, PartialEq)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// Per task, as `sbatch --time` takes it.
    pub time: Option<String>,
    pub cpus_per_task: Option<u32>,
    pub account: Option<String>,
    /// More `#SBATCH` lines, one option each.
    pub sbatch_args: Vec<String>,
    /// Write the batch script and the task list, submit nothing.
    pub dry_run: bool,
    /// Seconds between two looks at the queue.
    pub poll_seconds: f64,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        Self {
            partition: None,
            time: None,
            cpus_per_task: None,
            account: None,
            sbatch_args: Vec::new(),
            dry_run: false,
            poll_seconds: 2.0,
        }
    }
}

impl SlurmOptions {
    /// The options a sweep file's `executor:` section gives.
    pub fn from_spec(e: &ExecutorSpec) -> Self {
        Self {
            partition: e.partition.clone(),
            time: e.time.clone(),
            cpus_per_task: e.cpus_per_task,
            account: e.account.clone(),
            sbatch_args: e.sbatch_args.clone(),
            ..Self::default()
        }
    }
}

/// Times a point is submitted by one driver before it is left unfinished.
const MAX_SUBMITS: u32 = 4;
/// How long the driver waits for its cancelled runs to checkpoint.
const CANCEL_WAIT: Duration = Duration::from_secs(120);

/// Where one task of a live batch stands, as the driver saw it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Seen {
    Queued,
    Running,
    Over,
}

/// One task: its point (`None`: not this driver's to read), the run log's
/// length when it was submitted and the point's CPU seconds before it.
struct Task {
    point: Option<usize>,
    seen: Seen,
    from: u64,
    prior_cpu: Option<f64>,
}

/// A job array with tasks still to read.
struct Live {
    files: Files,
    job: u64,
    tasks: Vec<Task>,
    warned: bool,
}

/// What the driver shares between its steps.
struct Driver<'a> {
    points: &'a [Point],
    runs_dir: PathBuf,
    slurm_dir: PathBuf,
    exe: &'a Path,
    opts: &'a SlurmOptions,
    name: String,
    live: Vec<Live>,
    outcomes: Vec<Outcome>,
    submits: Vec<u32>,
}

/// Run every point not finished yet through Slurm and return each point's
/// outcome (in the points' order); reads and writes `runs_dir`'s run
/// directories and `runs_dir/../slurm/`. `on_event` sees each task start
/// (when Slurm shows it running) and each point's end.
pub fn execute(
    points: &[Point],
    runs_dir: &Path,
    exe: &Path,
    opts: &SlurmOptions,
    stop: &AtomicBool,
    mut on_event: impl FnMut(Event<'_>, &[Outcome]),
) -> Vec<Outcome> {
    let mut d = Driver::new(points, runs_dir, exe, opts);
    let adopted = d.adopt();
    let owned = adopted
        .as_ref()
        .map_or(vec![false; points.len()], Clone::clone);
    let mut pending = d.unfinished(&owned, &mut on_event);
    if let Err(e) = adopted {
        // Without knowing what is queued, submitting could run a point twice.
        eprintln!("error: slurm: {e}");
        for i in pending {
            d.outcomes[i].status = Status::Failed(format!("slurm: {e}"));
            on_event(Event::Finished(i, &points[i], &d.outcomes[i]), &d.outcomes);
        }
        return d.outcomes;
    }
    if opts.dry_run {
        d.dry_run(&pending);
        return d.outcomes;
    }
    let mut cancelled: Option<Instant> = None;
    loop {
        let stopping = stop.load(Ordering::SeqCst);
        if !pending.is_empty() && !stopping {
            d.submit(std::mem::take(&mut pending), &mut on_event);
        }
        if stopping && cancelled.is_none() {
            d.cancel();
            cancelled = Some(Instant::now());
        }
        if d.live.is_empty() && (pending.is_empty() || stopping) {
            break;
        }
        d.poll(&mut pending, stopping, &mut on_event);
        if d.live.is_empty() && (pending.is_empty() || stop.load(Ordering::SeqCst)) {
            break;
        }
        if cancelled.is_some_and(|t| t.elapsed() > CANCEL_WAIT) {
            eprintln!("warning: slurm: cancelled jobs still running after {CANCEL_WAIT:?}");
            break;
        }
        if !d.live.is_empty() {
            nap(opts.poll_seconds, stop, stopping);
        }
    }
    d.outcomes
}

/// Sleep `secs` (at least 0.1 s), waking early when `stop` turns true.
fn nap(secs: f64, stop: &AtomicBool, stopping: bool) {
    let end = Instant::now() + Duration::from_secs_f64(secs.max(0.1));
    while Instant::now() < end {
        if !stopping && stop.load(Ordering::SeqCst) {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

impl<'a> Driver<'a> {
    fn new(points: &'a [Point], runs_dir: &Path, exe: &'a Path, opts: &'a SlurmOptions) -> Self {
        let runs_dir = std::path::absolute(runs_dir).unwrap_or_else(|_| runs_dir.to_path_buf());
        let sweep_dir = runs_dir
            .parent()
            .map_or(runs_dir.clone(), Path::to_path_buf);
        let name = sweep_dir
            .file_name()
            .map_or("sweep".into(), |n| n.to_string_lossy().into_owned());
        Self {
            points,
            slurm_dir: sweep_dir.join("slurm"),
            runs_dir,
            exe,
            opts,
            name: format!("grainbox-{name}"),
            live: Vec::new(),
            outcomes: vec![Outcome::pending(); points.len()],
            submits: vec![0; points.len()],
        }
    }

    fn dir(&self, i: usize) -> PathBuf {
        self.runs_dir.join(&self.points[i].name)
    }

    /// Take over the recorded jobs that still have tasks in the queue; the
    /// points they hold (a point belongs to its latest batch; a finished
    /// run belongs to none).
    fn adopt(&mut self) -> Result<Vec<bool>, String> {
        let mut owned = vec![false; self.points.len()];
        let recorded = batch::recorded_jobs(&self.slurm_dir);
        if recorded.is_empty() {
            return Ok(owned);
        }
        let queued = query::queued_jobs()?;
        let mut live: Vec<Live> = Vec::new();
        for (job, k) in recorded {
            let files = Files {
                dir: self.slurm_dir.clone(),
                k,
            };
            // The same id and script: a job id of another cluster or of
            // before a reinstall is not this batch.
            let script = files.script().display().to_string();
            if !queued.iter().any(|(j, cmd)| *j == job && *cmd == script) {
                continue;
            }
            let tasks = batch::read_list(&files)
                .iter()
                .map(|d| {
                    let point = (0..self.points.len()).find(|&i| &self.dir(i) == d);
                    let finished = matches!(exec::found(d), Found::Final(_));
                    self.task(point.filter(|_| !finished))
                })
                .collect();
            live.push(Live {
                files,
                job,
                tasks,
                warned: false,
            });
        }
        live.sort_by_key(|b| b.files.k);
        for b in live.iter_mut().rev() {
            for t in &mut b.tasks {
                match t.point {
                    Some(i) if owned[i] => t.point = None,
                    Some(i) => owned[i] = true,
                    None => {}
                }
            }
            eprintln!(
                "slurm: job {} ({}) is still in the queue: waiting for it",
                b.job,
                b.files.script().display()
            );
        }
        self.live = live;
        Ok(owned)
    }

    /// A task for point `i` as its run directory stands now.
    fn task(&self, point: Option<usize>) -> Task {
        let (from, prior_cpu) = point.map_or((0, None), |i| {
            let dir = self.dir(i);
            match exec::found(&dir) {
                Found::Resume(cpu) => {
                    let len = std::fs::metadata(dir.join(exec::LOG)).map_or(0, |m| m.len());
                    (len, cpu)
                }
                _ => (0, None),
            }
        });
        Task {
            point,
            seen: Seen::Queued,
            from,
            prior_cpu,
        }
    }

    /// The points neither finished nor held by an adopted job; the finished
    /// ones get their outcome (and an event) now.
    fn unfinished(
        &mut self,
        owned: &[bool],
        on_event: &mut impl FnMut(Event<'_>, &[Outcome]),
    ) -> Vec<usize> {
        let mut pending = Vec::new();
        for (i, _) in owned.iter().enumerate().filter(|(_, o)| !**o) {
            match exec::found(&self.dir(i)) {
                Found::Final(o) => {
                    self.outcomes[i] = o;
                    on_event(
                        Event::Finished(i, &self.points[i], &self.outcomes[i]),
                        &self.outcomes,
                    );
                }
                _ => pending.push(i),
            }
        }
        pending
    }

    /// The task list lines of `points`: each run directory and the
    /// arguments of its fresh start.
    fn lines(&self, points: &[usize]) -> Vec<TaskLine> {
        points
            .iter()
            .map(|&i| {
                let dir = self.dir(i);
                let mut args = vec![
                    self.points[i].scene.display().to_string(),
                    "--out".into(),
                    dir.display().to_string(),
                ];
                for s in self.points[i].set_args() {
                    args.extend(["--set".into(), s]);
                }
                TaskLine { dir, args }
            })
            .collect()
    }

    fn write_batch(&self, points: &[usize]) -> Result<Files, String> {
        let files = Files {
            dir: self.slurm_dir.clone(),
            k: batch::next_index(&self.slurm_dir),
        };
        batch::write(&files, &self.lines(points), self.exe, &self.name, self.opts)?;
        Ok(files)
    }

    fn dry_run(&self, points: &[usize]) {
        if points.is_empty() {
            println!("slurm: every point is finished or queued; nothing to submit");
            return;
        }
        match self.write_batch(points) {
            Ok(f) => println!(
                "slurm: wrote {} ({} tasks, list {}); submit it with `sbatch {}`",
                f.script().display(),
                points.len(),
                f.list().display(),
                f.script().display()
            ),
            Err(e) => eprintln!("error: slurm: {e}"),
        }
    }

    /// Submit `points` as one job array; on failure they are failed for
    /// now (no record is written: the next sweep tries them again).
    fn submit(&mut self, points: Vec<usize>, on_event: &mut impl FnMut(Event<'_>, &[Outcome])) {
        let tasks: Vec<Task> = points.iter().map(|&i| self.task(Some(i))).collect();
        let submitted = self.write_batch(&points).and_then(|files| {
            let job = query::sbatch(&files.script())?;
            Ok((files, job))
        });
        match submitted {
            Ok((files, job)) => {
                if let Err(e) = batch::record_job(&self.slurm_dir, job, files.k) {
                    eprintln!("warning: {e}");
                }
                eprintln!(
                    "slurm: submitted job {job}: {} runs ({})",
                    points.len(),
                    files.script().display()
                );
                for &i in &points {
                    self.submits[i] += 1;
                }
                self.live.push(Live {
                    files,
                    job,
                    tasks,
                    warned: false,
                });
            }
            Err(e) => {
                eprintln!("error: slurm: {e}");
                for i in points {
                    self.outcomes[i] = Outcome {
                        status: Status::Failed(format!("not submitted: {e}")),
                        cpu_seconds: None,
                    };
                    on_event(
                        Event::Finished(i, &self.points[i], &self.outcomes[i]),
                        &self.outcomes,
                    );
                }
            }
        }
    }

    /// Cancel every live job (Ctrl-C): the runs get SIGTERM and checkpoint.
    fn cancel(&mut self) {
        let jobs: Vec<u64> = self.live.iter().map(|b| b.job).collect();
        if jobs.is_empty() {
            return;
        }
        match query::scancel(&jobs) {
            Ok(()) => {
                eprintln!("slurm: cancelled jobs {jobs:?}; waiting for the runs to checkpoint")
            }
            Err(e) => eprintln!("warning: slurm: {e}"),
        }
    }

    /// Look at each live job once: report starts, read the ends, queue the
    /// points worth resubmitting into `pending`, drop the jobs that are over.
    fn poll(
        &mut self,
        pending: &mut Vec<usize>,
        stopping: bool,
        on_event: &mut impl FnMut(Event<'_>, &[Outcome]),
    ) {
        let mut live = std::mem::take(&mut self.live);
        for b in &mut live {
            let states = match query::job_tasks(b.job) {
                Ok(Some(s)) => s,
                // Slurm forgot the job: whatever is not over ended unseen.
                Ok(None) => (0..b.tasks.len()).map(|t| forgotten(t, b.job)).collect(),
                Err(e) => {
                    if !b.warned {
                        eprintln!("warning: slurm: {e} (trying again)");
                        b.warned = true;
                    }
                    continue;
                }
            };
            for st in states {
                let Some(task) = b.tasks.get_mut(st.task) else {
                    continue;
                };
                let Some(i) = task.point.filter(|_| task.seen != Seen::Over) else {
                    continue;
                };
                if !st.is_final() {
                    if st.state == "RUNNING" && task.seen == Seen::Queued {
                        task.seen = Seen::Running;
                        on_event(Event::Started(i, &self.points[i]), &self.outcomes);
                    }
                    continue;
                }
                task.seen = Seen::Over;
                let (from, prior) = (task.from, task.prior_cpu);
                let again = self.finish(i, &b.files, &st, from, prior, stopping);
                if again && self.submits[i] < MAX_SUBMITS {
                    pending.push(i);
                } else {
                    on_event(
                        Event::Finished(i, &self.points[i], &self.outcomes[i]),
                        &self.outcomes,
                    );
                }
            }
        }
        live.retain(|b| {
            b.tasks
                .iter()
                .any(|t| t.point.is_some() && t.seen != Seen::Over)
        });
        self.live = live;
    }

    /// Point `i`'s outcome from its task's end and its run directory,
    /// recorded in the directory and reported when it failed; whether it
    /// is worth resubmitting.
    fn finish(
        &mut self,
        i: usize,
        files: &Files,
        st: &TaskState,
        from: u64,
        prior_cpu: Option<f64>,
        stopping: bool,
    ) -> bool {
        let dir = self.dir(i);
        let log = dir.join(exec::LOG);
        let (status, again) = classify(st, &dir, &log, from);
        let cpu_seconds = match (prior_cpu, batch::cpu_seconds(files, st.task)) {
            (Some(a), Some(b)) => Some(a + b),
            (a, b) => a.or(b),
        };
        let o = Outcome {
            status,
            cpu_seconds,
        };
        // A task cancelled before it ran has no run directory to record in.
        if dir.is_dir()
            && let Err(e) = exec::write_record(&dir, &o)
        {
            eprintln!("warning: {}: {e}", self.points[i].name);
        }
        let again = again && !stopping;
        if matches!(o.status, Status::Failed(_) | Status::Killed(_)) {
            report(&self.points[i].name, files, st, &log, from, again);
        } else if again {
            eprintln!(
                "slurm: {} {} ({}); resubmitting it",
                self.points[i].name,
                st.state,
                o.status.word()
            );
        }
        self.outcomes[i] = o;
        again
    }
}

/// A task Slurm no longer knows (its state unknown).
fn forgotten(task: usize, job: u64) -> TaskState {
    TaskState {
        task,
        job_id: job,
        state: "UNKNOWN".into(),
        exit_code: 0,
        signal: 0,
        restarts: 0,
    }
}

/// What a task's end means for its point, and whether to resubmit it:
/// done only with `summary.json` and no checkpoint; exit code 4 (stopped
/// with a checkpoint) resubmitted when the cluster cut it short; killed by
/// a signal resubmitted; cancelled by hand left unfinished; any other exit
/// code a failure with the run's first error line.
fn classify(st: &TaskState, dir: &Path, log: &Path, from: u64) -> (Status, bool) {
    let checkpoint = dir.join(crate::sim::checkpoint::FILE_NAME).is_file();
    let done = dir.join("summary.json").is_file() && !checkpoint;
    let signal = match (st.signal, st.exit_code) {
        (0, c) if c > 128 => c - 128,
        (s, _) => s,
    };
    if st.state == "UNKNOWN" {
        return if done {
            (Status::Done, false)
        } else {
            (Status::Interrupted, true)
        };
    }
    if st.exit_code == 0 && signal == 0 && (st.state == "COMPLETED" || done) {
        return if done {
            (Status::Done, false)
        } else {
            (
                Status::Failed("the run wrote no summary.json".into()),
                false,
            )
        };
    }
    if st.exit_code == EXIT_INTERRUPTED {
        (Status::Interrupted, st.cut_short())
    } else if st.state == "CANCELLED" {
        (Status::Interrupted, false)
    } else if signal != 0 {
        (Status::Killed(signal), true)
    } else if st.cut_short() {
        (Status::Interrupted, true)
    } else {
        let e = exec::first_error(log, from);
        (
            Status::Failed(e.unwrap_or_else(|| format!("exit code {}", st.exit_code))),
            false,
        )
    }
}

/// A failed task on stderr: its state, exit code and the tail of its
/// output (the run's `run.log`, then Slurm's log of the task).
fn report(name: &str, files: &Files, st: &TaskState, log: &Path, from: u64, again: bool) {
    eprintln!(
        "slurm: {name} (job {}, task {} of {}): {}, exit code {}:{}{}",
        st.job_id,
        st.task,
        files.script().display(),
        st.state,
        st.exit_code,
        st.signal,
        if again { "; resubmitting it" } else { "" }
    );
    for (path, from) in [(log.to_path_buf(), from), (files.log(st.task), 0)] {
        let lines = batch::tail(&path, from, 6);
        if !lines.is_empty() {
            eprintln!("  last lines of {}:", path.display());
            for l in lines {
                eprintln!("    {l}");
            }
        }
    }
}
