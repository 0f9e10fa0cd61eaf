//! Checkpoints and resume: a run killed with
//! SIGKILL or stopped with SIGTERM and resumed writes the same bytes as an
//! uninterrupted run; a state restored in-process continues bit for bit; a
//! bad checkpoint is a clear error; the full state is the same on 1 and 2
//! threads.
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use grainbox::Registry;
use grainbox::Simulation;
use grainbox::protocol::Phase;
use grainbox::protocol::tracks::TracksWriter;
use grainbox::scene::{self, LoadedScene};
use grainbox::stages::measure::HistoryWriter;

/// The quick biaxial scene, shortened: shear to εs = 0.02 (about 21 000
/// steps, 2 s), a checkpoint every 1000 steps, no report.
const SETS: &[&str] = &[
    "protocol.target_deviatoric_strain=0.02",
    "output.report=false",
    "output.checkpoint_every=1000",
];

fn scene_path() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/quick_disks_hertz.ron")
        .display()
        .to_string()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainbox-ckpt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn run_args(out: &Path) -> Vec<String> {
    let mut a = vec![
        "run".to_string(),
        scene_path(),
        "--out".into(),
        out.display().to_string(),
        "--quiet".into(),
    ];
    for s in SETS {
        a.push("--set".into());
        a.push(s.to_string());
    }
    a
}

fn grainbox(args: &[String]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grainbox"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cannot start grainbox")
}

fn spawn(args: &[String]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_grainbox"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start grainbox")
}

fn resume(dir: &Path) -> Output {
    grainbox(&[
        "run".into(),
        "--resume".into(),
        dir.display().to_string(),
        "--quiet".into(),
    ])
}

/// The uninterrupted run (once per test binary).
fn reference() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = temp_dir("reference");
        let out = grainbox(&run_args(&dir));
        assert!(out.status.success(), "{}", text(&out.stderr));
        assert!(
            !dir.join("checkpoint.bin").exists(),
            "a finished run keeps no checkpoint"
        );
        dir
    })
}

/// First step of the shear phase in the reference history.
fn shear_start() -> u64 {
    let h = std::fs::read_to_string(reference().join("history.csv")).unwrap();
    h.lines()
        .find(|l| l.split(',').nth(2) == Some("shear"))
        .and_then(|l| l.split(',').next()?.parse().ok())
        .expect("the reference run has a shear phase")
}

/// Last step in `dir/history.csv` and its phase.
fn last_row(dir: &Path) -> Option<(u64, String)> {
    let h = std::fs::read_to_string(dir.join("history.csv")).ok()?;
    let l = h
        .lines()
        .rev()
        .find(|l| l.ends_with(|c: char| c.is_ascii_digit()))?;
    let mut f = l.split(',');
    let step = f.next()?.parse().ok()?;
    f.next()?;
    Some((step, f.next()?.to_string()))
}

