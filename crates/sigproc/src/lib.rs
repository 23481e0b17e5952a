//! Signal processing for gearscope: the Hilbert transform, spectra,
//! time-synchronous averaging and empirical mode decomposition
//! (paper section 4.1, "Benchmark methods"; reference semantics in
//! `shared/BASELINES.md`).
//!
//! Every function validates its input (empty, NaN/Inf, out-of-range
//! parameters) and returns [`Error`] instead of panicking.
#![deny(missing_docs)]

pub mod emd;
pub mod error;
pub mod hilbert;
mod numeric;
pub mod order_tracking;
pub mod peaks;
pub mod spectrum;
pub mod spline;
pub mod stats;
pub mod tach;
pub mod tsa;

pub use emd::{emd, Decomposition, EmdConfig};
pub use error::Error;
pub use hilbert::{
    analytic_signal, hilbert_features, instantaneous_amplitude, instantaneous_frequency,
    instantaneous_phase, squared_amplitude, unwrap_phase, HilbertFeatures, HilbertTransform,
};
pub use order_tracking::{
    mesh_speed_track, pulse_angles, resample_to_angle, MeshSpeed, OrderTracked, ShaftAngle,
};
pub use peaks::{
    find_peaks, local_maxima, peak_prominences, peak_widths, Bound, FindPeaks, Peaks, Prominences,
    Widths,
};
pub use spectrum::{
    amplitude_spectrum, mark_harmonics, welch_psd, FrequencyUnit, Harmonic, Spectrum,
};
pub use stats::{crest_factor, kurtosis, mad, median, quantile, rms, skewness};
pub use tach::{pulses_with_hysteresis, speed_from_pulses, Speed};
pub use tsa::{difference_signal, tach_pulses, tsa, tsa_residual, Period, Tsa};
