//! Speed profiles of the driving shaft: a prescribed, time-varying rotation
//! speed for recordings of real-data shape (the paper's model runs at one
//! constant mesh frequency; docs/simulator.md, "Speed profiles").
//!
//! # Model
//!
//! The speed is prescribed as the driving shaft's angle (kinematic input,
//! as a speed-controlled test-rig motor does it): the relative speed
//! `r(t) > 0` (1 = nominal) integrates to the *nominal-time phase*
//!
//! ```text
//! Φ(t) = ∫₀ᵗ r(s) ds,        mesh phase φ(t) = Ω Φ(t),   gear angle = 360° Φ(t) / T_rev
//! ```
//!
//! and every term of the equation of motion that is periodic in the mesh
//! phase follows `φ(t)` instead of `Ω t` ([`crate::model`]): the stiffness
//! `K(φ)`, the crack window (gear angle in `[67°, 72°)`), and the
//! transmission-error force `F_te = −m_c ë` with `e(φ(t))`, which by the
//! chain rule is
//!
//! ```text
//! F_te(t) = Σ_j F_tej [ (j φ̇)² cos(jφ) + j φ̈ sin(jφ) ],   φ̇ = Ω r,  φ̈ = Ω ṙ
//! ```
//!
//! (for `r ≡ 1` the paper's `Σ F_tej (jΩ)² cos(jΩt)`). The external load
//! `F_var(t)` stays a function of time.
//!
//! # Profiles
//!
//! - `constant`: `r = 1` (the paper; the simulator then takes its original
//!   code path, bit for bit).
//! - `ramp:FROM:TO`: `r` linear from `FROM` at `t = 0` to `TO` at the last
//!   output sample `T`, held at `FROM` during the warm-up and at `TO` after
//!   `T`: `Φ(t) = FROM t + (TO − FROM) t² / (2T)` on `[0, T]`.
//! - `drift:AMPL:PERIOD`: `r = 1 + AMPL sin(2π t / P)` with `P` = `PERIOD`
//!   nominal revolutions of the damaged gear, `0 < AMPL < 1`:
//!   `Φ(t) = t + AMPL P / (2π) (1 − cos(2π t / P))`.
//! - `turbulent:INTENSITY[:SEED[:TAU]]`: a seeded, band-limited random speed
//!   with the spectrum of an Ornstein–Uhlenbeck process of time constant
//!   `τ` = `TAU` nominal revolutions of the damaged gear (default 1), mean
//!   1 and relative standard deviation `INTENSITY` (in `(0, 0.5]`) over the
//!   record, floored smoothly at [`TURBULENT_FLOOR`] = 20 % of nominal
//!   ([`TurbulentSpeed`] has the construction).
use crate::error::GearsimError;
use num_complex::Complex64;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::StandardNormal;
use realfft::RealFftPlanner;
use std::f64::consts::PI;
use std::sync::Arc;

/// The lowest relative speed of a turbulent profile (20 % of nominal).
pub const TURBULENT_FLOOR: f64 = 0.2;

/// Width `w` of the softplus floor of a turbulent profile
/// (`r = r_min + w ln(1 + e^{(x − r_min)/w})`): above `x = 0.4` the floor
/// adds less than 1e-5 to the speed.
const FLOOR_WIDTH: f64 = 0.025;

/// Components above `BAND_LIMIT / (2π τ)` (eight times the process's corner
/// frequency) are left out: the speed is band-limited, so smooth.
const BAND_LIMIT: f64 = 8.0;

/// Knots per shortest period of the band-limited speed (the knot spacing is
/// `h = 1 / (KNOTS_PER_PERIOD f_max)`).
const KNOTS_PER_PERIOD: f64 = 16.0;

