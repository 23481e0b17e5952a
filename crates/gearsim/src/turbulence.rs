//! Seeded hub-height turbulence with the IEC 61400-1 (ed. 3) Kaimal spectrum.
//!
//! # Model
//!
//! Longitudinal wind speed `u(t) = V_hub + u'(t)` at hub height, with the
//! one-sided Kaimal spectrum of IEC 61400-1 ed. 3, annex B (eq. B.14):
//!
//! ```text
//! S_u(f) = 4 σ₁² (L₁ / V_hub) / (1 + 6 f L₁ / V_hub)^{5/3}
//! σ₁ = I_ref (0.75 V_hub + b),  b = 5.6 m/s    (normal turbulence model, eq. 11)
//! Λ₁ = 0.7 · min(z_hub, 60 m),  L₁ = 8.1 Λ₁    (42 m and 340.2 m at z_hub = 90 m)
//! ```
//!
//! with `I_ref` = 0.16 / 0.14 / 0.12 for turbulence classes A / B / C.
//!
//! # Synthesis
//!
//! Random Fourier coefficients (the spectral-representation method with
//! Gaussian coefficients, so `u'` is a stationary Gaussian process):
//! for `f_k = k / (n Δt)`, `k = 1 … ⌊n/2⌋`, draw `a_k, b_k ~ N(0, S(f_k) Δf)`
//! from a ChaCha20 generator seeded with `seed` and sum
//! `u'(t_j) = Σ_k a_k cos(2π f_k t_j) + b_k sin(2π f_k t_j)` by one inverse
//! real FFT. The record is periodic with period `n Δt` and has zero sample
//! mean, and its expected variance is `Σ_k S(f_k) Δf`, which tends to `σ₁²`
//! when `n Δt ≫ L₁/V_hub` and `1/Δt ≫ V_hub/L₁` (a 600 s record at 5 m/s
//! holds about 71 % of `σ₁²`; the missing part lies below `1/600` Hz).
//!
//! # Conventions
//!
//! Time in seconds, frequency in Hz, speeds in m/s. Same seed, same record,
//! bit for bit.
use crate::error::GearsimError;
use num_complex::Complex64;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::StandardNormal;
use realfft::RealFftPlanner;

/// IEC 61400-1 turbulence category (reference intensity at 15 m/s).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TurbulenceClass {
    /// Higher turbulence, `I_ref = 0.16` (the default: the NREL 5-MW is
    /// commonly run as IEC class I-B or A; A is the conservative choice).
    #[default]
    A,
    /// Medium turbulence, `I_ref = 0.14`.
    B,
    /// Lower turbulence, `I_ref = 0.12`.
    C,
}

impl TurbulenceClass {
    /// Reference turbulence intensity `I_ref`.
    pub fn reference_intensity(self) -> f64 {
        match self {
            TurbulenceClass::A => 0.16,
            TurbulenceClass::B => 0.14,
            TurbulenceClass::C => 0.12,
        }
    }

    /// Parses `A`, `B` or `C` (case-insensitive).
    pub fn parse(s: &str) -> Result<Self, GearsimError> {
        match s.trim().to_ascii_uppercase().as_str() {
            "A" => Ok(TurbulenceClass::A),
            "B" => Ok(TurbulenceClass::B),
            "C" => Ok(TurbulenceClass::C),
            _ => Err(GearsimError::InvalidParameter(format!(
                "the turbulence class must be A, B or C (got '{s}')"
            ))),
        }
    }
}

/// The Kaimal spectrum of IEC 61400-1 at hub height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kaimal {
    /// Mean hub-height wind speed `V_hub` (m/s).
    pub mean_speed: f64,
    /// Hub height `z_hub` (m); 90 m for the NREL 5-MW.
    pub hub_height: f64,
    /// Turbulence class.
    pub class: TurbulenceClass,
}

impl Kaimal {
    /// The spectrum for a mean speed and class at the NREL 5-MW hub height (90 m).
    pub fn new(mean_speed: f64, class: TurbulenceClass) -> Result<Self, GearsimError> {
        let k = Kaimal {
            mean_speed,
            hub_height: 90.0,
            class,
        };
        k.validate()?;
        Ok(k)
    }

