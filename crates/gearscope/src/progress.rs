//! Stage progress on stderr, and the run time of each stage.
//!
//! A [`Progress`] walks through named stages ("reading input", "mrDMD level 3",
//! "writing figures", …). Each stage shows a spinner, or a bar when its length
//! is known. Nothing is drawn when stderr is not a terminal (pipes, CI logs,
//! tests), and nothing is drawn during the first second of a run either
//! ([`Progress::DEFAULT_DELAY`]), so short runs stay silent. Stage timings are
//! recorded in every case and returned by [`Progress::finish`] as [`Timings`],
//! ready to be put into `summary.json`.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// The run time of one stage.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StageTiming {
    /// The stage name given to [`Progress::stage`].
    pub name: String,
    /// Wall-clock seconds from the start of the stage to the start of the next (or the finish).
    pub seconds: f64,
}

/// The stage timings of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Timings {
    /// The stages in the order they ran.
    pub stages: Vec<StageTiming>,
    /// Wall-clock seconds from [`Progress::new`] to [`Progress::finish`].
    pub total_seconds: f64,
}

/// Stage progress on stderr with per-stage timings (see the module docs).
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    current: Option<(String, Instant)>,
    stages: Vec<StageTiming>,
    revealed: Arc<AtomicBool>,
    revealer: Option<(Sender<()>, JoinHandle<()>)>,
    finished: bool,
}

impl Default for Progress {
    fn default() -> Self {
        Progress::new()
    }
}

impl Progress {
    /// How long a run must last before anything is drawn.
    pub const DEFAULT_DELAY: Duration = Duration::from_secs(1);

    /// Progress on stderr if it is a terminal, shown after [`Self::DEFAULT_DELAY`].
    pub fn new() -> Progress {
        Progress::with_delay(Self::DEFAULT_DELAY)
    }

    /// Progress on stderr if it is a terminal, shown after `delay`.
    pub fn with_delay(delay: Duration) -> Progress {
        let draw = std::io::stderr().is_terminal();
        Progress::build(draw, delay)
    }

    /// Records timings only; never draws.
    pub fn hidden() -> Progress {
        Progress::build(false, Self::DEFAULT_DELAY)
    }

    fn build(draw: bool, delay: Duration) -> Progress {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        bar.set_style(spinner_style());
        let revealed = Arc::new(AtomicBool::new(false));
        let revealer = draw.then(|| {
            let (tx, rx) = mpsc::channel::<()>();
            let b = bar.clone();
            let flag = Arc::clone(&revealed);
            let handle = std::thread::spawn(move || {
                if let Err(RecvTimeoutError::Timeout) = rx.recv_timeout(delay) {
                    b.set_draw_target(ProgressDrawTarget::stderr());
                    b.enable_steady_tick(Duration::from_millis(120));
                    flag.store(true, Ordering::SeqCst);
                }
            });
            (tx, handle)
        });
        Progress {
            bar,
            start: Instant::now(),
            current: None,
            stages: Vec::new(),
            revealed,
            revealer,
            finished: false,
        }
    }

    /// Whether the bar is being drawn (stderr is a terminal and the delay has passed).
    pub fn is_visible(&self) -> bool {
        self.revealed.load(Ordering::SeqCst)
    }

    fn close_stage(&mut self) {
        if let Some((name, t0)) = self.current.take() {
            self.stages.push(StageTiming {
                name,
                seconds: t0.elapsed().as_secs_f64(),
            });
        }
    }

    /// Ends the current stage (recording its time) and starts a stage of unknown length (a spinner).
    pub fn stage(&mut self, name: impl Into<String>) {
        let name = name.into();
        self.close_stage();
        self.bar.set_style(spinner_style());
        self.bar.unset_length();
        self.bar.set_position(0);
        self.bar.set_message(name.clone());
        self.current = Some((name, Instant::now()));
    }