/// Wait until the running `child` writing `dir` is `margin` steps into
/// shear (so that its last checkpoint is in the shear phase).
fn wait_into_shear(child: &mut Child, dir: &Path, margin: u64) -> u64 {
    let target = shear_start() + margin;
    let t0 = Instant::now();
    loop {
        if let Some((step, phase)) = last_row(dir)
            && step >= target
        {
            assert_eq!(
                phase, "shear",
                "the run left the shear phase before the kill"
            );
            return step;
        }
        if let Ok(Some(s)) = child.try_wait() {
            panic!("the run ended ({s}) before reaching shear step {target}");
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "timeout");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn assert_same_outputs(dir: &Path) {
    for f in ["history.csv", "tracks.csv", "contacts.csv"] {
        let a = std::fs::read(reference().join(f)).unwrap();
        let b = std::fs::read(dir.join(f)).unwrap();
        assert!(a.len() > 1000, "{f} is nearly empty");
        assert!(
            a == b,
            "{f} differs from the uninterrupted run ({} vs {} bytes)",
            a.len(),
            b.len()
        );
    }
}

#[test]
fn sigkill_in_shear_then_resume_writes_the_same_files() {
    let dir = temp_dir("kill9");
    let mut child = spawn(&run_args(&dir));
    let at = wait_into_shear(&mut child, &dir, 1500);
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert!(!status.success());
    eprintln!("killed at about step {at}");
    assert!(dir.join("checkpoint.bin").exists());
    // What the killed run left is a prefix of the uninterrupted history.
    let part = std::fs::read(dir.join("history.csv")).unwrap();
    let full = std::fs::read(reference().join("history.csv")).unwrap();
    assert!(full.starts_with(&part), "killed history is not a prefix");
    let out = resume(&dir);
    let err = text(&out.stderr);
    assert!(out.status.success(), "resume failed: {err}");
    assert!(err.contains("(phase shear)"), "{err}");
    assert_same_outputs(&dir);
    assert!(!dir.join("checkpoint.bin").exists());
}

#[test]
fn sigterm_writes_a_checkpoint_exits_4_and_resumes() {
    let dir = temp_dir("term");
    let mut child = spawn(&run_args(&dir));
    wait_into_shear(&mut child, &dir, 500);
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "exit status: {err}");
    assert!(err.contains("interrupted by SIGTERM"), "{err}");
    let hint = format!("grainbox run --resume {}", dir.display());
    assert!(err.contains(&hint), "no resume hint in: {err}");
    // The checkpoint is of the last step, in shear.
    let bytes = std::fs::read(dir.join("checkpoint.bin")).unwrap();
    let (header, _) = grainbox::sim::checkpoint::parse(&bytes).unwrap();
    let (last, _) = last_row(&dir).unwrap();
    assert!(
        header.step > shear_start() && header.step >= last,
        "{header:?}"
    );
    assert!(
        !dir.join("summary.json").exists(),
        "an interrupted run wrote a summary"
    );
    let out = resume(&dir);
    assert!(out.status.success(), "resume failed: {}", text(&out.stderr));
    assert_same_outputs(&dir);
}

#[test]
fn resume_after_a_step_limit_drops_rows_written_after_the_checkpoint() {
    let dir = temp_dir("limit");
    // Stop between two checkpoints (every 1000 steps), ≥ 1500 steps into
    // shear, so that history rows after the last checkpoint must be cut.
    let stop = (shear_start() + 1500) / 1000 * 1000 + 1500;
    let mut args = run_args(&dir);
    args.extend(["--max-steps".into(), stop.to_string()]);
    let out = grainbox(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (last, _) = last_row(&dir).unwrap();
    let bytes = std::fs::read(dir.join("checkpoint.bin")).unwrap();
    let (header, _) = grainbox::sim::checkpoint::parse(&bytes).unwrap();
    assert!(
        last > header.step,
        "history ends at {last}, checkpoint at {}: nothing to cut back",
        header.step
    );
    let out = resume(&dir);
    assert!(out.status.success(), "resume failed: {}", text(&out.stderr));
    assert_same_outputs(&dir);
}

// ------------------------------------------------------------ in-process

fn load(sets: &[&str]) -> LoadedScene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    scene::load(Path::new(&scene_path()), &sets).expect("scene loads")
}

fn steps(sim: &mut Simulation, n: u64) {
    for _ in 0..n {
        sim.step();
        assert!(sim.stop_reason().is_none(), "{:?}", sim.stop_reason());
    }
}

/// Step an uninterrupted run `a` and its restored copy `b` `rounds` times
/// by `every` steps, requiring the same state hash after each round.
fn steps_alike(a: &mut Simulation, b: &mut Simulation, rounds: u64, every: u64) {
    for k in 0..rounds {
        steps(a, every);
        steps(b, every);
        assert_eq!(
            a.state_hash().unwrap(),
            b.state_hash().unwrap(),
            "states differ {} steps after the restore",
            every * (k + 1)
        );
    }
}

fn restored(loaded: &LoadedScene, sim: &mut Simulation) -> Simulation {
    let bytes = sim.checkpoint_bytes().unwrap();
    let mut b = Simulation::from_checkpoint(loaded, &Registry::default(), &bytes).unwrap();
    // Nothing is lost or changed by a save and restore.
    assert!(
        b.checkpoint_bytes().unwrap() == bytes,
        "the restored state re-encodes differently"
    );
    b
}

#[test]
fn restored_state_continues_bit_for_bit_through_generation_and_shear() {
    let loaded = load(SETS);
    let reg = Registry::default();
    let mut a = Simulation::new(&loaded, &reg).unwrap();
    // Mid-generation, between two growth steps (shapes at a partial scale).
    steps(&mut a, 1005);
    assert_eq!(a.phase(), Phase::Generate);
    let mut b = restored(&loaded, &mut a);
    steps_alike(&mut a, &mut b, 12, 100);
    assert_ne!(
        a.phase(),
        Phase::Generate,
        "the test should leave generation"
    );
    // Mid-shear, off the output interval; then both to the end.
    while a.phase() != Phase::Shear {
        steps(&mut a, 1);
    }
    steps(&mut a, 1003);
    let mut c = restored(&loaded, &mut a);
    let ra = a.run(None, |_| {});
    let rc = c.run(None, |_| {});
    assert_eq!((ra.steps, a.phase()), (rc.steps, Phase::Done));
    assert_eq!(ra.summary["phase_log"], rc.summary["phase_log"]);
    assert_eq!(
        ra.summary["peak_stress_ratio"],
        rc.summary["peak_stress_ratio"]
    );
    let h = |s: &Simulation| s.world.resource::<HistoryWriter>().rows.clone();
    let t = |s: &Simulation| s.world.resource::<TracksWriter>().rows.clone();
    assert!(h(&a).len() > 50 && t(&a).len() > 200);
    assert!(h(&a) == h(&c), "history rows differ");
    assert!(t(&a) == t(&c), "track rows differ");
    assert_eq!(a.state_hash().unwrap(), c.state_hash().unwrap());
}

#[test]
fn full_state_is_the_same_on_one_and_two_threads() {
    // Into the shear phase of the quick scene, and a 4× larger sample
    // (about 900 disks, several parallel chunks) through generation.
    for (extra, n) in [
        (&[][..], 17_500u64),
        (&["walls.width=0.2", "walls.height=0.2"][..], 2_500),
    ] {
        let mut hashes = Vec::new();
        for threads in ["schedule.threads=1", "schedule.threads=2"] {
            let mut sets = SETS.to_vec();
            sets.extend_from_slice(extra);
            sets.push(threads);
            let mut sim = Simulation::new(&load(&sets), &Registry::default()).unwrap();
            steps(&mut sim, n);
            hashes.push(sim.state_hash().unwrap());
            steps(&mut sim, 1);
            assert_ne!(sim.state_hash().unwrap(), hashes[hashes.len() - 1]);
        }
        eprintln!(
            "{extra:?} after {n} steps: {:016x} {:016x}",
            hashes[0], hashes[1]
        );
        assert_eq!(hashes[0], hashes[1], "{extra:?}: 1 and 2 threads differ");
    }
}

// ------------------------------------------------------------ bad input

fn small_checkpoint() -> (LoadedScene, Vec<u8>) {
    let loaded = load(SETS);
    let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
    steps(&mut sim, 300);
    let bytes = sim.checkpoint_bytes().unwrap();
    (loaded, bytes)
}

fn error_of(loaded: &LoadedScene, bytes: &[u8]) -> String {
    match std::panic::catch_unwind(|| {
        Simulation::from_checkpoint(loaded, &Registry::default(), bytes).map(|_| ())
    }) {
        Ok(Ok(())) => panic!("a bad checkpoint was accepted"),
        Ok(Err(e)) => e.to_string(),
        Err(_) => panic!("a bad checkpoint made grainbox panic"),
    }
}

#[test]
fn bad_checkpoints_are_clear_errors() {
    let (loaded, good) = small_checkpoint();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty", Vec::new(), "truncated"),
        (
            "garbage",
            b"hello, this is not a checkpoint".to_vec(),
            "not a grainbox checkpoint",
        ),
        ("half", good[..good.len() / 2].to_vec(), "truncated"),
        (
            "minus one byte",
            good[..good.len() - 1].to_vec(),
            "truncated",
        ),
        ("header only", good[..40].to_vec(), "truncated"),
        ("one more byte", [&good[..], &[0u8]].concat(), "corrupted"),
        (
            "flipped byte",
            {
                let mut b = good.clone();
                let k = b.len() / 3;
                b[k] ^= 0x10;
                b
            },
            "checksum",
        ),
        (
            "other format",
            {
                let mut b = good.clone();
                b[12] = 99;
                b
            },
            "format version 99",
        ),
    ];
    for (name, bytes, needle) in cases {
        let e = error_of(&loaded, &bytes);
        eprintln!("{name}: {e}");
        assert!(e.contains(needle), "{name}: `{e}` lacks `{needle}`");
    }
    // The same checkpoint with another scene.
    let mut sets = SETS.to_vec();
    sets.push("protocol.confining_stress=19600");
    let e = error_of(&load(&sets), &good);
    assert!(e.contains("scene hash differs"), "{e}");
    // And the good one is accepted.
    Simulation::from_checkpoint(&loaded, &Registry::default(), &good).unwrap();
}

