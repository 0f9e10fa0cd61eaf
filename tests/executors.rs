//! Both schedule executors, on 1 and 2 worker threads, give the same state.
//!
//! bevy's multi-threaded executor runs the systems on its own threads, which
//! call into the worker pool; the single-threaded one runs the schedule on a
//! pool thread (`Simulation::on_workers`). Holding the pool's only thread
//! while bevy's executor waits for systems that call into it deadlocked
//! `cargo bench --bench step` (variant `executor_multi`); this test did not
//! reproduce that hang with the fix removed, but each run has a deadline so
//! that a hang fails instead of stalling the suite.
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

use grainbox::registry::Registry;
use grainbox::scene;
use grainbox::sim::Simulation;

/// Full-state hash after `steps` steps of the 2676-disk bench packing, or
/// `None` when the run does not finish within two minutes.
fn hash_after(steps: u64, executor: &str, threads: usize) -> Option<u64> {
    let sets = vec![
        format!("schedule.executor=\"{executor}\""),
        format!("schedule.threads={threads}"),
    ];
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/bench_packing_2676_hertz.ron");
        let loaded = scene::load(&path, &sets).unwrap();
        let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
        sim.steps(steps);
        sim.run(Some(steps + 10), |_| {});
        let _ = tx.send(sim.state_hash().unwrap());
    });
    rx.recv_timeout(Duration::from_secs(120)).ok()
}

#[test]
fn executors_and_thread_counts_agree() {
    let reference = hash_after(100, "SingleThreaded", 1).expect("single-threaded, 1 thread");
    for (executor, threads) in [
        ("SingleThreaded", 2),
        ("MultiThreaded", 1),
        ("MultiThreaded", 2),
    ] {
        let h = hash_after(100, executor, threads).unwrap_or_else(|| {
            panic!("{executor} on {threads} threads did not finish (deadlock?)")
        });
        assert_eq!(h, reference, "{executor} on {threads} threads");
    }
}

/// Marks some particles, so that the particles are two tables.
#[derive(bevy_ecs::component::Component)]
struct Tagged;

/// Position, velocity and accumulated load of each particle, by index, as
/// bits.
fn particle_bits(world: &mut bevy_ecs::world::World) -> Vec<u64> {
    use grainbox::model::{Load, Particle, Pose, Velocity};
    let mut rows: Vec<(u32, [f64; 7])> = world
        .query::<(&Particle, &Pose, &Velocity, &Load)>()
        .iter(world)
        .map(|(p, pose, v, l)| {
            let s = [
                pose.pos.x, pose.pos.y, v.lin.x, v.lin.y, v.ang, l.force.x, l.torque,
            ];
            (p.index, s)
        })
        .collect();
    rows.sort_by_key(|r| r.0);
    rows.iter().flat_map(|r| r.1.map(f64::to_bits)).collect()
}

/// [`particle_bits`] and each wall's normal force, as bits, after `steps`
/// steps of the bench packing; with `split`, every third particle is
/// tagged first.
fn bits_after(steps: u64, threads: usize, split: bool) -> Vec<u64> {
    use grainbox::model::{Particle, Wall, WallLoad};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/bench_packing_2676_hertz.ron");
    let loaded = scene::load(&path, &[format!("schedule.threads={threads}")]).unwrap();
    let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
    if split {
        let world = &mut sim.world;
        let tagged: Vec<_> = world
            .query::<(bevy_ecs::entity::Entity, &Particle)>()
            .iter(world)
            .filter(|(_, p)| p.index % 3 == 0)
            .map(|(e, _)| e)
            .collect();
        for e in tagged {
            world.entity_mut(e).insert(Tagged);
        }
    }
    sim.steps(steps);
    let world = &mut sim.world;
    let tagged = world.query::<&Tagged>().iter(world).len();
    assert_eq!(tagged > 0, split);
    let mut walls: Vec<(u32, f64)> = world
        .query::<(&Wall, &WallLoad)>()
        .iter(world)
        .map(|(w, l)| (w.index, l.normal_force))
        .collect();
    walls.sort_by_key(|w| w.0);
    let mut out = particle_bits(world);
    out.extend(walls.iter().map(|w| w.1.to_bits()));
    out
}