/// A turbulent speed, tabulated (`SpeedProfile::Turbulent`).
///
/// # Construction
///
/// 1. Knots `t_k = k h`, `k = 0 … K − 1`, covering `[0, span]`, with
///    `h = 2π τ / (BAND_LIMIT · KNOTS_PER_PERIOD)` (`τ/20`).
/// 2. A stationary Gaussian process by the spectral representation (as the
///    wind in [`crate::turbulence`]): over the period `N h` (`N` ≥ `2K`, so
///    the end of the record is not tied to its start),
///    `g(t) = Σ_m a_m cos(2π f_m t) + b_m sin(2π f_m t)`, `f_m = m / (N h)`,
///    `a_m, b_m ~ N(0, S(f_m))` with the Ornstein–Uhlenbeck (Lorentzian)
///    spectrum `S(f) ∝ 1 / (1 + (2π f τ)²)` for `f ≤ 8 / (2π τ)` and 0 above
///    (autocorrelation `∫₀⁸ cos(u lag/τ)/(1 + u²) du / atan 8`: 0.41 at
///    `lag = τ` and 0.051 at `3τ`, against the untruncated process's
///    `e^{−lag/τ}` = 0.37 and 0.050), drawn from a ChaCha20
///    generator seeded with `SEED`; `g` and its derivative `ġ` at the knots
///    by two inverse real FFTs.
/// 3. Normalised over the knots to sample mean 0 and sample standard
///    deviation 1, then `x = 1 + INTENSITY · g` and the smooth floor
///    `r = 0.2 + w ln(1 + e^{(x − 0.2)/w})`, `w = 0.025`, `ṙ = σ((x − 0.2)/w) INTENSITY ġ`
///    at the knots (`σ` the logistic function). The floor lifts the speed
///    only where `x` comes near 0.2 (a 4σ dip at `INTENSITY = 0.2`), so
///    the mean stays 1 and the standard deviation `INTENSITY` to well within
///    1 % unless the intensity is large.
/// 4. Between knots `r(t)` is the cubic Hermite interpolant of `(r_k, ṙ_k)`
///    (continuous `r` and `ṙ`), `ṙ(t)` its derivative and `Φ(t)` its exact
///    integral (`h (r_k + r_{k+1})/2 + h² (ṙ_k − ṙ_{k+1})/12` per interval,
///    plus the partial interval), so angle, speed and acceleration are
///    consistent to rounding.
/// 5. Before `t = 0` (the warm-up) the speed is held at `r(0)`, after the
///    last knot at its last value (as the ramp does), with `ṙ = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct TurbulentSpeed {
    /// Relative standard deviation `INTENSITY`.
    pub intensity: f64,
    /// Seed of the generator.
    pub seed: u64,
    /// Time constant `τ` in model time units.
    pub tau: f64,
    /// Knot spacing `h`.
    h: f64,
    /// `r(t_k)`.
    rate: Vec<f64>,
    /// `ṙ(t_k)`.
    slope: Vec<f64>,
    /// `Φ(t_k)`.
    phase: Vec<f64>,
}

