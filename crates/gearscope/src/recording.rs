//! A recording analysed as consecutive windows (paper Algorithm 2 per
//! window, then the automated index of [`crate::detection::mrdmd_index`]),
//! and the verdicts of windows and recording.
//!
//! A recording longer than the protocol's window length `N` is cut into
//! windows `[s, s + N)` with `s = 0, H, 2H, …` (hop `H`, by default `N`: not
//! overlapping) while they fit; the samples after the last whole window are
//! reported, never silently dropped. Each window gets its own residual,
//! index, events and verdict.
//!
//! **The recording's verdict** (documented in docs/detection.md): with `m`
//! windows each compared with a threshold whose false-alarm bound is `ᾱ`
//! (the calibration's `(n + 1 − k)/(n + 1)`), the recording is `damaged`
//! when at least `j = ⌈m ᾱ / α⌉` of its windows are (`j = 1` for one
//! window). Every healthy window is a false alarm with probability at most
//! `ᾱ`, so the expected number of false window alarms is at most `m ᾱ`, and
//! by Markov's inequality `P(count ≥ j) ≤ m ᾱ / j ≤ α`, whatever the
//! dependence between the windows of one recording. A persistent fault
//! (a cracked tooth meshes in every window) raises every window's index;
//! a transient one is seen in the windows' own verdicts.

use serde::Serialize;

use crate::detection::calibrate::{Calibration, Verdict};
use crate::detection::configuration::{Configuration, Mismatch};
use crate::detection::mrdmd_index::{self, IndexOptions, MrdmdAnalysis};
use crate::detection::GearContext;
use crate::io::Signal;
use crate::pipeline::{self, Detection};
use crate::protocol::Protocol;
use mrdmd::TimeDelayMrdmd;

/// One window of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct WindowSpec {
    /// 0-based window number.
    pub index: usize,
    /// First sample of the window in the recording.
    pub start: usize,
    /// Samples in the window.
    pub len: usize,
}

/// The windows of a recording of `n` samples, and how many samples after
/// the last window are not analysed.
pub fn windows(n: usize, window: usize, hop: usize) -> (Vec<WindowSpec>, usize) {
    let mut out = Vec::new();
    if window == 0 || hop == 0 || window > n {
        return (out, n);
    }
    let mut start = 0;
    while start + window <= n {
        out.push(WindowSpec {
            index: out.len(),
            start,
            len: window,
        });
        start += hop;
    }
    let covered = out.last().map_or(0, |w| w.start + w.len);
    (out, n - covered)
}

/// The outcome of one window.
#[derive(Debug, Clone)]
pub struct WindowResult {
    /// Which window.
    pub spec: WindowSpec,
    /// The mrDMD residual and its Hilbert analysis.
    pub detection: Detection,
    /// The index, or the sentence saying why it cannot be computed.
    pub analysis: Result<MrdmdAnalysis, String>,
    /// What the index knew of the rotation.
    pub context: GearContext,
    /// The configuration this window ran under.
    pub configuration: Configuration,
}

impl WindowResult {
    /// The damage index, when it could be computed.
    pub fn damage_index(&self) -> Option<f64> {
        self.analysis
            .as_ref()
            .ok()
            .map(|a| a.indicator.damage_index)
    }
}

/// Runs the mrDMD and the index on one window of `signal`.
pub fn analyse_window(
    signal: &Signal,
    spec: WindowSpec,
    protocol: &Protocol,
    engine: &dyn TimeDelayMrdmd,
) -> anyhow::Result<WindowResult> {
    let values = &signal.values[spec.start..spec.start + spec.len];
    let detection = pipeline::detect(values, &protocol.options, engine)?;
    let (i0, len) = (detection.snapshot, detection.residual.len());
    let angle = signal
        .angle_deg
        .as_ref()
        .map(|a| a[spec.start + i0..spec.start + i0 + len].to_vec());
    let context = GearContext {
        angle_deg: angle,
        samples_per_rev: protocol.samples_per_rev,
        teeth: Some(protocol.teeth),
        dt: protocol.dt,
    };
    let known_rev = context.samples_per_rev();
    let analysis =
        mrdmd_index::mrdmd_indicator(&detection.amplitude, &context, &IndexOptions::default())
            .map_err(|e| format!("cannot compute the damage index: {e}"));
    let configuration =
        protocol.configuration(spec.len, detection.decomposition.max_level, known_rev);
    Ok(WindowResult {
        spec,
        detection,
        analysis,
        context,
        configuration,
    })
}

