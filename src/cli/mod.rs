//! The `grainbox` command line: run, resume, check, list, report, diagnose.
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::registry::Registry;
use crate::sim::Simulation;
use clap::{Parser, Subcommand};

mod run;

mod sweep;
mod sweep_progress;

mod study;

#[derive(Parser)]
#[command(
    name = "grainbox",
    version,
    about = "2D discrete element method for granular mechanics"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene and write the run directory, or continue an interrupted
    /// run with --resume DIR. Exit codes: 0 done, 2 bad input, 3 the run
    /// failed (a guard stopped it), 4 interrupted by SIGINT/SIGTERM with a
    /// checkpoint written (resume it with `grainbox run --resume DIR`).
    Run {
        /// The scene file (RON), e.g. scenes/biaxial_disks_hertz.ron.
        #[arg(required_unless_present = "resume")]
        scene: Option<PathBuf>,
        /// Output folder (default runs/<scene name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene field: path.to.field=value (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// Continue the run in DIR from DIR/checkpoint.bin (scene from DIR/scene.ron).
        #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "out", "sets"])]
        resume: Option<PathBuf>,
        /// Stop after this many steps whatever the protocol says.
        #[arg(long)]
        max_steps: Option<u64>,
        /// Hide the progress bar.
        #[arg(long)]
        quiet: bool,
        /// Time each stage of the step and print µs per step per stage
        /// (also `stage_timing` in summary.json).
        #[arg(long)]
        profile_stages: bool,
    },
    /// Validate a scene: syntax (line:column), names, physical values.
    Check {
        scene: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
    },
    /// Write DIR/report.html (plots, band analysis) for a run directory or dataset.
    Report {
        dir: PathBuf,
        /// Other run directories or datasets to overlay (repeatable), e.g. other pressures.
        #[arg(long)]
        compare: Vec<PathBuf>,
    },
    /// Diagnose a model against measured data: what it gets wrong, the
    /// ranked candidate causes, the calibrated extension and its gain.
    Diagnose {
        /// Measured dataset folder (dataset.ron + history.csv [+ tracks.csv]) or any run directory.
        #[arg(long)]
        measured: PathBuf,
        /// The model scene.
        #[arg(long)]
        model: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Candidate extensions, comma-separated (default: every built-in not marked slow;
        /// `particle_shape`, `inertial_number` and `time_step` are slow and run only when
        /// named or with --include-slow).
        #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
        candidates: Option<Vec<String>>,
        /// With the default candidates, also try the slow ones (particle_shape,
        /// inertial_number, time_step).
        #[arg(long)]
        include_slow: bool,
        /// Override a field of the model scene first: path.to.field=value (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// Calibration runs per free parameter of a candidate.
        #[arg(long)]
        runs_per_parameter: Option<usize>,
        /// Sample realisations per evaluation (the scene's seed, +1, …): misfits become
        /// means with a seed-to-seed standard error, which decides separability.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        seeds: u64,
        /// Simulations at a time.
        #[arg(long)]
        jobs: Option<usize>,
        /// No progress on stderr.
        #[arg(long)]
        quiet: bool,
        /// Held-out prediction: apply the chosen extension, as calibrated, unchanged to the
        /// model scene MODEL and score it against the dataset DATA (repeatable).
        #[arg(long, value_name = "MODEL=DATA", value_parser = crate::diagnose::predict::parse_pair)]
        predict: Vec<(PathBuf, PathBuf)>,
        #[command(flatten)]
        executor: sweep::ExecutorArgs,
    },
    /// List the registered contact laws, shapes, systems and stages.
    List,
    /// Run every point of a sweep file (scenes × overrides × seeds) and write DIR/sweep.csv.
    Sweep(sweep::SweepArgs),
    /// Put a sweep's results beside the seed study's table: DIR/study.csv and DIR/study.html.
    Study(study::StudyArgs),
}

/// A build for x86-64-v3 (`.cargo/config.toml`) on a CPU without AVX2 or FMA would stop at
/// its first vector instruction with SIGILL; say why instead, before any of that code runs.
#[inline(never)]
fn check_cpu() -> Result<(), ExitCode> {
    // `is_x86_feature_detected!` answers `true` at compile time for the
    // features the build enables, so ask the CPU itself (CPUID leaf 1: ECX
    // bit 12 FMA; leaf 7, read only where leaf 0 reports it: EBX bit 5 AVX2,
    // bit 8 BMI2 — the three `.ci/run` checks for).
    #[cfg(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        target_feature = "fma"
    ))]
    if !{
        use std::arch::x86_64::{__cpuid, __cpuid_count};
        let max = __cpuid(0).eax;
        let fma = __cpuid(1).ecx & (1 << 12) != 0;
        let leaf7 = if max >= 7 { __cpuid_count(7, 0).ebx } else { 0 };
        let (avx2, bmi2) = (leaf7 & (1 << 5) != 0, leaf7 & (1 << 8) != 0);
        fma && avx2 && bmi2
    } {
        eprintln!(
            "error: this grainbox was built for x86-64-v3 (AVX2, FMA, BMI2; .cargo/config.toml), which \
             this CPU lacks; rebuild with RUSTFLAGS=\"-C target-cpu=x86-64\" cargo build --release"
        );
        return Err(ExitCode::from(2));
    }
    Ok(())
}

