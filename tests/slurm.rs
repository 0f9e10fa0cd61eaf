//! `grainbox sweep --executor slurm`. On a Slurm cluster (`eval "$(ci/slurm.sh
//! up)"` sets SLURM_CONF; then `cargo test --release --test slurm --
//! --include-ignored`): a sweep through Slurm gives the local executor's
//! `sweep.csv` numbers and `history.csv` bytes; a task cancelled or killed
//! mid-run resumes from its checkpoint to the same bytes, with no run done
//! twice; a driver stopped with Ctrl-C cancels its job, and one killed
//! outright is replaced by a driver that waits for the queued job instead of
//! submitting it again. The cluster tests fail (they do not skip) when run
//! without a cluster. The dry run and the sweep file's `executor:` section
//! are tested everywhere.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_grainbox")
}

fn grainbox(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .output()
        .expect("cannot start grainbox")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainbox-slurm-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The quick Hertz disks at the study's three confining stresses, with a
/// checkpoint every 2000 steps.
fn write_sweep(dir: &Path, extra: &str) -> String {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/quick_disks_hertz.ron");
    let p = dir.join("pressures.ron");
    let body = format!(
        "(\n    scenes: [{:?}],\n    set: [\"output.report=false\", \"output.checkpoint_every=2000\"],\n    grid: {{\"protocol.confining_stress\": [19600, 39200, 58800]}},\n    seeds: [1],\n{extra})\n",
        scene.display().to_string()
    );
    std::fs::write(&p, body).unwrap();
    p.display().to_string()
}

const NAMES: [&str; 3] = [
    "quick_disks_hertz_19.6kPa_s1",
    "quick_disks_hertz_39.2kPa_s1",
    "quick_disks_hertz_58.8kPa_s1",
];

/// The cluster tests one at a time (they share the cluster's CPUs).
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// Fail unless a Slurm cluster answers.
fn cluster() {
    let conf = std::env::var("SLURM_CONF").unwrap_or_default();
    assert!(
        !conf.is_empty(),
        "SLURM_CONF is not set: bring a cluster up with eval \"$(ci/slurm.sh up)\""
    );
    let o = Command::new("sinfo").args(["-h", "-o", "%a"]).output();
    let ok = o.as_ref().is_ok_and(|o| o.status.success());
    assert!(ok, "sinfo fails with SLURM_CONF={conf}: {o:?}");
}

/// The local sweep every cluster test compares with (run once).
fn reference() -> &'static Path {
    static REF: OnceLock<PathBuf> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = temp_dir("reference");
        let spec = write_sweep(&dir, "");
        let out = dir.join("out");
        let t = Instant::now();
        let o = grainbox(&[
            "sweep",
            &spec,
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "2",
        ]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        eprintln!("local sweep, --jobs 2: {:.1} s", t.elapsed().as_secs_f64());
        out
    })
}

/// sweep.csv's rows without the columns that time the runs.
fn untimed(path: &Path) -> Vec<BTreeMap<String, String>> {
    let timing = |c: &str| c.ends_with("cpu_seconds") || c.ends_with("wall_seconds");
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .filter(|(c, _)| !timing(c))
                .collect()
        })
        .collect()
}

/// The SHA-256 of a file (sha256sum), for messages and comparison.
fn sha(path: &Path) -> String {
    let o = Command::new("sha256sum").arg(path).output().unwrap();
    text(&o.stdout)
        .split_whitespace()
        .next()
        .unwrap_or("")
        .to_string()
}

