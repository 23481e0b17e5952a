//! Long computations with the GIL released and Ctrl-C honoured.
//!
//! [`interruptible`] runs the work on a scoped helper thread with a cancel
//! flag (`mrdmd::TimeDelayMrdmd::decompose_cancellable` checks it before
//! every level and bin). The calling thread waits without the GIL in slices
//! of [`POLL`] and, between slices, takes the GIL to run
//! `Python::check_signals`: when a signal handler raises (SIGINT:
//! `KeyboardInterrupt`), it sets the flag, waits for the work to stop at
//! its next bin, and raises that exception. Nothing of Python is touched by
//! the helper thread.
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use mrdmd::{Decomposition, MrdmdOptions, Request, TimeDelayMrdmd};
use pyo3::prelude::*;

/// How often the waiting thread looks for pending signals.
pub const POLL: Duration = Duration::from_millis(100);

/// Runs `work(cancel)` off the calling thread (module docs).
pub fn interruptible<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&AtomicBool) -> T + Send,
{
    let cancel = AtomicBool::new(false);
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|s| {
        let (cancel, done) = (&cancel, &done);
        let handle = s.spawn(move || {
            // marks the work finished even when it panics
            struct Finished<'a>(&'a (Mutex<bool>, Condvar));
            impl Drop for Finished<'_> {
                fn drop(&mut self) {
                    let (lock, cv) = self.0;
                    *lock.lock().unwrap_or_else(|e| e.into_inner()) = true;
                    cv.notify_all();
                }
            }
            let _finished = Finished(done);
            work(cancel)
        });
        loop {
            let finished = py.detach(|| {
                let (lock, cv) = done;
                let guard = lock.lock().unwrap_or_else(|e| e.into_inner());
                let (guard, _) = cv
                    .wait_timeout_while(guard, POLL, |finished| !*finished)
                    .unwrap_or_else(|e| e.into_inner());
                *guard
            });
            if finished {
                break;
            }
            if let Err(e) = py.check_signals() {
                cancel.store(true, Ordering::Relaxed);
                // the work stops at its next bin; its result is dropped
                let _ = py.detach(move || handle.join());
                return Err(e);
            }
        }
        match py.detach(move || handle.join()) {
            Ok(v) => Ok(v),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}

/// An engine whose `decompose` is the inner engine's `decompose_cancellable`
/// under `cancel`: the pipeline and the recording functions of the core take
/// it as they take any engine.
pub struct Watched<'a> {
    /// The engine that computes.
    pub inner: &'a dyn TimeDelayMrdmd,
    /// The flag [`interruptible`] sets.
    pub cancel: &'a AtomicBool,
}

impl TimeDelayMrdmd for Watched<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn decompose(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
    ) -> mrdmd::Result<Decomposition> {
        self.inner
            .decompose_cancellable(signal, delay, options, request, self.cancel)
    }
}
