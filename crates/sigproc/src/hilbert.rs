//! The analytic signal and the instantaneous amplitude, phase and frequency
//! (paper section 4.1, "Hilbert transform (HT)"; DESIGN.md section 2).
//!
//! The analytic signal is `z = x + i H[x]`, computed exactly the way
//! `scipy.signal.hilbert` does it: `X = FFT_n(x)` of the full length `n`
//! (no padding), `Z[k] = h[k] X[k]` with
//!
//! * even `n`: `h = [1, 2, …, 2, 1, 0, …, 0]` (bins `1..n/2-1` doubled,
//!   the Nyquist bin `n/2` kept once, negative frequencies zeroed),
//! * odd `n`: `h = [1, 2, …, 2, 0, …, 0]` (bins `1..=(n-1)/2` doubled),
//!
//! and `z = IFFT_n(Z)` (normalised by `1/n`). Then
//!
//! * instantaneous amplitude `a = |z|` ([`instantaneous_amplitude`]),
//! * instantaneous phase `θ = unwrap(arg z)` in radians, with
//!   `numpy.unwrap`'s exact rule ([`unwrap_phase`], [`instantaneous_phase`]),
//! * instantaneous frequency `f_i = (θ_{i+1} − θ_i) / (2π Δt)` in cycles per
//!   unit of `Δt` (length `n − 1`, [`instantaneous_frequency`]).
//!
//! # Conventions
//! Time step `Δt` (pass `1.0` for cycles per sample); phase in radians;
//! frequency in cycles per time unit (Hz when `Δt` is in seconds).
//! The forward FFT is realfft's real-to-complex transform; the inverse is
//! rustfft's complex transform of length `n`. Results agree with scipy to
//! rounding (relative ~1e-15, tested at 1e-12 in `tests/oracle/test_sigproc.py`).
use std::f64::consts::PI;
use std::sync::Arc;

use num_complex::Complex64;
use realfft::{RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

use crate::error::{check_dt, check_finite, Error};

/// A planned Hilbert transform of one length, reusable across signals
/// (planning is done once in [`HilbertTransform::new`]).
pub struct HilbertTransform {
    n: usize,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn Fft<f64>>,
}

impl std::fmt::Debug for HilbertTransform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HilbertTransform")
            .field("n", &self.n)
            .finish()
    }
}

impl HilbertTransform {
    /// Plans the transform for signals of length `n` (`n ≥ 1`).
    pub fn new(n: usize) -> Result<Self, Error> {
        if n == 0 {
            return Err(Error::Empty);
        }
        let forward = RealFftPlanner::<f64>::new().plan_fft_forward(n);
        let inverse = FftPlanner::<f64>::new().plan_fft_inverse(n);
        Ok(Self {
            n,
            forward,
            inverse,
        })
    }

    /// The planned length.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a plan has at least one sample.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The analytic signal of `x` (length must equal the planned length;
    /// values must be finite).
    pub fn process(&self, x: &[f64]) -> Result<Vec<Complex64>, Error> {
        check_finite(x)?;
        if x.len() != self.n {
            return Err(Error::InvalidParameter {
                name: "x",
                reason: format!(
                    "the signal has {} samples but the transform was planned for {}",
                    x.len(),
                    self.n
                ),
            });
        }
        let n = self.n;
        let mut input = x.to_vec();
        let mut half = self.forward.make_output_vec();
        self.forward
            .process(&mut input, &mut half)
            .map_err(|e| Error::InvalidParameter {
                name: "x",
                reason: e.to_string(),
            })?;
        // half holds bins 0..=n/2. Build the one-sided spectrum of length n.
        let mut z = vec![Complex64::new(0.0, 0.0); n];
        z[0] = half[0];
        if n % 2 == 0 {
            for k in 1..n / 2 {
                z[k] = half[k] * 2.0;
            }
            z[n / 2] = half[n / 2];
        } else {
            for k in 1..=(n - 1) / 2 {
                z[k] = half[k] * 2.0;
            }
        }
        self.inverse.process(&mut z);
        let scale = 1.0 / n as f64;
        for v in &mut z {
            *v *= scale;
        }
        Ok(z)
    }
}

/// The analytic signal `z = x + i H[x]` of `x` with `scipy.signal.hilbert`
/// semantics (see the module docs). Errors on an empty or non-finite input.
pub fn analytic_signal(x: &[f64]) -> Result<Vec<Complex64>, Error> {
    HilbertTransform::new(x.len())?.process(x)
}

/// Instantaneous amplitude (envelope) `a_i = |z_i|` (hypot, like numpy's `abs`).
pub fn instantaneous_amplitude(z: &[Complex64]) -> Vec<f64> {
    z.iter().map(|v| v.norm()).collect()
}

/// Squared instantaneous amplitude `a_i² = Re(z_i)² + Im(z_i)²`.
pub fn squared_amplitude(z: &[Complex64]) -> Vec<f64> {
    z.iter().map(|v| v.norm_sqr()).collect()
}

