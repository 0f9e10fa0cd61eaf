//! The executors: [`Executor::Local`] here, [`Executor::Slurm`] in
//! [`super::slurm`] (each batch of points one Slurm job array; the run
//! directories mean the same to both).
//!
//! The local executor: each point runs as a child process of this same
//! binary (`grainbox run … --quiet`), at most `jobs` at a time. A child
//! isolates a crash, and killing the driver (even with SIGKILL) costs at
//! most the unfinished runs' last steps: on Linux each child gets SIGTERM
//! when the driver dies, writes its checkpoint and stops, and the next
//! driver on the same folder waits for it (`sweep.lock`) before resuming.
//!
//! What a run directory says about its point:
//! - `sweep_point.json` with status `failed`: failed before (bad input, a
//!   guard stopped it); not retried (remove the folder to try again); a
//!   run whose process died of a signal is retried;
//! - `summary.json` and no `checkpoint.bin`: finished; never redone;
//! - `checkpoint.bin`: unfinished; continued with `grainbox run --resume`;
//! - neither: started afresh in an emptied folder.
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, mpsc};
use std::time::Duration;

use serde_json::json;

use super::points::Point;

/// The record the driver leaves in each run directory it ran.
pub const RECORD: &str = "sweep_point.json";
/// The child's stdout and stderr (appended on each resume).
pub const LOG: &str = "run.log";
/// The exit code of `grainbox run` interrupted with a checkpoint.
pub(super) const EXIT_INTERRUPTED: i32 = 4;

/// Where a point stands.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Pending,
    Done,
    /// The first line of the error.
    Failed(String),
    /// Stopped by a signal with a checkpoint: the next sweep resumes it.
    Interrupted,
    /// The run's process died of this signal (a crash, the OOM killer):
    /// a failure in the table, retried by the next sweep.
    Killed(i32),
}

impl Status {
    pub fn word(&self) -> &'static str {
        match self {
            Status::Pending => "pending",
            Status::Done => "done",
            Status::Failed(_) | Status::Killed(_) => "failed",
            Status::Interrupted => "interrupted",
        }
    }

    /// The first line of the failure (empty unless failed).
    pub fn error(&self) -> String {
        match self {
            Status::Failed(e) => e.clone(),
            Status::Killed(s) => format!("killed by signal {s}"),
            _ => String::new(),
        }
    }

    /// The status as `sweep_point.json` records it: only `failed` is final.
    pub(super) fn record_word(&self) -> &'static str {
        match self {
            Status::Killed(_) => "killed",
            other => other.word(),
        }
    }
}

/// A point's result: its status and the CPU seconds (user + system) of the
/// child processes that ran it.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub status: Status,
    pub cpu_seconds: Option<f64>,
}

impl Outcome {
    pub fn pending() -> Self {
        Self {
            status: Status::Pending,
            cpu_seconds: None,
        }
    }
}

/// Where the points run.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Executor {
    /// Child processes of this driver, `jobs` at a time.
    #[default]
    Local,
    /// Slurm job arrays (`jobs` is then Slurm's business).
    Slurm(super::slurm::SlurmOptions),
}

/// How to run the points.
#[derive(Clone, Debug)]
pub struct ExecOptions {
    /// The `grainbox` binary the children (or the Slurm tasks) run.
    pub exe: PathBuf,
    /// Runs at a time (at least 1; the local executor's).
    pub jobs: usize,
    /// Where the points run.
    pub executor: Executor,
}

impl ExecOptions {
    /// Local children of `exe`, `jobs` at a time.
    pub fn local(exe: PathBuf, jobs: usize) -> Self {
        Self {
            exe,
            jobs,
            executor: Executor::Local,
        }
    }
}

/// What the executor reports while it works.
pub enum Event<'a> {
    Started(usize, &'a Point),
    Finished(usize, &'a Point, &'a Outcome),
}

/// What a run directory holds, read before running its point.
pub(super) enum Found {
    Final(Outcome),
    Resume(Option<f64>),
    Fresh,
}

fn read_record(dir: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join(RECORD)).ok()?;
    serde_json::from_str(&text).ok()
}

