//! `grainbox run`: start or resume a simulation, show its progress, write the
//! run directory's last files and print the headline numbers.
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::{Start, bad_input};
use crate::registry::Registry;
use crate::sim::{RunReport, Simulation, write_summary};
use indicatif::{ProgressBar, ProgressStyle};

/// Run from `start` to the end of the protocol (or `max_steps`), then write the
/// snapshot, `summary.json` and the report. Exit codes as in the `run` help.
pub(super) fn run(
    registry: &Registry,
    start: Start,
    max_steps: Option<u64>,
    quiet: bool,
    profile_stages: bool,
) -> ExitCode {
    let (mut sim, out) = match open(registry, start) {
        Ok(x) => x,
        Err(code) => return code,
    };
    if profile_stages {
        sim.profile_stages();
    }
    crate::sim::checkpoint::install_signal_handlers();
    let show = !quiet && std::io::stderr().is_terminal();
    let bar = progress_bar(show);
    eprintln!(
        "grainbox: {} particles, dt = {:.3e} s → {}",
        sim.world
            .query::<&crate::model::Particle>()
            .iter(&sim.world)
            .len(),
        sim.clock().dt,
        out.display()
    );
    let mut phase = String::new();
    let mut report = sim.run(max_steps, |s| show_progress(s, &bar, &mut phase, show));
    bar.finish_and_clear();
    if let Some(sig) = report.interrupted {
        return interrupted(&report, sig, &out);
    }
    write_outputs(&mut sim, &mut report, &out);
    print_results(&sim, &report, &out);
    if report.failed {
        eprintln!("error: {}", report.stop);
        return ExitCode::from(3);
    }
    ExitCode::SUCCESS
}

/// The simulation and its run directory: a scene built and attached to its
/// output folder, or an interrupted run resumed from its checkpoint.
fn open(registry: &Registry, start: Start) -> Result<(Simulation, PathBuf), ExitCode> {
    match start {
        Start::Scene { scene, out, sets } => {
            let mut sim = Simulation::from_file(&scene, &sets, registry).map_err(bad_input)?;
            if !threads_given(&scene, &sets) {
                use_default_threads(&mut sim);
            }
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&sim.scene.name));
            sim.attach_output(&out).map_err(bad_input)?;
            Ok((sim, out))
        }
        Start::Resume(dir) => {
            let sim = Simulation::resume(&dir, registry).map_err(bad_input)?;
            eprintln!(
                "grainbox: resuming {} after step {} (phase {})",
                dir.display(),
                sim.clock().step,
                sim.phase_name()
            );
            Ok((sim, dir))
        }
    }
}

/// Whether the scene file or a `--set` names `schedule.threads`.
fn threads_given(scene: &Path, sets: &[String]) -> bool {
    let text = std::fs::read_to_string(scene).unwrap_or_default();
    let named = text.lines().any(|line| {
        let code = line.split("//").next().unwrap_or("");
        code.match_indices("threads")
            .any(|(i, _)| code[i + "threads".len()..].trim_start().starts_with(':'))
    });
    named
        || sets
            .iter()
            .any(|s| s.trim_start().starts_with("schedule.threads"))
}

/// Run on every core the sample can use ([`crate::core::default_threads`]);
/// the numbers are the same bits on any thread count.
fn use_default_threads(sim: &mut Simulation) {
    let particles = sim
        .world
        .query::<&crate::model::Particle>()
        .iter(&sim.world)
        .len();
    let threads = crate::core::default_threads(particles);
    if threads > sim.scene.schedule.threads {
        sim.scene.schedule.threads = threads;
        sim.world.resource_mut::<crate::model::Settings>().threads = threads;
        sim.world
            .insert_resource(crate::core::Workers::new(threads));
    }
}

/// The progress bar on stderr (hidden unless `show`).
fn progress_bar(show: bool) -> ProgressBar {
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
    bar
}

/// Per-step progress: the phase as the bar's prefix (a line per finished phase
/// when the bar is hidden), the shear's strain or the step and balance otherwise.
fn show_progress(s: &Simulation, bar: &ProgressBar, phase: &mut String, show: bool) {
    let obs = s.world.resource::<crate::stages::measure::Observables>();
    let p = s.phase_name();
    if p != *phase {
        if !phase.is_empty() && !show {
            eprintln!("  phase {phase} done at step {}", s.clock().step);
        }
        *phase = p.clone();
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
}

/// A run stopped by a signal: where its checkpoint is and how to resume it
/// (exit 4), or that none could be written (exit 3).
fn interrupted(report: &RunReport, sig: i32, out: &Path) -> ExitCode {
    let name = crate::sim::checkpoint::signal_name(sig);
    match &report.checkpoint {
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
    }
}

/// The run directory's last files: the final (or failed) snapshot, `summary.json`
/// and, when the scene asks for it and the run did not fail, the band analysis
/// merged into the summary and `report.html`.
fn write_outputs(sim: &mut Simulation, report: &mut RunReport, out: &Path) {
    let snap = out.join("snapshots").join(if report.failed {
        "failed_state.vtp"
    } else {
        "final_state.vtp"
    });
    if let Err(e) = sim.write_snapshot(&snap) {
        eprintln!("note: no snapshot: {e}");
    }
    if let Err(e) = write_summary(out, &report.summary) {
        eprintln!("error: {e}");
    }
    if sim.scene.output.report && !report.failed {
        merge_analysis(report, out);
        if let Err(e) = crate::post::report::write_report(out) {
            eprintln!("note: report not written: {e}");
        }
    }
}

/// Add the band and rotation analysis of `out/tracks.csv` to the summary
/// (in memory and in `summary.json`).
fn merge_analysis(report: &mut RunReport, out: &Path) {
    match crate::post::report::analyse_run(out) {
        Ok(a) => {
            if let Ok(v) = serde_json::to_value(&a)
                && let (Some(extra), Some(base)) = (v.as_object(), report.summary.as_object())
            {
                let mut merged = base.clone();
                for (k, x) in extra {
                    merged.insert(k.clone(), x.clone());
                }
                let _ = write_summary(out, &serde_json::Value::Object(merged.clone()));
                report.summary = serde_json::Value::Object(merged);
            }
        }
        Err(e) => eprintln!("note: no band analysis ({e})"),
    }
}

/// The headline numbers on stdout: how the run stopped, checkpoints, the
/// summary's main quantities and, when profiled, the time per stage.
fn print_results(sim: &Simulation, report: &RunReport, out: &Path) {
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
        print_stage_times(t);
    }
    println!("  outputs in {}", out.display());
}

/// Microseconds per step per stage and their shares of the step.
fn print_stage_times(t: &crate::sim::stage_timer::StageTimes) {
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