/// Unwrapped instantaneous phase `θ = unwrap(atan2(Im z, Re z))` in radians.
pub fn instantaneous_phase(z: &[Complex64]) -> Vec<f64> {
    let wrapped: Vec<f64> = z.iter().map(|v| v.im.atan2(v.re)).collect();
    unwrap_phase(&wrapped)
}

/// numpy's floating-point `mod` (`np.remainder`): `fmod`, then shifted by the
/// divisor when the signs differ, so the result has the sign of `b`.
fn np_mod(a: f64, b: f64) -> f64 {
    let m = a % b;
    if m != 0.0 {
        if (b < 0.0) != (m < 0.0) {
            m + b
        } else {
            m
        }
    } else {
        0.0f64.copysign(b)
    }
}

/// `numpy.unwrap(p)` with the default `discont = π`, `period = 2π`, exactly:
/// `dd = diff p`, `m = mod(dd + π, 2π) − π`, `m = π` where `m = −π` and
/// `dd > 0`, correction `c = m − dd` set to 0 where `|dd| < π`, and
/// `θ_i = p_i + Σ_{j<i} c_j` (sequential cumulative sum).
pub fn unwrap_phase(p: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(p.len());
    if p.is_empty() {
        return out;
    }
    let period = 2.0 * PI;
    let high = period / 2.0;
    let low = -high;
    out.push(p[0]);
    let mut cum = 0.0;
    for i in 1..p.len() {
        let dd = p[i] - p[i - 1];
        let mut ddmod = np_mod(dd - low, period) + low;
        if ddmod == low && dd > 0.0 {
            ddmod = high;
        }
        let mut corr = ddmod - dd;
        if dd.abs() < high {
            corr = 0.0;
        }
        cum += corr;
        out.push(p[i] + cum);
    }
    out
}

/// Instantaneous frequency `f_i = (θ_{i+1} − θ_i) / (2π Δt)`, `i = 0..n−2`
/// (length `n − 1`; PyEMD instead repeats the last value to keep length `n`).
/// `dt` must be finite and positive.
pub fn instantaneous_frequency(phase: &[f64], dt: f64) -> Result<Vec<f64>, Error> {
    check_dt(dt)?;
    let denom = 2.0 * PI * dt;
    Ok(phase.windows(2).map(|w| (w[1] - w[0]) / denom).collect())
}

/// Amplitude, unwrapped phase and frequency of one signal's analytic signal.
#[derive(Debug, Clone, PartialEq)]
pub struct HilbertFeatures {
    /// `|z|`, length `n`.
    pub amplitude: Vec<f64>,
    /// `unwrap(arg z)` in radians, length `n`.
    pub phase: Vec<f64>,
    /// `diff(phase)/(2π Δt)`, length `n − 1`.
    pub frequency: Vec<f64>,
}

impl HilbertFeatures {
    /// Features of an analytic signal `z` with time step `dt`.
    pub fn from_analytic(z: &[Complex64], dt: f64) -> Result<Self, Error> {
        let phase = instantaneous_phase(z);
        let frequency = instantaneous_frequency(&phase, dt)?;
        Ok(Self {
            amplitude: instantaneous_amplitude(z),
            phase,
            frequency,
        })
    }
}

