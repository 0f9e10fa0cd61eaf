//! The `grainbox` command line: run, resume, check, list, report, diagnose.
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::registry::Registry;
use crate::sim::{Simulation, write_summary};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

mod sweep;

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
        /// `particle_shape` is slow and runs only when named or with --include-slow).
        #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
        candidates: Option<Vec<String>>,
        /// With the default candidates, also try the slow ones (particle_shape).
        #[arg(long)]
        include_slow: bool,
        /// Override a field of the model scene first: path.to.field=value (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// Calibration runs per free parameter of a candidate.
        #[arg(long)]
        runs_per_parameter: Option<usize>,
        /// Simulations at a time.
        #[arg(long)]
        jobs: Option<usize>,
        /// No progress on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// List the registered contact laws, shapes, systems and stages.
    List,
    /// Run every point of a sweep file (scenes × overrides × seeds) and write DIR/sweep.csv.
    Sweep(sweep::SweepArgs),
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
/// and systems): a downstream crate's `main` is one call.
pub fn main_with(registry: Registry) -> ExitCode {
    if let Err(code) = check_cpu() {
        return code;
    }
    let cli = Cli::parse();
    match cli.command {
        Command::Sweep(args) => sweep::run_sweep(args),
        Command::List => {
            println!("contact laws: {}", registry.laws.names().join(", "));
            println!("shapes:       {}", registry.shapes().join(", "));
            println!("systems:      {}", registry.systems.names().join(", "));
            let stages: Vec<_> = crate::core::SimSet::ALL.iter().map(|s| s.name()).collect();
            println!("stages:       {}", stages.join(" → "));
            ExitCode::SUCCESS
        }
        Command::Check { scene, sets } => match Simulation::from_file(&scene, &sets, &registry) {
            Ok(sim) => {
                let n = sim.world.resource::<crate::model::Bodies>().len();
                let _ = n;
                println!(
                    "{}: ok (time step {:.3e} s)",
                    scene.display(),
                    sim.clock().dt
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Command::Diagnose {
            measured,
            model,
            out,
            candidates,
            include_slow,
            sets,
            runs_per_parameter,
            jobs,
            quiet,
        } => {
            let d = crate::diagnose::DiagnoseOptions::default();
            let opts = crate::diagnose::DiagnoseOptions {
                candidates,
                include_slow,
                sets,
                runs_per_parameter: runs_per_parameter.unwrap_or(d.runs_per_parameter),
                jobs: jobs.unwrap_or(d.jobs),
                quiet,
                ..d
            };
            match crate::diagnose::diagnose(&measured, &model, &out, &opts) {
                Ok(_) => {
                    println!("diagnosis: {}", out.join("diagnosis.json").display());
                    println!("report:    {}", out.join("report.html").display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Report { dir, compare } => match crate::post::report::write_report_with(
            &dir,
            &crate::post::report::ReportOptions {
                compare,
                ..Default::default()
            },
        ) {
            Ok(p) => {
                println!("report: {}", p.display());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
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
                (None, None) => {
                    eprintln!("error: give a scene or --resume DIR");
                    return ExitCode::from(2);
                }
            };
            run(&registry, start, max_steps, quiet, profile_stages)
        }
    }
}

enum Start {
    Scene {
        scene: PathBuf,
        out: Option<PathBuf>,
        sets: Vec<String>,
    },
    Resume(PathBuf),
}

fn run(
    registry: &Registry,
    start: Start,
    max_steps: Option<u64>,
    quiet: bool,
    profile_stages: bool,
) -> ExitCode {
    let (mut sim, out) = match start {
        Start::Scene { scene, out, sets } => {
            let mut sim = match Simulation::from_file(&scene, &sets, registry) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&sim.scene.name));
            if let Err(e) = sim.attach_output(&out) {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
            (sim, out)
        }
        Start::Resume(dir) => match Simulation::resume(&dir, registry) {
            Ok(sim) => {
                eprintln!(
                    "grainbox: resuming {} after step {} (phase {})",
                    dir.display(),
                    sim.clock().step,
                    sim.phase().name()
                );
                (sim, dir)
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        },
    };
    if profile_stages {
        sim.profile_stages();
    }
    crate::sim::checkpoint::install_signal_handlers();
    let show = !quiet && std::io::stderr().is_terminal();
    let bar = if show {
        ProgressBar::new_spinner()
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {prefix:>9} {wide_bar} {pos:>4}/{len} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut phase = String::new();
    eprintln!(
        "grainbox: {} particles, dt = {:.3e} s → {}",
        sim.world
            .query::<&crate::model::Particle>()
            .iter(&sim.world)
            .len(),
        sim.clock().dt,
        out.display()
    );
    let mut report = sim.run(max_steps, |s| {
        let obs = s.world.resource::<crate::stages::measure::Observables>();
        let p = s.phase().name().to_string();
        if p != phase {
            if !phase.is_empty() && !show {
                eprintln!("  phase {phase} done at step {}", s.clock().step);
            }
            phase = p.clone();
            bar.set_prefix(p.clone());
            bar.set_position(0);
            bar.set_length(1000);
        }
        let (pos, msg) = match p.as_str() {
            "shear" => {
                let target = match &s.scene.protocol {
                    crate::scene::Protocol::Biaxial(b) => b.target_deviatoric_strain,
                    _ => 0.2,
                };
                (
                    (1000.0 * obs.deviatoric_strain() / target).clamp(0.0, 1000.0) as u64,
                    format!(
                        "εs {:.3} σ1/σ3 {:.3} r_m {:.1}°",
                        obs.deviatoric_strain(),
                        obs.stress_ratio(),
                        obs.rm_deg
                    ),
                )
            }
            _ => (
                (s.clock().step % 1000),
                format!(
                    "step {} unbalanced {:.1e} σ3 {:.3e} Pa",
                    s.clock().step,
                    obs.unbalanced_ratio,
                    obs.sigma3
                ),
            ),
        };
        bar.set_position(pos);
        bar.set_message(msg);
    });
    bar.finish_and_clear();
    if let Some(sig) = report.interrupted {
        let name = crate::sim::checkpoint::signal_name(sig);
        return match &report.checkpoint {
            Some(p) => {
                eprintln!(
                    "grainbox: interrupted by {name} after step {}; state saved to {}",
                    report.steps,
                    p.display()
                );
                eprintln!("resume with: grainbox run --resume {}", out.display());
                ExitCode::from(crate::sim::checkpoint::EXIT_INTERRUPTED)
            }
            None => {
                eprintln!(
                    "error: interrupted by {name} after step {}, and no checkpoint could be written now (an earlier one in {} may still resume)",
                    report.steps,
                    out.display()
                );
                ExitCode::from(3)
            }
        };
    }
    let snap = out.join("snapshots").join(if report.failed {
        "failed_state.vtp"
    } else {
        "final_state.vtp"
    });
    if let Err(e) = sim.write_snapshot(&snap) {
        eprintln!("note: no snapshot: {e}");
    }
    if let Err(e) = write_summary(&out, &report.summary) {
        eprintln!("error: {e}");
    }
    if sim.scene.output.report && !report.failed {
        match crate::post::report::analyse_run(&out) {
            Ok(a) => {
                if let Ok(v) = serde_json::to_value(&a)
                    && let (Some(extra), Some(base)) = (v.as_object(), report.summary.as_object())
                {
                    let mut merged = base.clone();
                    for (k, x) in extra {
                        merged.insert(k.clone(), x.clone());
                    }
                    let _ = write_summary(&out, &serde_json::Value::Object(merged.clone()));
                    report.summary = serde_json::Value::Object(merged);
                }
            }
            Err(e) => eprintln!("note: no band analysis ({e})"),
        }
        if let Err(e) = crate::post::report::write_report(&out) {
            eprintln!("note: report not written: {e}");
        }
    }
    let s = &report.summary;
    println!(
        "run: {} ({} steps, {:.1} s)",
        report.stop, report.steps, report.wall_seconds
    );
    if report.checkpoints > 0 {
        println!(
            "  {} checkpoints, {:.3} s writing them",
            report.checkpoints, report.checkpoint_seconds
        );
    }
    for k in [
        "critical_stress_ratio",
        "peak_stress_ratio",
        "rm_total_deg",
        "rm_inside_band_deg",
        "rm_outside_band_deg",
        "band_fraction",
        "rotation_ratio_small_big",
        "final_volumetric_strain",
        "final_porosity",
    ] {
        if let Some(v) = s.get(k).and_then(|v| v.as_f64()) {
            println!("  {k:28} {v:.4}");
        }
    }
    if let Some(t) = sim
        .world
        .get_resource::<crate::sim::stage_timer::StageTimes>()
    {
        let per = t.micros_per_step();
        let total: f64 = per.iter().map(|x| x.1).sum();
        println!(
            "  stage timing, µs per step ({} steps after the first):",
            t.steps
        );
        for (name, us) in per {
            println!(
                "    {name:12} {us:10.1}  {:5.1} %",
                100.0 * us / total.max(1e-300)
            );
        }
        println!("    {:12} {total:10.1}", "step");
    }
    println!("  outputs in {}", out.display());
    if report.failed {
        eprintln!("error: {}", report.stop);
        return ExitCode::from(3);
    }
    ExitCode::SUCCESS
}
