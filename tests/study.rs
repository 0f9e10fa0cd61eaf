//! `grainbox study DIR`: the table of a sweep directory holds the mean and
//! spread of its runs' summaries beside the seed study's numbers, and a
//! folder that is not a sweep directory gives a clear error.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn grainbox(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grainbox"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cannot start grainbox")
}

/// A fresh, empty temporary folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainbox-study-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The values of one fake run's summary.json.
struct Fake {
    name: &'static str,
    seed: u32,
    cs: f64,
    rm: [f64; 4],
}

/// A run directory with summary.json and a short shear history.csv.
fn write_run(dir: &Path, f: &Fake) {
    let run = dir.join("runs").join(f.name);
    std::fs::create_dir_all(&run).unwrap();
    let summary = format!(
        "{{\n  \"critical_stress_ratio\": {},\n  \"rm_total_deg\": {},\n  \"rm_inside_band_deg\": {},\n  \
         \"rm_outside_band_deg\": {},\n  \"rotation_ratio_small_big\": {},\n  \"scene\": \"quick_disks_hertz\"\n}}\n",
        f.cs, f.rm[0], f.rm[1], f.rm[2], f.rm[3]
    );
    std::fs::write(run.join("summary.json"), summary).unwrap();
    let mut h = String::from(
        "step,phase,deviatoric_strain,volumetric_strain,sigma1,sigma3,stress_ratio,rm_deg\n",
    );
    for i in 0..=20 {
        let e = i as f64 * 0.01;
        let r = 1.0 + (f.cs - 1.0) * (1.0 - (-e * 40.0).exp());
        h.push_str(&format!(
            "{i},shear,{e},{},{},19600,{r},{}\n",
            0.01 - e,
            r * 19600.0,
            100.0 * e
        ));
    }
    std::fs::write(run.join("history.csv"), h).unwrap();
}

