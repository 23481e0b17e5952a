//! Calibrated thresholds: the damage-index threshold is set from healthy
//! recordings for a stated false-alarm rate α.
//!
//! Rule (split-conformal order statistic): with `n` healthy indices sorted
//! `h_(1) ≤ … ≤ h_(n)`, the threshold is `h_(k)` with `k = ⌈(n + 1)(1 − α)⌉`,
//! and a recording is `damaged` when its index is strictly above it. If the
//! healthy indices and a new healthy recording's index are exchangeable (same
//! machine, same operating condition), `P(false alarm) ≤ (n + 1 − k)/(n + 1)
//! ≤ α` without any assumption on the distribution. This needs `k ≤ n`, i.e.
//! at least `⌈1/α⌉ − 1` healthy recordings (19 for α = 5 %); fewer is an error
//! rather than a threshold that cannot keep its promise.

use serde::{Deserialize, Serialize};

use super::configuration::Configuration;
use super::Method;

/// Errors of the calibration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// α outside (0, 1).
    #[error("the false-alarm rate must be in (0, 1), got {0}")]
    Rate(f64),
    /// Not enough healthy recordings for α.
    #[error("a false-alarm rate of {rate} needs at least {needed} healthy recordings, got {got}")]
    TooFew {
        /// α.
        rate: f64,
        /// Minimum count.
        needed: usize,
        /// Given count.
        got: usize,
    },
    /// A healthy index that is not a finite number.
    #[error("healthy damage index {0} is not a finite number")]
    NotFinite(usize),
}

/// The verdict of one recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Index at or below the threshold.
    Healthy,
    /// Index above the threshold.
    Damaged,
    /// No calibration is made for the run's configuration (the index is
    /// still computed and reported).
    Uncalibrated,
    /// The index could not be computed (the residual is still written).
    Unavailable,
}

impl Verdict {
    /// Lower-case name, as in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Healthy => "healthy",
            Verdict::Damaged => "damaged",
            Verdict::Uncalibrated => "uncalibrated",
            Verdict::Unavailable => "unavailable",
        }
    }
}

/// A threshold with its provenance, stored with results (`summary.json`)
/// and in calibration files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The method whose index this calibrates.
    pub method: Method,
    /// Requested false-alarm rate α.
    pub false_alarm_rate: f64,
    /// The threshold (`index > threshold` is damaged).
    pub threshold: f64,
    /// Number of healthy recordings.
    pub n_healthy: usize,
    /// Order statistic used (1-based rank `k`).
    pub order_statistic: usize,
    /// Guaranteed false-alarm bound `(n + 1 − k)/(n + 1)` under exchangeability.
    pub false_alarm_bound: f64,
    /// Where the healthy recordings came from.
    pub source: String,
    /// The healthy indices themselves (sorted).
    pub healthy_indices: Vec<f64>,
    /// The configuration the healthy indices were computed under; a
    /// calibration is used only for runs that match it. `None` in files
    /// written before calibrations recorded it (such files are never used
    /// for a verdict).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub configuration: Option<Configuration>,
    /// Which recording and window each healthy index came from (written by
    /// `gearscope calibrate`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub healthy_windows: Vec<HealthyWindow>,
    /// Healthy windows whose index could not be computed, with the reason
    /// (they are not among the healthy indices).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub excluded_windows: Vec<String>,
}

/// The provenance of one healthy index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthyWindow {
    /// The recording (path as given).
    pub recording: String,
    /// Window number in the recording.
    pub window: usize,
    /// First sample of the window.
    pub start: usize,
    /// The window's damage index.
    pub damage_index: f64,
}

impl Calibration {
    /// Calibrates `method`'s threshold from `healthy` indices for rate `alpha`.
    pub fn from_healthy(
        method: Method,
        healthy: &[f64],
        alpha: f64,
        source: impl Into<String>,
    ) -> Result<Calibration, CalibrationError> {
        if !(alpha > 0.0 && alpha < 1.0) {
            return Err(CalibrationError::Rate(alpha));
        }
        if let Some(i) = healthy.iter().position(|v| !v.is_finite()) {
            return Err(CalibrationError::NotFinite(i));
        }
        let n = healthy.len();
        let k = order_statistic(n, alpha);
        if k > n || n == 0 {
            return Err(CalibrationError::TooFew {
                rate: alpha,
                needed: minimum_healthy(alpha),
                got: n,
            });
        }
        let mut sorted = healthy.to_vec();
        sorted.sort_by(|a, b| a.total_cmp(b));
        Ok(Calibration {
            method,
            false_alarm_rate: alpha,
            threshold: sorted[k - 1],
            n_healthy: n,
            order_statistic: k,
            false_alarm_bound: (n + 1 - k) as f64 / (n + 1) as f64,
            source: source.into(),
            healthy_indices: sorted,
            configuration: None,
            healthy_windows: Vec::new(),
            excluded_windows: Vec::new(),
        })
    }