/// Same table numbers and the same history.csv bytes as the local sweep.
fn assert_same_as_local(out: &Path) {
    let reference = reference();
    assert_eq!(
        untimed(&out.join("sweep.csv")),
        untimed(&reference.join("sweep.csv"))
    );
    for name in NAMES {
        let (a, b) = (
            out.join("runs").join(name).join("history.csv"),
            reference.join("runs").join(name).join("history.csv"),
        );
        assert_eq!(
            std::fs::read(&a).unwrap(),
            std::fs::read(&b).unwrap(),
            "{name}"
        );
        assert_eq!(sha(&a), sha(&b), "{name}");
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_default()
}

/// Fresh starts and resumes in a run's log (each start prints the
/// particle count and dt, a resume first says so).
fn starts(out: &Path, name: &str) -> (usize, usize) {
    let log = read(&out.join("runs").join(name).join("run.log"));
    let resumes = log.matches("grainbox: resuming").count();
    (log.matches("particles, dt").count() - resumes, resumes)
}

/// The job ids `DIR/slurm/jobs.tsv` records.
fn jobs(out: &Path) -> Vec<String> {
    read(&out.join("slurm/jobs.tsv"))
        .lines()
        .filter_map(|l| l.split('\t').next().map(str::to_string))
        .collect()
}

fn wait_for(what: &str, mut ok: impl FnMut() -> bool) {
    let t = Instant::now();
    while !ok() {
        assert!(
            t.elapsed() < Duration::from_secs(300),
            "waited too long for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn has_checkpoint(out: &Path, name: &str) -> bool {
    out.join("runs").join(name).join("checkpoint.bin").is_file()
}

/// The pid of the `grainbox run` writing `dir` (from /proc).
fn run_pid(dir: &Path) -> Option<i32> {
    let want = dir.display().to_string();
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let pid: i32 = e.file_name().to_str()?.parse().ok()?;
        let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
        let args: Vec<String> = cmd
            .split(|&b| b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        let ours = args.first().is_some_and(|a| a.ends_with("grainbox"))
            && args.get(1).is_some_and(|a| a == "run")
            && args.iter().any(|a| a == &want);
        ours.then_some(pid)
    })
}

fn slurm_args<'a>(spec: &'a str, out: &'a Path) -> Vec<&'a str> {
    let out = out.to_str().unwrap();
    vec![
        "sweep",
        spec,
        "--out",
        out,
        "--executor",
        "slurm",
        "--poll",
        "0.3",
        "--quiet",
    ]
}

fn queued(job: &str) -> bool {
    let o = Command::new("squeue")
        .args(["-h", "-r", "-j", job])
        .output()
        .unwrap();
    !text(&o.stdout).trim().is_empty()
}

#[test]
#[ignore = "needs a Slurm cluster: eval \"$(ci/slurm.sh up)\""]
fn a_sweep_through_slurm_equals_the_local_sweep_bit_for_bit() {
    let _serial = serial();
    cluster();
    reference();
    let dir = temp_dir("same");
    let spec = write_sweep(&dir, "");
    let out = dir.join("out");
    let t = Instant::now();
    let o = grainbox(&slurm_args(&spec, &out));
    assert!(o.status.success(), "{}", text(&o.stderr));
    eprintln!(
        "the same sweep through Slurm: {:.1} s",
        t.elapsed().as_secs_f64()
    );
    assert_same_as_local(&out);
    assert_eq!(jobs(&out).len(), 1, "one job array for the batch");
    for name in NAMES {
        assert_eq!(starts(&out, name), (1, 0), "{name}");
        let rec = read(&out.join("runs").join(name).join("sweep_point.json"));
        assert!(rec.contains("\"done\""), "{name}: {rec}");
    }
    let script = read(&out.join("slurm/batch_0.sh"));
    assert!(script.contains("#SBATCH --array=0-2"), "{script}");
    // Run again: nothing is submitted, nothing rerun.
    let o = grainbox(&slurm_args(&spec, &out));
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(jobs(&out).len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "needs a Slurm cluster: eval \"$(ci/slurm.sh up)\""]
fn a_task_cancelled_or_killed_mid_run_resumes_to_the_same_bits() {
    let _serial = serial();
    cluster();
    reference();
    let dir = temp_dir("faults");
    let spec = write_sweep(&dir, "");
    let out = dir.join("out");
    let args = slurm_args(&spec, &out);
    let driver = Command::new(bin()).args(&args).spawn().unwrap();
    wait_for("the job", || !jobs(&out).is_empty());
    let job = jobs(&out)[0].clone();
    // Task 0: cancelled by hand once it has a checkpoint.
    wait_for("task 0's checkpoint", || has_checkpoint(&out, NAMES[0]));
    let o = Command::new("scancel")
        .arg(format!("{job}_0"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    // Task 1: its run killed outright (SIGKILL), as by the OOM killer.
    wait_for("task 1's checkpoint", || has_checkpoint(&out, NAMES[1]));
    let run1 = out.join("runs").join(NAMES[1]);
    let pid = run_pid(&run1).expect("task 1's grainbox run");
    assert!(
        Command::new("kill")
            .args(["-KILL", &pid.to_string()])
            .status()
            .unwrap()
            .success()
    );
    let o = driver.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(4), "task 0 was cancelled: unfinished");
    assert_eq!(starts(&out, NAMES[1]).1, 1, "the killed run resumed");
    assert!(jobs(&out).len() >= 2, "the killed task was resubmitted");
    let finished = std::fs::metadata(out.join("runs").join(NAMES[2]).join("summary.json"))
        .and_then(|m| m.modified())
        .unwrap();
    // The same command again finishes the cancelled run, and only it.
    let o = grainbox(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_same_as_local(&out);
    for name in NAMES {
        assert_eq!(starts(&out, name).0, 1, "{name} started afresh twice");
    }
    assert_eq!(
        starts(&out, NAMES[0]).1,
        1,
        "the cancelled run resumed once"
    );
    assert_eq!(starts(&out, NAMES[2]), (1, 0));
    let again = std::fs::metadata(out.join("runs").join(NAMES[2]).join("summary.json"))
        .and_then(|m| m.modified())
        .unwrap();
    assert_eq!(finished, again, "a finished run was redone");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "needs a Slurm cluster: eval \"$(ci/slurm.sh up)\""]
fn a_stopped_driver_cancels_and_a_restarted_one_adopts_its_job() {
    let _serial = serial();
    cluster();
    reference();
    let dir = temp_dir("driver");
    let spec = write_sweep(&dir, "");
    let out = dir.join("out");
    let args = slurm_args(&spec, &out);
    // Ctrl-C: the job is cancelled, the runs checkpoint.
    let driver = Command::new(bin()).args(&args).spawn().unwrap();
    wait_for("a checkpoint", || has_checkpoint(&out, NAMES[0]));
    let pid = driver.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let o = driver.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(4));
    let first = jobs(&out);
    assert_eq!(first.len(), 1);
    assert!(
        !queued(&first[0]),
        "job {} still queued after Ctrl-C",
        first[0]
    );
    // A driver killed outright: its job runs on; the next driver waits for it.
    let mut driver = Command::new(bin()).args(&args).spawn().unwrap();
    wait_for("the second job", || jobs(&out).len() == 2);
    driver.kill().unwrap();
    let _ = driver.wait();
    let second = jobs(&out)[1].clone();
    assert!(
        queued(&second),
        "job {second} ended before the test could restart its driver"
    );
    let o = grainbox(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("still in the queue"),
        "{}",
        text(&o.stderr)
    );
    assert_eq!(jobs(&out).len(), 2, "a queued job was submitted again");
    assert_same_as_local(&out);
    for name in NAMES {
        assert_eq!(starts(&out, name).0, 1, "{name} started afresh twice");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_dry_run_writes_the_batch_script_and_submits_nothing() {
    let dir = temp_dir("dry");
    let spec = write_sweep(
        &dir,
        "    executor: (kind: \"slurm\", partition: \"short\", time: \"00:20:00\", sbatch_args: [\"--mem=1G\"]),\n",
    );
    let out = dir.join("out");
    let o = grainbox(&[
        "sweep",
        &spec,
        "--out",
        out.to_str().unwrap(),
        "--dry-run",
        "--cpus-per-task",
        "2",
        "--account=lab",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("batch_0.sh"),
        "{}",
        text(&o.stdout)
    );
    let script = read(&out.join("slurm/batch_0.sh"));
    for line in [
        "#SBATCH --array=0-2",
        "#SBATCH --partition=short",
        "#SBATCH --time=00:20:00",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --account=lab",
        "#SBATCH --mem=1G",
        "#SBATCH --requeue",
        "--resume",
    ] {
        assert!(script.contains(line), "no `{line}` in\n{script}");
    }
    assert!(script.contains(&format!("exe='{}'", bin())), "{script}");
    let tasks = read(&out.join("slurm/batch_0.tasks"));
    assert_eq!(tasks.lines().count(), 3);
    assert!(tasks.lines().next().unwrap().contains(NAMES[0]), "{tasks}");
    assert!(
        !out.join("slurm/jobs.tsv").exists(),
        "a dry run submitted a job"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_executor_section_or_flag_is_a_clear_error() {
    let dir = temp_dir("bad");
    let cases = [
        (
            "    executor: (kind: \"slurm\", partitoin: \"a\"),\n",
            ":6:",
        ),
        (
            "    executor: (kind: \"slurm\", cpus_per_task: \"two\"),\n",
            ":6:",
        ),
        ("    executor: (kind: \"pbs\"),\n", "unknown kind"),
        (
            "    executor: (kind: \"slurm\", time: \"1 h\"),\n",
            "executor.time",
        ),
        (
            "    executor: (kind: \"slurm\", sbatch_args: [\"mem=1G\"]),\n",
            "sbatch_args",
        ),
    ];
    for (extra, want) in cases {
        let spec = write_sweep(&dir, extra);
        let o = grainbox(&[
            "sweep",
            &spec,
            "--out",
            dir.join("o").to_str().unwrap(),
            "--dry-run",
        ]);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra}: {err}");
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{extra}: {err}"
        );
    }
    let spec = write_sweep(&dir, "");
    let o = grainbox(&["sweep", &spec, "--partition", "short", "--dry-run"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("--executor slurm"),
        "{}",
        text(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
