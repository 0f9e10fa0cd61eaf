//! The run report leads with what ran and its headline numbers beside the
//! seed study's experiment and PFC values when the scene is one of the
//! study's models, says which of the study's values are means over the
//! pressures, and ends with the phase log as a table and the raw
//! `summary.json` fields in a collapsed table.
use grainbox::post::reference::{Model, QUANTITIES, REFERENCES};
use grainbox::post::report::write_report;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A fresh, empty temporary folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainbox-report-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A run directory of the hexagon Hertz scene at `sigma3` (Pa): its
/// `scene.ron`, a `summary.json` with a phase log and a short history (no
/// tracks: the report takes r_m and the band from the summary).
fn study_run(name: &str, scene: &str, sigma3: f64) -> PathBuf {
    let dir = temp_dir(name);
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{scene}.ron"));
    let text = std::fs::read_to_string(path).unwrap().replace(
        "confining_stress: 39200.0",
        &format!("confining_stress: {sigma3:?}"),
    );
    std::fs::write(dir.join("scene.ron"), text).unwrap();
    let summary = format!(
        r#"{{"scene": "{scene}", "critical_stress_ratio": 2.4, "peak_stress_ratio": 2.9,
        "critical_stress_ratio_definition": "mean over 0.15 <= deviatoric_strain <= 0.20",
        "final_volumetric_strain": -0.0215, "final_porosity": 0.1811, "final_coordination": 3.61,
        "rm_total_deg": 11.0, "rm_inside_band_deg": 16.5, "rm_outside_band_deg": 7.25,
        "rotation_ratio_small_big": 1.21, "band_fraction": 0.42, "particles": 2400,
        "steps": 1000, "dt": 1e-5, "simulated_seconds": 0.01, "cpu_seconds": 12.5,
        "wall_seconds": 13.0, "verlet_rebuilds": 17,
        "phase_log": [{{"step": 400, "event": "settle → isotropic: unbalanced-force ratio 9.9e-4"}},
                      {{"step": 1000, "event": "shear → done: εs = 0.2004"}}]}}"#
    );
    std::fs::write(dir.join("summary.json"), summary).unwrap();
    let mut h = String::from("step,time,phase,deviatoric_strain,volumetric_strain,stress_ratio\n");
    for k in 0..=10 {
        let phase = if k <= 4 { "settle" } else { "shear" };
        let es = if k <= 4 {
            0.0
        } else {
            0.2 * (k - 4) as f64 / 6.0
        };
        let _ = writeln!(
            h,
            "{},{},{phase},{es},{},{}",
            100 * k,
            1e-3 * k as f64,
            -0.1 * es,
            1.0 + 7.0 * es
        );
    }
    std::fs::write(dir.join("history.csv"), h).unwrap();
    dir
}

/// The report's text between `start` and the first `end` after it.
fn section<'a>(html: &'a str, start: &str, end: &str) -> &'a str {
    let i = html.find(start).unwrap_or_else(|| panic!("no {start:?}"));
    let rest = &html[i..];
    &rest[..rest.find(end).unwrap_or(rest.len())]
}

/// The cells after the first of the table row whose first cell starts with `label`.
fn row<'a>(table: &'a str, label: &str) -> Vec<&'a str> {
    let i = table
        .find(&format!("<tr><td>{label}"))
        .unwrap_or_else(|| panic!("no row {label:?}"));
    let r = &table[i..];
    let r = &r[..r.find("</tr>").unwrap()];
    r.split("<td")
        .skip(2)
        .map(|c| {
            let c = &c[c.find('>').unwrap() + 1..];
            let c = c.trim_end_matches("</td>");
            c.trim_start_matches("<b>").trim_end_matches("</b>")
        })
        .collect()
}