pub(super) fn found(dir: &Path) -> Found {
    let rec = read_record(dir);
    let field = |k: &str| rec.as_ref().and_then(|r| r.get(k).cloned());
    let cpu = field("cpu_seconds").and_then(|v| v.as_f64());
    let status = field("status").and_then(|v| v.as_str().map(str::to_string));
    if status.as_deref() == Some("failed") {
        let error = field("error")
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        return Found::Final(Outcome {
            status: Status::Failed(error),
            cpu_seconds: cpu,
        });
    }
    let checkpoint = dir.join(crate::sim::checkpoint::FILE_NAME).is_file();
    if dir.join("summary.json").is_file() && !checkpoint {
        return Found::Final(Outcome {
            status: Status::Done,
            cpu_seconds: cpu,
        });
    }
    if checkpoint {
        Found::Resume(cpu)
    } else {
        Found::Fresh
    }
}

pub(super) fn write_record(dir: &Path, o: &Outcome) -> Result<(), String> {
    let v = json!({
        "status": o.status.record_word(),
        "error": o.status.error(),
        "cpu_seconds": o.cpu_seconds,
    });
    let text = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?;
    crate::core::output::write_atomic(&dir.join(RECORD), text.as_bytes())
}

/// The first `error:` line the child wrote after `from` (else its last
/// line), without the `error: ` prefix.
pub(super) fn first_error(log: &Path, from: u64) -> Option<String> {
    let bytes = std::fs::read(log).ok()?;
    let tail = String::from_utf8_lossy(bytes.get(from as usize..).unwrap_or(&[])).into_owned();
    let lines: Vec<&str> = tail
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let line = lines
        .iter()
        .find(|l| l.starts_with("error:"))
        .or(lines.last())?;
    Some(line.trim_start_matches("error:").trim().to_string())
}

/// The pids of the children now running (to pass a stop signal on).
type Running = Mutex<Vec<u32>>;

/// Run one point's child to its end in `dir`; reads and writes `dir`.
fn run_point(p: &Point, dir: &Path, prior_cpu: Option<f64>, resume: bool, ctx: &Ctx) -> Outcome {
    let fail = |e: String| Outcome {
        status: Status::Failed(e),
        cpu_seconds: prior_cpu,
    };
    let mut args: Vec<String> = vec!["run".into()];
    if resume {
        args.extend(["--resume".into(), dir.display().to_string()]);
    } else {
        if dir.exists()
            && let Err(e) = std::fs::remove_dir_all(dir)
        {
            return fail(format!("cannot clear {}: {e}", dir.display()));
        }
        args.push(p.scene.display().to_string());
        args.extend(["--out".into(), dir.display().to_string()]);
        for s in p.set_args() {
            args.extend(["--set".into(), s]);
        }
    }
    args.push("--quiet".into());
    if let Err(e) = std::fs::create_dir_all(dir) {
        return fail(format!("cannot create {}: {e}", dir.display()));
    }
    let log_path = dir.join(LOG);
    let from = std::fs::metadata(&log_path).map_or(0, |m| m.len());
    let opened = File::options().create(true).append(true).open(&log_path);
    let Some((log, log2)) = opened.ok().and_then(|f| f.try_clone().ok().map(|g| (f, g))) else {
        return fail(format!("cannot open {}", log_path.display()));
    };
    let mut cmd = Command::new(&ctx.opts.exe);
    cmd.args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(log))
        .stderr(Stdio::from(log2));
    platform::prepare(&mut cmd, ctx.lock_fd);
    let child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => return fail(format!("cannot start {}: {e}", ctx.opts.exe.display())),
    };
    let pid = child.id();
    lock(&ctx.running).push(pid);
    let waited = platform::wait(child);
    lock(&ctx.running).retain(|&q| q != pid);
    let (exit, cpu) = match waited {
        Ok(x) => x,
        Err(e) => return fail(format!("lost the run's process: {e}")),
    };
    let cpu_seconds = match (prior_cpu, cpu) {
        (Some(a), Some(b)) => Some(a + b),
        (a, b) => a.or(b),
    };
    let status = match exit {
        platform::Exit::Code(0) if dir.join("summary.json").is_file() => Status::Done,
        platform::Exit::Code(0) => Status::Failed("the run wrote no summary.json".into()),
        platform::Exit::Code(EXIT_INTERRUPTED) => Status::Interrupted,
        platform::Exit::Code(c) => {
            Status::Failed(first_error(&log_path, from).unwrap_or_else(|| format!("exit code {c}")))
        }
        platform::Exit::Signal(s) => Status::Killed(s),
    };
    Outcome {
        status,
        cpu_seconds,
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// What every worker shares.
struct Ctx<'a> {
    opts: &'a ExecOptions,
    lock_fd: Option<i32>,
    running: Running,
    stop: &'a AtomicBool,
}