    /// The same calibration, recorded as valid for `configuration`.
    pub fn for_configuration(mut self, configuration: Configuration) -> Calibration {
        self.configuration = Some(configuration);
        self
    }

    /// The threshold of the same healthy indices for another rate `alpha`
    /// (the order statistic `k = ⌈(n + 1)(1 − α)⌉`), with its bound
    /// `(n + 1 − k)/(n + 1)`; `None` when `n` is too small for `alpha`.
    pub fn threshold_at(&self, alpha: f64) -> Option<(f64, f64)> {
        let n = self.healthy_indices.len();
        if !(alpha > 0.0 && alpha < 1.0) || n == 0 {
            return None;
        }
        let k = order_statistic(n, alpha);
        (k >= 1 && k <= n).then(|| {
            (
                self.healthy_indices[k - 1],
                (n + 1 - k) as f64 / (n + 1) as f64,
            )
        })
    }

    /// The verdict for `index` (NaN is never `damaged`).
    pub fn verdict(&self, index: f64) -> Verdict {
        if index > self.threshold {
            Verdict::Damaged
        } else {
            Verdict::Healthy
        }
    }
}

/// The rule of a multi-channel calibration ([`ChannelCalibrations`]).
pub const CHANNELS_RULE: &str = "bonferroni: the recording is damaged when any of its k channels is damaged under that channel's own threshold, each calibrated at alpha/k, so the false-alarm rate is at most the sum of the channel bounds, at most alpha (no assumption on how the channels depend on each other)";

/// One channel of a [`ChannelCalibrations`]: its name and its calibration
/// (made at `α/k`, bound to the configuration the channel was analysed in).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelCalibration {
    /// The channel (column name as the input's header spells it).
    pub channel: String,
    /// The channel's calibration at `α/k`.
    pub calibration: Calibration,
}

/// A calibration of several channels of one recording (`gearscope
/// calibrate --channels`), read by `detect --channels`.
///
/// Rule (Bonferroni, [`CHANNELS_RULE`]): each of the `k` channels gets the
/// split-conformal threshold of its own healthy indices at `α/k`
/// (`k_c = ⌈(n_c + 1)(1 − α/k)⌉`, bound `b_c = (n_c + 1 − k_c)/(n_c + 1) ≤
/// α/k`); the recording is damaged when any channel is. By the union bound
/// `P(false alarm) ≤ Σ b_c ≤ α` however the channels are correlated. The
/// price is more healthy windows: `⌈k/α⌉ − 1` per channel (79 for four
/// channels at α = 5 %).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelCalibrations {
    /// The method whose index this calibrates.
    pub method: Method,
    /// How the channels' verdicts combine ([`CHANNELS_RULE`]).
    pub rule: String,
    /// The recording's false-alarm rate α (each channel is calibrated at α/k).
    pub false_alarm_rate: f64,
    /// The recording's guaranteed bound, the sum of the channels' bounds.
    pub false_alarm_bound: f64,
    /// Where the healthy recordings came from.
    pub source: String,
    /// The channels, in the order they were given.
    pub channels: Vec<ChannelCalibration>,
}

impl ChannelCalibrations {
    /// Calibrates every channel of `healthy` (name, healthy indices) at
    /// `alpha / k` and binds it to its configuration when one is given.
    pub fn from_healthy(
        method: Method,
        healthy: Vec<(String, Vec<f64>, Option<Configuration>)>,
        alpha: f64,
        source: impl Into<String>,
    ) -> Result<ChannelCalibrations, CalibrationError> {
        if !(alpha > 0.0 && alpha < 1.0) {
            return Err(CalibrationError::Rate(alpha));
        }
        let k = healthy.len().max(1) as f64;
        let source = source.into();
        let mut channels = Vec::with_capacity(healthy.len());
        for (channel, indices, configuration) in healthy {
            let mut cal = Calibration::from_healthy(
                method,
                &indices,
                alpha / k,
                format!("{source}, channel {channel}"),
            )?;
            cal.configuration = configuration;
            channels.push(ChannelCalibration {
                channel,
                calibration: cal,
            });
        }
        Ok(ChannelCalibrations::from_channels(
            method, alpha, source, channels,
        ))
    }

