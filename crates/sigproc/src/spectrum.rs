//! Spectra: the one-sided amplitude spectrum, Welch's PSD, frequency axes and
//! mesh-harmonic marking (paper section 4.1, "Fast Fourier transform").
//!
//! # Conventions
//! * [`amplitude_spectrum`]: `A_k = 2|X_k|/n` for `0 < k < n/2`, and
//!   `A_0 = |X_0|/n`, `A_{n/2} = |X_{n/2}|/n` (even `n`) *not* doubled, with
//!   `X = rfft(x)` (no window, no detrending), so a sinusoid `a cos(2π f i)`
//!   on a bin has amplitude `a` and a constant `c` has `A_0 = |c|`.
//! * [`welch_psd`]: `scipy.signal.welch` defaults — periodic Hann window,
//!   `noverlap = nperseg/2`, `nfft = nperseg`, each segment's mean removed
//!   (`detrend='constant'`), density scaling `|FFT(w·x)|² / (fs Σ w²)`, one
//!   side doubled except DC and Nyquist, mean over segments
//!   `floor((n − noverlap)/(nperseg − noverlap))`. Units: signal² per Hz
//!   (per cycle/sample when `fs = 1`).
//! * Frequencies of bin `k`: `k/n` cycles per sample ([`FrequencyUnit`]
//!   converts to Hz with `fs`, or to orders of a mesh frequency).
use num_complex::Complex64;
use realfft::RealFftPlanner;

use crate::error::{check_finite, Error};

/// Unit of a frequency axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrequencyUnit {
    /// Cycles per sample (bin `k` of an `n`-point FFT at `k/n`).
    CyclesPerSample,
    /// Hertz for a sampling frequency `fs` (Hz): `f = fs · k/n`.
    Hertz(f64),
    /// Orders of a mesh frequency given in cycles per sample: `f / f_mesh`.
    MeshOrders(f64),
}

impl FrequencyUnit {
    /// Converts a frequency in cycles per sample to this unit.
    pub fn convert(&self, cycles_per_sample: f64) -> f64 {
        match *self {
            FrequencyUnit::CyclesPerSample => cycles_per_sample,
            FrequencyUnit::Hertz(fs) => cycles_per_sample * fs,
            FrequencyUnit::MeshOrders(fm) => cycles_per_sample / fm,
        }
    }

    fn validate(&self) -> Result<(), Error> {
        let (name, v) = match *self {
            FrequencyUnit::CyclesPerSample => return Ok(()),
            FrequencyUnit::Hertz(fs) => ("fs", fs),
            FrequencyUnit::MeshOrders(fm) => ("mesh_frequency", fm),
        };
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(Error::InvalidParameter {
                name,
                reason: format!("must be finite and positive, got {v}"),
            })
        }
    }
}

/// A one-sided spectrum on bins `0..=nfft/2`.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// Bin frequencies in cycles per sample.
    pub frequency: Vec<f64>,
    /// Amplitude (for [`amplitude_spectrum`]) or PSD (for [`welch_psd`]).
    pub value: Vec<f64>,
}

impl Spectrum {
    /// The frequency axis in `unit`.
    pub fn axis(&self, unit: FrequencyUnit) -> Result<Vec<f64>, Error> {
        unit.validate()?;
        Ok(self.frequency.iter().map(|&f| unit.convert(f)).collect())
    }

    /// Bin spacing in cycles per sample.
    pub fn resolution(&self) -> f64 {
        if self.frequency.len() > 1 {
            self.frequency[1] - self.frequency[0]
        } else {
            0.0
        }
    }
}

fn rfft(x: &[f64]) -> Result<Vec<Complex64>, Error> {
    let plan = RealFftPlanner::<f64>::new().plan_fft_forward(x.len());
    let mut buf = x.to_vec();
    let mut out = plan.make_output_vec();
    plan.process(&mut buf, &mut out)
        .map_err(|e| Error::InvalidParameter {
            name: "x",
            reason: e.to_string(),
        })?;
    Ok(out)
}

