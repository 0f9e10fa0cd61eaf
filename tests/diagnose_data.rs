//! Measured data as other codes and image analysis write them: a grainbox run converted to
//! another code's conventions (renamed and reordered columns, extra columns, stresses in kPa,
//! no phase column, size classes as `fine`/`coarse`, particle ids from 1001 with gaps,
//! rotations in degrees) gives the observables of the original; files that cannot be used
//! get errors naming the file, line and column.
//!
//! One quick simulation (`scenes/quick_disks_hertz.ron`, ≈ 2 s) makes the original.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use grainbox::Registry;
use grainbox::Simulation;
use grainbox::diagnose::{self, Spec, Value, dataset, observables};
use grainbox::post::analysis::tracks::load_tracks_as;
use grainbox::post::analysis::{Frame, load_tracks};
use grainbox::scene;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainbox-ddata-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).unwrap();
}

/// The grainbox run every comparison starts from.
fn original() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = temp_dir("original");
        let scene_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/quick_disks_hertz.ron");
        let loaded = scene::load(&scene_file, &[]).unwrap();
        let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
        sim.attach_output(&dir).unwrap();
        let r = sim.run(Some(2_000_000), |_| {});
        assert!(!r.failed, "run failed: {}", r.stop);
        grainbox::sim::write_summary(&dir, &r.summary).unwrap();
        dir
    })
}

/// A CSV file as a header and rows of cells (grainbox writes no quotes).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn index(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap()
}

/// `history.csv` of `src` as another code writes it: columns renamed and reordered, a text
/// column and a time column, stresses in kPa, no phase column, every row kept (the
/// consolidation at εs = 0 too).
fn other_history(src: &Path) -> String {
    let (h, rows) = read_csv(&src.join("history.csv"));
    let (t, es, ev, s1, s3) = (
        index(&h, "time"),
        index(&h, "deviatoric_strain"),
        index(&h, "volumetric_strain"),
        index(&h, "sigma1"),
        index(&h, "sigma3"),
    );
    let mut out = String::from("Time [s],Eps_v,sigma3,eps_s,sigma1,operator note\n");
    for r in &rows {
        let kpa = |c: usize| r[c].parse::<f64>().unwrap() / 1000.0;
        out += &format!(
            "{},{},{},{},{},\"checked, ok\"\n",
            r[t],
            r[ev],
            kpa(s3),
            r[es],
            kpa(s1)
        );
    }
    out
}

/// `tracks.csv` of `src` as image analysis writes it: ids from 1001 in steps of 3, classes
/// `fine`/`coarse`, rotations in degrees, positions in metres said in the header, an extra
/// column, another column order.
fn other_tracks(src: &Path) -> String {
    let (h, rows) = read_csv(&src.join("tracks.csv"));
    let c = |n: &str| index(&h, n);
    let (f, es, id, sc, x, y, r, rot) = (
        c("frame"),
        c("deviatoric_strain"),
        c("id"),
        c("size_class"),
        c("x"),
        c("y"),
        c("radius"),
        c("rotation"),
    );
    let mut out = String::from("particle,image,grade,X_m,Y_m,R_m,theta_deg,brightness,eps_s\n");
    for row in &rows {
        let pid = 1001 + 3 * row[id].parse::<u64>().unwrap();
        let grade = if row[sc] == "0" { "fine" } else { "coarse" };
        let deg = row[rot].parse::<f64>().unwrap().to_degrees();
        out += &format!(
            "{pid},{},{grade},{},{},{},{deg},{},{}\n",
            row[f],
            row[x],
            row[y],
            row[r],
            (pid * 7) % 255,
            row[es]
        );
    }
    out
}

fn confining(src: &Path) -> f64 {
    dataset::load_run_test(src)
        .unwrap()
        .confining_stress
        .unwrap()
}

fn scalar(m: &BTreeMap<String, Value>, k: &str) -> f64 {
    m.get(k)
        .and_then(Value::scalar)
        .unwrap_or_else(|| panic!("no {k}"))
}