/// One point from its run directory's state to its outcome, recorded in
/// the directory.
fn point_outcome(
    i: usize,
    p: &Point,
    runs_dir: &Path,
    ctx: &Ctx,
    tx: &mpsc::Sender<(usize, Option<Outcome>)>,
) -> Outcome {
    let dir = runs_dir.join(&p.name);
    let (prior, resume) = match found(&dir) {
        Found::Final(o) => return o,
        Found::Resume(cpu) => (cpu, true),
        Found::Fresh => (None, false),
    };
    let _ = tx.send((i, None));
    let o = run_point(p, &dir, prior, resume, ctx);
    if o.status != Status::Pending
        && let Err(e) = write_record(&dir, &o)
    {
        eprintln!("warning: {}: {e}", p.name);
    }
    o
}

/// Run every point not finished yet with `opts.executor` and return each
/// point's outcome (in the points' order). `on_event` sees each start and
/// end on the calling thread. When `stop` turns true (a signal), no new
/// point starts and the running ones are asked to checkpoint (SIGTERM to
/// local children, `scancel` of the Slurm jobs). `lock_fd` (the sweep
/// directory's lock) is kept open in local children.
pub fn execute(
    points: &[Point],
    runs_dir: &Path,
    opts: &ExecOptions,
    lock_fd: Option<i32>,
    stop: &AtomicBool,
    on_event: impl FnMut(Event<'_>, &[Outcome]),
) -> Vec<Outcome> {
    match &opts.executor {
        Executor::Local => execute_local(points, runs_dir, opts, lock_fd, stop, on_event),
        Executor::Slurm(s) => super::slurm::execute(points, runs_dir, &opts.exe, s, stop, on_event),
    }
}

/// The local executor: `opts.jobs` children at a time.
fn execute_local(
    points: &[Point],
    runs_dir: &Path,
    opts: &ExecOptions,
    lock_fd: Option<i32>,
    stop: &AtomicBool,
    mut on_event: impl FnMut(Event<'_>, &[Outcome]),
) -> Vec<Outcome> {
    let mut outcomes = vec![Outcome::pending(); points.len()];
    let ctx = Ctx {
        opts,
        lock_fd,
        running: Mutex::new(Vec::new()),
        stop,
    };
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<(usize, Option<Outcome>)>();
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.clamp(1, points.len().max(1)) {
            let tx = tx.clone();
            let (ctx, next) = (&ctx, &next);
            scope.spawn(move || {
                while !ctx.stop.load(Ordering::SeqCst) {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(p) = points.get(i) else { break };
                    let o = point_outcome(i, p, runs_dir, ctx, &tx);
                    let _ = tx.send((i, Some(o)));
                }
            });
        }
        drop(tx);
        let mut forwarded = false;
        loop {
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok((i, None)) => on_event(Event::Started(i, &points[i]), &outcomes),
                Ok((i, Some(o))) => {
                    outcomes[i] = o;
                    on_event(Event::Finished(i, &points[i], &outcomes[i]), &outcomes);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            if stop.load(Ordering::SeqCst) && !forwarded {
                forwarded = true;
                for &pid in lock(&ctx.running).iter() {
                    platform::terminate(pid);
                }
            }
        }
    });
    outcomes
}

/// Hold `DIR/sweep.lock` for as long as this driver and its children live
/// (on Linux; elsewhere nothing is locked): a second driver on the same
/// folder, or one restarted while the children of a killed one still
/// write their checkpoints, waits here.
pub fn lock_dir(dir: &Path) -> Result<Option<File>, String> {
    platform::lock_dir(dir)
}

#[cfg(target_os = "linux")]
mod platform {
    use std::fs::File;
    use std::io;
    use std::os::unix::io::AsRawFd;
    use std::os::unix::process::CommandExt;
    use std::path::Path;
    use std::process::{Child, Command};

    pub enum Exit {
        Code(i32),
        Signal(i32),
    }

    /// The child gets SIGTERM when the driver dies, and keeps the lock's
    /// file descriptor open (so the lock lasts until it ends).
    pub fn prepare(cmd: &mut Command, keep_fd: Option<i32>) {
        let parent = std::process::id() as libc::pid_t;
        // SAFETY: between fork and exec the closure makes only
        // async-signal-safe calls (prctl, getppid, fcntl) and allocates nothing.
        unsafe {
            cmd.pre_exec(move || {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                if libc::getppid() != parent {
                    return Err(io::Error::from_raw_os_error(libc::ESRCH));
                }
                if let Some(fd) = keep_fd {
                    libc::fcntl(fd, libc::F_SETFD, 0);
                }
                Ok(())
            });
        }
    }

    /// Wait for the child and take its CPU time (user + system, all its
    /// threads) from `wait4`.
    pub fn wait(child: Child) -> io::Result<(Exit, Option<f64>)> {
        let pid = child.id() as libc::pid_t;
        let mut status: libc::c_int = 0;
        // SAFETY: `rusage` is plain data; zero is a valid value.
        let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
        loop {
            // SAFETY: valid pointers to locals; `pid` is our own child.
            let r = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
            if r == pid {
                break;
            }
            let e = io::Error::last_os_error();
            if e.kind() != io::ErrorKind::Interrupted {
                return Err(e);
            }
        }
        drop(child);
        let secs = |t: libc::timeval| t.tv_sec as f64 + 1e-6 * t.tv_usec as f64;
        let cpu = secs(ru.ru_utime) + secs(ru.ru_stime);
        let exit = if libc::WIFEXITED(status) {
            Exit::Code(libc::WEXITSTATUS(status))
        } else if libc::WIFSIGNALED(status) {
            Exit::Signal(libc::WTERMSIG(status))
        } else {
            Exit::Code(-1)
        };
        Ok((exit, Some(cpu)))
    }

    pub fn terminate(pid: u32) {
        // SAFETY: a plain signal to a child this driver started and has not reaped.
        unsafe {
            libc::kill(pid as libc::pid_t, libc::SIGTERM);
        }
    }

    pub fn lock_dir(dir: &Path) -> Result<Option<File>, String> {
        let path = dir.join("sweep.lock");
        let f = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        let fd = f.as_raw_fd();
        // SAFETY: `fd` is an open file descriptor owned by `f`.
        if unsafe { libc::flock(fd, libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            eprintln!(
                "grainbox: waiting for another sweep (or the runs of a stopped one) in {} to end",
                dir.display()
            );
            // SAFETY: as above.
            if unsafe { libc::flock(fd, libc::LOCK_EX) } != 0 {
                return Err(format!(
                    "cannot lock {}: {}",
                    path.display(),
                    io::Error::last_os_error()
                ));
            }
        }
        Ok(Some(f))
    }
}

#[cfg(not(target_os = "linux"))]
mod platform {
    use std::fs::File;
    use std::io;
    use std::path::Path;
    use std::process::{Child, Command};

    pub enum Exit {
        Code(i32),
        Signal(i32),
    }

    pub fn prepare(_cmd: &mut Command, _keep_fd: Option<i32>) {}

    pub fn wait(mut child: Child) -> io::Result<(Exit, Option<f64>)> {
        let s = child.wait()?;
        Ok((s.code().map_or(Exit::Signal(0), Exit::Code), None))
    }

    pub fn terminate(_pid: u32) {}

    pub fn lock_dir(_dir: &Path) -> Result<Option<File>, String> {
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir_with(name: &str, files: &[(&str, &str)]) -> PathBuf {
        let d = std::env::temp_dir().join(format!("grainbox-exec-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        for (f, text) in files {
            std::fs::write(d.join(f), text).unwrap();
        }
        d
    }

    fn kind(f: Found) -> String {
        match f {
            Found::Final(o) => o.status.word().to_string(),
            Found::Resume(_) => "resume".into(),
            Found::Fresh => "fresh".into(),
        }
    }

    #[test]
    fn a_run_directory_tells_what_to_do() {
        let ck = crate::sim::checkpoint::FILE_NAME;
        let failed = r#"{"status": "failed", "error": "bad", "cpu_seconds": 1.0}"#;
        let killed = r#"{"status": "killed", "error": "", "cpu_seconds": 1.0}"#;
        type Case<'a> = (&'a str, Vec<(&'a str, &'a str)>, &'a str);
        let cases: [Case; 6] = [
            ("empty", vec![], "fresh"),
            ("finished", vec![("summary.json", "{}")], "done"),
            (
                "checkpoint",
                vec![("summary.json", "{}"), (ck, "")],
                "resume",
            ),
            ("failed", vec![(RECORD, failed), (ck, "")], "failed"),
            ("killed", vec![(RECORD, killed)], "fresh"),
            ("killed_ck", vec![(RECORD, killed), (ck, "")], "resume"),
        ];
        for (name, files, want) in cases {
            let d = dir_with(name, &files);
            assert_eq!(kind(found(&d)), want, "{name}");
            let _ = std::fs::remove_dir_all(&d);
        }
    }
}