/// study.csv as rows of column → cell.
fn read_table(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            header
                .iter()
                .cloned()
                .zip(rec.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

fn num(row: &BTreeMap<String, String>, col: &str) -> f64 {
    row[col]
        .parse()
        .unwrap_or_else(|_| panic!("{col} = {:?} is not a number", row[col]))
}

#[test]
fn study_table_is_the_mean_of_the_runs_beside_the_reference() {
    let dir = temp_dir("table");
    let runs = [
        Fake {
            name: "quick_disks_hertz_19.6kPa_s1",
            seed: 1,
            cs: 1.9,
            rm: [20.0, 28.0, 16.0, 1.5],
        },
        Fake {
            name: "quick_disks_hertz_19.6kPa_s2",
            seed: 2,
            cs: 2.1,
            rm: [22.0, 31.0, 17.0, 1.7],
        },
    ];
    let mut csv = String::from("name,scene,seed,protocol.confining_stress,status,error\n");
    for f in &runs {
        write_run(&dir, f);
        csv.push_str(&format!(
            "{},quick_disks_hertz,{},19600,done,\n",
            f.name, f.seed
        ));
    }
    csv.push_str("quick_disks_hertz_19.6kPa_s3,quick_disks_hertz,3,19600,failed,diverged\n");
    std::fs::write(dir.join("sweep.csv"), csv).unwrap();

    let o = grainbox(&["study", dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "stderr: {err}");
    assert!(err.contains("quick_disks_hertz_19.6kPa_s3"), "{err}");
    assert!(dir.join("study.html").is_file());
    assert!(
        dir.join("plots_study/stress_ratio_disks_hertz.png")
            .is_file()
    );
    assert!(
        dir.join("plots_study/stress_ratio_disks_hertz.svg")
            .is_file()
    );

    let rows = read_table(&dir.join("study.csv"));
    let keys: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r["model"].as_str(), r["sigma3_kpa"].as_str()))
        .collect();
    assert_eq!(keys, [("disks_hertz", "19.6"), ("disks_hertz", "mean")]);
    let (at, mean) = (&rows[0], &rows[1]);
    assert_eq!(at["seeds"], "2");
    assert_eq!(mean["seeds"], "2");
    let m = (1.9 + 2.1) / 2.0;
    assert!((num(at, "cs_ratio_grainbox") - m).abs() < 1e-12);
    assert!((num(mean, "cs_ratio_grainbox") - m).abs() < 1e-12);
    let sd = ((1.9f64 - m).powi(2) + (2.1f64 - m).powi(2)).sqrt();
    assert!((num(at, "cs_ratio_grainbox_sd") - sd).abs() < 1e-12);
    assert!((num(at, "rm_inside_grainbox") - 29.5).abs() < 1e-12);
    assert!((num(at, "rm_small_big_grainbox") - 1.6).abs() < 1e-12);
    // The study's numbers (PHYSICS.md) in the mean row; none reported is "—".
    assert_eq!(mean["cs_ratio_experiment"], "1.8");
    assert_eq!(mean["cs_ratio_pfc"], "1.76");
    assert_eq!(mean["rm_outside_pfc"], "—");
    assert_eq!(at["cs_ratio_experiment"], "—");
    let rel = 100.0 * (m - 1.8) / 1.8;
    assert!((num(mean, "cs_ratio_vs_experiment_pct") - rel).abs() < 1e-9);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn folder_without_sweep_csv_is_bad_input() {
    let dir = temp_dir("empty");
    let o = grainbox(&["study", dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(
        err.contains("sweep.csv") && err.contains("not found"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.join("study.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn scene_names_give_the_study_models() {
    use grainbox::sweep::study::Model;
    assert_eq!(
        Model::of_scene("quick_disks_hertz"),
        Some(Model::DisksHertz)
    );
    assert_eq!(
        Model::of_scene("biaxial_hexagons_linear"),
        Some(Model::HexagonsLinear)
    );
    assert_eq!(
        Model::of_scene("quick_disks_rolling_fine"),
        Some(Model::DisksRolling)
    );
    assert_eq!(Model::of_scene("quick_disks_hertzian"), None);
    assert_eq!(Model::of_scene("quick_gas"), None);
}

#[test]
fn runs_at_another_inertial_number_are_their_own_row() {
    let dir = temp_dir("variant");
    let mut csv = String::from(
        "name,scene,seed,protocol.confining_stress,protocol.inertial_number,status,error\n",
    );
    for (name, seed, inertial, cs) in [
        ("quick_disks_hertz_19.6kPa_s1", 1, "1e-3", 2.0),
        ("quick_disks_hertz_19.6kPa_s2", 2, "1e-3", 2.2),
        ("quick_disks_hertz_19.6kPa_I1e-4_s1", 1, "1e-4", 1.9),
    ] {
        write_run(
            &dir,
            &Fake {
                name,
                seed,
                cs,
                rm: [20.0, 28.0, 16.0, 1.5],
            },
        );
        csv.push_str(&format!(
            "{name},quick_disks_hertz,{seed},19600,{inertial},done,\n"
        ));
    }
    std::fs::write(dir.join("sweep.csv"), csv).unwrap();
    let o = grainbox(&["study", dir.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rows = read_table(&dir.join("study.csv"));
    let keys: Vec<(&str, &str, &str)> = rows
        .iter()
        .map(|r| {
            (
                r["model"].as_str(),
                r["sigma3_kpa"].as_str(),
                r["seeds"].as_str(),
            )
        })
        .collect();
    assert_eq!(
        keys,
        [
            ("disks_hertz", "19.6", "2"),
            ("disks_hertz", "mean", "2"),
            ("disks_hertz_I1e-4", "19.6", "1"),
            ("disks_hertz_I1e-4", "mean", "1"),
        ]
    );
    assert!((num(&rows[2], "cs_ratio_grainbox") - 1.9).abs() < 1e-12);
    // The figures per model, per pressure (the models overlaid), and the
    // Markdown table with the seed scatter row.
    for f in [
        "stress_ratio_disks_hertz_I1e-4.png",
        "volumetric_strain_disks_hertz.png",
        "rm_disks_hertz.svg",
        "stress_ratio_19.6kPa.png",
    ] {
        assert!(dir.join("plots_study").join(f).is_file(), "{f} missing");
    }
    let md = std::fs::read_to_string(dir.join("study.md")).unwrap();
    assert!(
        md.contains("| disks_hertz | 19.6 | 2 | 2.10 ± 0.14 (— · —) |"),
        "{md}"
    );
    assert!(
        md.contains("| disks_hertz_I1e-4 | mean of all | 1 | 1.90 (1.80 · 1.76) |"),
        "{md}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn readme_validation_table_is_generated_from_the_committed_results() {
    use grainbox::sweep::study_markdown::{block_of, markdown};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let csv_path = root.join("scenes/study/results/study.csv");
    let csv = std::fs::read_to_string(&csv_path).expect("scenes/study/results/study.csv");
    let table = markdown(&csv, "study.csv").unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let block = block_of(&readme).expect("README.md has no study-table block");
    assert_eq!(
        block, table,
        "README's validation table differs from scenes/study/results/study.csv: run \
         `grainbox study scenes/study/results --readme README.md`"
    );
    // The full matrix: the five models at three pressures each.
    for model in [
        "disks_hertz",
        "hexagons_hertz",
        "disks_linear",
        "disks_rolling",
        "hexagons_linear",
    ] {
        assert!(
            table.contains(&format!("| {model} | mean of all | ")),
            "{model}: {table}"
        );
    }
}
