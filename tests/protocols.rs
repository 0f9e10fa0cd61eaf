//! Protocols by name: the registry's errors, and the oedometer against a
//! closed form.
//!
//! A regular triangular lattice of equal frictionless disks with linear
//! normal springs, rows horizontal, in a box that fits it exactly, under
//! uniaxial strain (side walls fixed, top wall pushed down): the horizontal
//! bonds carry no force (their length does not change) and the two
//! diagonal bond families at ±60° carry one force f each. Per disk of area
//! A = (√3/2)d² the stress is σ_ij = (1/A) Σ f d n_i n_j over the bonds, so
//! σ_xx : σ_yy = cos²60° : sin²60° = 1 : 3 and K0 = σ3/σ1 = 1/3. (The 2D
//! elastic constants of the lattice are isotropic with C11 = 3·C12, so the
//! 2D Poisson ratio is C12/C11 = 1/3, and in 2D uniaxial strain K0 = ν₂D.)
//!
//! With walls the forces on them are counted row by row: n disks in the
//! rows that touch the side walls, n − 1 in the rows between, R rows
//! (odd); the top wall carries (n − 1)·√3·f over the width n·d, the side
//! walls (R − 1)·f/2 over the height (R − 1)·(√3/2)·d + d, which gives the
//! finite-box value of [`k0_lattice`].
use std::path::PathBuf;

use grainbox::scene::{LoadedScene, parse};
use grainbox::{Registry, Simulation};

const D: f64 = 0.01;

/// K0 that the walls of the n × R lattice box read (→ 1/3 for large boxes).
fn k0_lattice(n: usize, rows: usize) -> f64 {
    let (n, r) = (n as f64, rows as f64);
    let s3 = 3f64.sqrt();
    let sigma1 = (n - 1.0) * s3 / (n * D);
    let sigma3 = 0.5 * (r - 1.0) / ((r - 1.0) * 0.5 * s3 * D + D);
    sigma3 / sigma1
}

/// A lattice scene: `rows` rows (odd), n disks in even rows, n − 1 in odd.
fn lattice_scene(n: usize, rows: usize, stages: &str) -> String {
    let dy = 0.5 * 3f64.sqrt() * D;
    let mut parts = Vec::new();
    for j in 0..rows {
        let y = 0.5 * D + j as f64 * dy;
        let (count, x0) = if j % 2 == 0 { (n, 0.5 * D) } else { (n - 1, D) };
        for i in 0..count {
            let x = x0 + i as f64 * D;
            parts.push(format!(
                "(pos: ({x:?}, {y:?}), shape: Disk(radius: {:?}), material: \"grain\")",
                0.5 * D
            ));
        }
    }
    let width = n as f64 * D;
    let height = (rows - 1) as f64 * dy + D;
    format!(
        r#"(
    name: "lattice",
    materials: [(name: "grain", density: 2700.0), (name: "wall", density: 2700.0)],
    interactions: [
        (materials: ("grain", "grain"), law: "linear", params: {{"emod": 1e8, "kratio": 2.0, "friction": 0.0}}),
        (materials: ("grain", "wall"), law: "linear", params: {{"emod": 1e8, "kratio": 2.0, "friction": 0.0}}),
    ],
    particles: List([{}]),
    walls: Box((width: {width:?}, height: {height:?}, material: "wall")),
    damping: (local: 0.7),
    time_step: Auto(safety: 0.2),
    protocol: Named(name: "oedometer", params: {{{stages}}}),
    output: (history_every: 50),
)"#,
        parts.join(",\n")
    )
}

fn build(text: &str) -> Result<Simulation, String> {
    let scene = parse(text, "test").map_err(|e| e.to_string())?;
    let loaded = LoadedScene {
        scene,
        base_dir: PathBuf::from("."),
    };
    Simulation::new(&loaded, &Registry::default()).map_err(String::from)
}