    /// Assembles channel calibrations already made at `alpha / k`; the
    /// recording's bound is the sum of theirs.
    pub fn from_channels(
        method: Method,
        alpha: f64,
        source: impl Into<String>,
        channels: Vec<ChannelCalibration>,
    ) -> ChannelCalibrations {
        let bound = channels
            .iter()
            .map(|c| c.calibration.false_alarm_bound)
            .sum();
        ChannelCalibrations {
            method,
            rule: CHANNELS_RULE.to_string(),
            false_alarm_rate: alpha,
            false_alarm_bound: bound,
            source: source.into(),
            channels,
        }
    }

    /// The channel names, in order.
    pub fn names(&self) -> Vec<&str> {
        self.channels.iter().map(|c| c.channel.as_str()).collect()
    }

    /// The calibration of `channel` (exact name first, then ignoring case).
    pub fn channel(&self, channel: &str) -> Option<&Calibration> {
        self.channels
            .iter()
            .find(|c| c.channel == channel)
            .or_else(|| {
                self.channels
                    .iter()
                    .find(|c| c.channel.eq_ignore_ascii_case(channel))
            })
            .map(|c| &c.calibration)
    }

    /// The combined verdict of one index per channel (in the order of
    /// [`ChannelCalibrations::channels`]): damaged when any is above its
    /// channel's threshold (NaN is never damaged).
    pub fn verdict(&self, indices: &[f64]) -> Verdict {
        if self
            .channels
            .iter()
            .zip(indices)
            .any(|(c, &d)| c.calibration.verdict(d) == Verdict::Damaged)
        {
            Verdict::Damaged
        } else {
            Verdict::Healthy
        }
    }
}

/// `k = ⌈(n + 1)(1 − α)⌉` (1-based), computed so that rounding noise in
/// `(n + 1)(1 − α)` cannot push an exact integer up by one.
pub fn order_statistic(n: usize, alpha: f64) -> usize {
    let x = (n as f64 + 1.0) * (1.0 - alpha);
    let r = x.round();
    if (x - r).abs() < 1e-9 {
        r as usize
    } else {
        x.ceil() as usize
    }
}

