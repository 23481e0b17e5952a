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
    marks: std::cell::RefCell<Vec<(&'static str, f64)>>,
}

impl Trace {
    pub(super) fn start(level: usize, index: usize, len: usize) -> Trace {
        let now = std::time::Instant::now();
        Trace {
            on: trace_on(),
            what: (level, index, len),
            t0: now,
            last: std::cell::Cell::new(now),
            marks: Default::default(),
        }
    }
    pub(super) fn mark(&self, phase: &'static str) {
        if self.on {
            let now = std::time::Instant::now();
            let dt = (now - self.last.get()).as_secs_f64();
            self.last.set(now);
            self.marks.borrow_mut().push((phase, dt));
        }
    }
    pub(super) fn finish(&self, rank: usize) {
        if self.on {
            let (l, i, len) = self.what;
            let parts: Vec<String> = self
                .marks
                .borrow()
                .iter()
                .map(|(p, t)| format!("{p} {t:.2} s"))
                .collect();
            eprintln!(
                "mrdmd trace: level {l} bin {i} ({len} columns, rank {rank}): {:.2} s = {}",
                self.t0.elapsed().as_secs_f64(),
                parts.join(", ")
            );
        }
    }
}
