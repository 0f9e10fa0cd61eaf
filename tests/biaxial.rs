//! The biaxial protocol end to end on the quick disk scenes.
use std::path::PathBuf;

use grainbox::Registry;
use grainbox::Simulation;
use grainbox::model::{MassProps, SizeClass};
use grainbox::protocol::Phase;
use grainbox::scene::{self, LoadedScene};
use grainbox::stages::measure::HistoryWriter;

fn load(name: &str, sets: &[&str]) -> LoadedScene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    scene::load(&path, &sets).expect("scene loads")
}

fn run(name: &str, sets: &[&str]) -> (Simulation, serde_json::Value) {
    let loaded = load(name, sets);
    let mut sim = Simulation::new(&loaded, &Registry::default()).expect("scene builds");
    let report = sim.run(Some(2_000_000), |_| {});
    assert!(!report.failed, "run failed: {}", report.stop);
    assert_eq!(
        sim.phase(),
        Phase::Done,
        "protocol did not finish: {}",
        report.stop
    );
    (sim, report.summary)
}

fn column(sim: &Simulation, name: &str, phase: &str) -> Vec<f64> {
    let h = sim.world.resource::<HistoryWriter>();
    let c = h.column(name).unwrap();
    h.rows
        .iter()
        .filter(|r| r.phase == phase)
        .map(|r| r.values[c])
        .collect()
}

fn critical(summary: &serde_json::Value) -> f64 {
    summary["critical_stress_ratio"]
        .as_f64()
        .expect("critical ratio")
}

#[test]
fn generated_sample_has_requested_mass_fractions_and_porosity() {
    let loaded = load("quick_disks_linear.ron", &[]);
    let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
    while matches!(sim.phase(), Phase::Generate | Phase::Settle) {
        sim.step();
    }
    let mut q = sim.world.query::<(&MassProps, &SizeClass)>();
    let (mut big, mut all) = (0.0, 0.0);
    for (m, c) in q.iter(&sim.world) {
        all += m.mass;
        if c.0 == 1 {
            big += m.mass;
        }
    }
    let frac_big = big / all;
    // Scene: 0.4 big by mass; ±2 % (absolute fraction 0.4 ± 0.008).
    assert!(
        (frac_big - 0.4).abs() < 0.02 * 0.4,
        "big mass fraction {frac_big}"
    );
    let obs = sim
        .world
        .resource::<grainbox::stages::measure::Observables>();
    assert!(
        (obs.porosity - 0.16).abs() < 0.005,
        "porosity {}",
        obs.porosity
    );
}