    /// Like [`Self::stage`] for a stage of `len` steps (a bar; advance it with
    /// [`Self::set_position`] or [`Self::inc`]).
    pub fn stage_with_len(&mut self, name: impl Into<String>, len: u64) {
        self.stage(name);
        self.bar.set_style(bar_style());
        self.bar.set_length(len);
    }

    /// Sets the position within the current stage.
    pub fn set_position(&self, pos: u64) {
        self.bar.set_position(pos);
    }

    /// Replaces the current stage's message on the bar (the stage keeps its
    /// name in the timings), e.g. with counts of what is done.
    pub fn set_message(&self, msg: impl Into<String>) {
        self.bar.set_message(msg.into());
    }

    /// Prints a line on stderr above the bar while it is drawn, plainly
    /// otherwise.
    pub fn println(&self, line: impl AsRef<str>) {
        if self.is_visible() {
            self.bar.println(line.as_ref());
        } else {
            eprintln!("{}", line.as_ref());
        }
    }

    /// Advances the position within the current stage.
    pub fn inc(&self, delta: u64) {
        self.bar.inc(delta);
    }

    /// Timings of the stages finished so far.
    pub fn timings(&self) -> &[StageTiming] {
        &self.stages
    }

    fn stop(&mut self) {
        if self.finished {
            return;
        }
        self.finished = true;
        if let Some((tx, handle)) = self.revealer.take() {
            let _ = tx.send(());
            let _ = handle.join();
        }
        self.bar.finish_and_clear();
    }

    /// Ends the last stage, clears the bar and returns all timings.
    pub fn finish(mut self) -> Timings {
        self.close_stage();
        self.stop();
        Timings {
            stages: std::mem::take(&mut self.stages),
            total_seconds: self.start.elapsed().as_secs_f64(),
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.stop();
    }
}

fn spinner_style() -> ProgressStyle {
    ProgressStyle::with_template("{spinner} {msg} [{elapsed}]")
        .unwrap_or_else(|_| ProgressStyle::default_spinner())
}

fn bar_style() -> ProgressStyle {
    ProgressStyle::with_template(
        "{spinner} {msg} [{elapsed}] {wide_bar} {pos}/{len} ({per_sec}, eta {eta})",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timings_are_recorded_in_order() {
        let mut p = Progress::hidden();
        p.stage("read");
        std::thread::sleep(Duration::from_millis(30));
        p.stage_with_len("levels", 3);
        for i in 0..3 {
            p.set_position(i + 1);
        }
        assert_eq!(p.timings().len(), 1);
        p.stage("write");
        let t = p.finish();
        let names: Vec<&str> = t.stages.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["read", "levels", "write"]);
        // sleep() sleeps at least the requested time.
        assert!(t.stages[0].seconds >= 0.030, "{:?}", t.stages[0]);
        let sum: f64 = t.stages.iter().map(|s| s.seconds).sum();
        assert!(t.total_seconds >= sum);
        let json = serde_json::to_value(&t).unwrap();
        assert_eq!(json["stages"][1]["name"], "levels");
    }

    #[test]
    fn reveals_only_after_the_delay() {
        // Force the drawing path even though test stderr is not a terminal
        // (indicatif's stderr target then draws nothing).
        let mut p = Progress::build(true, Duration::from_millis(200));
        p.stage("short");
        assert!(!p.is_visible());
        std::thread::sleep(Duration::from_millis(600));
        assert!(
            p.is_visible(),
            "not revealed after 600 ms with a 200 ms delay"
        );
        let _ = p.finish();

        // A run that finishes before the delay is never revealed.
        let p = Progress::build(true, Duration::from_secs(5));
        let flag = Arc::clone(&p.revealed);
        let t0 = Instant::now();
        let _ = p.finish();
        assert!(
            t0.elapsed() < Duration::from_secs(1),
            "finish must not wait for the delay"
        );
        assert!(!flag.load(Ordering::SeqCst));
    }
}