/// The per-particle passes take a fast path when the particles are one
/// table in index order (packing copied by ranges, contact sums added to
/// `Load` inside the force sum's tasks) and a path by particle index
/// otherwise: both give the same bits, on 1 and 2 threads.
#[test]
fn particles_in_two_tables_give_the_same_bits() {
    let one = bits_after(300, 1, false);
    assert!(one.iter().any(|&b| f64::from_bits(b) != 0.0));
    assert!(
        one == bits_after(300, 1, true),
        "1 thread: split tables differ"
    );
    assert!(
        one == bits_after(300, 2, true),
        "2 threads: split tables differ"
    );
    assert!(one == bits_after(300, 2, false), "2 threads differ");
}

/// Marks contacts, so that they leave the table new contacts are spawned in.
#[derive(bevy_ecs::component::Component)]
struct TaggedContact;

/// [`particle_bits`] for the quick biaxial scene with friction
/// during generation (so that contacts carry shear history from the start),
/// stepped one step at a time; with `tag`, every contact without
/// [`TaggedContact`] gets it before each step. Also returns how many
/// contacts carry a non-zero shear history at the end.
fn quick_bits(fuse: bool, threads: usize, tag: bool) -> (Vec<u64>, usize) {
    let (bits, sheared, _) = quick_bits_with(fuse, threads, tag, None, &[]);
    (bits, sheared)
}