#[test]
fn another_codes_dataset_gives_the_observables_of_the_original() {
    let src = original();
    let dir = temp_dir("other_code");
    write(&dir, "history.csv", &other_history(src));
    write(&dir, "tracks.csv", &other_tracks(src));
    let kpa = confining(src) / 1000.0;
    write(
        &dir,
        "dataset.ron",
        &format!(
            r#"(name: "other_code", stress_unit: "kPa",
                tests: [(name: "converted", confining_stress: {kpa})])"#
        ),
    );
    let ds = diagnose::load_dataset(&dir).unwrap();
    let conv = &ds.tests[0];
    let orig = dataset::load_run_test(src).unwrap();
    assert!((conv.confining_stress.unwrap() / orig.confining_stress.unwrap() - 1.0).abs() < 1e-12);
    let (fo, fc) = (orig.frames.as_ref().unwrap(), conv.frames.as_ref().unwrap());
    assert_eq!(fo.len(), fc.len());
    for (a, b) in fo.iter().zip(fc) {
        assert_eq!(a.size_class, b.size_class, "fine/coarse → 0/1 by radius");
        assert_eq!(a.x, b.x);
    }
    let max = orig.curves.as_ref().unwrap().max_strain();
    let spec = Spec::new(
        Some(max),
        max,
        observables::data_rotation_strain(&orig, &BTreeMap::new()),
    );
    let (o, c) = (
        observables::compute(&orig, &spec),
        observables::compute(conv, &spec),
    );
    for k in [
        "critical_stress_ratio",
        "peak_stress_ratio",
        "rm_total_deg",
        "rm_inside_band_deg",
        "rm_outside_band_deg",
        "rm_small_deg",
        "rm_big_deg",
        "rotation_ratio_small_big",
        "band_fraction",
        "max_dilatancy_rate",
    ] {
        let (a, b) = (scalar(&o, k), scalar(&c, k));
        eprintln!("{k}: original {a}, converted {b}");
        assert!(
            (a - b).abs() <= 1e-9 * a.abs().max(1e-9),
            "{k}: original {a}, converted {b}"
        );
    }
    // The consolidation rows (εs = 0) are left out: the curves match on the grid.
    for k in ["stress_ratio_curve", "volumetric_strain_curve"] {
        let (Some(Value::Curve(a)), Some(Value::Curve(b))) = (o.get(k), c.get(k)) else {
            panic!("no {k}");
        };
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{k}: {x} vs {y}");
        }
    }
    let stiff = (
        scalar(&o, "initial_stiffness"),
        scalar(&c, "initial_stiffness"),
    );
    assert!((stiff.0 / stiff.1 - 1.0).abs() < 1e-3, "{stiff:?}");
}

