//! The engine's trace (`MRDMD_TRACE=1`, docs/engine.md "The trace"): per-bin
//! phase timings and the decisions of the accuracy checks on stderr, a
//! profiling aid that changes no result.
//!
//! What it may touch: the environment variable and stderr, nothing else;
//! every file of the engine may call it (the eigensolvers through
//! `super::trace_on`). The code was moved here unchanged from `mod.rs`
//! (issue 26).

/// Whether `MRDMD_TRACE` is set: phase timings go to stderr.
pub(crate) fn trace_on() -> bool {
    std::env::var_os("MRDMD_TRACE").is_some()
}

/// Per-bin phase timings on stderr when the environment variable
/// `MRDMD_TRACE` is set (a profiling aid; silent otherwise).
pub(super) struct Trace {
    on: bool,
    what: (usize, usize, usize),
    t0: std::time::Instant,
    last: std::cell::Cell<std::time::Instant>,
    marks: std::cell::RefCell<Vec<(&'static str, f64, Option<f64>)>>,
    peak: std::cell::Cell<Option<f64>>,
}

impl Trace {
    pub(super) fn start(level: usize, index: usize, len: usize) -> Trace {
        let now = std::time::Instant::now();
        let on = trace_on();
        Trace {
            on,
            what: (level, index, len),
            t0: now,
            last: std::cell::Cell::new(now),
            marks: Default::default(),
            peak: std::cell::Cell::new(if on { peak_resident_mb() } else { None }),
        }
    }
    pub(super) fn mark(&self, phase: &'static str) {
        if self.on {
            let now = std::time::Instant::now();
            let dt = (now - self.last.get()).as_secs_f64();
            self.last.set(now);
            // the phase that raised the process's peak resident memory
            // names the new peak
            let peak = peak_resident_mb();
            let raised = match (peak, self.peak.get()) {
                (Some(p), Some(q)) => p > q,
                (Some(_), None) => true,
                _ => false,
            };
            self.peak.set(peak);
            self.marks
                .borrow_mut()
                .push((phase, dt, raised.then_some(peak).flatten()));
        }
    }
    pub(super) fn finish(&self, rank: usize) {
        if self.on {
            let (l, i, len) = self.what;
            let parts: Vec<String> = self
                .marks
                .borrow()
                .iter()
                .map(|(p, t, peak)| match peak {
                    Some(mb) => format!("{p} {t:.2} s (peak {mb:.0} MB)"),
                    None => format!("{p} {t:.2} s"),
                })
                .collect();
            let peak = peak_resident_mb().map_or(String::new(), |mb| {
                format!("; peak resident memory so far {mb:.0} MB")
            });
            eprintln!(
                "mrdmd trace: level {l} bin {i} ({len} columns, rank {rank}): {:.2} s = {}{peak}",
                self.t0.elapsed().as_secs_f64(),
                parts.join(", ")
            );
        }
    }
}

/// The process's peak resident memory so far (`VmHWM` of
/// `/proc/self/status`, in MB of 10⁶ bytes); `None` where it cannot be read
/// (not Linux).
fn peak_resident_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0 / 1e6)
}