/// The whole command line with the built-in laws and systems.
pub fn main() -> ExitCode {
    main_with(Registry::default())
}

/// The whole command line with a caller's registry (their own contact laws
/// and systems): a downstream crate's `main` is one call (see
/// `examples/custom_cli.rs`). `run`, `check`, `list` and `diagnose` build and
/// name with this registry; `report` reads files only and needs none.
pub fn main_with(registry: Registry) -> ExitCode {
    if let Err(code) = check_cpu() {
        return code;
    }
    let cli = Cli::parse();
    match cli.command {
        Command::Sweep(args) => sweep::run_sweep(args),
        Command::Study(args) => study::run_study(args),
        Command::List => list(&registry),
        Command::Check { scene, sets } => check(&registry, &scene, &sets),
        Command::Diagnose {
            measured,
            model,
            out,
            candidates,
            include_slow,
            sets,
            runs_per_parameter,
            seeds,
            jobs,
            quiet,
            predict,
            executor,
        } => {
            let executor = match executor.executor(None, false) {
                Ok(e) => e,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let d = crate::diagnose::DiagnoseOptions::default();
            let opts = crate::diagnose::DiagnoseOptions {
                candidates,
                include_slow,
                sets,
                runs_per_parameter: runs_per_parameter.unwrap_or(d.runs_per_parameter),
                seeds: seeds as usize,
                exe: std::env::current_exe().ok(),
                executor,
                jobs: jobs.unwrap_or(d.jobs),
                quiet,
                predict,
                registry: registry.clone(),
                ..d
            };
            diagnose(&measured, &model, &out, &opts)
        }
        Command::Report { dir, compare } => report(&dir, compare),
        Command::Run {
            scene,
            out,
            sets,
            resume,
            max_steps,
            quiet,
            profile_stages,
        } => {
            let start = match (resume, scene) {
                (Some(dir), _) => Start::Resume(dir),
                (None, Some(scene)) => Start::Scene { scene, out, sets },
                (None, None) => return bad_input("give a scene or --resume DIR"),
            };
            run::run(&registry, start, max_steps, quiet, profile_stages)
        }
    }
}

/// Say `error: {e}` on stderr; exit code 2 (bad input).
fn bad_input(e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// `grainbox list`: the registered contact laws, shapes, systems and the stages.
fn list(registry: &Registry) -> ExitCode {
    println!("contact laws: {}", registry.laws.names().join(", "));
    println!("shapes:       {}", registry.shapes().join(", "));
    println!("systems:      {}", registry.systems.names().join(", "));
    println!("protocols:    {}", registry.protocols.names().join(", "));
    let stages: Vec<_> = crate::core::SimSet::ALL.iter().map(|s| s.name()).collect();
    println!("stages:       {}", stages.join(" → "));
    ExitCode::SUCCESS
}

/// `grainbox check`: build the scene (syntax, names, values) and print its time step.
fn check(registry: &Registry, scene: &Path, sets: &[String]) -> ExitCode {
    match Simulation::from_file(scene, sets, registry) {
        Ok(sim) => {
            println!(
                "{}: ok (time step {:.3e} s)",
                scene.display(),
                sim.clock().dt
            );
            ExitCode::SUCCESS
        }
        Err(e) => bad_input(e),
    }
}

/// `grainbox diagnose`: write `OUT/diagnosis.json` and `OUT/report.html`.
fn diagnose(
    measured: &Path,
    model: &Path,
    out: &Path,
    opts: &crate::diagnose::DiagnoseOptions,
) -> ExitCode {
    match crate::diagnose::diagnose(measured, model, out, opts) {
        Ok(_) => {
            println!("diagnosis: {}", out.join("diagnosis.json").display());
            println!("report:    {}", out.join("report.html").display());
            ExitCode::SUCCESS
        }
        Err(e) => bad_input(e),
    }
}

/// `grainbox report`: write `DIR/report.html`, overlaying the `compare` directories.
fn report(dir: &Path, compare: Vec<PathBuf>) -> ExitCode {
    let opts = crate::post::report::ReportOptions {
        compare,
        ..Default::default()
    };
    match crate::post::report::write_report_with(dir, &opts) {
        Ok(p) => {
            println!("report: {}", p.display());
            ExitCode::SUCCESS
        }
        Err(e) => bad_input(e),
    }
}

/// Where `grainbox run` starts: a scene file or an interrupted run directory.
enum Start {
    Scene {
        scene: PathBuf,
        out: Option<PathBuf>,
        sets: Vec<String>,
    },
    Resume(PathBuf),
}
