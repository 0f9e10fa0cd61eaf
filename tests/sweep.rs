//! `grainbox sweep`: the table of a sweep equals its runs' summaries, a
//! killed sweep finishes where it stopped, one failed point leaves the
//! others alone, and malformed sweep files give line:column errors.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_grainbox")
}

fn grainbox(args: &[&str]) -> Output {
    Command::new(bin())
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
    let d = std::env::temp_dir().join(format!("grainbox-sweep-{}-{name}", std::process::id()));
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

/// A sweep file over scenes/quick_gas.ron in `dir`.
fn write_sweep(dir: &Path, body: &str) -> String {
    let p = dir.join("sweep.spec.ron");
    let text = format!("(\n    scenes: [{:?}],\n{body}\n)\n", quick_gas());
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// sweep.csv as its header and rows (column → cell).
fn read_table(path: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect();
    (header, rows)
}

/// Every number of a JSON value under a dotted name.
fn numbers(prefix: &str, v: &serde_json::Value, out: &mut BTreeMap<String, f64>) {
    let name = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        serde_json::Value::Number(n) => {
            out.insert(prefix.to_string(), n.as_f64().unwrap());
        }
        serde_json::Value::Object(m) => m.iter().for_each(|(k, x)| numbers(&name(k), x, out)),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| numbers(&name(&i.to_string()), x, out)),
        _ => {}
    }
}

fn summary_numbers(run: &Path) -> BTreeMap<String, f64> {
    let t = std::fs::read_to_string(run.join("summary.json")).unwrap();
    let mut out = BTreeMap::new();
    numbers("", &serde_json::from_str(&t).unwrap(), &mut out);
    out
}

