//! Malformed and invalid scenes: each gives an error that names the problem
//! (field, line:column, the known alternatives), and nothing panics.
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use grainbox::scene::{LoadedScene, Protocol, overrides, parse};
use grainbox::{Registry, Simulation};

/// A valid scene; tests break it by text replacement. Line numbers below
/// refer to this text (line 1 is `(`).
const BASE: &str = r#"(
    name: "base",
    materials: [(name: "grain", density: 2700.0), (name: "wall", density: 2700.0)],
    interactions: [
        (materials: ("grain", "grain"), law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.2}),
        (materials: ("grain", "wall"), law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.2}),
    ],
    particles: List([
        (pos: (0.02, 0.02), shape: Disk(radius: 0.005), material: "grain", velocity: (0.3, 0.1)),
        (pos: (0.05, 0.03), shape: Disk(radius: 0.003), material: "grain"),
    ]),
    walls: Box((width: 0.1, height: 0.1, material: "wall")),
    damping: (local: 0.2),
    time_step: Auto(safety: 0.2),
    protocol: Run(steps: 100),
    systems: [(name: "gravity", stage: "Control", params: {"gy": -9.81})],
)"#;

/// Parse and build `text`; the error text, or "ok". Panics are caught and
/// turned into a test failure with the panic message.
fn outcome(text: &str) -> Result<(), String> {
    let text = text.to_string();
    let res = catch_unwind(AssertUnwindSafe(move || {
        let scene = parse(&text, "test")?;
        let loaded = LoadedScene {
            scene,
            base_dir: PathBuf::from("."),
        };
        Simulation::new(&loaded, &Registry::default())
            .map(|_| ())
            .map_err(String::from)
    }));
    match res {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
            panic!("the engine panicked on a bad scene: {msg:?}");
        }
    }
}

/// `BASE` with `from` replaced by `to` (which must occur).
fn broken(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "`{from}` is not in the base scene");
    BASE.replacen(from, to, 1)
}

fn error_of(text: &str) -> String {
    match outcome(text) {
        Ok(()) => panic!("scene was accepted:\n{text}"),
        Err(e) => e,
    }
}

fn assert_contains(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "error message lacks `{p}`:\n{msg}");
    }
}

#[test]
fn base_scene_is_valid() {
    outcome(BASE).expect("the base scene must be valid");
}

#[test]
fn syntax_error_has_line_and_column() {
    // Missing comma after the first particle (line 9); RON reports where
    // it expected it: the start of line 10.
    let text = broken(r#"velocity: (0.3, 0.1)),"#, r#"velocity: (0.3, 0.1))"#);
    let e = error_of(&text);
    eprintln!("{e}");
    assert!(e.starts_with("test:"), "{e}");
    let mut it = e.split(':').skip(1);
    let line: usize = it.next().unwrap().parse().expect("line number");
    let col: usize = it.next().unwrap().parse().expect("column number");
    assert!((9..=10).contains(&line), "line {line} in {e}");
    assert!(col >= 1, "column {col} in {e}");
}

#[test]
fn unclosed_scene_reports_position() {
    let text = &BASE[..BASE.len() - 1];
    let e = error_of(text);
    eprintln!("{e}");
    let mut it = e.split(':').skip(1);
    let line: usize = it.next().unwrap().parse().expect("line number");
    // The text ends on line 16 (the closing paren was cut off).
    assert!(
        line >= 16,
        "an unclosed paren is found at the end, got line {line}: {e}"
    );
    assert_contains(&e, &["end"]);
}

#[test]
fn unknown_field_is_named_with_line_and_column() {
    // `densty` on line 3, column 32 (1-based) where the field name starts.
    let text = broken(
        r#"(name: "grain", density: 2700.0)"#,
        r#"(name: "grain", densty: 2700.0)"#,
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["densty", "test:3:"]);
    let col: usize = e.split(':').nth(2).unwrap().parse().unwrap();
    let expected_col = text.lines().nth(2).unwrap().find("densty").unwrap() + 1;
    assert!(
        col.abs_diff(expected_col) <= 8,
        "column {col}, field at {expected_col}: {e}"
    );
}

#[test]
fn unknown_top_level_field_is_named() {
    let text = broken("    damping: (local: 0.2),", "    dampin: (local: 0.2),");
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["dampin", "test:13:"]);
}

