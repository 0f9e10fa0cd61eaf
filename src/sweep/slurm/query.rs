//! Slurm's commands as the driver uses them: `sbatch --parsable` to
//! submit, `scontrol -o show job` for each array task's state and exit
//! code (no accounting database needed), `squeue --me` for the jobs still
//! in the queue, `scancel` to stop them. Each reads and writes nothing but
//! the commands' output.
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// One array task as `scontrol -o show job` gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskState {
    /// The task's index in its array.
    pub task: usize,
    /// Its own job id (`JobId`; the array's is the one submitted).
    pub job_id: u64,
    /// `JobState`, e.g. `RUNNING`, `COMPLETED`, `TIMEOUT`.
    pub state: String,
    /// `ExitCode`'s two halves: the exit status and the signal.
    pub exit_code: i32,
    pub signal: i32,
    /// Times Slurm requeued it.
    pub restarts: u32,
}

/// The states after which a task runs no more (unless requeued by hand).
const FINAL: [&str; 9] = [
    "COMPLETED",
    "FAILED",
    "CANCELLED",
    "TIMEOUT",
    "NODE_FAIL",
    "PREEMPTED",
    "BOOT_FAIL",
    "DEADLINE",
    "OUT_OF_MEMORY",
];

impl TaskState {
    /// Whether the task is over (every other state may still run).
    pub fn is_final(&self) -> bool {
        FINAL.contains(&self.state.as_str())
    }

    /// Ended by the cluster (time limit, preemption, a node lost), not by
    /// the run: worth resubmitting from its checkpoint.
    pub fn cut_short(&self) -> bool {
        matches!(
            self.state.as_str(),
            "TIMEOUT" | "NODE_FAIL" | "PREEMPTED" | "BOOT_FAIL" | "OUT_OF_MEMORY"
        )
    }
}

/// Run a Slurm command; its stdout, or its stderr's first line as the error.
fn run(cmd: &str, args: &[&str]) -> Result<String, String> {
    let out = Command::new(cmd)
        .args(args)
        .output()
        .map_err(|e| format!("cannot run `{cmd}` (is Slurm's client installed?): {e}"))?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    } else {
        let err = String::from_utf8_lossy(&out.stderr);
        let line = err.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        Err(format!(
            "`{cmd} {}` failed ({}): {line}",
            args.join(" "),
            out.status
        ))
    }
}

/// Submit a batch script; the job id.
pub fn sbatch(script: &Path) -> Result<u64, String> {
    let out = run("sbatch", &["--parsable", &script.display().to_string()])?;
    parse_job_id(&out).ok_or_else(|| format!("sbatch gave no job id: `{}`", out.trim()))
}

/// `sbatch --parsable`'s `JOBID` or `JOBID;CLUSTER`.
fn parse_job_id(out: &str) -> Option<u64> {
    out.trim().split(';').next()?.trim().parse().ok()
}

/// Each task of array job `job`; `None` when Slurm no longer knows the job
/// (purged after `MinJobAge`).
pub fn job_tasks(job: u64) -> Result<Option<Vec<TaskState>>, String> {
    match run("scontrol", &["-o", "show", "job", &job.to_string()]) {
        Ok(out) => Ok(Some(parse_show_job(&out))),
        Err(e) if e.contains("Invalid job id") => Ok(None),
        Err(e) => Err(e),
    }
}

/// The lines of `scontrol -o show job`, one task (or one range of pending
/// tasks) each, as task states.
pub fn parse_show_job(out: &str) -> Vec<TaskState> {
    let mut tasks = Vec::new();
    for line in out.lines().filter(|l| l.contains("JobState=")) {
        let f: BTreeMap<&str, &str> = line
            .split_whitespace()
            .filter_map(|w| w.split_once('='))
            .collect();
        let (exit_code, signal) = f
            .get("ExitCode")
            .and_then(|e| e.split_once(':'))
            .map_or((0, 0), |(a, b)| {
                (a.parse().unwrap_or(0), b.parse().unwrap_or(0))
            });
        let state = f.get("JobState").copied().unwrap_or("UNKNOWN").to_string();
        let job_id = f.get("JobId").and_then(|j| j.parse().ok()).unwrap_or(0);
        let restarts = f.get("Restarts").and_then(|r| r.parse().ok()).unwrap_or(0);
        for task in task_ids(f.get("ArrayTaskId").copied().unwrap_or("0")) {
            tasks.push(TaskState {
                task,
                job_id,
                state: state.clone(),
                exit_code,
                signal,
                restarts,
            });
        }
    }
    tasks
}

/// `3`, `0-4`, `1,3-5`, `0-9%2` (a throttle after `%`) as task indices.
fn task_ids(spec: &str) -> Vec<usize> {
    let spec = spec.split('%').next().unwrap_or("");
    let mut ids = Vec::new();
    for part in spec.split(',') {
        let part = part.split(':').next().unwrap_or(part);
        match part.split_once('-') {
            Some((a, b)) => {
                if let (Ok(a), Ok(b)) = (a.parse::<usize>(), b.parse::<usize>()) {
                    ids.extend(a..=b);
                }
            }
            None => ids.extend(part.parse::<usize>().ok()),
        }
    }
    ids
}

/// This user's jobs with a task still in the queue (pending, running,
/// requeued…): each array job id and its batch script.
pub fn queued_jobs() -> Result<Vec<(u64, String)>, String> {
    let out = run("squeue", &["--me", "-h", "-r", "-o", "%F|%o"])?;
    let mut jobs: Vec<(u64, String)> = out
        .lines()
        .filter_map(|l| {
            let (id, cmd) = l.split_once('|')?;
            Some((id.trim().parse().ok()?, cmd.trim().to_string()))
        })
        .collect();
    jobs.sort_unstable();
    jobs.dedup();
    Ok(jobs)
}

/// Cancel these jobs (every task; the runs get SIGTERM and checkpoint).
pub fn scancel(jobs: &[u64]) -> Result<(), String> {
    if jobs.is_empty() {
        return Ok(());
    }
    let ids: Vec<String> = jobs.iter().map(u64::to_string).collect();
    let args: Vec<&str> = ids.iter().map(String::as_str).collect();
    run("scancel", &args).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_task_ranges_expand() {
        assert_eq!(task_ids("3"), [3]);
        assert_eq!(task_ids("0-2"), [0, 1, 2]);
        assert_eq!(task_ids("1,3-4%2"), [1, 3, 4]);
        assert_eq!(parse_job_id("42;cluster\n"), Some(42));
        assert_eq!(parse_job_id("Submitted"), None);
    }

    #[test]
    fn show_job_lines_give_each_tasks_state() {
        let out = "JobId=2 ArrayJobId=1 ArrayTaskId=0 JobName=t JobState=COMPLETED Reason=None Restarts=0 ExitCode=0:0\n\
                   JobId=3 ArrayJobId=1 ArrayTaskId=1 JobState=FAILED Reason=NonZeroExitCode Restarts=1 ExitCode=3:0\n\
                   JobId=1 ArrayJobId=1 ArrayTaskId=2-3 JobState=PENDING Reason=None Restarts=0 ExitCode=0:9\n";
        let t = parse_show_job(out);
        assert_eq!(t.len(), 4);
        assert_eq!((t[0].task, t[0].state.as_str()), (0, "COMPLETED"));
        assert_eq!((t[1].exit_code, t[1].restarts, t[1].job_id), (3, 1, 3));
        assert!(t[1].is_final() && !t[2].is_final());
        assert_eq!((t[3].task, t[3].signal), (3, 9));
    }
}