#[test]
fn three_point_sweep_tabulates_each_runs_summary() {
    let dir = temp_dir("three");
    let spec = write_sweep(
        &dir,
        r#"    set: ["output.report=false"],
    grid: {"protocol.steps": [1000, 2000, 3000]},
    seeds: [7],"#,
    );
    let out = dir.join("out");
    let o = grainbox(&[
        "sweep",
        &spec,
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(out.join("sweep.ron").is_file());
    let (header, rows) = read_table(&out.join("sweep.csv"));
    assert_eq!(rows.len(), 3, "{header:?}");
    // report.html lists every point, linking its run's report.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for r in &rows {
        let link = format!("<a href=\"runs/{n}/report.html\">{n}</a>", n = r["name"]);
        assert!(html.contains(&link), "{link} not in report.html");
    }
    for col in [
        "name",
        "scene",
        "seed",
        "protocol.steps",
        "cpu_seconds",
        "status",
    ] {
        assert!(header.iter().any(|h| h == col), "no `{col}` in {header:?}");
    }
    let names: Vec<&str> = rows.iter().map(|r| r["name"].as_str()).collect();
    assert_eq!(
        names,
        [
            "quick_gas_steps1000_s7",
            "quick_gas_steps2000_s7",
            "quick_gas_steps3000_s7"
        ]
    );
    for row in &rows {
        assert_eq!(row["status"], "done");
        assert_eq!(row["seed"], "7");
        let nums = summary_numbers(&out.join("runs").join(&row["name"]));
        assert!(nums.contains_key("steps") && nums.contains_key("final_porosity"));
        for (k, x) in &nums {
            let col = if header.iter().any(|h| h == &format!("summary.{k}")) {
                format!("summary.{k}")
            } else {
                k.clone()
            };
            let cell: f64 = row[&col].parse().unwrap_or_else(|e| panic!("{col}: {e}"));
            assert_eq!(cell.to_bits(), x.to_bits(), "{}: {col}", row["name"]);
        }
        assert_eq!(row["steps"], row["protocol.steps"]);
    }
    // The same run made directly gives the same history, bit for bit.
    let direct = dir.join("direct");
    let o = grainbox(&[
        "run",
        &quick_gas(),
        "--out",
        direct.to_str().unwrap(),
        "--set",
        "output.report=false",
        "--set",
        "protocol.steps=2000",
        "--set",
        "seed=7",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let a = std::fs::read(direct.join("history.csv")).unwrap();
    let b = std::fs::read(out.join("runs/quick_gas_steps2000_s7/history.csv")).unwrap();
    assert!(
        !a.is_empty() && a == b,
        "history.csv differs from the direct run"
    );
    // Run again: nothing is redone.
    let before = std::fs::metadata(out.join("runs/quick_gas_steps1000_s7/summary.json"))
        .and_then(|m| m.modified())
        .unwrap();
    let o = grainbox(&["sweep", &spec, "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let after = std::fs::metadata(out.join("runs/quick_gas_steps1000_s7/summary.json"))
        .and_then(|m| m.modified())
        .unwrap();
    assert_eq!(before, after);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The table without the columns that time the runs.
fn untimed(path: &Path) -> Vec<BTreeMap<String, String>> {
    let timing = |c: &str| c.ends_with("cpu_seconds") || c.ends_with("wall_seconds");
    let (_, rows) = read_table(path);
    rows.into_iter()
        .map(|r| r.into_iter().filter(|(c, _)| !timing(c)).collect())
        .collect()
}

fn wait_for(what: &str, limit: Duration, mut ok: impl FnMut() -> bool) {
    let t = Instant::now();
    while !ok() {
        assert!(t.elapsed() < limit, "waited too long for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn killed_sweep_finishes_the_rest_and_redoes_nothing() {
    let dir = temp_dir("kill");
    let spec = write_sweep(
        &dir,
        r#"    set: ["output.report=false", "output.checkpoint_every=5000"],
    grid: {"protocol.steps": [40000, 50000, 60000]},"#,
    );
    let reference = dir.join("reference");
    let o = grainbox(&[
        "sweep",
        &spec,
        "--out",
        reference.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));

    let out = dir.join("out");
    let args = ["sweep", &spec, "--out", out.to_str().unwrap(), "--quiet"];
    let mut driver = Command::new(bin()).args(args).spawn().unwrap();
    let runs = out.join("runs");
    let first = runs.join("quick_gas_steps40000_s0");
    let second = runs.join("quick_gas_steps50000_s0");
    let limit = Duration::from_secs(60);
    wait_for("the first point", limit, || {
        first.join("sweep_point.json").is_file()
    });
    wait_for("the second point's checkpoint", limit, || {
        second.join("checkpoint.bin").is_file() || second.join("sweep_point.json").is_file()
    });
    driver.kill().unwrap(); // SIGKILL
    let _ = driver.wait();
    let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).unwrap();
    let finished = mtime(&first.join("summary.json"));

    let o = grainbox(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(
        mtime(&first.join("summary.json")),
        finished,
        "a finished run was redone"
    );
    let log = std::fs::read_to_string(first.join("run.log")).unwrap();
    assert_eq!(log.matches("particles, dt").count(), 1, "{log}");
    assert_eq!(
        untimed(&out.join("sweep.csv")),
        untimed(&reference.join("sweep.csv"))
    );
    let second_log = std::fs::read_to_string(second.join("run.log")).unwrap();
    if second_log.contains("interrupted") {
        assert!(second_log.contains("resuming"), "{second_log}");
    }
    for name in ["quick_gas_steps50000_s0", "quick_gas_steps60000_s0"] {
        let a = std::fs::read(runs.join(name).join("history.csv")).unwrap();
        let b = std::fs::read(reference.join("runs").join(name).join("history.csv")).unwrap();
        assert!(
            a == b,
            "{name}: history.csv differs from the uninterrupted sweep"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failed_point_is_reported_and_the_others_finish() {
    let dir = temp_dir("fail");
    let spec = write_sweep(
        &dir,
        r#"    set: ["output.report=false"],
    points: [
        (name: "short", set: ["protocol.steps=1000"]),
        (name: "typo", set: ["protocol.stepz=1000"]),
        (name: "long", set: ["protocol.steps=2000"]),
    ],"#,
    );
    let out = dir.join("out");
    let o = grainbox(&["sweep", &spec, "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    let (_, rows) = read_table(&out.join("sweep.csv"));
    let status: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r["name"].as_str(), r["status"].as_str()))
        .collect();
    assert_eq!(
        status,
        [
            ("quick_gas_short_s0", "done"),
            ("quick_gas_typo_s0", "failed"),
            ("quick_gas_long_s0", "done")
        ]
    );
    assert!(rows[1]["error"].contains("stepz"), "{:?}", rows[1]);
    assert!(text(&o.stdout).contains("stepz"), "{}", text(&o.stdout));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn malformed_sweep_files_give_line_and_column() {
    let dir = temp_dir("malformed");
    let scene = quick_gas();
    let cases = [
        (
            "syntax",
            format!("(\n    scenes: [{scene:?}]\n    grid: {{}},\n)"),
            ":3:",
        ),
        (
            "unknown field",
            format!("(\n  scenes: [{scene:?}],\n  seedz: [1],\n)"),
            ":3:",
        ),
        (
            "wrong type",
            "(\n  scenes: \"one.ron\",\n)".to_string(),
            ":2:",
        ),
        ("not a sweep", "[1, 2, 3]".to_string(), ":1:"),
        (
            "truncated",
            format!("(\n  scenes: [{scene:?}],\n  grid: {{\"a\": [1,"),
            ":",
        ),
    ];
    for (what, body, at) in cases {
        let p = dir.join("bad.ron");
        std::fs::write(&p, &body).unwrap();
        let o = grainbox(&[
            "sweep",
            p.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ]);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        let located = format!("{}{at}", p.display());
        assert!(err.contains(&located), "{what}: no `{located}` in {err}");
    }
    let semantic = [
        ("no scenes", "(scenes: [])".to_string(), "scenes"),
        (
            "two seed forms",
            format!("(scenes: [{scene:?}], seeds: [1], seed_count: 2)"),
            "not both",
        ),
        (
            "seed as override",
            format!("(scenes: [{scene:?}], set: [\"seed=3\"])"),
            "seed_count",
        ),
        (
            "missing scene",
            "(scenes: [\"no_such_scene.ron\"])".to_string(),
            "no_such_scene",
        ),
        (
            "bad set",
            format!("(scenes: [{scene:?}], set: [\"steps\"])"),
            "path.to.field=value",
        ),
    ];
    for (what, body, needle) in semantic {
        let p = dir.join("bad.ron");
        std::fs::write(&p, &body).unwrap();
        let o = grainbox(&[
            "sweep",
            p.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ]);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(
            err.contains(needle) && !err.contains("panicked"),
            "{what}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_study_sweeps_list_their_named_points() {
    // The quick matrix: 5 models × 3 pressures; the full one adds seeds 2, 3
    // and I = 1e-4 for the two Hertz–Mindlin models at 39.2 kPa.
    for (file, first, count) in [
        (
            "scenes/study/seed_study_quick.ron",
            "quick_disks_hertz_19.6kPa_s1",
            "15 points",
        ),
        (
            "scenes/study/seed_study.ron",
            "biaxial_disks_hertz_19.6kPa_s1",
            "21 points",
        ),
    ] {
        let o = grainbox(&["sweep", file, "--dry-run"]);
        assert!(o.status.success(), "{file}: {}", text(&o.stderr));
        let s = text(&o.stdout);
        assert!(s.contains(count), "{s}");
        assert!(s.starts_with(first), "{s}");
        assert!(
            s.contains("_39.2kPa_s1") && s.contains("hexagons_linear_58.8kPa_s1"),
            "{s}"
        );
        assert!(s.contains("--set schedule.threads=1"), "{s}");
    }
    let o = grainbox(&["sweep", "scenes/study/seed_study.ron", "--dry-run"]);
    let s = text(&o.stdout);
    for name in [
        "biaxial_hexagons_hertz_39.2kPa_s3",
        "biaxial_disks_hertz_39.2kPa_I1e-4_s1",
    ] {
        assert!(s.contains(name), "{name}: {s}");
    }
    assert!(!s.contains("biaxial_disks_linear_39.2kPa_s2"), "{s}");
}