#[test]
fn history_from_principal_strains_with_units_in_headers_and_a_stage_column() {
    let d = temp_dir("principal");
    // ε1, ε3 in %, σ in kPa said by the header; consolidation rows at εs = 0 with σ1 ≠ σ3.
    write(
        &d,
        "history.csv",
        "Stage,ε1 [%],eps3 [%],s1 (kPa),s3 (kPa)\n\
         consolidation,0,0,50,20\n\
         consolidation,0,0,40,40\n\
         shearing,1,-0.5,60,40\n\
         shearing,2,-1.2,72,40\n\
         shearing,3,-2.0,76,40\n",
    );
    write(
        &d,
        "dataset.ron",
        r#"(name: "p", tests: [(name: "a", confining_stress: 40000.0)])"#,
    );
    let ds = diagnose::load_dataset(&d).unwrap();
    let c = ds.tests[0].curves.as_ref().unwrap();
    assert_eq!(
        c.deviatoric_strain.len(),
        3,
        "the stage column picks the shear rows"
    );
    assert!((c.deviatoric_strain[1] - 0.032).abs() < 1e-12);
    assert!((c.volumetric_strain.as_ref().unwrap()[2] - 0.01).abs() < 1e-12);
    assert_eq!(c.stress_ratio.as_ref().unwrap(), &vec![1.5, 1.8, 1.9]);
    // Without the stage column the shear starts at the last row before εs rises.
    write(
        &d,
        "history.csv",
        "eps1_pct,eps3_pct,sigma1_kpa,sigma3_kpa\n0,0,50,20\n0,0,40,40\n1,-0.5,60,40\n2,-1.2,72,40\n",
    );
    let ds = diagnose::load_dataset(&d).unwrap();
    let c = ds.tests[0].curves.as_ref().unwrap();
    assert_eq!(c.deviatoric_strain[0], 0.0);
    assert_eq!(c.stress_ratio.as_ref().unwrap(), &vec![1.0, 1.5, 1.8]);
    // σ1 from the deviator stress q and σ3.
    write(
        &d,
        "history.csv",
        "eps_s,q [kPa],sigma_3 [kPa]\n0,0,40\n0.01,20,40\n0.02,32,40\n",
    );
    let ds = diagnose::load_dataset(&d).unwrap();
    let c = ds.tests[0].curves.as_ref().unwrap();
    assert_eq!(c.stress_ratio.as_ref().unwrap(), &vec![1.0, 1.5, 1.8]);
}

#[test]
fn strain_unit_and_test_units_override_the_dataset() {
    let d = temp_dir("units");
    write(
        &d,
        "history.csv",
        "deviatoric_strain,sigma1,sigma3\n0,0.04,0.04\n5,0.07,0.04\n10,0.08,0.04\n",
    );
    write(
        &d,
        "dataset.ron",
        r#"(name: "u", stress_unit: "kPa", strain_unit: "%",
            tests: [(name: "a", confining_stress: 0.04, stress_unit: "MPa",
                scalars: {"rm_total_deg": (value: 10.0, at_deviatoric_strain: 10.0)})])"#,
    );
    let ds = diagnose::load_dataset(&d).unwrap();
    let t = &ds.tests[0];
    assert_eq!(t.confining_stress, Some(40000.0));
    assert_eq!(
        t.curves.as_ref().unwrap().deviatoric_strain,
        vec![0.0, 0.05, 0.1]
    );
    assert!((t.scalars["rm_total_deg"].at_deviatoric_strain.unwrap() - 0.1).abs() < 1e-15);
}

fn tracks_file(d: &Path, text: &str) -> PathBuf {
    let p = d.join("tracks.csv");
    std::fs::write(&p, text).unwrap();
    p
}

fn classes(f: &Frame) -> Vec<u8> {
    f.size_class.clone()
}