/// Amplitude, phase and frequency of `x` (time step `dt`) in one call.
pub fn hilbert_features(x: &[f64], dt: f64) -> Result<HilbertFeatures, Error> {
    check_dt(dt)?;
    HilbertFeatures::from_analytic(&analytic_signal(x)?, dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Naive O(n²) DFT version of scipy's algorithm, the in-crate reference.
    fn naive_analytic(x: &[f64]) -> Vec<Complex64> {
        let n = x.len();
        let xf: Vec<Complex64> = (0..n)
            .map(|k| {
                x.iter()
                    .enumerate()
                    .map(|(j, &v)| {
                        Complex64::from_polar(v, -2.0 * PI * (j * k % n) as f64 / n as f64)
                    })
                    .sum()
            })
            .collect();
        let h: Vec<f64> = (0..n)
            .map(|k| {
                if k == 0 || (n % 2 == 0 && k == n / 2) {
                    1.0
                } else if k < n.div_ceil(2) {
                    2.0
                } else {
                    0.0
                }
            })
            .collect();
        (0..n)
            .map(|j| {
                (0..n)
                    .map(|k| {
                        xf[k]
                            * h[k]
                            * Complex64::from_polar(1.0, 2.0 * PI * (j * k % n) as f64 / n as f64)
                    })
                    .sum::<Complex64>()
                    / n as f64
            })
            .collect()
    }

    #[test]
    fn matches_naive_dft_on_odd_and_even_lengths() {
        for n in [1usize, 2, 3, 4, 5, 8, 17, 64, 99] {
            let x: Vec<f64> = (0..n)
                .map(|i| ((i * 7919 % 113) as f64 / 113.0 - 0.5) + (i as f64 * 0.3).sin())
                .collect();
            let fast = analytic_signal(&x).unwrap();
            let slow = naive_analytic(&x);
            let scale = slow
                .iter()
                .map(|v| v.norm())
                .fold(0.0, f64::max)
                .max(1e-300);
            for (a, b) in fast.iter().zip(&slow) {
                assert!((a - b).norm() / scale < 1e-12, "n={n}: {a} vs {b}");
            }
            // The real part is the signal itself.
            for (a, &v) in fast.iter().zip(&x) {
                assert!((a.re - v).abs() < 1e-12 * scale.max(1.0));
            }
        }
    }

    #[test]
    fn short_lengths_have_zero_imaginary_part() {
        // n = 1: h = [1]; n = 2: h = [1, 1]: z = x exactly (up to rounding).
        let z = analytic_signal(&[3.5]).unwrap();
        assert!((z[0] - Complex64::new(3.5, 0.0)).norm() < 1e-15);
        let z = analytic_signal(&[1.0, -2.0]).unwrap();
        assert!((z[0] - Complex64::new(1.0, 0.0)).norm() < 1e-15);
        assert!((z[1] - Complex64::new(-2.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn pure_sine_whole_periods_has_unit_amplitude_and_linear_phase() {
        // cos(2π f i) with an integer number of periods in the window is a
        // single FFT bin, so z = exp(i 2π f i) exactly: |z| = 1 everywhere,
        // phase 2π f i − π/2 for sin, frequency f.
        let n = 1000;
        let cycles = 25.0;
        let f = cycles / n as f64;
        let x: Vec<f64> = (0..n).map(|i| (2.0 * PI * f * i as f64).sin()).collect();
        let feat = hilbert_features(&x, 1.0).unwrap();
        for a in &feat.amplitude {
            assert!((a - 1.0).abs() < 1e-12, "amplitude {a}");
        }
        for (i, p) in feat.phase.iter().enumerate() {
            let expected = 2.0 * PI * f * i as f64 - PI / 2.0;
            assert!(
                (p - expected).abs() < 1e-9,
                "phase at {i}: {p} vs {expected}"
            );
        }
        assert_eq!(feat.frequency.len(), n - 1);
        for fr in &feat.frequency {
            assert!((fr - f).abs() < 1e-10);
        }
        // Frequency in Hz with dt = 0.01 s.
        let fr = instantaneous_frequency(&feat.phase, 0.01).unwrap();
        assert!((fr[10] - f / 0.01).abs() < 1e-8);
    }

    #[test]
    fn non_whole_periods_amplitude_is_one_away_from_edges() {
        let n = 2000;
        let f = 0.0123;
        let x: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * f * i as f64 + 0.3).cos())
            .collect();
        let a = hilbert_features(&x, 1.0).unwrap().amplitude;
        for v in &a[300..n - 300] {
            assert!((v - 1.0).abs() < 0.02, "{v}");
        }
    }

    #[test]
    fn unwrap_matches_numpy_rules() {
        // Jumps of exactly ±π stay (|dd| < π is false but mod gives π or −π
        // with the sign of dd, so the correction is 0).
        assert_eq!(unwrap_phase(&[0.0, PI]), vec![0.0, PI]);
        assert_eq!(unwrap_phase(&[0.0, -PI]), vec![0.0, -PI]);
        // A jump of 3π/2 becomes −π/2.
        let u = unwrap_phase(&[0.0, 1.5 * PI]);
        assert!((u[1] + 0.5 * PI).abs() < 1e-15);
        // Wrapped ramp recovers the ramp.
        let ramp: Vec<f64> = (0..100).map(|i| i as f64 * 0.9).collect();
        let wrapped: Vec<f64> = ramp.iter().map(|v| (v.sin()).atan2(v.cos())).collect();
        for (a, b) in unwrap_phase(&wrapped).iter().zip(&ramp) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!(unwrap_phase(&[]).is_empty());
        assert_eq!(np_mod(-1.0, 3.0), 2.0);
        assert_eq!(np_mod(1.0, -3.0), -2.0);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert_eq!(analytic_signal(&[]), Err(Error::Empty));
        assert!(matches!(
            analytic_signal(&[1.0, f64::NAN]),
            Err(Error::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            analytic_signal(&[f64::INFINITY]),
            Err(Error::NonFinite { index: 0, .. })
        ));
        assert!(instantaneous_frequency(&[0.0, 1.0], 0.0).is_err());
        assert!(instantaneous_frequency(&[0.0, 1.0], f64::NAN).is_err());
        let plan = HilbertTransform::new(4).unwrap();
        assert!(plan.process(&[1.0, 2.0]).is_err());
        assert!(HilbertTransform::new(0).is_err());
    }
}
