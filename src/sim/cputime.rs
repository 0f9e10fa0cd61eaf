//! CPU time used by this process (all threads), for benchmark figures that
//! stay meaningful when other jobs share the machine.

/// CPU seconds of this process so far: the sum over its live threads of
/// the scheduler's run time (`/proc/self/task/*/schedstat`, ns resolution),
/// else user + system time from `/proc/self/stat` (10 ms resolution).
/// `None` where neither exists (not Linux). Threads that have exited drop
/// out of the first sum; grainbox's worker pool lives as long as the run.
pub fn process_cpu_seconds() -> Option<f64> {
    scheduler_run_seconds().or_else(stat_cpu_seconds)
}

/// Σ over `/proc/self/task/*/schedstat` of the first field (ns on a CPU).
fn scheduler_run_seconds() -> Option<f64> {
    let mut ns: u64 = 0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let path = task.ok()?.path().join("schedstat");
        let text = std::fs::read_to_string(path).ok()?;
        ns += text.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 * 1e-9)
}

/// User + system CPU seconds from `/proc/self/stat` (10 ms resolution).
fn stat_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // rest[0] is field 3 (state); utime and stime are fields 14 and 15.
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

#[cfg(test)]
mod tests {
    #[test]
    fn cpu_time_grows_with_work() {
        let Some(t0) = super::process_cpu_seconds() else {
            return; // not Linux
        };
        let s0 = super::stat_cpu_seconds();
        let stat_grown = |s0: Option<f64>| match (s0, super::stat_cpu_seconds()) {
            (Some(a), Some(b)) => b - a,
            _ => f64::INFINITY, // no stat source: nothing to check
        };
        // Spin until both clocks have seen 0.1 s of work (or 30 s of wall
        // time pass: on a loaded machine this thread may get little of a
        // core, and the 10 ms source is updated at the scheduler's ticks).
        let mut x = 0u64;
        let start = std::time::Instant::now();
        let mut t1 = t0;
        while (t1 - t0 < 0.1 || stat_grown(s0) < 0.1) && start.elapsed().as_secs() < 30 {
            for _ in 0..100_000 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            }
            t1 = super::process_cpu_seconds().unwrap();
        }
        std::hint::black_box(x);
        assert!(t1 - t0 >= 0.1, "{t0} -> {t1}");
        // The 10 ms source sees the same work (this thread lives throughout,
        // so it counts in both).
        assert!(
            stat_grown(s0) >= 0.1,
            "stat: {s0:?} grew by {}",
            stat_grown(s0)
        );
    }
}