#[test]
fn size_classes_from_labels_numbers_or_radius() {
    let d = temp_dir("classes");
    // Numbers without 0 (1 = coarse here): ranked by mean radius.
    let p = tracks_file(
        &d,
        "frame,deviatoric_strain,id,type,x,y,diameter,rotation\n\
         0,0,5,1,0,0,10,0\n0,0,9,2,1,0,6,0\n0,0,12,2,2,0,6,0\n",
    );
    let f = load_tracks(&p).unwrap();
    assert_eq!(classes(&f[0]), vec![1, 0, 0]);
    assert_eq!(f[0].radius, vec![5.0, 3.0, 3.0]);
    // No class column: from the radius; three sizes: the middle one is neither.
    let p = tracks_file(
        &d,
        "frame,deviatoric_strain,id,x,y,radius,rotation\n\
         0,0,1,0,0,3,0\n0,0,2,1,0,5,0\n0,0,3,2,0,4,0\n0,0,4,3,0,3,0\n",
    );
    assert_eq!(classes(&load_tracks(&p).unwrap()[0]), vec![0, 1, 2, 0]);
    // Measured radii (many distinct values): split at the largest gap.
    let mut text = String::from("frame,deviatoric_strain,id,x,y,radius,rotation\n");
    for i in 0..20 {
        let r = if i % 2 == 0 { 3.0 } else { 5.0 } + 0.01 * i as f64;
        text += &format!("0,0,{i},{i},0,{r},0\n");
    }
    let f = load_tracks(&tracks_file(&d, &text)).unwrap();
    assert!((0..20).all(|i| f[0].size_class[i] == (i % 2) as u8));
    // Known names without a radius; string ids; no frame column (frames by εs).
    let p = tracks_file(
        &d,
        "particle_id,size,eps_s,x,y,rot\n\
         p-a,small,0,0,0,0\np-b,big,0,1,0,0\np-a,small,0.1,0,0,0.1\np-b,big,0.1,1,0,0.2\n",
    );
    let f = load_tracks(&p);
    assert!(f.is_err(), "`size` is not a class alias");
    let p = tracks_file(
        &d,
        "particle_id,class,eps_s,x,y,rot\n\
         p-a,small,0,0,0,0\np-b,big,0,1,0,0\np-a,small,0.1,0,0,0.1\np-b,big,0.1,1,0,0.2\n",
    );
    let f = load_tracks(&p).unwrap();
    assert_eq!(f.len(), 2);
    assert_eq!(classes(&f[1]), vec![0, 1]);
    assert_eq!(f[1].id, vec![0, 1]);
    assert_eq!(f[1].rotation, vec![0.1, 0.2]);
    assert!(f[1].radius[0].is_nan());
    // Negative ids are shifted; an angle unit from the caller.
    let p = tracks_file(
        &d,
        "frame,deviatoric_strain,id,size_class,x,y,radius,rotation\n\
         0,0,-2,0,0,0,1,90\n0,0,7,1,0,0,2,-90\n",
    );
    let units = grainbox::post::analysis::table::Units {
        angle: std::f64::consts::PI / 180.0,
        ..Default::default()
    };
    let f = load_tracks_as(&p, &units).unwrap();
    assert_eq!(f[0].id, vec![0, 9]);
    assert!((f[0].rotation[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
}

fn tracks_error(d: &Path, text: &str) -> String {
    load_tracks(&tracks_file(d, text)).unwrap_err().to_string()
}

#[test]
fn unusable_tracks_get_file_line_and_column() {
    let d = temp_dir("bad_tracks");
    let head = "frame,id,size_class,deviatoric_strain,x,y,radius,rotation\n";
    let e = tracks_error(
        &d,
        &format!("{head}0,1001,fine,0,0,0,1,0\n0,1001,coarse,0,1,0,2,0\n"),
    );
    assert!(
        e.contains("tracks.csv:3:2") && e.contains("appears twice"),
        "{e}"
    );
    assert!(e.contains("line 2"), "{e}");
    let e = tracks_error(&d, &format!("{head}0,1,a,0,0,0,1,0\n0,2,b,0,1,0,1,0\n"));
    assert!(
        e.contains("tracks.csv:3:3") && e.contains("same mean radius"),
        "{e}"
    );
    let e = tracks_error(
        &d,
        &format!("{head}0,1,coarse,0,0,0,1,0\n0,2,fine,0,1,0,2,0\n"),
    );
    assert!(
        e.contains("tracks.csv:2:3") && e.contains("opposite"),
        "{e}"
    );
    let e = tracks_error(
        &d,
        "frame,id,grade,deviatoric_strain,x,y,rotation\n0,1,A,0,0,0,0\n0,2,B,0,1,0,0\n",
    );
    assert!(e.contains("tracks.csv:2:3") && e.contains("radius"), "{e}");
    let e = tracks_error(&d, "frame,id,deviatoric_strain,x,y,rotation\n0,1,0,0,0,0\n");
    assert!(
        e.contains("tracks.csv:1:") && e.contains("neither a size_class nor a radius"),
        "{e}"
    );
    let e = tracks_error(&d, &format!("{head}0,1,0,0,0,0,1,0\n0,,1,0,1,0,1,0\n"));
    assert!(
        e.contains("tracks.csv:3:2") && e.contains("expected a particle id"),
        "{e}"
    );
    let e = tracks_error(&d, &format!("{head}0,1,0,0,0,0,1,0\n0,2,1,0,1,0,1,spin\n"));
    assert!(e.contains("tracks.csv:3:8") && e.contains("'spin'"), "{e}");
    let e = tracks_error(
        &d,
        "frame,id,size_class,deviatoric_strain,x [kPa],y,radius,rotation\n0,1,0,0,0,0,1,0\n",
    );
    assert!(
        e.contains("tracks.csv:1:5") && e.contains("not a length unit"),
        "{e}"
    );
    let e = tracks_error(
        &d,
        "frame,id,size_class,deviatoric_strain,x,y,radius\n0,1,0,0,0,0,1\n",
    );
    assert!(e.contains("missing column 'rotation'"), "{e}");
}

fn dataset_error(d: &Path, ron: &str, history: &str) -> String {
    write(d, "dataset.ron", ron);
    write(d, "history.csv", history);
    diagnose::load_dataset(d).unwrap_err().to_string()
}

#[test]
fn unusable_histories_and_units_get_file_line_and_column() {
    let d = temp_dir("bad_history");
    let ron = r#"(name: "b", stress_unit: "kPa", tests: [(name: "a", confining_stress: 40.0)])"#;
    let e = dataset_error(
        &d,
        ron,
        "# from the lab\nstep,eps_s,sigma1,sigma3\n1,0,40,40\n2,0.01,55,40\n3,0.02,n/a,40\n",
    );
    assert!(e.contains("history.csv:5:3") && e.contains("'n/a'"), "{e}");
    assert!(
        e.contains("column 'sigma1'") && e.contains("expected a finite number"),
        "{e}"
    );
    let e = dataset_error(
        &d,
        ron,
        "eps_s,sigma1 [deg],sigma3\n0,40,40\n0.01,55,40\n0.02,60,40\n",
    );
    assert!(
        e.contains("history.csv:1:2") && e.contains("not a stress unit"),
        "{e}"
    );
    let e = dataset_error(
        &d,
        r#"(name: "b", stress_unit: "kpascal", tests: [(name: "a", confining_stress: 40.0)])"#,
        "eps_s,sigma1,sigma3\n0,40,40\n0.01,55,40\n0.02,60,40\n",
    );
    assert!(
        e.contains("dataset.ron") && e.contains("stress_unit") && e.contains("kpascal"),
        "{e}"
    );
    let e = dataset_error(
        &d,
        r#"(name: "b", tests: [(name: "a", confining_stress: 40.0, angle_unit: "grad")])"#,
        "eps_s,sigma1,sigma3\n0,40,40\n0.01,55,40\n0.02,60,40\n",
    );
    assert!(e.contains("test `a`") && e.contains("angle unit"), "{e}");
    // Stresses in kPa, confining stress in Pa: the unit applies to both.
    let e = dataset_error(
        &d,
        r#"(name: "b", stress_unit: "kPa", tests: [(name: "a", confining_stress: 40000.0)])"#,
        "eps_s,sigma1,sigma3\n0,40,40\n0.01,55,40\n0.02,60,40\n",
    );
    assert!(e.contains("check stress_unit"), "{e}");
    // A tension-positive code: εs falls.
    let e = dataset_error(
        &d,
        ron,
        "eps_s,sigma1,sigma3\n0,40,40\n-0.01,55,40\n-0.02,60,40\n-0.03,61,40\n",
    );
    assert!(
        e.contains("history.csv:3:1") && e.contains("compression positive"),
        "{e}"
    );
    let e = dataset_error(
        &d,
        r#"(name: "b", tests: [(name: "a", confining_stress: 40.0, units: "kPa")])"#,
        "eps_s,sigma1,sigma3\n0,40,40\n0.01,55,40\n0.02,60,40\n",
    );
    assert!(e.contains("dataset.ron:1:") && e.contains("units"), "{e}");
}