/// Why a run has no healthy/damaged verdict, or which calibration it used.
#[derive(Debug, Clone)]
pub enum CalibrationChoice<'a> {
    /// A calibration whose configuration matches.
    Matched {
        /// The calibration.
        calibration: &'a Calibration,
        /// Whether it is one of the built-in ones.
        builtin: bool,
    },
    /// None matches; the sentence says which field differs and how to calibrate.
    Uncalibrated {
        /// One sentence.
        reason: String,
        /// The differing fields of the nearest calibration.
        mismatches: Vec<Mismatch>,
    },
}

/// How to calibrate, for the `uncalibrated` sentences.
pub const HOW_TO_CALIBRATE: &str = "run `gearscope calibrate HEALTHY_RECORDINGS... --out calibration.json` with the same options on healthy recordings of this machine, then `gearscope detect --calibration calibration.json`";

/// Chooses the calibration for a run of `configuration`: the explicit one
/// when given (and matching), else the first built-in one that matches.
pub fn choose_calibration<'a>(
    explicit: Option<(&'a Calibration, &str)>,
    builtins: &'a [Calibration],
    configuration: &Configuration,
) -> CalibrationChoice<'a> {
    let list = |m: &[Mismatch]| {
        m.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some((cal, name)) = explicit {
        let Some(cc) = &cal.configuration else {
            return CalibrationChoice::Uncalibrated {
                reason: format!(
                    "uncalibrated: {name} does not record the configuration it was made for (it predates configuration-bound calibrations); {HOW_TO_CALIBRATE}"
                ),
                mismatches: Vec::new(),
            };
        };
        let m = configuration.mismatches(cc);
        if m.is_empty() {
            return CalibrationChoice::Matched {
                calibration: cal,
                builtin: false,
            };
        }
        return CalibrationChoice::Uncalibrated {
            reason: format!(
                "uncalibrated: {name} was made for another configuration ({}); {HOW_TO_CALIBRATE}",
                list(&m)
            ),
            mismatches: m,
        };
    }
    let mut nearest: Option<(&Calibration, Vec<Mismatch>)> = None;
    for cal in builtins {
        let Some(cc) = &cal.configuration else {
            continue;
        };
        let m = configuration.mismatches(cc);
        if m.is_empty() {
            return CalibrationChoice::Matched {
                calibration: cal,
                builtin: true,
            };
        }
        if nearest
            .as_ref()
            .is_none_or(|(_, best)| m.len() < best.len())
        {
            nearest = Some((cal, m));
        }
    }
    match nearest {
        Some((_, m)) => CalibrationChoice::Uncalibrated {
            reason: format!(
                "uncalibrated: no built-in calibration is made for this configuration (the nearest built-in one differs: {}); {HOW_TO_CALIBRATE}",
                list(&m)
            ),
            mismatches: m,
        },
        None => CalibrationChoice::Uncalibrated {
            reason: format!("uncalibrated: no calibration given; {HOW_TO_CALIBRATE}"),
            mismatches: Vec::new(),
        },
    }
}

/// A verdict with the sentence that explains it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assessment {
    /// The verdict.
    pub verdict: Verdict,
    /// Why (for `uncalibrated` and `unavailable`), or how it was reached.
    pub reason: String,
}

/// The verdict of one window.
pub fn window_verdict(window: &WindowResult, choice: &CalibrationChoice) -> Assessment {
    match (&window.analysis, choice) {
        (Err(e), _) => Assessment {
            verdict: Verdict::Unavailable,
            reason: e.clone(),
        },
        (Ok(_), CalibrationChoice::Uncalibrated { reason, .. }) => Assessment {
            verdict: Verdict::Uncalibrated,
            reason: reason.clone(),
        },
        (Ok(a), CalibrationChoice::Matched { calibration, .. }) => {
            let v = calibration.verdict(a.indicator.damage_index);
            Assessment {
                verdict: v,
                reason: format!(
                    "damage index {:.1} {} threshold {:.1} (false-alarm rate {})",
                    a.indicator.damage_index,
                    if v == Verdict::Damaged {
                        "above"
                    } else {
                        "at or below"
                    },
                    calibration.threshold,
                    calibration.false_alarm_rate
                ),
            }
        }
    }
}