/// One-sided amplitude spectrum `A_k` of `x` (module docs).
pub fn amplitude_spectrum(x: &[f64]) -> Result<Spectrum, Error> {
    check_finite(x)?;
    let n = x.len();
    let spec = rfft(x)?;
    let nf = n as f64;
    let value = spec
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let a = c.norm() / nf;
            if k == 0 || (n % 2 == 0 && k == n / 2) {
                a
            } else {
                2.0 * a
            }
        })
        .collect();
    let frequency = (0..spec.len()).map(|k| k as f64 / nf).collect();
    Ok(Spectrum { frequency, value })
}

/// Welch's power spectral density with `scipy.signal.welch(x, fs, nperseg=…)`
/// defaults (module docs). `nperseg` larger than the signal is lowered to its
/// length, as scipy does. Frequencies are returned in cycles per sample;
/// the density is per unit of `fs` (pass `fs = 1` for per cycle/sample).
pub fn welch_psd(x: &[f64], nperseg: usize, fs: f64) -> Result<Spectrum, Error> {
    check_finite(x)?;
    FrequencyUnit::Hertz(fs).validate()?;
    if nperseg == 0 {
        return Err(Error::InvalidParameter {
            name: "nperseg",
            reason: "the segment length must be at least 1".to_string(),
        });
    }
    let nperseg = nperseg.min(x.len());
    let noverlap = nperseg / 2;
    let step = nperseg - noverlap;
    let nseg = (x.len() - noverlap) / step;
    // Periodic Hann window: 0.5 − 0.5 cos(2π j / nperseg).
    let win: Vec<f64> = (0..nperseg)
        .map(|j| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * j as f64 / nperseg as f64).cos())
        .collect();
    let scale = 1.0 / (fs * win.iter().map(|w| w * w).sum::<f64>());
    let plan = RealFftPlanner::<f64>::new().plan_fft_forward(nperseg);
    let nbins = nperseg / 2 + 1;
    let mut acc = vec![0.0; nbins];
    let mut buf = vec![0.0; nperseg];
    let mut out = plan.make_output_vec();
    for s in 0..nseg {
        let seg = &x[s * step..s * step + nperseg];
        let mean = seg.iter().sum::<f64>() / nperseg as f64;
        for ((b, &v), &w) in buf.iter_mut().zip(seg).zip(&win) {
            *b = (v - mean) * w;
        }
        plan.process(&mut buf, &mut out)
            .map_err(|e| Error::InvalidParameter {
                name: "x",
                reason: e.to_string(),
            })?;
        for (a, c) in acc.iter_mut().zip(&out) {
            *a += c.norm_sqr() * scale;
        }
    }
    let value = acc
        .iter()
        .enumerate()
        .map(|(k, &a)| {
            let v = a / nseg as f64;
            if k == 0 || (nperseg % 2 == 0 && k == nperseg / 2) {
                v
            } else {
                2.0 * v
            }
        })
        .collect();
    let frequency = (0..nbins).map(|k| k as f64 / nperseg as f64).collect();
    Ok(Spectrum { frequency, value })
}

/// One located harmonic of the mesh frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Harmonic {
    /// Harmonic number `h` (1 = the mesh frequency itself).
    pub order: usize,
    /// `h · f_mesh` in cycles per sample.
    pub expected: f64,
    /// Bin of the located peak.
    pub bin: usize,
    /// Frequency of that bin in cycles per sample.
    pub frequency: f64,
    /// Spectrum value at that bin.
    pub value: f64,
}