#[test]
fn triangular_lattice_k0_is_one_third() {
    let (n, rows) = (20, 21);
    let text = lattice_scene(
        n,
        rows,
        r#""stages": [2e4, 4e4], "equilibrium_ratio": 1e-4, "stress_tolerance": 0.002, "min_stage_steps": 500"#,
    );
    let mut sim = build(&text).expect("the lattice scene builds");
    let report = sim.run(Some(400_000), |_| {});
    assert!(!report.failed, "{}", report.stop);
    let stages = report.summary["oedometer_stages"]
        .as_array()
        .expect("stages in the summary")
        .clone();
    assert_eq!(stages.len(), 2, "{}", report.stop);
    let expected = k0_lattice(n, rows);
    assert!((expected / (1.0 / 3.0) - 1.0).abs() < 0.01);
    for s in &stages {
        let k0 = s["k0"].as_f64().expect("k0");
        let sigma1 = s["sigma1"].as_f64().expect("sigma1");
        let target = s["target"].as_f64().expect("target");
        eprintln!(
            "σ1 = {sigma1:.4e} (target {target:.1e}): K0 = {k0:.5} (box {expected:.5}, lattice 1/3)"
        );
        assert!(s["settled"].as_bool().expect("settled"), "{s}");
        assert!((sigma1 / target - 1.0).abs() < 0.01, "{s}");
        assert!((k0 / expected - 1.0).abs() < 0.03, "K0 {k0} vs {expected}");
    }
}

#[test]
fn unknown_protocol_lists_the_known_ones() {
    let text = lattice_scene(4, 3, r#""stages": [1e4]"#)
        .replace("name: \"oedometer\"", "name: \"triaxial\"");
    let e = build(&text).err().expect("an unknown protocol is refused");
    for part in [
        "protocol.name",
        "triaxial",
        "known protocols: biaxial, oedometer",
    ] {
        assert!(e.contains(part), "`{part}` not in: {e}");
    }
}

#[test]
fn oedometer_parameters_are_checked() {
    let cases = [
        (r#""stages": [1e4], "gain": 0.5"#, "no parameter `gain`"),
        (r#""servo_gain": 0.5"#, "needs parameter `stages`"),
        (r#""stages": [1e4, -2.0]"#, "positive"),
        (r#""stages": "many""#, "list of numbers"),
        (r#""stages": [1e4], "max_stage_steps": 1.5"#, "whole number"),
    ];
    for (params, part) in cases {
        let e = build(&lattice_scene(4, 3, params))
            .err()
            .unwrap_or_else(|| panic!("{params} accepted"));
        assert!(e.contains(part), "`{part}` not in: {e}");
        assert!(e.contains("oedometer"), "{e}");
    }
}

#[test]
fn named_biaxial_is_the_biaxial_form() {
    let text = lattice_scene(4, 3, r#""confining_stress": 1e4, "strain_rate": 0.1"#)
        .replace("name: \"oedometer\"", "name: \"biaxial\"");
    let sim = build(&text).expect("a named biaxial test builds");
    assert_eq!(sim.protocol_name(), Some("biaxial"));
    let bad = lattice_scene(4, 3, r#""confining": 1e4"#).replace("\"oedometer\"", "\"biaxial\"");
    let e = build(&bad).err().expect("a wrong field is refused");
    assert!(e.contains("confining"), "{e}");
}

#[test]
fn oedometer_resumes_from_a_checkpoint_with_its_stages() {
    let text = lattice_scene(
        8,
        7,
        r#""stages": [2e4, 4e4, 8e4], "equilibrium_ratio": 1e-4, "min_stage_steps": 300"#,
    );
    let scene = parse(&text, "test").expect("the lattice scene parses");
    let loaded = LoadedScene {
        scene,
        base_dir: PathBuf::from("."),
    };
    let reg = Registry::default();
    let mut a = Simulation::new(&loaded, &reg).expect("builds");
    while a.phase_name() != "stage2" {
        a.step();
        assert!(a.stop_reason().is_none(), "{:?}", a.stop_reason());
        assert!(a.clock().step < 300_000, "stage 1 never ended");
    }
    for _ in 0..137 {
        a.step();
    }
    let bytes = a.checkpoint_bytes().expect("a checkpoint");
    let mut b = Simulation::from_checkpoint(&loaded, &reg, &bytes).expect("restores");
    assert_eq!(b.checkpoint_bytes().expect("re-encodes"), bytes);
    let (ra, rb) = (a.run(Some(400_000), |_| {}), b.run(Some(400_000), |_| {}));
    assert_eq!(ra.steps, rb.steps);
    assert_eq!(
        ra.summary["oedometer_stages"],
        rb.summary["oedometer_stages"]
    );
    assert_eq!(ra.summary["phase_log"], rb.summary["phase_log"]);
    let stages = ra.summary["oedometer_stages"].as_array().expect("stages");
    assert_eq!(stages.len(), 3, "{}", ra.stop);
}