/// `j = ⌈m ᾱ / α⌉` (at least 1, at most `m`): damaged windows needed for a
/// damaged recording of `m` windows (module docs).
pub fn windows_needed(m: usize, window_bound: f64, alpha: f64) -> usize {
    if m <= 1 || !(alpha > 0.0) {
        return 1;
    }
    let x = m as f64 * window_bound / alpha;
    let j = if (x - x.round()).abs() < 1e-9 {
        x.round()
    } else {
        x.ceil()
    };
    (j as usize).clamp(1, m)
}

/// The recording's verdict from its windows' (module docs).
pub fn recording_verdict(
    windows: &[Assessment],
    choice: &CalibrationChoice,
) -> (Assessment, Option<usize>) {
    let m = windows.len();
    if m == 1 {
        return (windows[0].clone(), Some(1));
    }
    let unavailable = windows
        .iter()
        .filter(|w| w.verdict == Verdict::Unavailable)
        .count();
    if unavailable > 0 {
        let first = windows
            .iter()
            .position(|w| w.verdict == Verdict::Unavailable)
            .unwrap_or(0);
        return (
            Assessment {
                verdict: Verdict::Unavailable,
                reason: format!(
                    "{unavailable} of {m} windows have no damage index (window {first}: {})",
                    windows[first].reason
                ),
            },
            None,
        );
    }
    match choice {
        CalibrationChoice::Uncalibrated { reason, .. } => (
            Assessment {
                verdict: Verdict::Uncalibrated,
                reason: reason.clone(),
            },
            None,
        ),
        CalibrationChoice::Matched { calibration, .. } => {
            let j = windows_needed(
                m,
                calibration.false_alarm_bound,
                calibration.false_alarm_rate,
            );
            let damaged = windows
                .iter()
                .filter(|w| w.verdict == Verdict::Damaged)
                .count();
            let v = if damaged >= j {
                Verdict::Damaged
            } else {
                Verdict::Healthy
            };
            (
                Assessment {
                    verdict: v,
                    reason: format!(
                        "{damaged} of {m} windows damaged; the recording is damaged from {j} on (false-alarm rate at most {} by Markov's inequality)",
                        calibration.false_alarm_rate
                    ),
                },
                Some(j),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_tile_the_recording_and_report_the_rest() {
        let (w, rest) = windows(100, 30, 30);
        assert_eq!(w.len(), 3);
        assert_eq!((w[2].start, w[2].len, rest), (60, 30, 10));
        let (w, rest) = windows(100, 40, 20);
        assert_eq!(
            w.iter().map(|w| w.start).collect::<Vec<_>>(),
            vec![0, 20, 40, 60]
        );
        assert_eq!(rest, 0);
        let (w, rest) = windows(10, 10, 10);
        assert_eq!((w.len(), rest), (1, 0));
        let (w, rest) = windows(9, 10, 10);
        assert_eq!((w.len(), rest), (0, 9));
    }

    #[test]
    fn windows_needed_follows_markov() {
        // one window: any alarm
        assert_eq!(windows_needed(1, 0.05, 0.05), 1);
        // bound equal to alpha: every window
        assert_eq!(windows_needed(5, 0.05, 0.05), 5);
        // a calibration from 99 windows at k = 95: bound 0.05 -> all 4
        assert_eq!(windows_needed(4, 5.0 / 100.0, 0.05), 4);
        // a tighter bound needs fewer windows
        assert_eq!(windows_needed(10, 0.01, 0.05), 2);
        assert_eq!(windows_needed(10, 0.005, 0.05), 1);
    }

    #[test]
    fn markov_rule_keeps_the_false_alarm_rate_with_dependent_windows() {
        // windows of a healthy recording that are perfectly dependent (all
        // equal) or independent: the recording's false-alarm rate stays <= α
        let alpha = 0.05;
        let bound = 0.04;
        let m = 6;
        let j = windows_needed(m, bound, alpha);
        // independent: P(Binomial(m, bound) >= j)
        let mut p = 0.0;
        for c in j..=m {
            let binom = (0..c).fold(1.0, |acc, i| acc * (m - i) as f64 / (i + 1) as f64);
            p += binom * bound.powi(c as i32) * (1.0 - bound).powi((m - c) as i32);
        }
        assert!(p <= alpha, "{p}");
        // comonotone: all windows alarm together with probability `bound`
        assert!(bound <= alpha);
    }
}
