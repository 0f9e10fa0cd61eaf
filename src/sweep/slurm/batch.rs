//! The files of one batch in `DIR/slurm/`: `batch_<k>.sh` (the job array's
//! script, `sbatch`-able by hand), `batch_<k>.tasks` (line i: task i's run
//! directory, then `grainbox run`'s arguments for a fresh start, separated
//! by tabs), `batch_<k>_<i>.log` (Slurm's output of task i: the script's
//! lines and slurmstepd's messages; the run's own output goes to its
//! `run.log`), `batch_<k>_<i>.cpu` (the CPU time of each attempt of task
//! i, as bash's `times` gives it), and `jobs.tsv` (each submitted job id
//! and its batch).
use std::path::{Path, PathBuf};

use super::SlurmOptions;

/// One task of a batch: its run directory and the arguments of a fresh
/// `grainbox run` (scene, `--out`, `--set`s).
pub struct TaskLine {
    pub dir: PathBuf,
    pub args: Vec<String>,
}

/// Where batch `k`'s files are.
#[derive(Clone, Debug)]
pub struct Files {
    pub dir: PathBuf,
    pub k: usize,
}

impl Files {
    pub fn script(&self) -> PathBuf {
        self.dir.join(format!("batch_{}.sh", self.k))
    }
    pub fn list(&self) -> PathBuf {
        self.dir.join(format!("batch_{}.tasks", self.k))
    }
    pub fn log(&self, task: usize) -> PathBuf {
        self.dir.join(format!("batch_{}_{task}.log", self.k))
    }
    pub fn cpu(&self, task: usize) -> PathBuf {
        self.dir.join(format!("batch_{}_{task}.cpu", self.k))
    }
}

/// The first batch number with no script in `dir` yet.
pub fn next_index(dir: &Path) -> usize {
    let used = std::fs::read_dir(dir).into_iter().flatten().flatten();
    used.filter_map(|e| {
        let name = e.file_name().to_string_lossy().into_owned();
        name.strip_prefix("batch_")?
            .strip_suffix(".sh")?
            .parse::<usize>()
            .ok()
    })
    .map(|k| k + 1)
    .max()
    .unwrap_or(0)
}

/// `s` in single quotes for bash.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// `#SBATCH` lines: the array, the logs, requeue on node failure or
/// preemption, then the user's options.
fn header(f: &Files, tasks: usize, name: &str, o: &SlurmOptions) -> String {
    let mut h = vec![
        "#!/bin/bash".to_string(),
        format!("#SBATCH --job-name={name}"),
        format!("#SBATCH --array=0-{}", tasks.saturating_sub(1)),
        format!(
            "#SBATCH --output={}",
            f.dir.join(format!("batch_{}_%a.log", f.k)).display()
        ),
        "#SBATCH --open-mode=append".into(),
        "#SBATCH --requeue".into(),
        "#SBATCH --ntasks=1".into(),
    ];
    let opt = |flag: &str, v: &Option<String>| v.as_ref().map(|v| format!("#SBATCH --{flag}={v}"));
    h.extend(opt("partition", &o.partition));
    h.extend(opt("time", &o.time));
    h.extend(opt("account", &o.account));
    h.extend(
        o.cpus_per_task
            .map(|c| format!("#SBATCH --cpus-per-task={c}")),
    );
    h.extend(o.sbatch_args.iter().map(|a| format!("#SBATCH {a}")));
    h.join("\n")
}

/// The task's body: pick its line, resume from a checkpoint, skip a
/// finished run, else start afresh in an emptied folder. SIGTERM (time
/// limit, scancel) is ignored by the script and handled by `grainbox run`
/// (it checkpoints and exits 4); the CPU time of the run is appended to
/// the task's `.cpu` file.
const BODY: &str = r#"
set -u
trap '' TERM
line=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$list")
IFS=$'\t' read -r -a task <<< "$line"
run=${task[0]}
if [ -f "$run/checkpoint.bin" ]; then
  args=(run --resume "$run" --quiet)
elif [ -f "$run/summary.json" ]; then
  echo "task $SLURM_ARRAY_TASK_ID: $run is finished"
  exit 0
else
  rm -rf "$run" && mkdir -p "$run" || exit 2
  args=(run "${task[@]:1}" --quiet)
fi
echo "$(date -u +%FT%TZ) job ${SLURM_JOB_ID} (array ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}, restart ${SLURM_RESTART_COUNT:-0}) on $(hostname): grainbox ${args[*]}"
"$exe" "${args[@]}" >> "$run/run.log" 2>&1
rc=$?
times > "$cpu.now"  # not in a pipe: a subshell has no children's times
tail -n 1 "$cpu.now" >> "$cpu" && rm -f "$cpu.now"
echo "$(date -u +%FT%TZ) exit code $rc"
exit $rc
"#;

