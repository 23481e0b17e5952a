//! Automated, calibrated damage detection (the paper's section 4.1
//! 'Automation', which the paper leaves out of scope).
//!
//! Every method — the mrDMD residual and the three classical baselines —
//! turns its output into an [`Indicator`]: one scalar damage index (larger
//! means more damage-like), the events it found, and where it locates the
//! fault on the monitored gear. A [`calibrate::Calibration`] sets the index
//! threshold from healthy recordings for a stated false-alarm rate; the
//! verdict is `damaged` when the index exceeds it.
//!
//! - [`mrdmd_index`]: events and damage index of the mrDMD residual envelope;
//! - [`baselines`]: the indicators of the FFT, TSA and EMD literature;
//! - [`calibrate`]: thresholds from healthy indices, verdicts;
//! - [`configuration`]: what a calibration is valid for;
//! - [`roc`]: ROC curves and their area.

pub mod baselines;
pub mod builtin;
pub mod calibrate;
pub mod configuration;
pub mod mrdmd_index;
pub mod roc;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The four methods compared (paper section 4.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// mrDMD residual envelope (paper Algorithm 2).
    Mrdmd,
    /// Amplitude spectrum: mesh-harmonic sidebands.
    Fft,
    /// Time-synchronous average: residual-signal kurtosis.
    Tsa,
    /// Empirical mode decomposition: IMF-1 envelope kurtosis.
    Emd,
}

impl Method {
    /// All methods, in report order.
    pub const ALL: [Method; 4] = [Method::Mrdmd, Method::Fft, Method::Tsa, Method::Emd];

    /// Lower-case name (`mrdmd`, `fft`, `tsa`, `emd`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Mrdmd => "mrdmd",
            Method::Fft => "fft",
            Method::Tsa => "tsa",
            Method::Emd => "emd",
        }
    }
}

/// What is known about the monitored (damaged) gear's rotation over the
/// analysed signal. Sample indices are those of the signal given to the
/// indicator.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GearContext {
    /// Cumulative angle of the gear in degrees at every sample (the
    /// simulator's `angle_deg` column), when known.
    pub angle_deg: Option<Vec<f64>>,
    /// Samples per revolution of the gear (from the rotation rate or a
    /// tachometer), when known. With `angle_deg` given it follows from it.
    pub samples_per_rev: Option<f64>,
    /// Number of teeth of the gear (the mesh period is
    /// `samples_per_rev / teeth`).
    pub teeth: Option<usize>,
    /// Sampling interval (time units per sample) for event times.
    pub dt: Option<f64>,
}

impl GearContext {
    /// The simulator's gear sampled every `step` output samples (1 = the
    /// simulator's own Δt = 0.015): 16 teeth, mesh frequency 0.5 rad per unit.
    pub fn simulator(step: usize, angle_deg: Option<Vec<f64>>) -> Self {
        let dt = gearsim::model::OUTPUT_STEP * step as f64;
        let rev_time = 2.0 * std::f64::consts::PI * gearsim::model::TEETH as f64
            / gearsim::model::MESH_FREQUENCY;
        GearContext {
            angle_deg,
            samples_per_rev: Some(rev_time / dt),
            teeth: Some(gearsim::model::TEETH as usize),
            dt: Some(dt),
        }
    }

    /// Samples per revolution: given, or from the angle column's mean rate.
    pub fn samples_per_rev(&self) -> Option<f64> {
        if let Some(s) = self.samples_per_rev {
            return Some(s);
        }
        let a = self.angle_deg.as_ref()?;
        if a.len() < 2 {
            return None;
        }
        let rate = (a[a.len() - 1] - a[0]) / (a.len() - 1) as f64;
        (rate.abs() > 0.0).then(|| 360.0 / rate.abs())
    }

    /// Mesh period in samples, when teeth and revolution are known.
    pub fn mesh_period_samples(&self) -> Option<f64> {
        Some(self.samples_per_rev()? / self.teeth? as f64)
    }

    /// Angle (degrees, cumulative) of the gear at sample `k` (fractional
    /// positions interpolate linearly); from the angle column, or from the
    /// revolution length counting from 0° at sample 0.
    pub fn angle_at(&self, k: f64) -> Option<f64> {
        if let Some(a) = &self.angle_deg {
            if a.is_empty() || !k.is_finite() || k < 0.0 {
                return None;
            }
            let i = k.floor() as usize;
            if i + 1 >= a.len() {
                return (i < a.len()).then(|| a[i]);
            }
            let f = k - i as f64;
            return Some(a[i] + f * (a[i + 1] - a[i]));
        }
        Some(k * 360.0 / self.samples_per_rev?)
    }
}

/// One event: a local maximum of a method's envelope that passes its
/// prominence and width criteria.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Sample index in the analysed signal.
    pub sample: usize,
    /// Time (`sample · dt`) when the sampling interval is known.
    pub time: Option<f64>,
    /// Cumulative angle of the gear in degrees when known.
    pub angle_deg: Option<f64>,
    /// Envelope value at the peak.
    pub amplitude: f64,
    /// Strength: the peak's prominence over the envelope's robust noise
    /// level (median absolute deviation).
    pub strength: f64,
}

/// A method's damage indicator for one signal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Indicator {
    /// Which method.
    pub method: Method,
    /// The scalar damage index (larger = more damage-like); compared with a
    /// calibrated threshold.
    pub damage_index: f64,
    /// Angle of the located fault on the gear, degrees in `[0, 360)`, when
    /// the method locates one.
    pub location_deg: Option<f64>,
    /// Events (may be empty: the spectrum has none).
    pub events: Vec<Event>,
    /// Named secondary statistics (kurtosis, crest factor, ...), for the
    /// report.
    pub features: BTreeMap<String, f64>,
}
