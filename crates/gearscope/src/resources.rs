//! What a computation cost this process: CPU time and peak resident memory,
//! read from Linux's `/proc/self` (elsewhere every reading is `None`).
//!
//! - [`cpu_seconds`]: user + system time of all threads, `/proc/self/stat`
//!   fields 14 and 15 in clock ticks (`sysconf(_SC_CLK_TCK)`, 100 on every
//!   Linux this project runs on), so a reading is good to 10 ms.
//! - [`peak_rss`]: the high-water mark of the resident set, `VmHWM` in
//!   `/proc/self/status`.
//! - [`reset_peak_rss`]: sets that mark back to the current resident set
//!   (writing `5` to `/proc/self/clear_refs`, Linux ≥ 4.0), so one process
//!   can measure the peak of several computations run one after another.
//!
//! Both figures are per process: a computation's share is only known when
//! nothing else runs in the process beside it (`evaluate --threads 1`, the
//! `bench` child processes).

/// Peak resident set size of this process in bytes (`VmHWM`).
pub fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// User + system CPU time of this process in seconds, all threads.
pub fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // the command name (field 2) is parenthesised and may hold spaces
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Resets [`peak_rss`] to the current resident set; `false` where the
/// kernel does not allow it (then later readings include earlier peaks).
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", b"5").is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_time_grows_with_work() {
        let Some(t0) = cpu_seconds() else { return };
        let start = std::time::Instant::now();
        let mut x = 0u64;
        while start.elapsed().as_secs_f64() < 0.3 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
        }
        std::hint::black_box(x);
        let t1 = cpu_seconds().unwrap();
        assert!(t1 - t0 >= 0.1, "{t0} -> {t1} after 0.3 s of busy work");
    }

    #[test]
    fn the_peak_follows_an_allocation_and_resets() {
        let Some(before) = peak_rss() else { return };
        let n = 200 << 20;
        let mut v = vec![0u8; n];
        for i in (0..n).step_by(4096) {
            v[i] = 1;
        }
        std::hint::black_box(&v);
        let peak = peak_rss().unwrap();
        assert!(peak >= before.max(n as u64 / 2), "{before} -> {peak}");
        drop(v);
        if reset_peak_rss() {
            let after = peak_rss().unwrap();
            assert!(
                after + (n as u64) / 2 <= peak,
                "reset left {after} of {peak}"
            );
        }
    }
}