/// Write batch `f.k`'s task list and script for `tasks`.
pub fn write(
    f: &Files,
    tasks: &[TaskLine],
    exe: &Path,
    name: &str,
    o: &SlurmOptions,
) -> Result<(), String> {
    let mut list = String::new();
    for t in tasks {
        let mut fields = vec![t.dir.display().to_string()];
        fields.extend(t.args.iter().cloned());
        if fields
            .iter()
            .any(|x| x.is_empty() || x.contains(['\t', '\n']))
        {
            return Err(format!(
                "{}: an argument is empty or has a tab or a line break, which a Slurm task list cannot hold",
                t.dir.display()
            ));
        }
        list.push_str(&fields.join("\t"));
        list.push('\n');
    }
    let script = format!(
        "{}\n# grainbox sweep: task i runs `grainbox run` on line i+1 of the list.\nexe={}\nlist={}\ncpu={}\"_$SLURM_ARRAY_TASK_ID.cpu\"\n{BODY}",
        header(f, tasks.len(), name, o),
        quote(&exe.display().to_string()),
        quote(&f.list().display().to_string()),
        quote(&f.dir.join(format!("batch_{}", f.k)).display().to_string()),
    );
    std::fs::create_dir_all(&f.dir)
        .map_err(|e| format!("cannot create {}: {e}", f.dir.display()))?;
    crate::core::output::write_atomic(&f.list(), list.as_bytes())?;
    crate::core::output::write_atomic(&f.script(), script.as_bytes())
}

/// The run directories of batch `f.k`, in task order.
pub fn read_list(f: &Files) -> Vec<PathBuf> {
    let text = std::fs::read_to_string(f.list()).unwrap_or_default();
    text.lines()
        .map(|l| PathBuf::from(l.split('\t').next().unwrap_or("")))
        .collect()
}

/// Append job `job` of batch `k` to `DIR/slurm/jobs.tsv`.
pub fn record_job(dir: &Path, job: u64, k: usize) -> Result<(), String> {
    use std::io::Write;
    let path = dir.join("jobs.tsv");
    std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .and_then(|mut f| writeln!(f, "{job}\t{k}"))
        .map_err(|e| format!("cannot record job {job} in {}: {e}", path.display()))
}

/// The jobs `jobs.tsv` records: (job id, batch).
pub fn recorded_jobs(dir: &Path) -> Vec<(u64, usize)> {
    let text = std::fs::read_to_string(dir.join("jobs.tsv")).unwrap_or_default();
    text.lines()
        .filter_map(|l| {
            let (j, k) = l.split_once('\t')?;
            Some((j.trim().parse().ok()?, k.trim().parse().ok()?))
        })
        .collect()
}

/// The CPU seconds (user + system) of every attempt of task `task`: the
/// sum of its `.cpu` file's lines (`0m1.250s 0m0.030s` each).
pub fn cpu_seconds(f: &Files, task: usize) -> Option<f64> {
    let text = std::fs::read_to_string(f.cpu(task)).ok()?;
    let mut total = None;
    for w in text.split_whitespace() {
        let (m, s) = w.strip_suffix('s')?.split_once('m')?;
        let secs = m.parse::<f64>().ok()? * 60.0 + s.parse::<f64>().ok()?;
        total = Some(total.unwrap_or(0.0) + secs);
    }
    total
}

/// The last `n` non-empty lines of `path` after byte `from`.
pub fn tail(path: &Path, from: u64, n: usize) -> Vec<String> {
    let bytes = std::fs::read(path).unwrap_or_default();
    let text = String::from_utf8_lossy(bytes.get(from as usize..).unwrap_or(&[])).into_owned();
    let lines: Vec<String> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(str::to_string)
        .collect();
    lines[lines.len().saturating_sub(n)..].to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_lines_and_quotes() {
        let d = std::env::temp_dir().join(format!("grainbox-batch-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let f = Files {
            dir: d.clone(),
            k: 0,
        };
        std::fs::write(f.cpu(1), "0m1.500s 0m0.250s\n1m0.000s 0m0.000s\n").unwrap();
        assert_eq!(cpu_seconds(&f, 1), Some(61.75));
        assert_eq!(cpu_seconds(&f, 2), None);
        assert_eq!(quote("a'b"), r"'a'\''b'");
        std::fs::write(f.script(), "").unwrap();
        assert_eq!(next_index(&d), 1);
        let _ = std::fs::remove_dir_all(&d);
    }
}
