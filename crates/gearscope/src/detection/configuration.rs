//! What a calibration is valid for: the configuration of the detector
//! (signal window, embedding, mrDMD parameters, rotation, engine and index
//! version) under which its healthy indices were computed.
//!
//! The damage index is scale-free, but its healthy distribution depends on
//! everything that shapes the residual `r_i` (paper Algorithm 2: the delay
//! `d`, the levels `L`, the slow-mode threshold, the rank rule) and on the
//! index's angular bookkeeping (samples per revolution, teeth). A threshold
//! made for every-4th-sample recordings flags healthy full-rate ones, so a
//! calibration is used only for runs whose [`Configuration`] matches its own
//! ([`Configuration::mismatches`]); otherwise the verdict is `uncalibrated`.
//!
//! Matching rules (documented in docs/detection.md):
//! - integers (window samples, delay, effective `max_level`, snapshot, teeth)
//!   and strings (rank rule, mode kind, detector version) must be equal;
//! - `max_cycles` equal to a relative 1e-12;
//! - the sampling interval, when both sides know it, equal to a relative
//!   1e-6 (text files print `t` with limited digits);
//! - samples per revolution, when both sides know it, equal to a relative
//!   0.5 % (a revolution estimated from an angle column or a tachometer
//!   drifts; 0.5 % of three revolutions is 5.4°, the index's tolerance);
//!   a calibration that knows the revolution does not match a run that
//!   does not (the index would estimate it from the envelope instead);
//! - the engines `hankel` and `dense` are one class (the same PyDMD
//!   semantics, tested to agree within 1e-7); `hankel-fast` estimates the
//!   optimal hard threshold's rank and is its own class.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Version of the mrDMD damage index and its event rules. Bump it whenever
/// the index's definition or [`super::mrdmd_index::IndexOptions::default`]
/// change: old calibrations then no longer match.
pub const DETECTOR_VERSION: &str = "mrdmd-envelope-kurtosis/1";

/// The configuration of one detector run (one analysed window).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Configuration {
    /// Sampling interval (time units per sample), when known.
    pub sample_interval: Option<f64>,
    /// Samples of the analysed window (the signal given to the mrDMD).
    pub samples: usize,
    /// Delay `d` of the time-delay embedding.
    pub delay: usize,
    /// Deepest mrDMD level actually used (after PyDMD's cap).
    pub max_level: usize,
    /// Slow-mode threshold in cycles per bin.
    pub max_cycles: f64,
    /// Rank rule in the command-line spelling (`oht`, `energy:F`, `fixed:R`, `full`).
    pub rank_rule: String,
    /// `projected` or `exact`.
    pub modes: String,
    /// The analysed residual `r_i`.
    pub snapshot: usize,
    /// Samples per revolution of the monitored gear, when given (option,
    /// angle column, preset); `None` when the index estimates it.
    pub samples_per_rev: Option<f64>,
    /// Teeth of the monitored gear.
    pub teeth: usize,
    /// mrDMD engine name.
    pub engine: String,
    /// [`DETECTOR_VERSION`] of the index.
    pub detector: String,
}

/// One field in which two configurations differ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mismatch {
    /// Field name, as in the calibration file.
    pub field: &'static str,
    /// The calibration's value.
    pub calibrated: String,
    /// This run's value.
    pub this_run: String,
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} is {} in the calibration but {} here",
            self.field, self.calibrated, self.this_run
        )
    }
}

fn show_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "unknown".to_string(), |x| format!("{x}"))
}

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    a == b || (a - b).abs() <= tol * a.abs().max(b.abs())
}

/// The class of engines that give the same answers.
fn engine_class(name: &str) -> &str {
    match name {
        "hankel" | "dense" => "exact",
        other => other,
    }
}

impl Configuration {
    /// The fields in which this run (`self`) differs from `calibrated`,
    /// in a fixed order (window and embedding first).
    pub fn mismatches(&self, calibrated: &Configuration) -> Vec<Mismatch> {
        let mut out = Vec::new();
        let mut push = |field: &'static str, c: String, r: String| {
            out.push(Mismatch {
                field,
                calibrated: c,
                this_run: r,
            })
        };
        let (c, r) = (calibrated, self);
        let exact: [(&'static str, String, String); 7] = [
            ("samples", c.samples.to_string(), r.samples.to_string()),
            ("delay", c.delay.to_string(), r.delay.to_string()),
            (
                "max_level",
                c.max_level.to_string(),
                r.max_level.to_string(),
            ),
            (
                "max_cycles",
                c.max_cycles.to_string(),
                r.max_cycles.to_string(),
            ),
            ("rank_rule", c.rank_rule.clone(), r.rank_rule.clone()),
            ("modes", c.modes.clone(), r.modes.clone()),
            ("snapshot", c.snapshot.to_string(), r.snapshot.to_string()),
        ];
        for (field, cv, rv) in exact {
            let same = if field == "max_cycles" {
                rel_close(c.max_cycles, r.max_cycles, 1e-12)
            } else {
                cv == rv
            };
            if !same {
                push(field, cv, rv);
            }
        }
        if let (Some(a), Some(b)) = (r.sample_interval, c.sample_interval) {
            if !rel_close(a, b, 1e-6) {
                push("sample_interval", b.to_string(), a.to_string());
            }
        }
        match (r.samples_per_rev, c.samples_per_rev) {
            (Some(a), Some(b)) if !rel_close(a, b, 5e-3) => {
                push("samples_per_rev", format!("{b:.2}"), format!("{a:.2}"))
            }
            (None, Some(b)) => push("samples_per_rev", format!("{b:.2}"), "unknown".into()),
            (Some(a), None) => push("samples_per_rev", "unknown".into(), format!("{a:.2}")),
            _ => {}
        }
        if r.teeth != c.teeth {
            push("teeth", c.teeth.to_string(), r.teeth.to_string());
        }
        if engine_class(&r.engine) != engine_class(&c.engine) {
            push("engine", c.engine.clone(), r.engine.clone());
        }
        if r.detector != c.detector {
            push("detector", c.detector.clone(), r.detector.clone());
        }
        out
    }

