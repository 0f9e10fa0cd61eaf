//! Large packed samples are spawned in cell order (slots follow space) while
//! ids stay the file's rows: in the state, in VTK snapshots and through a
//! checkpoint.
use std::path::PathBuf;

use glam::DVec2;
use grainbox::Simulation;
use grainbox::model::{Particle, Pose};
use grainbox::registry::Registry;
use grainbox::scene;
use grainbox::setup::build::CELL_ORDER_MIN;

const SIDE: usize = 110; // 12 100 disks ≥ CELL_ORDER_MIN
const R: f64 = 0.001;
const PITCH: f64 = 2.05 * R;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainbox-cell-order-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Row `k` of the file: a grid site visited in a scrambled order, so that
/// file order is far from space order.
fn site(k: usize) -> DVec2 {
    let n = SIDE * SIDE;
    let s = (k * 7919) % n; // 7919 is prime to n
    let (ix, iy) = (s % SIDE, s / SIDE);
    DVec2::new(PITCH * (ix as f64 + 0.5), PITCH * (iy as f64 + 0.5))
}

fn scene_file(dir: &std::path::Path) -> PathBuf {
    const { assert!(SIDE * SIDE >= CELL_ORDER_MIN) };
    let mut csv = String::from("id,x,y,radius\n");
    for k in 0..SIDE * SIDE {
        let p = site(k);
        csv.push_str(&format!("{},{:.17e},{:.17e},{R}\n", k + 1, p.x, p.y));
    }
    std::fs::write(dir.join("grid.csv"), csv).unwrap();
    let l = PITCH * SIDE as f64;
    let ron = format!(
        r#"(
    name: "cell_order_grid",
    thickness: 0.01,
    materials: [(name: "m", density: 2700.0)],
    interactions: [(materials: ("m", "m"), law: "linear",
                    params: {{"emod": 2e7, "kratio": 2.0, "friction": 0.3}})],
    particles: Packing(file: "grid.csv", material: "m"),
    walls: List([
        (name: "left",   center: (0.0, {h}),  normal: (1.0, 0.0),  length: {l}, material: "m"),
        (name: "right",  center: ({l}, {h}),  normal: (-1.0, 0.0), length: {l}, material: "m"),
        (name: "bottom", center: ({h}, 0.0),  normal: (0.0, 1.0),  length: {l}, material: "m"),
        (name: "top",    center: ({h}, {l}),  normal: (0.0, -1.0), length: {l}, material: "m"),
    ]),
    time_step: Fixed(1e-6),
    protocol: Run(steps: 3),
    output: (history_every: 1, tracks: false, report: false),
)"#,
        h = 0.5 * l
    );
    let path = dir.join("scene.ron");
    std::fs::write(&path, ron).unwrap();
    path
}

/// (index, id, pos) of every particle, by index.
fn rows(sim: &mut Simulation) -> Vec<(u32, u32, DVec2)> {
    let mut q = sim.world.query::<(&Particle, &Pose)>();
    let mut v: Vec<_> = q
        .iter(&sim.world)
        .map(|(p, x)| (p.index, p.id, x.pos))
        .collect();
    v.sort_by_key(|r| r.0);
    v
}

#[test]
fn slots_follow_space_and_ids_follow_the_file() {
    let dir = temp_dir("state");
    let path = scene_file(&dir);
    let loaded = scene::load(&path, &[]).unwrap();
    let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
    let r = rows(&mut sim);
    let n = SIDE * SIDE;
    assert_eq!(r.len(), n);
    // Ids are the file's rows (0-based), each once, and carry that row's position.
    let mut ids: Vec<u32> = r.iter().map(|x| x.1).collect();
    ids.sort();
    assert_eq!(ids, (0..n as u32).collect::<Vec<_>>());
    for &(_, id, pos) in &r {
        assert!(
            (pos - site(id as usize)).length() < 1e-12,
            "id {id} at {pos}"
        );
    }
    // Slots follow space: consecutive slots are neighbours, file rows are not.
    let mean_gap = |p: &dyn Fn(usize) -> DVec2| {
        (1..n).map(|k| (p(k) - p(k - 1)).length()).sum::<f64>() / (n - 1) as f64
    };
    let by_slot = mean_gap(&|k| r[k].2);
    let by_file = mean_gap(&|k| site(k));
    assert!(by_slot < 3.0 * PITCH, "slot order gap {by_slot}");
    assert!(by_file > 20.0 * PITCH, "file order gap {by_file}");

    // A snapshot names particles by id; its contacts index its rows (= slots).
    sim.steps(2);
    let snap = dir.join("snap.vtp");
    sim.write_snapshot(&snap).unwrap();
    let text = std::fs::read_to_string(&snap).unwrap();
    let ids_start = text.find("Name=\"id\"").expect("an id array");
    let after = &text[ids_start..];
    let body = &after[after.find('>').unwrap() + 1..];
    let first: Vec<u64> = body
        .split_whitespace()
        .take(5)
        .map(|s| s.parse().unwrap())
        .collect();
    let want: Vec<u64> = r.iter().take(5).map(|x| x.1 as u64).collect();
    assert_eq!(first, want);

    // A checkpoint keeps slots and ids.
    let bytes = sim.checkpoint_bytes().unwrap();
    let before = rows(&mut sim);
    let mut back = Simulation::from_checkpoint(&loaded, &Registry::default(), &bytes).unwrap();
    let after = rows(&mut back);
    assert_eq!(before, after);
    // … and the restored run continues with the same bits, on 1 and 2 threads.
    sim.steps(3);
    back.steps(3);
    assert_eq!(sim.state_hash().unwrap(), back.state_hash().unwrap());
    let two = scene::load(&path, &["schedule.threads=2".to_string()]).unwrap();
    let mut par = Simulation::new(&two, &Registry::default()).unwrap();
    par.steps(5);
    assert_eq!(par.state_hash().unwrap(), sim.state_hash().unwrap());
}