impl TurbulentSpeed {
    /// Builds the table over `[0, span]` (type docs).
    pub fn new(intensity: f64, seed: u64, tau: f64, span: f64) -> Result<Self, GearsimError> {
        let err = |s: String| Err(GearsimError::InvalidParameter(s));
        if !(intensity > 0.0 && intensity <= 0.5) {
            return err(format!("needs an intensity in (0, 0.5] (got {intensity})"));
        }
        if !(tau > 0.0 && tau.is_finite()) {
            return err(format!("needs a positive time constant (got {tau})"));
        }
        if !(span > 0.0 && span.is_finite()) {
            return err(format!("needs a positive record length (got {span})"));
        }
        let f_max = BAND_LIMIT / (2.0 * PI * tau);
        let h = 1.0 / (KNOTS_PER_PERIOD * f_max);
        let knots = (span / h).ceil() as usize + 1;
        if knots > 50_000_000 {
            return err(format!(
                "would need {knots} knots; choose a longer time constant"
            ));
        }
        let n_fft = (2 * knots).max(16).next_multiple_of(2);
        let df = 1.0 / (n_fft as f64 * h);
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let mut spec_g = vec![Complex64::new(0.0, 0.0); n_fft / 2 + 1];
        let mut spec_d = spec_g.clone();
        for m in 1..n_fft / 2 {
            let f = m as f64 * df;
            if f > f_max {
                break;
            }
            let sd = (1.0 / (1.0 + (2.0 * PI * f * tau).powi(2))).sqrt();
            let a: f64 = rng.sample::<f64, _>(StandardNormal) * sd;
            let b: f64 = rng.sample::<f64, _>(StandardNormal) * sd;
            let w = 2.0 * PI * f;
            // 2 Re(X e^{iθ}) = a cos θ + b sin θ for X = (a − i b)/2; the
            // derivative −a w sin θ + b w cos θ has (a, b) → (b w, −a w)
            spec_g[m] = Complex64::new(0.5 * a, -0.5 * b);
            spec_d[m] = Complex64::new(0.5 * b * w, 0.5 * a * w);
        }
        let mut planner = RealFftPlanner::<f64>::new();
        let c2r = planner.plan_fft_inverse(n_fft);
        let mut g = c2r.make_output_vec();
        let mut d = c2r.make_output_vec();
        let fft_err = |e: realfft::FftError| {
            GearsimError::InvalidParameter(format!("the turbulent speed's FFT failed ({e})"))
        };
        c2r.process(&mut spec_g, &mut g).map_err(fft_err)?;
        c2r.process(&mut spec_d, &mut d).map_err(fft_err)?;
        g.truncate(knots);
        d.truncate(knots);
        let mean = g.iter().sum::<f64>() / knots as f64;
        let sd = (g.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / knots as f64).sqrt();
        if !(sd > 0.0 && sd.is_finite()) {
            return err("has a record too short for a random speed".into());
        }
        let mut rate = Vec::with_capacity(knots);
        let mut slope = Vec::with_capacity(knots);
        for (gk, dk) in g.iter().zip(&d) {
            let x = 1.0 + intensity * (gk - mean) / sd;
            let z = (x - TURBULENT_FLOOR) / FLOOR_WIDTH;
            // softplus and its derivative, the logistic function, both
            // written to stay finite for any z
            let softplus = z.max(0.0) + (-z.abs()).exp().ln_1p();
            let logistic = if z >= 0.0 {
                1.0 / (1.0 + (-z).exp())
            } else {
                let e = z.exp();
                e / (1.0 + e)
            };
            rate.push(TURBULENT_FLOOR + FLOOR_WIDTH * softplus);
            slope.push(logistic * intensity * dk / sd);
        }
        let mut phase = Vec::with_capacity(knots);
        phase.push(0.0);
        for k in 0..knots - 1 {
            let inc = h * 0.5 * (rate[k] + rate[k + 1]) + h * h * (slope[k] - slope[k + 1]) / 12.0;
            phase.push(phase[k] + inc);
        }
        Ok(TurbulentSpeed {
            intensity,
            seed,
            tau,
            h,
            rate,
            slope,
            phase,
        })
    }

    /// Time of the last knot (`≥ span`).
    pub fn end(&self) -> f64 {
        (self.rate.len() - 1) as f64 * self.h
    }

    /// The interval `k` and the position `s ∈ [0, 1]` in it, for `0 < t < end`.
    fn locate(&self, t: f64) -> (usize, f64) {
        let u = t / self.h;
        let k = (u.floor() as usize).min(self.rate.len() - 2);
        (k, u - k as f64)
    }

    /// The Hermite data of interval `k`: `(r_k, h ṙ_k, r_{k+1}, h ṙ_{k+1})`.
    fn segment(&self, k: usize) -> (f64, f64, f64, f64) {
        (
            self.rate[k],
            self.h * self.slope[k],
            self.rate[k + 1],
            self.h * self.slope[k + 1],
        )
    }