/// Marks the mesh frequency `f_mesh` (cycles per sample) and its harmonics
/// `h = 1..=count` on a spectrum: for each, the bin nearest to `h f_mesh`,
/// then the largest value within `±search` bins of it (`search = 0`: the
/// nearest bin). Harmonics above the last bin are left out.
pub fn mark_harmonics(
    spectrum: &Spectrum,
    mesh_frequency: f64,
    count: usize,
    search: usize,
) -> Result<Vec<Harmonic>, Error> {
    FrequencyUnit::MeshOrders(mesh_frequency).validate()?;
    let df = spectrum.resolution();
    if df.is_nan() || df <= 0.0 {
        return Err(Error::TooShort {
            len: spectrum.frequency.len(),
            needed: 2,
            what: "marking harmonics on a spectrum",
        });
    }
    let last = spectrum.value.len() - 1;
    let mut out = Vec::new();
    for h in 1..=count {
        let expected = h as f64 * mesh_frequency;
        let nearest = (expected / df).round();
        if nearest > last as f64 {
            break;
        }
        let nearest = nearest as usize;
        let lo = nearest.saturating_sub(search);
        let hi = (nearest + search).min(last);
        let mut bin = nearest;
        for k in lo..=hi {
            if spectrum.value[k] > spectrum.value[bin] {
                bin = k;
            }
        }
        out.push(Harmonic {
            order: h,
            expected,
            bin,
            frequency: spectrum.frequency[bin],
            value: spectrum.value[bin],
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn on_bin_sinusoids_have_their_amplitude() {
        for n in [64usize, 65] {
            let x: Vec<f64> = (0..n)
                .map(|i| {
                    let t = i as f64;
                    3.0 + 2.0 * (2.0 * PI * 5.0 * t / n as f64).cos()
                        + 0.5 * (2.0 * PI * 11.0 * t / n as f64 + 0.3).sin()
                })
                .collect();
            let s = amplitude_spectrum(&x).unwrap();
            assert_eq!(s.value.len(), n / 2 + 1);
            assert!((s.value[0] - 3.0).abs() < 1e-12);
            assert!((s.value[5] - 2.0).abs() < 1e-12);
            assert!((s.value[11] - 0.5).abs() < 1e-12);
            assert!((s.frequency[5] - 5.0 / n as f64).abs() < 1e-15);
        }
        // Nyquist: (-1)^i has amplitude 1, not 2.
        let x: Vec<f64> = (0..16)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let s = amplitude_spectrum(&x).unwrap();
        assert!((s.value[8] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn welch_integrates_to_the_variance() {
        // Parseval for the density: Σ PSD · Δf ≈ variance of a white signal.
        let n = 1 << 14;
        let mut state = 7u64;
        let x: Vec<f64> = (0..n)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 12f64.sqrt()
            })
            .collect();
        let p = welch_psd(&x, 256, 1.0).unwrap();
        let total: f64 = p.value.iter().sum::<f64>() * p.resolution();
        assert!((total - 1.0).abs() < 0.05, "{total}");
        let hz = welch_psd(&x, 256, 100.0).unwrap();
        assert!((hz.value[10] * 100.0 - p.value[10]).abs() < 1e-12 * p.value[10].abs().max(1.0));
        assert_eq!(hz.axis(FrequencyUnit::Hertz(100.0)).unwrap()[128], 50.0);
    }

    #[test]
    fn marks_mesh_harmonics() {
        // Mesh period 837.758 samples (the simulator's), 3 harmonics, on a
        // 40201-sample signal: bins are 1/40201 apart, the nearest bin to
        // h·f_mesh is within half a bin, and the peak within ±2 bins.
        let n = 40201;
        let fm = 0.015 / (4.0 * PI);
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64;
                (1..=3)
                    .map(|h| (2.0 * PI * h as f64 * fm * t).sin() / h as f64)
                    .sum::<f64>()
            })
            .collect();
        let s = amplitude_spectrum(&x).unwrap();
        let marks = mark_harmonics(&s, fm, 3, 2).unwrap();
        assert_eq!(marks.len(), 3);
        for m in &marks {
            assert!((m.frequency - m.expected).abs() <= s.resolution(), "{m:?}");
            // Off-bin leakage: the peak keeps > 60% of the amplitude 1/h.
            assert!(m.value > 0.6 / m.order as f64, "{m:?}");
        }
        let orders = s.axis(FrequencyUnit::MeshOrders(fm)).unwrap();
        assert!((orders[marks[1].bin] - 2.0).abs() < 0.03);
        // Harmonics beyond Nyquist are left out.
        assert_eq!(mark_harmonics(&s, 0.3, 5, 0).unwrap().len(), 1);
    }

    #[test]
    fn bad_input() {
        assert_eq!(amplitude_spectrum(&[]), Err(Error::Empty));
        assert!(matches!(
            amplitude_spectrum(&[1.0, f64::INFINITY]),
            Err(Error::NonFinite { index: 1, .. })
        ));
        assert!(welch_psd(&[1.0; 10], 0, 1.0).is_err());
        assert!(welch_psd(&[1.0; 10], 4, -1.0).is_err());
        let s = amplitude_spectrum(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert!(mark_harmonics(&s, 0.0, 3, 1).is_err());
        assert!(s.axis(FrequencyUnit::Hertz(f64::NAN)).is_err());
    }
}