/// The smallest `n` with `order_statistic(n, α) ≤ n`.
pub fn minimum_healthy(alpha: f64) -> usize {
    (1..)
        .find(|&n| order_statistic(n, alpha) <= n)
        .unwrap_or(usize::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64* uniform in (0, 1): deterministic, no dependency.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let v = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
            ((v >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn exponential(&mut self) -> f64 {
            -self.uniform().ln()
        }
    }

    #[test]
    fn order_statistic_and_minimum_counts() {
        assert_eq!(order_statistic(19, 0.05), 19);
        assert_eq!(order_statistic(20, 0.05), 20);
        assert_eq!(order_statistic(18, 0.05), 19);
        assert_eq!(minimum_healthy(0.05), 19);
        assert_eq!(minimum_healthy(0.1), 9);
        assert_eq!(minimum_healthy(0.01), 99);
        assert_eq!(order_statistic(99, 0.5), 50);
    }

    #[test]
    fn too_few_and_bad_rates_are_errors() {
        let e = Calibration::from_healthy(Method::Mrdmd, &[1.0; 10], 0.05, "t").unwrap_err();
        assert_eq!(
            e,
            CalibrationError::TooFew {
                rate: 0.05,
                needed: 19,
                got: 10
            }
        );
        assert!(Calibration::from_healthy(Method::Mrdmd, &[1.0; 10], 0.0, "t").is_err());
        assert!(Calibration::from_healthy(Method::Mrdmd, &[1.0, f64::NAN], 0.5, "t").is_err());
    }

    #[test]
    fn threshold_converges_to_the_known_quantile_of_an_exponential() {
        // Exp(1): the (1 − α) quantile is −ln α
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for alpha in [0.01, 0.05, 0.2] {
            let healthy: Vec<f64> = (0..200_000).map(|_| rng.exponential()).collect();
            let cal = Calibration::from_healthy(Method::Fft, &healthy, alpha, "exp").unwrap();
            let q = -alpha.ln();
            // the order statistic's standard error is sqrt(α(1−α)/n)/f(q) = sqrt((1−α)/(α n))
            let se = ((1.0 - alpha) / (alpha * 200_000.0)).sqrt();
            assert!(
                (cal.threshold - q).abs() < 5.0 * se,
                "{alpha}: {} vs {q}",
                cal.threshold
            );
        }
    }

    #[test]
    fn false_alarm_rate_is_kept_on_fresh_healthy_draws() {
        // n = 19 healthy recordings, α = 5 %: k = 19 (the maximum); the
        // marginal false-alarm probability is exactly 1/20 = α; averaged
        // over many calibrations it must be ≈ 0.05 (binomial tolerance).
        let mut rng = Rng(42);
        let (mut alarms, mut trials) = (0usize, 0usize);
        for _ in 0..4000 {
            let healthy: Vec<f64> = (0..19).map(|_| rng.exponential()).collect();
            let cal = Calibration::from_healthy(Method::Mrdmd, &healthy, 0.05, "exp").unwrap();
            assert_eq!(cal.false_alarm_bound, 0.05);
            for _ in 0..25 {
                trials += 1;
                if cal.verdict(rng.exponential()) == Verdict::Damaged {
                    alarms += 1;
                }
            }
        }
        let rate = alarms as f64 / trials as f64;
        assert!((rate - 0.05).abs() < 0.006, "false-alarm rate {rate}");
    }

    #[test]
    fn the_channel_rule_keeps_its_false_alarm_rate_on_fresh_healthy_draws() {
        // k = 4 channels, α = 0.2: each channel at α/k = 0.05 from n = 19
        // healthy windows (k_c = 19, bound exactly 1/20), so the combined
        // bound is 4/20 = α. Three channels share a common factor (strongly
        // correlated), one is independent: the union bound holds for any
        // dependence, so the empirical rate must be at most α (binomial
        // tolerance), and with independent channels it would approach
        // 1 − 0.95⁴ = 0.185.
        let mut rng = Rng(7);
        let draw = |rng: &mut Rng| {
            let common = rng.exponential();
            [
                common + 0.3 * rng.exponential(),
                common + 0.3 * rng.exponential(),
                0.5 * common + rng.exponential(),
                rng.exponential(),
            ]
        };
        let (mut alarms, mut trials) = (0usize, 0usize);
        for _ in 0..3000 {
            let healthy: Vec<[f64; 4]> = (0..19).map(|_| draw(&mut rng)).collect();
            let per_channel = (0..4)
                .map(|c| {
                    (
                        format!("a{}", c + 1),
                        healthy.iter().map(|h| h[c]).collect(),
                        None,
                    )
                })
                .collect();
            let cal =
                ChannelCalibrations::from_healthy(Method::Mrdmd, per_channel, 0.2, "t").unwrap();
            assert!((cal.false_alarm_bound - 0.2).abs() < 1e-12);
            for c in &cal.channels {
                assert_eq!(c.calibration.order_statistic, 19);
                assert_eq!(c.calibration.false_alarm_rate, 0.05);
            }
            for _ in 0..20 {
                trials += 1;
                if cal.verdict(&draw(&mut rng)) == Verdict::Damaged {
                    alarms += 1;
                }
            }
        }
        let rate = alarms as f64 / trials as f64;
        let se = (0.2 * 0.8 / trials as f64).sqrt();
        assert!(rate <= 0.2 + 4.0 * se, "combined false-alarm rate {rate}");
        // the split is not vacuous: the union of four channels alarms far
        // more often than one channel at α/k would
        assert!(rate > 0.08, "combined false-alarm rate {rate}");
    }

    #[test]
    fn the_channel_rule_needs_k_over_alpha_windows_per_channel() {
        let few = vec![("a1".to_string(), vec![1.0; 40], None); 4];
        let e = ChannelCalibrations::from_healthy(Method::Mrdmd, few, 0.05, "t").unwrap_err();
        assert_eq!(
            e,
            CalibrationError::TooFew {
                rate: 0.0125,
                needed: 79,
                got: 40
            }
        );
    }

    #[test]
    fn verdict_is_strictly_above() {
        let cal = Calibration::from_healthy(Method::Tsa, &[1.0, 2.0, 3.0], 0.5, "t").unwrap();
        assert_eq!(cal.order_statistic, 2);
        assert_eq!(cal.threshold, 2.0);
        assert_eq!(cal.verdict(2.0), Verdict::Healthy);
        assert_eq!(cal.verdict(2.0001), Verdict::Damaged);
        assert_eq!(cal.verdict(f64::NAN), Verdict::Healthy);
    }
}