#[test]
fn unknown_law_lists_known_laws() {
    let text = broken(
        r#"law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.2}),
    ]"#,
        r#"law: "hooke", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.2}),
    ]"#,
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(
        &e,
        &[
            "interactions[1].law",
            "hooke",
            "linear",
            "hertz_mindlin",
            "rolling_linear",
        ],
    );
}

#[test]
fn unknown_law_parameter_lists_known_parameters() {
    let text = broken(
        r#""friction": 0.2}),
        (materials: ("grain", "wall")"#,
        r#""frictin": 0.2}),
        (materials: ("grain", "wall")"#,
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(
        &e,
        &[
            "interactions[0]",
            "frictin",
            "friction",
            "emod",
            "kratio",
            "normal_damping",
        ],
    );
}

#[test]
fn missing_required_law_parameter_is_named() {
    let text = broken(
        r#"law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.2}),
    ]"#,
        r#"law: "hertz_mindlin", params: {"shear_modulus": 1e9}),
    ]"#,
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["interactions[1]", "poisson"]);
}

#[test]
fn unknown_material_lists_known_materials() {
    let text = broken(
        r#"shape: Disk(radius: 0.003), material: "grain""#,
        r#"shape: Disk(radius: 0.003), material: "steel""#,
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["particles[1].material", "steel", "grain", "wall"]);
}

#[test]
fn negative_radius_is_rejected() {
    let text = broken("Disk(radius: 0.003)", "Disk(radius: -0.003)");
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["particles[1].shape", "radius", "-0.003"]);
}

#[test]
fn zero_and_negative_density_are_rejected() {
    for d in ["0.0", "-5.0"] {
        let text = broken(
            r#"(name: "wall", density: 2700.0)"#,
            &format!(r#"(name: "wall", density: {d})"#),
        );
        let e = error_of(&text);
        eprintln!("{e}");
        assert_contains(&e, &["materials[1].density", "> 0"]);
    }
}

#[test]
fn negative_friction_is_rejected() {
    let text = broken(r#""friction": 0.2})"#, r#""friction": -0.1})"#);
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["interactions[0]", "friction", "-0.1"]);
}

#[test]
fn poisson_outside_range_is_rejected() {
    for nu in ["0.5", "0.7", "-1.0", "-2.0"] {
        let text = broken(
            r#"law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.2}),
    ]"#,
            &format!(
                r#"law: "hertz_mindlin", params: {{"shear_modulus": 1e9, "poisson": {nu}}}),
    ]"#
            ),
        );
        let e = error_of(&text);
        eprintln!("{e}");
        assert_contains(&e, &["interactions[1]", "poisson", "(-1, 0.5)"]);
    }
    // The limits are open: 0.49 and -0.99 are fine.
    for nu in ["0.49", "-0.99"] {
        let text = broken(
            r#"law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.2}),
    ]"#,
            &format!(
                r#"law: "hertz_mindlin", params: {{"shear_modulus": 1e9, "poisson": {nu}}}),
    ]"#
            ),
        );
        outcome(&text).unwrap_or_else(|e| panic!("poisson {nu} must be accepted: {e}"));
    }
}

#[test]
fn walls_facing_away_do_not_enclose_anything() {
    let text = broken(
        r#"walls: Box((width: 0.1, height: 0.1, material: "wall")),"#,
        r#"walls: List([
        (name: "a", center: (0.0, 0.05), normal: (-1.0, 0.0), length: 0.2, material: "wall"),
        (name: "b", center: (0.1, 0.05), normal: (1.0, 0.0), length: 0.2, material: "wall"),
    ]),"#,
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["walls[0].normal", "do not enclose"]);
}

