//! `grainbox sweep SPEC --out DIR [--jobs N] [--executor local|slurm …]`:
//! run every point of a sweep file as a child `grainbox run` (or as Slurm
//! job array tasks) and gather `DIR/sweep.csv`. Exit codes: 0 every point
//! done, 2 bad input, 3 some point failed, 4 interrupted (run the same
//! command again to finish).
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use crate::sweep::slurm::SlurmOptions;
use crate::sweep::spec::{EXECUTORS, ExecutorSpec};
use crate::sweep::{Event, Executor, Status};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(clap::Args)]
pub struct SweepArgs {
    /// The sweep file (RON), e.g. scenes/study/seed_study_quick.ron.
    spec: PathBuf,
    /// The sweep directory (default runs/<sweep file name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Runs at a time (local executor).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// List the points and their commands, run nothing (with Slurm: write
    /// the batch script and its task list into DIR/slurm/, submit nothing).
    #[arg(long)]
    dry_run: bool,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    executor: ExecutorArgs,
}

/// `--executor` and the Slurm executor's options (over a sweep file's
/// `executor:` section); any command that runs sweep points can flatten it.
#[derive(clap::Args)]
pub(super) struct ExecutorArgs {
    /// Where the points run: child processes here, or Slurm job arrays
    /// (default: the sweep file's `executor:` section, else local).
    #[arg(long, value_parser = EXECUTORS)]
    executor: Option<String>,
    /// Slurm partition (`sbatch --partition`).
    #[arg(long)]
    partition: Option<String>,
    /// Time limit of each task (`sbatch --time`, e.g. 00:30:00).
    #[arg(long)]
    time: Option<String>,
    /// CPUs per task (`sbatch --cpus-per-task`).
    #[arg(long)]
    cpus_per_task: Option<u32>,
    /// Account to charge (`sbatch --account`).
    #[arg(long)]
    account: Option<String>,
    /// One more sbatch option, e.g. --sbatch-arg=--qos=long (repeatable).
    #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
    /// Seconds between two looks at the Slurm queue.
    #[arg(long, default_value_t = 2.0)]
    poll: f64,
}

impl ExecutorArgs {
    fn any_slurm(&self) -> bool {
        self.partition.is_some()
            || self.time.is_some()
            || self.cpus_per_task.is_some()
            || self.account.is_some()
            || !self.sbatch_args.is_empty()
    }

    /// The executor: these flags over `section` (a sweep file's) over
    /// local; `dry_run` makes the Slurm executor submit nothing.
    pub(super) fn executor(
        &self,
        section: Option<ExecutorSpec>,
        dry_run: bool,
    ) -> Result<Executor, String> {
        let mut e = section.unwrap_or_else(|| ExecutorSpec {
            kind: "local".into(),
            ..ExecutorSpec::default()
        });
        if let Some(k) = &self.executor {
            e.kind = k.clone();
        }
        if e.kind != "slurm" {
            if self.any_slurm() {
                return Err("--partition, --time, --cpus-per-task, --account and --sbatch-arg need --executor slurm".into());
            }
            return Ok(Executor::Local);
        }
        self.slurm(e, dry_run)
    }

    fn slurm(&self, mut e: ExecutorSpec, dry_run: bool) -> Result<Executor, String> {
        let s = self;
        e.partition = s.partition.clone().or(e.partition);
        e.time = s.time.clone().or(e.time);
        e.cpus_per_task = s.cpus_per_task.or(e.cpus_per_task);
        e.account = s.account.clone().or(e.account);
        e.sbatch_args.extend(s.sbatch_args.iter().cloned());
        e.validate()?;
        if !(s.poll.is_finite() && s.poll > 0.0) {
            return Err(format!("--poll {}: expected seconds > 0", s.poll));
        }
        Ok(Executor::Slurm(SlurmOptions {
            dry_run,
            poll_seconds: s.poll,
            ..SlurmOptions::from_spec(&e)
        }))
    }
}

/// The executor of `grainbox sweep`: its flags over the file's section.
fn executor(args: &SweepArgs) -> Result<Executor, String> {
    let section = crate::sweep::spec::load(&args.spec)?.spec.executor;
    args.executor.executor(section, args.dry_run)
}

fn stem(args: &SweepArgs) -> String {
    args.spec
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().into_owned())
}