#[test]
fn servo_holds_confinement_and_isotropic_state_is_isotropic() {
    let (sim, _) = run("quick_disks_linear.ron", &[]);
    let iso = column(&sim, "stress_ratio", "friction");
    let last = *iso.last().unwrap();
    assert!((last - 1.0).abs() < 0.01, "isotropic σ1/σ3 = {last}");
    let s3 = column(&sim, "sigma3", "shear");
    let es = column(&sim, "deviatoric_strain", "shear");
    let target = 39200.0;
    let rows: Vec<f64> = s3
        .iter()
        .zip(&es)
        .filter(|(_, e)| **e > 0.01)
        .map(|(s, _)| *s)
        .collect();
    let mean = rows.iter().sum::<f64>() / rows.len() as f64;
    assert!(
        (mean / target - 1.0).abs() < 0.01,
        "mean σ3 during shear {mean} vs {target}"
    );
    let mut dev: Vec<f64> = rows.iter().map(|s| (s / target - 1.0).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let median = dev[dev.len() / 2];
    assert!(median < 0.015, "median |σ3/σ3* − 1| = {median}");
}

#[test]
fn dense_sample_contracts_then_dilates() {
    let (sim, _) = run("quick_disks_hertz.ron", &[]);
    let ev = column(&sim, "volumetric_strain", "shear");
    let (imax, vmax) =
        ev.iter().enumerate().fold(
            (0, f64::MIN),
            |a, (i, v)| if *v > a.1 { (i, *v) } else { a },
        );
    let last = *ev.last().unwrap();
    // Compression positive: first εn > 0 (contraction), then it falls below
    // zero (dilation) well before the end.
    assert!(vmax > 0.0, "no contraction: max εn = {vmax}");
    assert!(
        imax < ev.len() / 3,
        "contraction peak late: row {imax} of {}",
        ev.len()
    );
    assert!(last < -0.005, "no dilation: final εn = {last}");
}

#[test]
fn strength_rises_with_friction_and_rolling_resistance() {
    let base = ["interactions.1.params.friction=0.0"];
    let mut by_mu = Vec::new();
    for mu in ["0.05", "0.2", "0.6"] {
        let set = format!("interactions.0.params.friction={mu}");
        let (_, s) = run("quick_disks_linear.ron", &[base[0], &set]);
        by_mu.push(critical(&s));
    }
    let mut by_mur = Vec::new();
    for mur in ["0.0", "0.2", "0.6"] {
        let a = format!("interactions.0.params.rolling_friction={mur}");
        let b = format!("interactions.1.params.rolling_friction={mur}");
        let (_, s) = run("quick_disks_rolling.ron", &[base[0], &a, &b]);
        by_mur.push(critical(&s));
    }
    eprintln!("(σ1/σ3)cs by μ {by_mu:?}, by μr {by_mur:?}");
    // Physical band for frictional disks: above 1, below 6.
    for r in by_mu.iter().chain(&by_mur) {
        assert!(
            *r > 1.05 && *r < 6.0,
            "critical ratio {r} out of the physical band"
        );
    }
    assert!(
        by_mu[0] < by_mu[1] && by_mu[1] < by_mu[2],
        "not monotone in μ: {by_mu:?}"
    );
    assert!(
        by_mur[0] < by_mur[1] && by_mur[1] < by_mur[2],
        "not monotone in μr: {by_mur:?}"
    );
}

#[test]
fn halving_the_strain_rate_barely_changes_the_critical_state() {
    // A 150 mm box (about 500 disks) with smooth walls, two packings (seeds)
    // per rate with the same seeds at both rates: one packing alone scatters
    // by ±3 % between runs, as much as the tolerance.
    let common = [
        "walls.width=0.15",
        "walls.height=0.15",
        "interactions.1.params.friction=0",
    ];
    // The observable is the late-shear mean σ1/σ3 over 10 % ≤ εs ≤ 20 %
    // (the 15–20 % window holds too few stress fluctuations for 500 disks).
    let mean_cs = |i: &str| {
        let mut sum = 0.0;
        for seed in ["seed=1", "seed=2"] {
            let (sim, _) = run(
                "quick_disks_linear.ron",
                &[common[0], common[1], common[2], seed, i],
            );
            let es = column(&sim, "deviatoric_strain", "shear");
            let r = column(&sim, "stress_ratio", "shear");
            let late: Vec<f64> = es
                .iter()
                .zip(&r)
                .filter(|(e, _)| **e >= 0.10)
                .map(|(_, r)| *r)
                .collect();
            sum += late.iter().sum::<f64>() / late.len() as f64;
        }
        sum / 2.0
    };
    let a = mean_cs("protocol.inertial_number=1e-3");
    let b = mean_cs("protocol.inertial_number=5e-4");
    eprintln!("late-shear σ1/σ3 of two packings at I = 1e-3: {a}, at 5e-4: {b}");
    assert!((a - b).abs() / b < 0.03, "rate dependence {a} vs {b}");
}

#[test]
fn whole_protocol_is_deterministic_on_one_and_two_threads() {
    let (a, _) = run(
        "quick_disks_hertz.ron",
        &["protocol.target_deviatoric_strain=0.03"],
    );
    let (b, _) = run(
        "quick_disks_hertz.ron",
        &[
            "protocol.target_deviatoric_strain=0.03",
            "schedule.threads=2",
        ],
    );
    let ra = &a.world.resource::<HistoryWriter>().rows;
    let rb = &b.world.resource::<HistoryWriter>().rows;
    assert!(ra.len() > 50);
    assert_eq!(ra, rb, "histories differ between 1 and 2 threads");
}