#[test]
fn resume_without_a_usable_checkpoint_is_a_clear_cli_error() {
    let dir = temp_dir("bad_cli");
    // Not a run directory.
    let out = resume(&dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("no scene.ron"),
        "{}",
        text(&out.stderr)
    );
    // A run directory without a checkpoint.
    let mut args = run_args(&dir);
    args.extend(["--max-steps".into(), "500".into()]);
    assert!(grainbox(&args).status.success());
    let out = resume(&dir);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("no checkpoint in"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // A corrupt one.
    let mut args = run_args(&dir);
    args.extend(["--max-steps".into(), "1500".into()]);
    assert!(grainbox(&args).status.success());
    let ck = dir.join("checkpoint.bin");
    let mut b = std::fs::read(&ck).unwrap();
    let k = b.len() - 100;
    b[k] ^= 1;
    std::fs::write(&ck, &b).unwrap();
    let out = resume(&dir);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("checksum mismatch"), "{err}");
    // History cut shorter than the checkpoint knows.
    b[k] ^= 1;
    std::fs::write(&ck, &b).unwrap();
    std::fs::write(dir.join("history.csv"), "step\n").unwrap();
    let out = resume(&dir);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("history.csv") && err.contains("truncated"),
        "{err}"
    );
}

/// Polygon contacts keep a note of the configuration that decided them
/// (`ContactPair::hint`), which steers the next step's narrow phase: a
/// restored hexagon sample carries the notes (`restored` re-encodes the
/// state and compares the bytes, so a dropped note fails there) and
/// continues bit for bit. (Notes zeroed by hand after the restore happen
/// not to change this run: the search finds the same configurations here;
/// a contact the search would clip and its note decides is rare.)
#[test]
fn restored_hexagons_continue_bit_for_bit_with_their_contact_notes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/quick_hexagons_hertz.ron");
    let loaded = scene::load(&path, &["output.report=false".to_string()]).expect("scene loads");
    let reg = Registry::default();
    let mut a = Simulation::new(&loaded, &reg).unwrap();
    steps(&mut a, 2500);
    let noted = a
        .world
        .query::<&grainbox::model::ContactPair>()
        .iter(&a.world)
        .filter(|p| p.hint != 0)
        .count();
    assert!(noted > 50, "only {noted} contacts carry a note");
    let mut b = restored(&loaded, &mut a);
    steps_alike(&mut a, &mut b, 8, 500);
}
