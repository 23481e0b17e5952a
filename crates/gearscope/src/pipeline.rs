//! The mrDMD residual damage-detection pipeline (paper Algorithm 2, §3.3).
//!
//! 1. Embed the scalar signal `y_0 … y_{n−1}` in time-delay snapshots
//!    `ỹ_i = [y_i … y_{i+d}]` (`n − d` of them, length `d + 1`).
//! 2. Run the mrDMD (PyDMD semantics, DESIGN.md §2) on the snapshots and
//!    reconstruct the slow modes `ŷ_i`.
//! 3. The residual `r_i = ỹ_i − ŷ_i` (real part) holds the fast structures
//!    where a cracked tooth shows; its analytic signal `z = r + i H[r]`
//!    (`scipy.signal.hilbert` semantics) gives the instantaneous amplitude
//!    `|z|`, its square, the unwrapped phase and the instantaneous frequency
//!    `diff(phase) / (2π Δt)`.
//!
//! # Conventions
//! `r_i` covers samples `i … i + d` of the input; the paper studies `r_0`.
//! The default delay keeps the paper's fraction of the signal,
//! `d = round(n · 32000 / 40201)` (DESIGN.md §3), which is 32000 at paper scale.

use std::time::{Duration, Instant};

use mrdmd::{Decomposition, DmdOptions, ModeKind, MrdmdOptions, Rank, Request, TimeDelayMrdmd};

/// Errors of the pipeline.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// From the mrDMD.
    #[error(transparent)]
    Mrdmd(#[from] mrdmd::Error),
    /// From the Hilbert transform.
    #[error(transparent)]
    Signal(#[from] sigproc::Error),
    /// A parameter that makes no sense.
    #[error("{0}")]
    Invalid(String),
}

/// The paper's delay (32000) over the paper's signal length (40201).
pub const PAPER_DELAY_FRACTION: f64 = 32000.0 / 40201.0;

/// The default delay for a signal of `n` samples: the paper's fraction.
pub fn default_delay(n: usize) -> usize {
    ((n as f64) * PAPER_DELAY_FRACTION).round() as usize
}

/// Parameters of [`detect`]. The defaults are the paper's.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectOptions {
    /// Delay `d`; `None` uses [`default_delay`].
    pub delay: Option<usize>,
    /// Deepest mrDMD level (paper: 11).
    pub max_level: usize,
    /// Slow-mode threshold in cycles per bin (paper: 1).
    pub max_cycles: f64,
    /// SVD rank rule of every DMD (paper: optimal hard threshold).
    pub rank: Rank,
    /// Projected (PyDMD default) or exact modes.
    pub modes: ModeKind,
    /// Which residual `r_i` to analyse (paper: 0).
    pub snapshot: usize,
    /// Sampling interval of the signal, for the instantaneous frequency.
    pub dt: f64,
    /// Also compute the per-level components `p_i^l`.
    pub components: bool,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            delay: None,
            max_level: 11,
            max_cycles: 1.0,
            rank: Rank::OptimalHardThreshold,
            modes: ModeKind::Projected,
            snapshot: 0,
            dt: 1.0,
            components: false,
        }
    }
}

impl DetectOptions {
    /// The mrDMD options these parameters imply.
    pub fn mrdmd(&self) -> MrdmdOptions {
        MrdmdOptions {
            dmd: DmdOptions {
                rank: self.rank,
                modes: self.modes,
            },
            max_level: self.max_level,
            max_cycles: self.max_cycles,
        }
    }
}