#[test]
fn fixed_time_step_above_critical_names_the_critical_step() {
    // Critical step √(m/kn) of the small disk against a wall (the stiffest
    // partner: ball–wall kn = 2E*t = 4e7 N/m, ks = kn/2, and the rotational
    // √(I/(ks r²)) = √(m/(2ks)) = √(m/kn) as well): m = ρπr²t.
    let m = 2700.0 * std::f64::consts::PI * 0.003f64.powi(2);
    let crit = (m / 4e7).sqrt();
    let text = broken(
        "time_step: Auto(safety: 0.2)",
        &format!("time_step: Fixed({:?})", 2.0 * crit),
    );
    let e = error_of(&text);
    eprintln!("{e} (expected critical {crit:.3e})");
    assert_contains(&e, &["time_step", "critical step", &format!("{crit:.3e}")]);
    // Just below the critical step is accepted.
    let text = broken(
        "time_step: Auto(safety: 0.2)",
        &format!("time_step: Fixed({:?})", 0.99 * crit),
    );
    outcome(&text).unwrap_or_else(|e| panic!("dt below critical must be accepted: {e}"));
}

#[test]
fn unknown_stage_lists_stages() {
    let text = broken(r#"stage: "Control""#, r#"stage: "Forces""#);
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(
        &e,
        &[
            "systems[0].stage",
            "Forces",
            "Control",
            "Detect",
            "ContactLaw",
            "Walls",
            "Damping",
            "Integrate",
            "Measure",
        ],
    );
}

#[test]
fn unknown_system_lists_systems() {
    let text = broken(r#"(name: "gravity", stage"#, r#"(name: "wind", stage"#);
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["systems[0].name", "wind", "gravity"]);
}

#[test]
fn unknown_system_parameter_is_named() {
    let text = broken(r#"params: {"gy": -9.81}"#, r#"params: {"gz": -9.81}"#);
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["gravity", "gz", "gx, gy"]);
}

#[test]
fn missing_packing_file_is_reported() {
    let text = broken(
        r#"particles: List([
        (pos: (0.02, 0.02), shape: Disk(radius: 0.005), material: "grain", velocity: (0.3, 0.1)),
        (pos: (0.05, 0.03), shape: Disk(radius: 0.003), material: "grain"),
    ]),"#,
        r#"particles: Packing(file: "no/such/packing.csv", material: "grain"),"#,
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["particles.file", "no/such/packing.csv"]);
}

#[test]
fn missing_law_for_a_material_pair_is_reported() {
    let text = broken(
        r#"        (materials: ("grain", "wall"), law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.2}),
"#,
        "",
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["no law", "grain", "wall"]);
}

#[test]
fn duplicate_material_is_reported() {
    let text = broken(
        r#"(name: "wall", density: 2700.0)"#,
        r#"(name: "wall", density: 2700.0), (name: "grain", density: 1.0)"#,
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["materials[", "grain", "twice"]);
}

#[test]
fn several_problems_are_all_reported() {
    let text = broken("Disk(radius: 0.003)", "Disk(radius: -0.003)").replacen(
        "damping: (local: 0.2)",
        "damping: (local: 1.5)",
        1,
    );
    let e = error_of(&text);
    eprintln!("{e}");
    assert_contains(&e, &["particles[1].shape", "damping.local"]);
}

// ----------------------------------------------------------- --set

fn base_scene() -> grainbox::scene::Scene {
    parse(BASE, "test").unwrap()
}

#[test]
fn set_override_changes_values() {
    let s = base_scene();
    let t = overrides::apply(&s, "interactions.0.params.friction=0.3").unwrap();
    assert_eq!(t.interactions[0].params["friction"], 0.3);
    assert_eq!(
        t.interactions[1].params["friction"], 0.2,
        "only item 0 changes"
    );
    let t = overrides::apply(&t, "protocol.steps=10").unwrap();
    assert_eq!(
        t.protocol,
        Protocol::Run {
            steps: Some(10),
            duration: None
        }
    );
    let t = overrides::apply(&t, "time_step={\"Fixed\": 1e-6}").unwrap();
    assert_eq!(t.time_step, grainbox::scene::TimeStep::Fixed(1e-6));
    let t = overrides::apply(&t, "name=renamed").unwrap();
    assert_eq!(t.name, "renamed");
    // Everything else is unchanged.
    let mut back = t.clone();
    back.name = s.name.clone();
    back.interactions[0].params.insert("friction".into(), 0.2);
    back.protocol = s.protocol.clone();
    back.time_step = s.time_step.clone();
    assert_eq!(back, s);
    // The overridden scene still builds.
    let loaded = LoadedScene {
        scene: t,
        base_dir: PathBuf::from("."),
    };
    let sim = Simulation::new(&loaded, &Registry::default()).unwrap();
    assert_eq!(sim.clock().dt, 1e-6);
}

