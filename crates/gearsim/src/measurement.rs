//! What a test rig's instruments add to the simulated gear: a tachometer
//! channel, the structural transfer path from the mesh to the accelerometer
//! (one resonance of the case) and measurement noise (docs/simulator.md,
//! "Measurement chain"). None of it is in the paper; all of it is seeded and
//! deterministic.
//!
//! - **Tachometer** ([`tachometer`]): a TTL-like 0/5 V square wave with `N`
//!   pulses per revolution of a shaft turning `R` times per revolution of the
//!   damaged gear. With `u = frac(N R θ / 360°)` (θ the damaged gear's
//!   angle) the level is 5 V for `u ∈ [0, ½)` and 0 V otherwise, with
//!   linear edges of width `w = 0.01` (in `u`) centred on `u = 0` and
//!   `u = ½`, so the rising edge crosses 2.5 V exactly where the shaft angle
//!   is a multiple of `360°/N` (and the damaged gear's angle a multiple of
//!   `360°/(N R)`).
//! - **Transfer path** ([`Resonance`]): the 2nd-order band-pass
//!   `H(s) = 2ζω_r s / (s² + 2ζω_r s + ω_r²)` (unit gain at `ω_r`),
//!   discretised by the bilinear transform with frequency prewarping (the
//!   "constant 0 dB peak gain" band-pass of R. Bristow-Johnson's Audio EQ
//!   Cookbook): `w₀ = ω_r Δt`, `α = sin(w₀) ζ`,
//!   `y_k = (α x_k − α x_{k−2} + 2cos(w₀) y_{k−1} − (1 − α) y_{k−2}) / (1 + α)`.
//!   The resonance is fixed in time (a property of the case), not in the
//!   gear's orders.
//! - **Noise** ([`add_noise`]): white Gaussian noise of standard deviation
//!   `rms(x) · 10^(−SNR/20)` from `ChaCha20Rng::seed_from_u64(seed)`.
use crate::error::GearsimError;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::StandardNormal;

/// Edge width of the tachometer's square wave, as a fraction of a pulse period.
pub const TACH_EDGE: f64 = 0.01;
/// High level of the tachometer (V).
pub const TACH_HIGH: f64 = 5.0;

/// The tachometer voltage at each gear angle `angle_deg` (module docs):
/// `pulses_per_rev` pulses per revolution of a shaft turning `ratio` times
/// per revolution of the damaged gear.
pub fn tachometer(
    angle_deg: &[f64],
    pulses_per_rev: usize,
    ratio: f64,
) -> Result<Vec<f64>, GearsimError> {
    if pulses_per_rev == 0 {
        return Err(GearsimError::InvalidParameter(
            "the tachometer needs at least 1 pulse per revolution".into(),
        ));
    }
    if !(ratio > 0.0 && ratio.is_finite()) {
        return Err(GearsimError::InvalidParameter(format!(
            "the tachometer shaft's ratio must be a positive number (got {ratio})"
        )));
    }
    let w = TACH_EDGE;
    let scale = pulses_per_rev as f64 * ratio / 360.0;
    Ok(angle_deg
        .iter()
        .map(|&a| {
            let p = a * scale;
            let u = p - p.floor();
            let level = if u < 0.5 * w {
                0.5 + u / w
            } else if u < 0.5 - 0.5 * w {
                1.0
            } else if u < 0.5 + 0.5 * w {
                0.5 - (u - 0.5) / w
            } else if u < 1.0 - 0.5 * w {
                0.0
            } else {
                0.5 + (u - 1.0) / w
            };
            TACH_HIGH * level
        })
        .collect())
}

/// A structural resonance of the transfer path (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resonance {
    /// Resonance frequency `ω_r` in rad per model time unit.
    pub omega: f64,
    /// Damping ratio `ζ` in `(0, 1)`.
    pub damping: f64,
}