    /// `r(t)`.
    pub fn rate(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return self.rate[0];
        }
        if t >= self.end() {
            return *self.rate.last().unwrap_or(&1.0);
        }
        let (k, s) = self.locate(t);
        let (p0, m0, p1, m1) = self.segment(k);
        let (s2, s3) = (s * s, s * s * s);
        (2.0 * s3 - 3.0 * s2 + 1.0) * p0
            + (s3 - 2.0 * s2 + s) * m0
            + (3.0 * s2 - 2.0 * s3) * p1
            + (s3 - s2) * m1
    }

    /// `ṙ(t)` (0 outside the knots).
    pub fn rate_derivative(&self, t: f64) -> f64 {
        if t < 0.0 || t >= self.end() {
            return 0.0;
        }
        let (k, s) = self.locate(t);
        let (p0, m0, p1, m1) = self.segment(k);
        let s2 = s * s;
        ((6.0 * s2 - 6.0 * s) * (p0 - p1)
            + (3.0 * s2 - 4.0 * s + 1.0) * m0
            + (3.0 * s2 - 2.0 * s) * m1)
            / self.h
    }

    /// `Φ(t) = ∫₀ᵗ r`.
    pub fn phase(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return self.rate[0] * t;
        }
        let end = self.end();
        if t >= end {
            return self.phase[self.phase.len() - 1] + self.rate[self.rate.len() - 1] * (t - end);
        }
        let (k, s) = self.locate(t);
        let (p0, m0, p1, m1) = self.segment(k);
        let (s2, s3, s4) = (s * s, s * s * s, s * s * s * s);
        self.phase[k]
            + self.h
                * ((0.5 * s4 - s3 + s) * p0
                    + (0.25 * s4 - 2.0 * s3 / 3.0 + 0.5 * s2) * m0
                    + (s3 - 0.5 * s4) * p1
                    + (0.25 * s4 - s3 / 3.0) * m1)
    }

    /// The lowest knot speed (the Hermite interpolant between knots of a
    /// smooth, finely sampled speed departs from it by far less than the
    /// margin to zero; [`SpeedProfile::time_of_phase`] guards the rest).
    pub fn min_rate(&self) -> f64 {
        self.rate.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// A prescribed speed of the driving shaft, relative to the nominal one.
#[derive(Clone, Debug, PartialEq)]
pub enum SpeedProfile {
    /// `r = 1`.
    Constant,
    /// Linear from `from` (t = 0) to `to` (t = `span`).
    Ramp {
        /// Relative speed at `t = 0` (and during the warm-up).
        from: f64,
        /// Relative speed at `t = span` (and after it).
        to: f64,
        /// The ramp's length in model time units (the output span).
        span: f64,
    },
    /// `1 + amplitude · sin(2π t / period)`.
    Drift {
        /// Relative amplitude in `(0, 1)`.
        amplitude: f64,
        /// Period in model time units.
        period: f64,
    },
    /// A seeded random speed ([`TurbulentSpeed`]).
    Turbulent(Arc<TurbulentSpeed>),
}

impl SpeedProfile {
    /// Parses `constant`, `ramp:FROM:TO`, `drift:AMPL:PERIOD` or
    /// `turbulent:INTENSITY[:SEED[:TAU]]` (module docs); `span` is the output
    /// span `(n − 1) Δt` (the ramp's length, the turbulent table's) and
    /// `revolution` the nominal revolution period of the damaged gear (the
    /// unit of the drift period and of the turbulent time constant).
    pub fn parse(text: &str, span: f64, revolution: f64) -> Result<Self, GearsimError> {
        let bad = |why: String| {
            GearsimError::InvalidParameter(format!(
                "the speed profile '{text}' {why} (use constant, ramp:FROM:TO, drift:AMPL:PERIOD or turbulent:INTENSITY[:SEED[:TAU]])"
            ))
        };
        let parts: Vec<&str> = text.trim().split(':').collect();
        let num = |s: &str, what: &str| -> Result<f64, GearsimError> {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("has {what} '{s}', which is not a number")))
        };
        let p = match parts.as_slice() {
            [name] if name.eq_ignore_ascii_case("constant") => SpeedProfile::Constant,
            [name, a, b] if name.eq_ignore_ascii_case("ramp") => SpeedProfile::Ramp {
                from: num(a, "the start speed")?,
                to: num(b, "the end speed")?,
                span,
            },
            [name, a, p] if name.eq_ignore_ascii_case("drift") => SpeedProfile::Drift {
                amplitude: num(a, "the amplitude")?,
                period: num(p, "the period")? * revolution,
            },
            [name, rest @ ..]
                if name.eq_ignore_ascii_case("turbulent") && (1..=3).contains(&rest.len()) =>
            {
                let intensity = num(rest[0], "the intensity")?;
                let seed = match rest.get(1) {
                    None => 0,
                    Some(s) => s.trim().parse::<u64>().map_err(|_| {
                        bad(format!(
                            "has the seed '{s}', which is not a non-negative integer"
                        ))
                    })?,
                };
                let tau = match rest.get(2) {
                    None => 1.0,
                    Some(s) => num(s, "the time constant")?,
                } * revolution;
                SpeedProfile::Turbulent(Arc::new(
                    TurbulentSpeed::new(intensity, seed, tau, span).map_err(|e| match e {
                        GearsimError::InvalidParameter(why) => bad(why),
                        other => other,
                    })?,
                ))
            }
            _ => return Err(bad("is not a known profile".into())),
        };
        p.validate().map_err(|e| match e {
            GearsimError::InvalidParameter(why) => bad(why),
            other => other,
        })?;
        Ok(p)
    }

    /// Checks the ranges (speeds positive, amplitude in (0, 1), period and
    /// span positive).
    pub fn validate(&self) -> Result<(), GearsimError> {
        let err = |s: String| Err(GearsimError::InvalidParameter(s));
        match *self {
            SpeedProfile::Constant => Ok(()),
            SpeedProfile::Ramp { from, to, span } => {
                if !(from > 0.0 && to > 0.0 && from.is_finite() && to.is_finite()) {
                    return err(format!(
                        "needs positive relative speeds (got {from} and {to})"
                    ));
                }
                if !(span > 0.0 && span.is_finite()) {
                    return err(format!("needs a positive ramp length (got {span})"));
                }
                Ok(())
            }
            SpeedProfile::Drift { amplitude, period } => {
                if !(amplitude > 0.0 && amplitude < 1.0) {
                    return err(format!("needs an amplitude in (0, 1) (got {amplitude})"));
                }
                if !(period > 0.0 && period.is_finite()) {
                    return err(format!("needs a positive period (got {period})"));
                }
                Ok(())
            }
            // checked when built
            SpeedProfile::Turbulent(_) => Ok(()),
        }
    }

    /// Whether this is the paper's constant speed.
    pub fn is_constant(&self) -> bool {
        matches!(self, SpeedProfile::Constant)
    }

    /// Relative speed `r(t)`.
    pub fn rate(&self, t: f64) -> f64 {
        match *self {
            SpeedProfile::Constant => 1.0,
            SpeedProfile::Ramp { from, to, span } => {
                let u = (t / span).clamp(0.0, 1.0);
                from + (to - from) * u
            }
            SpeedProfile::Drift { amplitude, period } => {
                1.0 + amplitude * (2.0 * PI * t / period).sin()
            }
            SpeedProfile::Turbulent(ref s) => s.rate(t),
        }
    }

    /// Its derivative `ṙ(t)` (right-continuous at the ramp's ends).
    pub fn rate_derivative(&self, t: f64) -> f64 {
        match *self {
            SpeedProfile::Constant => 0.0,
            SpeedProfile::Ramp { from, to, span } => {
                if (0.0..span).contains(&t) {
                    (to - from) / span
                } else {
                    0.0
                }
            }
            SpeedProfile::Drift { amplitude, period } => {
                let w = 2.0 * PI / period;
                amplitude * w * (w * t).cos()
            }
            SpeedProfile::Turbulent(ref s) => s.rate_derivative(t),
        }
    }

    /// Nominal-time phase `Φ(t) = ∫₀ᵗ r` (module docs).
    pub fn phase(&self, t: f64) -> f64 {
        match *self {
            SpeedProfile::Constant => t,
            SpeedProfile::Ramp { from, to, span } => {
                if t <= 0.0 {
                    from * t
                } else if t <= span {
                    from * t + 0.5 * (to - from) * t * t / span
                } else {
                    0.5 * (from + to) * span + to * (t - span)
                }
            }
            SpeedProfile::Drift { amplitude, period } => {
                let w = 2.0 * PI / period;
                t + amplitude / w * (1.0 - (w * t).cos())
            }
            SpeedProfile::Turbulent(ref s) => s.phase(t),
        }
    }

    /// The lowest relative speed the profile reaches.
    pub fn min_rate(&self) -> f64 {
        match *self {
            SpeedProfile::Constant => 1.0,
            SpeedProfile::Ramp { from, to, .. } => from.min(to),
            SpeedProfile::Drift { amplitude, .. } => 1.0 - amplitude,
            SpeedProfile::Turbulent(ref s) => s.min_rate(),
        }
    }

    /// The time `t ≥ t0` at which the phase reaches `target ≥ Φ(t0)`
    /// (bisection on the monotone `Φ`, to a few ulps).
    pub fn time_of_phase(&self, t0: f64, target: f64) -> f64 {
        let mut lo = t0;
        let mut hi = t0 + (target - self.phase(t0)).max(0.0) / self.min_rate();
        // Φ(hi) ≥ target because r ≥ min_rate; guard the rounding
        while self.phase(hi) < target {
            hi += (hi - lo).max(1e-9);
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if self.phase(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi
    }

    /// Times where `ṙ` jumps (the ramp's ends), for the integrator's breakpoints.
    pub fn breakpoints(&self) -> Vec<f64> {
        match *self {
            SpeedProfile::Ramp { span, .. } => vec![0.0, span],
            SpeedProfile::Turbulent(ref s) => vec![0.0, s.end()],
            _ => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_is_the_integral_of_the_rate() {
        let profiles = [
            SpeedProfile::Constant,
            SpeedProfile::Ramp {
                from: 0.8,
                to: 1.2,
                span: 600.0,
            },
            SpeedProfile::Drift {
                amplitude: 0.2,
                period: 300.0,
            },
            SpeedProfile::parse("turbulent:0.2:3:0.5", 600.0, 201.0).unwrap(),
        ];
        for p in profiles {
            // midpoint rule on a fine grid against the closed form
            let (a, b, n) = (-100.0, 700.0, 80_000);
            let h = (b - a) / n as f64;
            let mut acc = p.phase(a);
            for k in 0..n {
                acc += h * p.rate(a + (k as f64 + 0.5) * h);
            }
            assert!(
                (acc - p.phase(b)).abs() < 1e-6,
                "{p:?}: {acc} vs {}",
                p.phase(b)
            );
            // the derivative against a central difference
            let t = 123.4;
            let d = (p.rate(t + 1e-4) - p.rate(t - 1e-4)) / 2e-4;
            assert!((d - p.rate_derivative(t)).abs() < 1e-7, "{p:?}");
        }
    }

    #[test]
    fn time_of_phase_inverts_the_phase() {
        let p = SpeedProfile::Drift {
            amplitude: 0.3,
            period: 201.0,
        };
        for target in [0.5, 10.0, 333.3, 1000.0] {
            let t = p.time_of_phase(0.0, target);
            assert!((p.phase(t) - target).abs() < 1e-9, "{target}");
        }
    }

    #[test]
    fn parsing_and_bad_profiles() {
        assert_eq!(
            SpeedProfile::parse("constant", 600.0, 201.0).unwrap(),
            SpeedProfile::Constant
        );
        assert_eq!(
            SpeedProfile::parse("ramp:0.8:1.2", 600.0, 201.0).unwrap(),
            SpeedProfile::Ramp {
                from: 0.8,
                to: 1.2,
                span: 600.0
            }
        );
        assert_eq!(
            SpeedProfile::parse("drift:0.2:2", 600.0, 201.0).unwrap(),
            SpeedProfile::Drift {
                amplitude: 0.2,
                period: 402.0
            }
        );
        for bad in ["ramp:0:1", "drift:1.2:2", "drift:0.2:0", "sine", "ramp:a:1"] {
            let e = SpeedProfile::parse(bad, 600.0, 201.0)
                .unwrap_err()
                .to_string();
            assert!(e.contains(bad), "{e}");
        }
    }

    fn turbulent(text: &str, span: f64) -> TurbulentSpeed {
        match SpeedProfile::parse(text, span, 201.0).unwrap() {
            SpeedProfile::Turbulent(s) => (*s).clone(),
            other => panic!("{other:?}"),
        }
    }

    /// Time average and standard deviation of `r` over `[0, span]` from the
    /// profile's own phase (mean) and a fine midpoint rule (variance).
    fn moments(s: &TurbulentSpeed, span: f64) -> (f64, f64) {
        let mean = s.phase(span) / span;
        let n = 400_000;
        let h = span / n as f64;
        let var = (0..n)
            .map(|k| (s.rate((k as f64 + 0.5) * h) - mean).powi(2))
            .sum::<f64>()
            / n as f64;
        (mean, var.sqrt())
    }

    #[test]
    fn turbulent_is_deterministic_for_a_seed() {
        let a = turbulent("turbulent:0.15:7", 5000.0);
        let b = turbulent("turbulent:0.15:7", 5000.0);
        assert_eq!(a, b);
        for k in 0..500 {
            let t = 10.3 * k as f64;
            assert_eq!(a.rate(t).to_bits(), b.rate(t).to_bits());
            assert_eq!(a.phase(t).to_bits(), b.phase(t).to_bits());
        }
        let c = turbulent("turbulent:0.15:8", 5000.0);
        assert!((0..500).any(|k| a.rate(10.3 * k as f64) != c.rate(10.3 * k as f64)));
        // the seed defaults to 0 and the time constant to one revolution
        assert_eq!(
            turbulent("turbulent:0.15", 900.0),
            turbulent("turbulent:0.15:0:1", 900.0)
        );
    }

    #[test]
    fn turbulent_mean_std_and_time_constant_over_a_long_record() {
        // 20000 revolutions, τ = 1 revolution: 20000 correlation times
        // (the autocorrelation estimate's spread is then about 0.01)
        let rev = 201.0;
        let span = 20_000.0 * rev;
        for (intensity, seed) in [(0.05, 1), (0.2, 2), (0.3, 3)] {
            let s = turbulent(&format!("turbulent:{intensity}:{seed}"), span);
            let (mean, sd) = moments(&s, span);
            assert!((mean - 1.0).abs() < 2e-3, "{intensity}: mean {mean}");
            assert!(
                (sd / intensity - 1.0).abs() < 0.02,
                "{intensity}: std {sd} against {intensity}"
            );
            // the band-limited Ornstein–Uhlenbeck autocorrelation at lag τ
            // and 3τ (type docs: ∫₀⁸ cos(u lag/τ)/(1 + u²) du / atan 8)
            let n = 400_000;
            let h = span / n as f64;
            let x: Vec<f64> = (0..n).map(|k| s.rate(k as f64 * h) - mean).collect();
            let c0 = x.iter().map(|v| v * v).sum::<f64>();
            for (lag_tau, want) in [(1.0f64, 0.4096), (3.0, 0.0508)] {
                let lag = (lag_tau * rev / h).round() as usize;
                let c = x.iter().zip(&x[lag..]).map(|(a, b)| a * b).sum::<f64>() / c0;
                assert!(
                    (c - want).abs() < 0.03,
                    "{intensity}: autocorrelation {c} at {lag_tau} τ, want {want}"
                );
            }
        }
    }

    #[test]
    fn turbulent_angle_is_monotone_and_the_floor_holds() {
        // a strong intensity, so that the floor is reached
        let span = 300.0 * 201.0;
        let s = turbulent("turbulent:0.5:4:0.5", span);
        let (mut prev, mut low) = (s.phase(-50.0), f64::INFINITY);
        let n = 300_000;
        for k in 0..=n {
            let t = -50.0 + (span + 100.0) * k as f64 / n as f64;
            let (r, p) = (s.rate(t), s.phase(t));
            assert!(p > prev || k == 0, "Φ not increasing at {t}");
            assert!(r.is_finite() && s.rate_derivative(t).is_finite());
            prev = p;
            low = low.min(r);
        }
        assert!(
            low > TURBULENT_FLOOR - 1e-3 && low < 0.3,
            "lowest speed {low}"
        );
        // the time of a phase inverts it across the floor's slow stretches
        let p = SpeedProfile::Turbulent(Arc::new(s));
        for target in [1.0, 1000.0, 20_000.0, 50_000.0] {
            let t = p.time_of_phase(0.0, target);
            assert!((p.phase(t) - target).abs() < 1e-8, "{target}");
        }
    }

    #[test]
    fn bad_turbulent_profiles() {
        for bad in [
            "turbulent:0",
            "turbulent:0.6",
            "turbulent:0.1:-1",
            "turbulent:0.1:1:0",
            "turbulent:x",
            "turbulent:0.1:1:2:3",
        ] {
            let e = SpeedProfile::parse(bad, 600.0, 201.0)
                .unwrap_err()
                .to_string();
            assert!(e.contains(bad), "{e}");
        }
    }
}
