//! The `grainbox` command line: list, check, run and the run directory.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn grainbox(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grainbox"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cannot start grainbox")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A fresh, empty temporary folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainbox-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn quick_gas() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/quick_gas.ron")
        .display()
        .to_string()
}

#[test]
fn list_prints_laws_systems_and_stages() {
    let out = grainbox(&["list"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    let laws = s
        .lines()
        .find(|l| l.starts_with("contact laws:"))
        .unwrap_or_else(|| panic!("no law line:\n{s}"));
    for law in ["linear", "rolling_linear", "hertz_mindlin"] {
        assert!(
            laws.split([' ', ',']).any(|w| w == law),
            "`{law}` missing from: {laws}"
        );
    }
    assert!(
        s.lines()
            .any(|l| l.starts_with("systems:") && l.contains("gravity")),
        "{s}"
    );
    assert!(s.contains("Control") && s.contains("Measure"), "{s}");
}

#[test]
fn check_accepts_the_example_scene() {
    let out = grainbox(&["check", &quick_gas()]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("ok") && s.contains("time step"), "{s}");
}

#[test]
fn check_rejects_a_broken_scene_with_line_and_column() {
    let dir = temp_dir("check_broken");
    let good = std::fs::read_to_string(quick_gas()).unwrap();
    // A typo in a field name on the line of the walls.
    let bad = good.replacen("walls: Box((width", "walls: Box((widht", 1);
    assert_ne!(good, bad);
    let line = bad.lines().position(|l| l.contains("widht")).unwrap() + 1;
    let path = dir.join("broken.ron");
    std::fs::write(&path, &bad).unwrap();
    let out = grainbox(&["check", path.to_str().unwrap()]);
    let err = text(&out.stderr);
    eprintln!("{err}");
    assert!(!out.status.success(), "a broken scene passed the check");
    let needle = format!("broken.ron:{line}:");
    assert!(err.contains(&needle), "stderr lacks `{needle}`: {err}");
    assert!(err.contains("widht"), "{err}");
    // What follows `line:` is a column number.
    let rest = &err[err.find(&needle).unwrap() + needle.len()..];
    let col: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    assert!(
        col.parse::<usize>().is_ok_and(|c| c > 0),
        "no column in {err}"
    );
}

#[test]
fn check_rejects_a_bad_set_path() {
    let out = grainbox(&["check", &quick_gas(), "--set", "protocol.nothing.here=3"]);
    let err = text(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("protocol.nothing"), "{err}");
}

#[test]
fn run_rejects_a_bad_scene_without_writing_outputs() {
    let dir = temp_dir("run_bad");
    let out_dir = dir.join("out");
    let out = grainbox(&[
        "run",
        &quick_gas(),
        "--out",
        out_dir.to_str().unwrap(),
        "--set",
        "damping.local=2.0",
    ]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("damping.local"),
        "{}",
        text(&out.stderr)
    );
    assert!(!out_dir.exists(), "outputs written for a rejected scene");
}

/// Run quick_gas for 2000 steps into a temp folder; returns the folder.
fn run_quick_gas(name: &str) -> PathBuf {
    run_quick_gas_with(name, &[]).0
}

/// 2000 steps of the quick gas with `extra` arguments: the run directory
/// and what the run printed.
fn run_quick_gas_with(name: &str, extra: &[&str]) -> (PathBuf, String) {
    let dir = temp_dir(name);
    let scene = quick_gas();
    let mut args = vec![
        "run",
        &scene,
        "--out",
        dir.to_str().unwrap(),
        "--set",
        "protocol.steps=2000",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let out = grainbox(&args);
    assert!(
        out.status.success(),
        "run failed: {}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    (dir, text(&out.stdout))
}

#[test]
fn run_writes_the_run_directory() {
    let dir = run_quick_gas("run");
    // scene.ron: the scene as run, with the override applied.
    let scene_text = std::fs::read_to_string(dir.join("scene.ron")).expect("scene.ron");
    let scene = grainbox::scene::parse(&scene_text, "scene.ron").expect("scene.ron parses back");
    assert_eq!(scene.name, "quick_gas");
    assert_eq!(
        scene.protocol,
        grainbox::scene::Protocol::Run {
            steps: Some(2000),
            duration: None
        }
    );

    // history.csv: the contract columns, then every wall's columns.
    let hist = std::fs::read_to_string(dir.join("history.csv")).expect("history.csv");
    let mut lines = hist.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..3], ["step", "time", "phase"]);
    for col in [
        "kinetic_energy",
        "contacts",
        "sigma1",
        "sigma3",
        "porosity",
        "coordination",
    ] {
        assert!(
            header.contains(&col),
            "history.csv lacks `{col}`: {header:?}"
        );
    }
    for wall in ["left", "right", "bottom", "top"] {
        for s in ["sn", "st", "pos"] {
            let c = format!("{wall}_{s}");
            assert!(header.contains(&c.as_str()), "history.csv lacks `{c}`");
        }
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(
        rows.iter().all(|r| r.len() == header.len()),
        "ragged history.csv"
    );
    // history_every = 200 in quick_gas: rows at 200, 400, …, 2000.
    assert_eq!(rows.len(), 10, "{} rows", rows.len());
    assert_eq!(rows[0][0], "200");
    let ke = header.iter().position(|h| *h == "kinetic_energy").unwrap();
    let ke0: f64 = rows[0][ke].parse().unwrap();
    assert!(ke0 > 0.0, "the gas has no kinetic energy");
    let last_step: u64 = rows.last().unwrap()[0].parse().unwrap();

    // summary.json
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"),
    )
    .expect("valid JSON");
    let steps = summary["steps"].as_u64().expect("`steps` is a number");
    assert_eq!(steps, last_step, "summary steps vs the last history row");
    assert_eq!(steps, 2000, "--set protocol.steps=2000 must run 2000 steps");
    assert_eq!(summary["particles"].as_u64(), Some(4));
    assert_eq!(summary["scene"].as_str(), Some("quick_gas"));
    let dt = summary["dt"].as_f64().unwrap();
    let t = summary["simulated_seconds"].as_f64().unwrap();
    assert!(
        (t - steps as f64 * dt).abs() < 1e-9 * t,
        "simulated time {t} vs steps·dt"
    );
}

#[test]
fn run_history_has_only_finite_numbers() {
    let dir = run_quick_gas("run_finite");
    let hist = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    let mut lines = hist.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for l in lines {
        for (h, v) in header.iter().zip(l.split(',')) {
            if *h == "phase" {
                continue;
            }
            let x: f64 = v
                .parse()
                .unwrap_or_else(|_| panic!("`{h}` = `{v}` is not a number"));
            assert!(x.is_finite(), "`{h}` = {v} in row {l}");
        }
    }
}

#[test]
fn profile_stages_prints_and_records_every_stage() {
    let (dir, s) = run_quick_gas_with("profile", &["--profile-stages"]);
    assert!(
        s.contains("stage timing, µs per step (1999 steps after the first)"),
        "{s}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let t = &summary["stage_timing"];
    assert_eq!(t["steps"].as_u64(), Some(1999));
    let per = t["us_per_step"].as_object().expect("us_per_step");
    let names: Vec<&str> = grainbox::core::SimSet::ALL
        .iter()
        .map(|s| s.name())
        .collect();
    assert_eq!(per.len(), names.len());
    for name in names {
        let us = per[name].as_f64().unwrap_or(-1.0);
        assert!(us >= 0.0 && us.is_finite(), "{name}: {us}");
        assert!(
            s.contains(&format!("    {name:12}")),
            "{name} not printed:\n{s}"
        );
    }
    assert!(t["first_step_us"]["Detect"].as_f64().unwrap() > 0.0);
    // Without the flag: no timing.
    let plain = run_quick_gas("profile_off");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(plain.join("summary.json")).unwrap())
            .unwrap();
    assert!(summary.get("stage_timing").is_none());
}