impl Resonance {
    /// A resonance at `orders` times the nominal mesh frequency `Ω`.
    pub fn at_mesh_orders(
        orders: f64,
        damping: f64,
        mesh_frequency: f64,
    ) -> Result<Self, GearsimError> {
        if !(orders > 0.0 && orders.is_finite()) {
            return Err(GearsimError::InvalidParameter(format!(
                "the resonance frequency must be a positive multiple of the mesh frequency (got {orders})"
            )));
        }
        if !(damping > 0.0 && damping < 1.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the resonance damping ratio must be in (0, 1) (got {damping})"
            )));
        }
        Ok(Resonance {
            omega: orders * mesh_frequency,
            damping,
        })
    }

    /// Filters `x` sampled at step `dt` (zero initial state).
    pub fn apply(&self, x: &[f64], dt: f64) -> Result<Vec<f64>, GearsimError> {
        let w0 = self.omega * dt;
        if !(w0 > 0.0 && w0 < std::f64::consts::PI) {
            return Err(GearsimError::InvalidParameter(format!(
                "the resonance at {} rad per unit lies above the Nyquist frequency of the step {dt}",
                self.omega
            )));
        }
        let alpha = w0.sin() * self.damping;
        let (b0, b2) = (alpha / (1.0 + alpha), -alpha / (1.0 + alpha));
        let (a1, a2) = (
            2.0 * w0.cos() / (1.0 + alpha),
            (1.0 - alpha) / (1.0 + alpha),
        );
        let mut y = Vec::with_capacity(x.len());
        let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
        for &xk in x {
            let yk = b0 * xk + b2 * x2 + a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = xk;
            y2 = y1;
            y1 = yk;
            y.push(yk);
        }
        Ok(y)
    }
}

/// `x` plus white Gaussian noise at the signal-to-noise ratio `snr_db`
/// (module docs), seeded by `seed`.
pub fn add_noise(x: &[f64], snr_db: f64, seed: u64) -> Result<Vec<f64>, GearsimError> {
    if !snr_db.is_finite() {
        return Err(GearsimError::InvalidParameter(format!(
            "the signal-to-noise ratio must be a finite number of dB (got {snr_db})"
        )));
    }
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
    let sd = rms * 10f64.powf(-snr_db / 20.0);
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    Ok(x.iter()
        .map(|v| v + sd * rng.sample::<f64, _>(StandardNormal))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tachometer_edges_cross_mid_level_at_pulse_angles() {
        // 4 pulses per rev, ratio 1: rising 2.5 V crossings at multiples of 90°
        let a: Vec<f64> = (0..7200).map(|k| k as f64 * 0.1).collect();
        let v = tachometer(&a, 4, 1.0).unwrap();
        let mut ups = Vec::new();
        for k in 1..a.len() {
            if v[k - 1] < 2.5 && v[k] >= 2.5 {
                let f = (2.5 - v[k - 1]) / (v[k] - v[k - 1]);
                ups.push(a[k - 1] + f * (a[k] - a[k - 1]));
            }
        }
        assert_eq!(ups.len(), 7);
        for (k, u) in ups.iter().enumerate() {
            assert!((u - 90.0 * (k + 1) as f64).abs() < 1e-9, "{k}: {u}");
        }
        assert!(v.iter().all(|&x| (0.0..=5.0).contains(&x)));
        assert!(tachometer(&a, 0, 1.0).is_err());
    }

    #[test]
    fn resonance_has_unit_gain_at_its_frequency_and_attenuates_elsewhere() {
        let r = Resonance::at_mesh_orders(2.0, 0.05, 0.5).unwrap();
        let dt = 0.015;
        let gain = |w: f64| {
            let x: Vec<f64> = (0..200_000).map(|k| (w * k as f64 * dt).sin()).collect();
            let y = r.apply(&x, dt).unwrap();
            let tail = &y[100_000..];
            (2.0 * tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt()
        };
        assert!((gain(1.0) - 1.0).abs() < 1e-3, "{}", gain(1.0));
        // |H(jω)| = 1/sqrt(1 + ((ω² − ω_r²)/(2ζω_rω))²)
        let exact = |w: f64| 1.0 / (1.0 + ((w * w - 1.0) / (0.1 * w)).powi(2)).sqrt();
        for w in [0.5, 2.0] {
            assert!((gain(w) - exact(w)).abs() < 2e-3, "{w}: {}", gain(w));
        }
        assert!(Resonance::at_mesh_orders(1.0, 1.5, 0.5).is_err());
        let fast = Resonance::at_mesh_orders(1000.0, 0.1, 0.5).unwrap();
        assert!(fast.apply(&[1.0], dt).is_err());
    }

    #[test]
    fn noise_has_the_asked_snr_and_is_seeded() {
        let x: Vec<f64> = (0..100_000).map(|k| (k as f64 * 0.01).sin()).collect();
        let y = add_noise(&x, 20.0, 7).unwrap();
        let n: f64 = x.iter().zip(&y).map(|(a, b)| (b - a).powi(2)).sum::<f64>();
        let s: f64 = x.iter().map(|a| a * a).sum();
        let snr = 10.0 * (s / n).log10();
        assert!((snr - 20.0).abs() < 0.1, "{snr}");
        assert_eq!(y, add_noise(&x, 20.0, 7).unwrap());
        assert_ne!(y, add_noise(&x, 20.0, 8).unwrap());
    }
}
