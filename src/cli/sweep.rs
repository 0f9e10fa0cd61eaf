//! `grainbox sweep SPEC --out DIR [--jobs N]`: run every point of a sweep
//! file as a child `grainbox run` and gather `DIR/sweep.csv`. Exit codes:
//! 0 every point done, 2 bad input, 3 some point failed, 4 interrupted
//! (run the same command again to finish).
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use crate::sweep::{Event, Status};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(clap::Args)]
pub struct SweepArgs {
    /// The sweep file (RON), e.g. scenes/study/seed_study_quick.ron.
    spec: PathBuf,
    /// The sweep directory (default runs/<sweep file name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Runs at a time.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// List the points and their commands, run nothing.
    #[arg(long)]
    dry_run: bool,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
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
    if args.dry_run {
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