    /// A short description for messages: "40201 samples, delay 32000,
    /// max_level 11, oht".
    pub fn describe(&self) -> String {
        format!(
            "{} samples, delay {}, max_level {}, {}, {} modes, {} samples per revolution, sample interval {}",
            self.samples,
            self.delay,
            self.max_level,
            self.rank_rule,
            self.modes,
            self.samples_per_rev
                .map_or_else(|| "estimated".to_string(), |s| format!("{s:.1}")),
            show_opt(self.sample_interval),
        )
    }
}

/// The rank rule in the command-line spelling that [`mrdmd::Rank::parse`]
/// reads back.
pub fn rank_spelling(rank: mrdmd::Rank) -> String {
    match rank {
        mrdmd::Rank::OptimalHardThreshold => "oht".into(),
        mrdmd::Rank::Energy(f) => format!("energy:{f}"),
        mrdmd::Rank::Fixed(r) => format!("fixed:{r}"),
        mrdmd::Rank::Full => "full".into(),
        #[allow(unreachable_patterns)]
        other => format!("{other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Configuration {
        Configuration {
            sample_interval: Some(0.015),
            samples: 40201,
            delay: 32000,
            max_level: 11,
            max_cycles: 1.0,
            rank_rule: "oht".into(),
            modes: "projected".into(),
            snapshot: 0,
            samples_per_rev: Some(13404.13),
            teeth: 16,
            engine: "hankel".into(),
            detector: DETECTOR_VERSION.into(),
        }
    }

    #[test]
    fn identical_configurations_match() {
        assert!(paper().mismatches(&paper()).is_empty());
    }

    #[test]
    fn every_field_that_shapes_the_index_is_compared() {
        let base = paper();
        let cases: Vec<(&str, Box<dyn Fn(&mut Configuration)>)> = vec![
            ("samples", Box::new(|c| c.samples = 10051)),
            ("delay", Box::new(|c| c.delay = 8000)),
            ("max_level", Box::new(|c| c.max_level = 8)),
            ("max_cycles", Box::new(|c| c.max_cycles = 2.0)),
            ("rank_rule", Box::new(|c| c.rank_rule = "fixed:20".into())),
            ("modes", Box::new(|c| c.modes = "exact".into())),
            ("snapshot", Box::new(|c| c.snapshot = 3)),
            (
                "sample_interval",
                Box::new(|c| c.sample_interval = Some(0.06)),
            ),
            (
                "samples_per_rev",
                Box::new(|c| c.samples_per_rev = Some(3351.0)),
            ),
            ("samples_per_rev", Box::new(|c| c.samples_per_rev = None)),
            ("teeth", Box::new(|c| c.teeth = 20)),
            ("engine", Box::new(|c| c.engine = "hankel-fast".into())),
            ("detector", Box::new(|c| c.detector = "other/2".into())),
        ];
        for (field, change) in cases {
            let mut run = base.clone();
            change(&mut run);
            let m = run.mismatches(&base);
            assert_eq!(m.len(), 1, "{field}: {m:?}");
            assert_eq!(m[0].field, field);
            assert!(m[0].to_string().contains(field));
        }
    }

    #[test]
    fn tolerances_and_equivalences() {
        let base = paper();
        let mut run = base.clone();
        run.engine = "dense".into();
        run.samples_per_rev = Some(13404.13 * 1.004);
        run.sample_interval = Some(0.015 * (1.0 + 1e-8));
        assert!(run.mismatches(&base).is_empty());
        // an unknown sampling interval on either side is not a mismatch
        run.sample_interval = None;
        assert!(run.mismatches(&base).is_empty());
        run.samples_per_rev = Some(13404.13 * 1.01);
        assert_eq!(run.mismatches(&base)[0].field, "samples_per_rev");
    }

    #[test]
    fn rank_spellings_parse_back() {
        for r in [
            mrdmd::Rank::OptimalHardThreshold,
            mrdmd::Rank::Energy(0.95),
            mrdmd::Rank::Fixed(12),
            mrdmd::Rank::Full,
        ] {
            assert_eq!(mrdmd::Rank::parse(&rank_spelling(r)).unwrap(), r);
        }
    }
}