/// The outcome of [`detect`].
#[derive(Debug, Clone)]
pub struct Detection {
    /// The delay that was used.
    pub delay: usize,
    /// The analysed snapshot `i`.
    pub snapshot: usize,
    /// The residual `r_i` (length `d + 1`).
    pub residual: Vec<f64>,
    /// Instantaneous amplitude `|H(r_i)|`.
    pub amplitude: Vec<f64>,
    /// Squared instantaneous amplitude.
    pub squared_amplitude: Vec<f64>,
    /// Unwrapped instantaneous phase (rad).
    pub phase: Vec<f64>,
    /// Instantaneous frequency (cycles per unit of `dt`; length `d`).
    pub frequency: Vec<f64>,
    /// The mrDMD result (per-level bins, components when requested).
    pub decomposition: Decomposition,
    /// Wall time of the mrDMD.
    pub mrdmd_time: Duration,
    /// Wall time of the Hilbert analysis.
    pub hilbert_time: Duration,
}

/// Runs Algorithm 2 on `signal` with `engine`.
pub fn detect(
    signal: &[f64],
    options: &DetectOptions,
    engine: &dyn TimeDelayMrdmd,
) -> Result<Detection, Error> {
    if !(options.dt > 0.0 && options.dt.is_finite()) {
        return Err(Error::Invalid(format!(
            "the sampling interval must be a positive number, got {}",
            options.dt
        )));
    }
    let delay = options.delay.unwrap_or_else(|| default_delay(signal.len()));
    let request = Request {
        snapshots: vec![options.snapshot],
        all_bins: false,
        components: options.components,
        modes: false,
    };
    let t0 = Instant::now();
    let decomposition = engine.decompose(signal, delay, &options.mrdmd(), &request)?;
    let mrdmd_time = t0.elapsed();
    let residual = decomposition
        .residual(options.snapshot)
        .ok_or_else(|| Error::Invalid("the engine returned no residual".into()))?
        .to_vec();
    let t1 = Instant::now();
    let z = sigproc::analytic_signal(&residual)?;
    let amplitude = sigproc::instantaneous_amplitude(&z);
    let squared_amplitude = sigproc::squared_amplitude(&z);
    let phase = sigproc::instantaneous_phase(&z);
    let frequency = sigproc::instantaneous_frequency(&phase, options.dt)?;
    let hilbert_time = t1.elapsed();
    Ok(Detection {
        delay,
        snapshot: options.snapshot,
        residual,
        amplitude,
        squared_amplitude,
        phase,
        frequency,
        decomposition,
        mrdmd_time,
        hilbert_time,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use mrdmd::DenseEngine;

    #[test]
    fn default_delay_is_the_papers() {
        assert_eq!(default_delay(40201), 32000);
        assert_eq!(default_delay(3000), 2388);
    }

    #[test]
    fn residual_of_a_pure_slow_tone_is_small_and_impulses_survive() {
        // one slow tone plus two short impulses: the tone is removed, the
        // impulses stay in r_0 and dominate its envelope
        let n = 1200;
        let mut y: Vec<f64> = (0..n)
            .map(|k| (2.0 * std::f64::consts::PI * k as f64 / 400.0).sin())
            .collect();
        for c in [300usize, 700] {
            for k in 0..5 {
                y[c + k] += 0.5 * (k as f64 * 1.3).cos();
            }
        }
        let opts = DetectOptions {
            delay: Some(900),
            max_level: 4,
            ..Default::default()
        };
        let det = detect(&y, &opts, &DenseEngine).unwrap();
        assert_eq!(det.residual.len(), 901);
        assert_eq!(det.frequency.len(), 900);
        let peak = det
            .amplitude
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert!(
            (295..=310).contains(&peak) || (695..=710).contains(&peak),
            "peak at {peak}"
        );
    }

    #[test]
    fn bad_parameters_are_errors() {
        let y = vec![1.0; 100];
        let e = detect(
            &y,
            &DetectOptions {
                delay: Some(99),
                ..Default::default()
            },
            &DenseEngine,
        )
        .unwrap_err();
        assert!(e.to_string().contains("delay 99"), "{e}");
        let e = detect(
            &y,
            &DetectOptions {
                dt: 0.0,
                ..Default::default()
            },
            &DenseEngine,
        )
        .unwrap_err();
        assert!(e.to_string().contains("sampling interval"), "{e}");
    }
}
