//! A numerical blow-up stops the run with a diagnosis, a non-zero exit code,
//! readable outputs and a snapshot of the failed state.
use std::process::Command;

/// Write `scene` to a fresh temp folder, run it with the CLI, and return the
/// output, its stderr and the run directory.
fn run_scene(tag: &str, scene: &str) -> (std::process::Output, String, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("grainbox_guard_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{tag}.ron"));
    std::fs::write(&path, scene).unwrap();
    let out = dir.join("run");
    let res = Command::new(env!("CARGO_BIN_EXE_grainbox"))
        .args([
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&res.stderr).into_owned();
    (res, stderr, out)
}

#[test]
fn crushing_servo_stops_with_a_diagnosis_and_keeps_outputs() {
    // A servo wall pushing with 1e11 Pa on soft disks: overlaps explode.
    let scene = r#"(
        name: "crush",
        materials: [(name: "al", density: 2710.0)],
        interactions: [(materials: ("al", "al"), law: "linear", params: {"emod": 1e5, "friction": 0.2})],
        particles: List([
            (pos: (0.01, 0.005), shape: Disk(radius: 0.004), material: "al"),
            (pos: (0.02, 0.005), shape: Disk(radius: 0.004), material: "al"),
        ]),
        walls: List([
            (name: "floor", center: (0.015, 0.0), normal: (0.0, 1.0), length: 0.1, material: "al"),
            (name: "press", center: (0.015, 0.0095), normal: (0.0, -1.0), length: 0.1, material: "al",
             drive: Servo(stress: 1e11, gain: 0.5, max_speed: 0.05)),
        ]),
        protocol: Run(steps: 200000),
        output: (history_every: 10),
    )"#;
    let (res, stderr, out) = run_scene("crush", scene);
    assert_eq!(res.status.code(), Some(3), "stderr: {stderr}");
    assert!(
        stderr.contains("overlaps by") && stderr.contains("step "),
        "diagnosis missing: {stderr}"
    );
    assert!(stderr.contains("likely cause"), "no likely cause: {stderr}");
    let history = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let lines: Vec<&str> = history.lines().collect();
    assert!(lines.len() > 2, "history lost");
    let cols = lines[0].split(',').count();
    assert!(
        lines.iter().all(|l| l.split(',').count() == cols),
        "a history row is cut"
    );
    assert!(out.join("summary.json").exists());
    let snap = std::fs::read_to_string(out.join("snapshots/failed_state.vtp")).unwrap();
    assert!(snap.contains("NumberOfPoints=\"2\""));
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

/// Runaway motion (a kinetic-energy explosion) stops the run and names the
/// particle: here a disk given a spin of 0.5 rad per step.
#[test]
fn runaway_spin_stops_with_the_particle_named() {
    let scene = r#"(
        name: "spin",
        materials: [(name: "al", density: 2710.0)],
        interactions: [(materials: ("al", "al"), law: "linear", params: {"emod": 1e8, "friction": 0.2})],
        particles: List([
            (pos: (0.01, 0.004), shape: Disk(radius: 0.004), material: "al"),
            (pos: (0.03, 0.004), shape: Disk(radius: 0.004), material: "al", spin: 5e5),
        ]),
        walls: List([
            (name: "floor", center: (0.02, 0.0), normal: (0.0, 1.0), length: 0.1, material: "al"),
        ]),
        time_step: Fixed(1e-6),
        protocol: Run(steps: 1000),
        output: (history_every: 10),
    )"#;
    let (res, stderr, out) = run_scene("spin", scene);
    assert_eq!(res.status.code(), Some(3), "stderr: {stderr}");
    assert!(
        stderr.contains("particle 1 runs away") && stderr.contains("0.50 rad per step"),
        "diagnosis missing: {stderr}"
    );
    assert!(stderr.contains("likely cause"), "no likely cause: {stderr}");
    assert!(out.join("snapshots/failed_state.vtp").exists());
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}