#[test]
fn headline_table_holds_the_study_references() {
    let dir = study_run("hex39", "biaxial_hexagons_hertz", 39_200.0);
    let html = std::fs::read_to_string(write_report(&dir).unwrap()).unwrap();
    let reference = Model::HexagonsHertz.reference();
    assert_eq!(reference.experiment[0], Some(2.54));
    assert_eq!(reference.pfc[0], Some(2.52));

    let top = section(&html, "<table class=\"facts\">", "</table>");
    for fact in [
        "biaxial_hexagons_hertz",
        "hexagons, Hertz–Mindlin",
        "hertz_mindlin",
    ] {
        assert!(top.contains(fact), "facts lack {fact:?}: {top}");
    }
    for fact in [
        "hexagon inscribed r = 5 mm",
        "39.2 kPa",
        "2400",
        "1000",
        "12.5 s",
    ] {
        assert!(top.contains(fact), "facts lack {fact:?}: {top}");
    }
    assert!(
        html.find("class=\"facts\"") < html.find("Headline numbers"),
        "the facts lead"
    );

    let t = section(&html, "<table class=\"headline\">", "</table>");
    assert!(t.contains("experiment (hexagon rods)") && t.contains("study's PFC"));
    let cs = row(t, "(σ1/σ3) at critical state");
    assert_eq!(&cs[..6], ["−", "2.400", "2.54", "-5.5 %", "2.52", "-4.8 %"]);
    assert!(cs[6].contains("mean over the three pressures"), "{cs:?}");
    let rm = row(t, "r_m all particles");
    assert_eq!(&rm[..6], ["°", "11.0", "9.7", "+13.4 %", "10.5", "+4.8 %"]);
    assert!(rm[6].contains("39.2 kPa"));
    let inside = row(t, "r_m inside the shear band");
    assert_eq!(&inside[2..5], ["11.9", "+38.7 %", "15.8"]);
    let outside = row(t, "r_m outside the shear band");
    assert_eq!(
        &outside[2..4],
        ["—", "—"],
        "the study gives no hexagon value outside the band"
    );
    let ratio = row(t, "r_m small / r_m big");
    assert_eq!(&ratio[1..5], ["1.21", "1.10", "+10.0 %", "1.30"]);
    assert_eq!(&row(t, "final volumetric strain")[..2], ["%", "-2.15"]);
    assert_eq!(row(t, "final porosity")[1], "0.1811");
    assert_eq!(row(t, "coordination number")[1], "3.61");
    assert_eq!(&row(t, "shear band fraction")[..2], ["%", "42.0"]);
    assert_eq!(row(t, "(σ1/σ3) at peak")[1], "2.900");
    assert!(html.contains("mean over σ3 = 19.6, 39.2 and 58.8 kPa"));

    let log = section(&html, "<h2>Phase log</h2>", "</table>");
    assert!(
        !log.contains("\"event\""),
        "the phase log is a table, not JSON"
    );
    let settle = row(log, "<b>settle");
    assert_eq!(
        &settle[..7],
        ["400", "400", "0.0040", "0.00", "0.00", "1.000", "isotropic"]
    );
    assert_eq!(settle[7], "unbalanced-force ratio 9.9e-4");
    assert_eq!(&row(log, "<b>shear")[..2], ["600", "1000"]);

    let raw = section(&html, "<details", "</details>");
    assert!(raw.contains("All fields of summary.json"));
    for key in [
        "cpu_seconds",
        "verlet_rebuilds",
        "critical_stress_ratio",
        "phase_log",
    ] {
        assert!(raw.contains(&format!("<td>{key}</td>")), "no raw {key}");
    }
    assert!(
        raw.contains("<td>2.4</td>"),
        "raw values as summary.json holds them"
    );
    assert!(
        html.rfind("<details") > html.find("<h2>Phase log</h2>"),
        "raw fields last"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rotations_need_a_study_pressure() {
    // 19.6 kPa ± 1 %: the rotations (given at 39.2 kPa) are shown and say so.
    let dir = study_run("disk19", "biaxial_disks_hertz", 19_700.0);
    let html = std::fs::read_to_string(write_report(&dir).unwrap()).unwrap();
    let t = section(&html, "<table class=\"headline\">", "</table>");
    let rm = row(t, "r_m all particles");
    assert_eq!(&rm[2..5], ["18.6", "-40.9 %", "21.6"]);
    assert!(rm[6].contains("this run: 19.6 kPa"), "{rm:?}");
    let _ = std::fs::remove_dir_all(&dir);

    // 30 kPa: none of the study's pressures, only the mean over pressures applies.
    let dir = study_run("disk30", "biaxial_disks_hertz", 30_000.0);
    let html = std::fs::read_to_string(write_report(&dir).unwrap()).unwrap();
    let t = section(&html, "<table class=\"headline\">", "</table>");
    assert_eq!(
        &row(t, "(σ1/σ3) at critical state")[2..5],
        ["1.80", "+33.3 %", "1.76"]
    );
    assert_eq!(&row(t, "r_m all particles")[2..6], ["—", "—", "—", "—"]);
    assert!(html.contains("is not within 1 % of the study's"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn other_scenes_have_no_reference_columns() {
    let dir = study_run("gas", "quick_gas", 39_200.0);
    let html = std::fs::read_to_string(write_report(&dir).unwrap()).unwrap();
    let t = section(&html, "<table class=\"headline\">", "</table>");
    assert!(!t.contains("experiment"), "{t}");
    assert_eq!(row(t, "(σ1/σ3) at critical state").len(), 2);
    assert!(html.contains("not one of the seed study's models"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_study_command_reads_the_same_references() {
    let (a, b) = (&grainbox::sweep::study::REFERENCES, &REFERENCES);
    for (x, y) in a.iter().zip(b.iter()) {
        assert_eq!(x.model, y.model);
        assert_eq!(x.experiment, y.experiment);
        assert_eq!(x.pfc, y.pfc);
    }
    assert_eq!(grainbox::sweep::study::QUANTITIES.len(), QUANTITIES.len());
}