    fn validate(&self) -> Result<(), GearsimError> {
        if !(self.mean_speed.is_finite() && self.mean_speed > 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the mean wind speed must be positive (got {} m/s)",
                self.mean_speed
            )));
        }
        if !(self.hub_height.is_finite() && self.hub_height > 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the hub height must be positive (got {} m)",
                self.hub_height
            )));
        }
        Ok(())
    }

    /// Standard deviation `σ₁ = I_ref (0.75 V_hub + 5.6)` (m/s).
    pub fn sigma(&self) -> f64 {
        self.class.reference_intensity() * (0.75 * self.mean_speed + 5.6)
    }

    /// Integral length scale `L₁ = 8.1 · 0.7 · min(z_hub, 60)` (m).
    pub fn length_scale(&self) -> f64 {
        8.1 * 0.7 * self.hub_height.min(60.0)
    }

    /// One-sided spectral density `S_u(f)` in (m/s)²/Hz.
    pub fn density(&self, f: f64) -> f64 {
        let s = self.sigma();
        let lv = self.length_scale() / self.mean_speed;
        4.0 * s * s * lv / (1.0 + 6.0 * f * lv).powf(5.0 / 3.0)
    }

    /// `∫_{f_a}^{f_b} S_u(f) df` in closed form.
    pub fn band_variance(&self, f_a: f64, f_b: f64) -> f64 {
        let s = self.sigma();
        let lv = self.length_scale() / self.mean_speed;
        let g = |f: f64| -(1.0 + 6.0 * f * lv).powf(-2.0 / 3.0);
        s * s * (g(f_b) - g(f_a))
    }
}

/// A seeded turbulence record request.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurbulenceConfig {
    /// The spectrum.
    pub spectrum: Kaimal,
    /// Sample time `Δt` in seconds.
    pub dt: f64,
    /// Number of samples `n`.
    pub samples: usize,
    /// Seed of the ChaCha20 generator.
    pub seed: u64,
}

/// Generates the hub-height wind speed `u(t_j)`, `t_j = j Δt` (m/s).
pub fn generate_wind(cfg: &TurbulenceConfig) -> Result<Vec<f64>, GearsimError> {
    cfg.spectrum.validate()?;
    if !(cfg.dt.is_finite() && cfg.dt > 0.0) {
        return Err(GearsimError::InvalidParameter(format!(
            "the wind sample time must be positive (got {} s)",
            cfg.dt
        )));
    }
    let n = cfg.samples;
    if n < 4 {
        return Err(GearsimError::InvalidParameter(format!(
            "a turbulence record needs at least 4 samples (got {n})"
        )));
    }
    let df = 1.0 / (n as f64 * cfg.dt);
    let mut rng = ChaCha20Rng::seed_from_u64(cfg.seed);
    let mut spec = vec![Complex64::new(0.0, 0.0); n / 2 + 1];
    for (k, c) in spec.iter_mut().enumerate().skip(1) {
        let var = cfg.spectrum.density(k as f64 * df) * df;
        let sd = var.sqrt();
        let a: f64 = rng.sample::<f64, _>(StandardNormal) * sd;
        let b: f64 = rng.sample::<f64, _>(StandardNormal) * sd;
        // 2 Re(X e^{iθ}) = a cos θ + b sin θ for X = (a − i b)/2.
        *c = if n % 2 == 0 && k == n / 2 {
            Complex64::new(a, 0.0)
        } else {
            Complex64::new(0.5 * a, -0.5 * b)
        };
    }
    let mut planner = RealFftPlanner::<f64>::new();
    let c2r = planner.plan_fft_inverse(n);
    let mut out = c2r.make_output_vec();
    c2r.process(&mut spec, &mut out).map_err(|e| {
        GearsimError::InvalidParameter(format!("the inverse FFT of the turbulence failed ({e})"))
    })?;
    let v = cfg.spectrum.mean_speed;
    for u in out.iter_mut() {
        *u += v;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iec_parameters() {
        let k = Kaimal::new(13.0, TurbulenceClass::A).unwrap();
        assert!((k.sigma() - 0.16 * (9.75 + 5.6)).abs() < 1e-12);
        assert!((k.length_scale() - 340.2).abs() < 1e-9);
        // The whole spectrum integrates to σ².
        let total = k.band_variance(0.0, f64::INFINITY);
        assert!((total - k.sigma().powi(2)).abs() < 1e-12);
        assert!(TurbulenceClass::parse("b").unwrap() == TurbulenceClass::B);
        assert!(TurbulenceClass::parse("D").is_err());
        assert!(Kaimal::new(-1.0, TurbulenceClass::A).is_err());
    }

    #[test]
    fn seeded_and_deterministic() {
        let cfg = TurbulenceConfig {
            spectrum: Kaimal::new(5.0, TurbulenceClass::B).unwrap(),
            dt: 0.1,
            samples: 1001,
            seed: 7,
        };
        let a = generate_wind(&cfg).unwrap();
        let b = generate_wind(&cfg).unwrap();
        assert_eq!(a.len(), 1001);
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
        let c = generate_wind(&TurbulenceConfig { seed: 8, ..cfg }).unwrap();
        assert!(a.iter().zip(&c).any(|(x, y)| x != y));
        let mean = a.iter().sum::<f64>() / a.len() as f64;
        assert!((mean - 5.0).abs() < 1e-9);
    }
}