/// [`quick_bits`] with the cache hints forced on and the fused pass in
/// blocks of `blocks` rows (`Bodies::cache_hints`, `FusedLaw::block`; by
/// default only samples of 16 384 bodies and more use them) and extra
/// `--set`s. Also returns the most contacts seen in a step.
fn quick_bits_with(
    fuse: bool,
    threads: usize,
    tag: bool,
    blocks: Option<usize>,
    extra: &[&str],
) -> (Vec<u64>, usize, usize) {
    use grainbox::model::{ContactHistory, ContactPair};
    let mut sets = vec![
        format!("schedule.fuse_contact_passes={fuse}"),
        format!("schedule.threads={threads}"),
        "protocol.generation_friction=0.2".to_string(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let mut sim = scene_sim("scenes/quick_disks_hertz.ron", &sets);
    if let Some(rows) = blocks {
        sim.world
            .resource_mut::<grainbox::model::Bodies>()
            .cache_hints = Some(true);
        sim.world
            .resource_mut::<grainbox::stages::contact_law::FusedLaw>()
            .block = rows;
    }
    let mut most = 0;
    for _ in 0..4_000 {
        if tag {
            let world = &mut sim.world;
            let fresh: Vec<_> = world
                .query_filtered::<bevy_ecs::entity::Entity, (
                    bevy_ecs::query::With<ContactPair>,
                    bevy_ecs::query::Without<TaggedContact>,
                )>()
                .iter(world)
                .collect();
            for e in fresh {
                world.entity_mut(e).insert(TaggedContact);
            }
        }
        sim.step();
        let world = &mut sim.world;
        most = most.max(world.query::<&ContactPair>().iter(world).len());
    }
    let world = &mut sim.world;
    let sheared = world
        .query::<&ContactHistory>()
        .iter(world)
        .filter(|h| h.shear != 0.0)
        .count();
    (particle_bits(world), sheared, most)
}

/// `Detect` evaluating the laws of the contacts it refreshes
/// (`schedule.fuse_contact_passes`, the default) gives the bits of the
/// separate `ContactLaw` pass, on 1 and 2 threads, through the quick
/// biaxial scene's generation (radii growing, thousands of contacts
/// spawned and despawned, with friction so that every contact carries
/// shear history), also when the user's extra component on the existing
/// contacts puts the new ones in another table (each is then evaluated
/// once, in `ContactLaw`: evaluating a row twice would advance its shear
/// history twice).
#[test]
fn fused_and_separate_contact_passes_give_the_same_bits() {
    let (separate, sheared) = quick_bits(false, 1, false);
    assert!(sheared > 100, "only {sheared} contacts carry shear history");
    assert!(separate.iter().any(|&b| f64::from_bits(b) != 0.0));
    assert!(
        separate == quick_bits(true, 1, false).0,
        "1 thread: fused differs"
    );
    assert!(
        separate == quick_bits(true, 2, false).0,
        "2 threads: fused differs"
    );
    assert!(
        separate == quick_bits(false, 2, false).0,
        "2 threads, separate: differs"
    );
    // Two contact tables sum in another order than one: compare with the
    // separate pass on the same layout.
    let tagged = quick_bits(false, 1, true).0;
    assert!(tagged != separate, "tagging should change the layout");
    assert!(
        tagged == quick_bits(true, 1, true).0,
        "fused, tagged: differs"
    );
    assert!(
        tagged == quick_bits(true, 2, true).0,
        "fused, tagged, 2 threads: differs"
    );
}

/// The fused pass in blocks with cache hints (what samples of 16 384
/// bodies and more do; forced here) gives the bits of the separate pass:
/// the rows that stopped touching are numbered across blocks and tasks. A
/// denser quick scene, so that on 2 threads the table splits into two
/// tasks; blocks of 100 rows (not a multiple of the law's 64) and of 1.
#[test]
fn fused_pass_in_blocks_gives_the_same_bits() {
    let dense = ["walls.width=0.25", "walls.height=0.25"];
    let (separate, sheared, most) = quick_bits_with(false, 1, false, None, &dense);
    assert!(sheared > 100, "only {sheared} contacts carry shear history");
    assert!(
        most > 2 * grainbox::stages::detect::CHUNK,
        "{most} contacts: 2 threads would run one task"
    );
    for threads in [1, 2] {
        for rows in [100, 1] {
            assert!(
                separate == quick_bits_with(true, threads, false, Some(rows), &dense).0,
                "{threads} thread(s), blocks of {rows}: differs"
            );
        }
    }
}

/// The contact records (`ContactPair`, `ContactGeometry`, `ContactForce`) as
/// bits, sorted by pair.
fn contact_record_bits(world: &mut bevy_ecs::world::World) -> Vec<u64> {
    use grainbox::model::{ContactForce, ContactGeometry, ContactPair};
    let mut rows: Vec<_> = world
        .query::<(&ContactPair, &ContactGeometry, &ContactForce)>()
        .iter(world)
        .map(|(p, g, f)| {
            let g = &g.0;
            let v = [
                g.normal.x,
                g.normal.y,
                g.overlap,
                g.point.x,
                g.point.y,
                f.normal,
                f.tangential,
                f.rolling,
                f.stiffness,
                f.force.x,
                f.force.y,
            ];
            ((p.a, p.b), v.map(f64::to_bits), f.sliding)
        })
        .collect();
    rows.sort_by_key(|r| r.0);
    rows.iter()
        .flat_map(|r| r.1.into_iter().chain([u64::from(r.2)]))
        .collect()
}

/// The dense quick scene with `schedule.contact_records=policy` on
/// `threads`, the fused pass in blocks of 100 rows (as large samples run
/// it): the contact records after `steps` steps and after one more, and
/// the particles' and walls' bits then (the quick scene samples every 200 steps).
fn records_after(policy: &str, threads: usize, steps: u64) -> [Vec<u64>; 3] {
    let sets = [
        "walls.width=0.25".to_string(),
        "walls.height=0.25".to_string(),
        "protocol.generation_friction=0.2".to_string(),
        format!("schedule.threads={threads}"),
        format!("schedule.contact_records={policy}"),
    ];
    let mut sim = scene_sim("scenes/quick_disks_hertz.ron", &sets);
    sim.world
        .resource_mut::<grainbox::model::Bodies>()
        .cache_hints = Some(true);
    sim.world
        .resource_mut::<grainbox::stages::contact_law::FusedLaw>()
        .block = 100;
    sim.steps(steps);
    let at = contact_record_bits(&mut sim.world);
    sim.step();
    let after = contact_record_bits(&mut sim.world);
    let world = &mut sim.world;
    let mut bits = particle_bits(world);
    // The walls' loads, stiffness included (summed from the wall rows'
    // records, which every step writes).
    let mut walls: Vec<_> = world
        .query::<(&grainbox::model::Wall, &grainbox::model::WallLoad)>()
        .iter(world)
        .map(|(w, l)| {
            (
                w.index,
                [l.normal_force, l.stiffness, w.center.x, w.center.y],
            )
        })
        .collect();
    walls.sort_by_key(|w| w.0);
    bits.extend(walls.iter().flat_map(|w| w.1.map(f64::to_bits)));
    [bits, at, after]
}

/// Writing the contact records only on the steps whose records are read
/// (`schedule.contact_records=SampleSteps`, what large samples do) gives
/// the numbers of writing them every step (through generation and 600 steps
/// of servo-controlled walls, which read the stiffness of wall rows), on 1
/// and 2 threads, and the same
/// records on a sample step and on the run loop's last step; between sample
/// steps the records are really not written (else the option would be a
/// no-op and this test could not tell).
#[test]
fn contact_records_on_sample_steps_give_the_same_bits() {
    for threads in [1, 2] {
        let [every_bits, every_at, every_after] = records_after("EveryStep", threads, 4400);
        let [lazy_bits, lazy_at, lazy_after] = records_after("SampleSteps", threads, 4400);
        assert!(every_at.len() > 12 * 1000, "few contacts");
        assert!(
            every_bits == lazy_bits,
            "{threads} thread(s): the numbers differ"
        );
        assert!(
            every_at == lazy_at,
            "{threads} thread(s): records of a sample step differ"
        );
        assert!(
            every_after != lazy_after,
            "{threads} thread(s): records written off a sample step"
        );
    }
    // `Simulation::run` writes its last step's records.
    let sets = [
        "walls.width=0.25".to_string(),
        "walls.height=0.25".to_string(),
        "protocol.generation_friction=0.2".to_string(),
        "schedule.contact_records=SampleSteps".to_string(),
    ];
    let mut sim = scene_sim("scenes/quick_disks_hertz.ron", &sets);
    sim.run(Some(4401), |_| {});
    let [_, _, every_after] = records_after("EveryStep", 1, 4400);
    assert!(
        contact_record_bits(&mut sim.world) == every_after,
        "the last step's records differ"
    );
}

/// The simulation of `scene_file` (relative to the crate) with `sets`
/// overrides.
fn scene_sim(scene_file: &str, sets: &[String]) -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(scene_file);
    Simulation::new(&scene::load(&path, sets).unwrap(), &Registry::default()).unwrap()
}

/// Particle bits after `steps` steps of `scene` with the given settings,
/// and how many pairs the last step's separation certificates skip.
fn certified_bits(scene_file: &str, steps: u64, sets: &[&str]) -> (Vec<u64>, usize) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let mut sim = scene_sim(scene_file, &sets);
    sim.steps(steps);
    let skipped = sim
        .world
        .resource::<grainbox::stages::detect::BroadPhase>()
        .certified_apart();
    (particle_bits(&mut sim.world), skipped)
}

