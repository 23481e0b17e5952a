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
use crate::error::GearsimError;
use std::f64::consts::PI;

/// A prescribed speed of the driving shaft, relative to the nominal one.
#[derive(Clone, Copy, Debug, PartialEq)]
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
}

impl SpeedProfile {
    /// Parses `constant`, `ramp:FROM:TO` or `drift:AMPL:PERIOD` (module
    /// docs); `span` is the output span `(n − 1) Δt` (the ramp's length) and
    /// `revolution` the nominal revolution period of the damaged gear (the
    /// drift period's unit).
    pub fn parse(text: &str, span: f64, revolution: f64) -> Result<Self, GearsimError> {
        let bad = |why: String| {
            GearsimError::InvalidParameter(format!(
                "the speed profile '{text}' {why} (use constant, ramp:FROM:TO or drift:AMPL:PERIOD)"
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
        }
    }

    /// The lowest relative speed the profile reaches.
    pub fn min_rate(&self) -> f64 {
        match *self {
            SpeedProfile::Constant => 1.0,
            SpeedProfile::Ramp { from, to, .. } => from.min(to),
            SpeedProfile::Drift { amplitude, .. } => 1.0 - amplitude,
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
}
