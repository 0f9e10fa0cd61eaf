//! A dense hexagon packing under 39.2 kPa must come to equilibrium. With
//! the separating-axis depth (`overlap: Deepest`) the contact feeds energy
//! into the packing and it does not; with the mean depth (`overlap: Mean`)
//! and the two conservative contacts (`Conservative`, `Winkler` — what the
//! hexagon scenes use) it does. The chord contact (`overlap: Chord`) is
//! borderline and not asserted here: smallest unbalanced ratio 3e-2 on one
//! generated packing, 9.6e-4 on the next (systems_docs/shapes.md).
use std::path::PathBuf;

use grainbox::Registry;
use grainbox::Simulation;
use grainbox::protocol::Phase;
use grainbox::scene;
use grainbox::stages::measure::HistoryWriter;

/// Smallest unbalanced-force ratio and last kinetic energy in the
/// isotropic + friction phases of the quick hexagon scene in a 60 mm box.
fn equilibrium(overlap: &str) -> (f64, f64) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/quick_hexagons_linear.ron");
    let mut text = std::fs::read_to_string(&path).unwrap();
    for m in ["Deepest", "Mean", "Chord", "Conservative", "Winkler"] {
        text = text.replace(&format!("overlap: {m}"), &format!("overlap: {overlap}"));
    }
    let mut sc = scene::parse(&text, "quick_hexagons_linear").unwrap();
    for s in [
        "walls.width=0.06",
        "walls.height=0.06",
        "protocol.max_phase_steps=40000",
    ] {
        sc = scene::overrides::apply(&sc, s).unwrap();
    }
    let loaded = scene::LoadedScene {
        scene: sc,
        base_dir: path.parent().unwrap().to_path_buf(),
    };
    let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
    while sim.phase() != Phase::Shear && sim.stop_reason().is_none() && sim.clock().step < 400_000 {
        sim.step();
    }
    let h = sim.world.resource::<HistoryWriter>();
    let (cu, ck) = (
        h.column("unbalanced_ratio").unwrap(),
        h.column("kinetic_energy").unwrap(),
    );
    let rows: Vec<_> = h.rows.iter().filter(|r| r.phase == "friction").collect();
    let min_unb = rows
        .iter()
        .map(|r| r.values[cu])
        .fold(f64::INFINITY, f64::min);
    (
        min_unb,
        rows.last().map(|r| r.values[ck]).unwrap_or(f64::NAN),
    )
}

#[test]
fn dense_hexagon_packing_equilibrates_winkler() {
    let (unb, ke) = equilibrium("Winkler");
    eprintln!("Winkler: unbalanced {unb:.2e}, KE {ke:.2e} J");
    assert!(unb < 1e-3, "Winkler packing did not equilibrate: {unb:e}");
}

#[test]
fn dense_hexagon_packing_equilibrates_conservative() {
    let (unb, ke) = equilibrium("Conservative");
    eprintln!("Conservative: unbalanced {unb:.2e}, KE {ke:.2e} J");
    assert!(
        unb < 1e-3,
        "conservative packing did not equilibrate: {unb:e}"
    );
}

#[test]
fn dense_hexagon_packing_equilibrates_with_mean_not_deepest() {
    let (mean_unb, mean_ke) = equilibrium("Mean");
    let (deep_unb, deep_ke) = equilibrium("Deepest");
    eprintln!(
        "Mean: unbalanced {mean_unb:.2e}, KE {mean_ke:.2e} J; Deepest: unbalanced {deep_unb:.2e}, KE {deep_ke:.2e} J"
    );
    assert!(
        mean_unb < 1e-3,
        "mean-depth packing did not equilibrate: {mean_unb:e}"
    );
    assert!(
        deep_unb > 10.0 * mean_unb,
        "deepest-depth packing equilibrated too ({deep_unb:e}): the note in OverlapMeasure is stale"
    );
}