/// Skipping the narrow phase of polygon pairs known to be apart
/// (`schedule.separation_certificates`, the default) gives the bits of
/// testing every pair, on 1 and 2 threads: the quick hexagon scene through
/// its generation (particles growing and falling, pairs closing and opening
/// all the time) and the hexagon sample at the start of shear. The
/// certificates must be in use (pairs skipped), and there are none for
/// disks.
#[test]
fn separation_certificates_give_the_same_bits() {
    for (scene_file, steps) in [
        ("scenes/quick_hexagons_hertz.ron", 6_000),
        ("benches/data/shear_start_hexagons_hertz.ron", 150),
    ] {
        let (all, none_skipped) = certified_bits(
            scene_file,
            steps,
            &["schedule.separation_certificates=false"],
        );
        assert_eq!(none_skipped, 0);
        for threads in [1, 2] {
            let t = format!("schedule.threads={threads}");
            let (bits, skipped) = certified_bits(scene_file, steps, &[&t]);
            assert!(skipped > 50, "{scene_file}: only {skipped} pairs skipped");
            assert!(
                bits == all,
                "{scene_file}, {threads} threads: certificates change the bits"
            );
        }
    }
    let mut disks = scene_sim("scenes/quick_disks_hertz.ron", &[]);
    disks.step();
    let broad = disks
        .world
        .resource::<grainbox::stages::detect::BroadPhase>();
    assert!(!broad.certifying(), "certificates kept for disks");
}

/// The particles' bits after `steps` of `scene_file` with `set`, and how
/// many contact rows the vector lanes decided.
fn lane_bits(scene_file: &str, steps: u64, set: &str) -> (Vec<u64>, usize) {
    let mut sim = scene_sim(scene_file, &[set.to_string()]);
    sim.steps(steps);
    let used = sim.world.resource::<grainbox::model::Bodies>().lane_rows();
    (particle_bits(&mut sim.world), used)
}