/// `protocol: Run(steps: N)` must run N steps (here set through `--set`).
#[test]
fn set_protocol_steps_runs_exactly_that_many_steps() {
    let t = overrides::apply(&base_scene(), "protocol.steps=10").unwrap();
    let loaded = LoadedScene {
        scene: t,
        base_dir: PathBuf::from("."),
    };
    let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
    let r = sim.run(Some(1000), |_| {});
    assert_eq!(r.steps, 10, "stop: {}", r.stop);
}

#[test]
fn set_override_bad_path_names_the_path() {
    let s = base_scene();
    let cases = [
        ("walls.widht=0.2", "walls.widht"),
        ("damping.locl=0.1", "damping.locl"),
        ("interactions.7.params.friction=0.3", "interactions.7"),
        ("interactions.x.law=linear", "interactions.x"),
        ("materials.0.densty=3", "materials.0.densty"),
        ("name.first=3", "name.first"),
    ];
    for (set, path) in cases {
        let res = catch_unwind(AssertUnwindSafe(|| overrides::apply(&s, set)));
        let e = match res {
            Ok(Ok(_)) => panic!("`{set}` was accepted"),
            Ok(Err(e)) => e.to_string(),
            Err(_) => panic!("`{set}` panicked"),
        };
        eprintln!("{e}");
        assert_contains(&e, &[path]);
    }
    let e = overrides::apply(&s, "protocol.steps")
        .unwrap_err()
        .to_string();
    assert_contains(&e, &["path.to.field=value"]);
    let e = overrides::apply(&s, "protocol.steps=many")
        .unwrap_err()
        .to_string();
    assert_contains(&e, &["protocol.steps"]);
}

/// Typos in the fields of enum variants (`Run(...)`, `Servo(...)`,
/// `Disk(...)`) must be errors too, as for every struct; otherwise
/// `Servo(stress: 1e5, gian: 0.3)` silently runs with the default gain.
#[test]
fn unknown_fields_in_enum_variants_are_errors() {
    let cases = [
        (
            broken(
                "protocol: Run(steps: 100)",
                "protocol: Run(steps: 100, duraton: 1.0)",
            ),
            "duraton",
        ),
        (
            broken("Disk(radius: 0.003)", "Disk(radius: 0.003, radus: 0.004)"),
            "radus",
        ),
        (
            broken(
                r#"walls: Box((width: 0.1, height: 0.1, material: "wall")),"#,
                r#"walls: List([(name: "floor", center: (0.05, 0.0), normal: (0.0, 1.0), length: 0.2, material: "wall", drive: Servo(stress: 1e5, gian: 0.3))]),"#,
            ),
            "gian",
        ),
        (
            broken(
                "time_step: Auto(safety: 0.2)",
                "time_step: Auto(safety: 0.2, safty: 0.1)",
            ),
            "safty",
        ),
    ];
    for (text, field) in cases {
        let e = error_of(&text);
        eprintln!("{e}");
        assert_contains(&e, &[field, "test:"]);
    }
    let e = overrides::apply(&base_scene(), "protocol.stepz=10")
        .expect_err("`protocol.stepz` was accepted")
        .to_string();
    assert_contains(&e, &["protocol.stepz"]);
}

#[test]
fn bad_checkpoint_interval_is_rejected() {
    let with = |v: &str| {
        broken(
            "protocol: Run(steps: 100),",
            &format!("protocol: Run(steps: 100),\n    output: (checkpoint_every: {v}),"),
        )
    };
    let e = error_of(&with("0"));
    eprintln!("{e}");
    assert_contains(&e, &["output.checkpoint_every", "≥ 1", "None"]);
    // Not a count of steps: a parse error with its position.
    let e = error_of(&with("-5"));
    eprintln!("{e}");
    assert_contains(&e, &["test:"]);
    let e = error_of(&with("\"often\""));
    eprintln!("{e}");
    assert_contains(&e, &["test:"]);
    assert!(outcome(&with("None")).is_ok());
    assert!(outcome(&with("500")).is_ok());
    assert!(outcome(&with("Some(500)")).is_ok());
}