fn dry_run(args: &SweepArgs, out: &std::path::Path) -> ExitCode {
    match crate::sweep::plan(&args.spec) {
        Ok((_, points)) => {
            for p in &points {
                let sets: Vec<String> =
                    p.set_args().iter().map(|s| format!(" --set {s}")).collect();
                println!(
                    "{}: grainbox run {} --out {}{}",
                    p.name,
                    p.scene.display(),
                    out.join("runs").join(&p.name).display(),
                    sets.concat()
                );
            }
            println!("{} points", points.len());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// The progress bar over runs (hidden with --quiet or off a terminal,
/// where each finished point gets a line unless --quiet).
fn progress(quiet: bool) -> (ProgressBar, bool) {
    let show = !quiet && std::io::stderr().is_terminal();
    let bar = if show {
        ProgressBar::new(0)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] {wide_bar} {pos:>3}/{len} runs {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    (bar, show)
}

/// A thread that refreshes the bar's message with each running point's
/// phase every second, until the returned flag is set.
fn phase_ticker(
    bar: ProgressBar,
    running: Arc<std::sync::Mutex<Vec<(String, PathBuf)>>>,
) -> (Arc<AtomicBool>, std::thread::JoinHandle<()>) {
    let done = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&done);
    let handle = std::thread::spawn(move || {
        while !flag.load(std::sync::atomic::Ordering::Relaxed) {
            let list = running.lock().map(|r| r.clone()).unwrap_or_default();
            bar.set_message(super::sweep_progress::message(&list));
            std::thread::sleep(std::time::Duration::from_millis(500));
        }
    });
    (done, handle)
}

pub fn run_sweep(args: SweepArgs) -> ExitCode {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(stem(&args)));
    let executor = match executor(&args) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let slurm_dry_run = matches!(&executor, Executor::Slurm(s) if s.dry_run);
    if args.dry_run && !slurm_dry_run {
        return dry_run(&args, &out);
    }
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: cannot find the grainbox binary: {e}");
            return ExitCode::from(2);
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, Arc::clone(&stop));
    }
    let opts = crate::sweep::SweepOptions {
        out: out.clone(),
        jobs: args.jobs,
        exe,
        executor,
    };
    let (bar, show) = progress(args.quiet);
    let running = Arc::new(std::sync::Mutex::new(Vec::<(String, PathBuf)>::new()));
    let ticker = show.then(|| phase_ticker(bar.clone(), Arc::clone(&running)));
    let runs_dir = out.join("runs");
    let result = crate::sweep::run(&args.spec, &opts, &stop, |ev, all| {
        bar.set_length(all.len() as u64);
        let mut running = running.lock().unwrap_or_else(|e| e.into_inner());
        match ev {
            Event::Started(_, p) => running.push((p.name.clone(), runs_dir.join(&p.name))),
            Event::Finished(_, p, o) => {
                running.retain(|(n, _)| n != &p.name);
                bar.inc(1);
                if !show && !args.quiet {
                    let done = all.iter().filter(|o| o.status != Status::Pending).count();
                    let err = match o.status.error() {
                        e if e.is_empty() => e,
                        e => format!(": {e}"),
                    };
                    eprintln!(
                        "  [{done}/{}] {} {}{err}",
                        all.len(),
                        p.name,
                        o.status.word()
                    );
                }
            }
        }
        bar.set_message(super::sweep_progress::message(&running));
    });
    if let Some((done, handle)) = ticker {
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        let _ = handle.join();
    }
    bar.finish_and_clear();
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if slurm_dry_run {
        return ExitCode::SUCCESS;
    }
    let (done, failed) = (report.count("done"), report.count("failed"));
    let unfinished = report.points.len() - done - failed;
    println!(
        "sweep: {} points, {done} done, {failed} failed, {unfinished} unfinished",
        report.points.len()
    );
    for (p, o) in report.points.iter().zip(&report.outcomes) {
        if o.status.word() == "failed" {
            println!("  failed {}: {}", p.name, o.status.error());
        }
    }
    println!("  table in {}", report.table.display());
    if unfinished > 0 {
        eprintln!("interrupted: run the same command again to finish");
        ExitCode::from(4)
    } else if failed > 0 {
        ExitCode::from(3)
    } else {
        ExitCode::SUCCESS
    }
}