/// The hexagon pairs' noted contacts in vector lanes (`schedule.contact_lanes`,
/// the default) give the bits of the scalar narrow phase, on 1 and 2
/// threads: the quick hexagon scene through its generation and the hexagon
/// sample at the start of shear. The lanes must be in use.
#[test]
fn contact_lanes_give_the_same_bits() {
    for (scene_file, steps) in [
        ("scenes/quick_hexagons_hertz.ron", 6_000),
        ("benches/data/shear_start_hexagons_hertz.ron", 150),
    ] {
        let (scalar, none) = lane_bits(scene_file, steps, "schedule.contact_lanes=false");
        assert_eq!(none, 0, "{scene_file}: lanes used with contact_lanes=false");
        for threads in [1, 2] {
            let t = format!("schedule.threads={threads}");
            let (bits, used) = lane_bits(scene_file, steps, &t);
            assert!(used > 1_000, "{scene_file}: only {used} rows in lanes");
            assert!(
                bits == scalar,
                "{scene_file}, {threads} threads: the lanes change the bits"
            );
        }
    }
}

/// A shape changed without changing its bounding radius keeps the Verlet
/// list but drops the certificates, which were found for the old shape:
/// the hexagon sample's polygons replaced by their bounding disks after 150
/// steps (no rebuild) give the bits of testing every pair.
#[test]
fn changed_shapes_drop_the_separation_certificates() {
    use grainbox::model::ShapeComp;
    use grainbox::shape::Shape;
    use grainbox::stages::detect::BroadPhase;
    let run = |certificates: bool| {
        let sets = [format!("schedule.separation_certificates={certificates}")];
        let mut sim = scene_sim("benches/data/shear_start_hexagons_hertz.ron", &sets);
        sim.steps(150);
        let skipped = sim.world.resource::<BroadPhase>().certified_apart();
        let rebuilds = sim.world.resource::<BroadPhase>().rebuilds;
        let world = &mut sim.world;
        for mut s in world.query::<&mut ShapeComp>().iter_mut(world) {
            s.0 = Shape::Disk {
                radius: s.0.bounding_radius(),
            };
        }
        sim.step();
        assert_eq!(sim.world.resource::<BroadPhase>().rebuilds, rebuilds);
        (particle_bits(&mut sim.world), skipped)
    };
    let (all, _) = run(false);
    let (bits, skipped) = run(true);
    assert!(
        skipped > 50,
        "only {skipped} pairs certified before the change"
    );
    assert!(bits == all, "stale certificates after a shape change");
}

/// A run resumed from a checkpoint keeps separation certificates from its
/// first step (not only after its next Verlet rebuild) and continues with
/// the bits of the uninterrupted run.
#[test]
fn resumed_runs_keep_separation_certificates() {
    use grainbox::stages::detect::BroadPhase;
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/data/shear_start_hexagons_hertz.ron");
    let loaded = scene::load(&path, &[]).unwrap();
    let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
    sim.steps(100);
    let bytes = sim.checkpoint_bytes().unwrap();
    let mut back = Simulation::from_checkpoint(&loaded, &Registry::default(), &bytes).unwrap();
    let rebuilds = back.world.resource::<BroadPhase>().rebuilds;
    sim.steps(5);
    back.steps(5);
    assert_eq!(back.world.resource::<BroadPhase>().rebuilds, rebuilds);
    let skipped = back.world.resource::<BroadPhase>().certified_apart();
    assert!(
        skipped > 50,
        "only {skipped} pairs certified after the resume"
    );
    assert!(particle_bits(&mut sim.world) == particle_bits(&mut back.world));
}

/// A scene system placed in `Detect` or `ContactLaw` could not see the rows
/// between the narrow phase and the laws of a fused pass: such scenes run
/// unfused, others fused unless `schedule.fuse_contact_passes=false`.
#[test]
fn scene_systems_between_detect_and_laws_turn_fusion_off() {
    use grainbox::scene::schema::SystemSpec;
    use grainbox::stages::contact_law::FusedLaw;
    let fused = |sets: &[&str], stage: Option<&str>| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/quick_disks_hertz.ron");
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let mut loaded = scene::load(&path, &sets).unwrap();
        if let Some(stage) = stage {
            loaded.scene.systems.push(SystemSpec {
                name: "gravity".into(),
                stage: stage.into(),
                params: [("gx".to_string(), 0.0), ("gy".to_string(), -9.81)].into(),
            });
        }
        let sim = Simulation::new(&loaded, &Registry::default()).unwrap();
        sim.world.resource::<FusedLaw>().enabled
    };
    assert!(fused(&[], None));
    assert!(!fused(&["schedule.fuse_contact_passes=false"], None));
    assert!(fused(&[], Some("Control")));
    assert!(!fused(&[], Some("contactlaw")));
    assert!(!fused(&[], Some("Detect")));
}
