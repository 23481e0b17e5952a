//! Running the gear model on the fixed output grid (paper section 4.3).
//!
//! # Protocol
//!
//! 1. Start at `t = −T_w` from static contact `x = 1 + F_m`, `ẋ = 0`.
//! 2. Integrate the warm-up `[−T_w, 0)` without output; the external force is
//!    held at `F_var(0)` and the crack pattern runs on (it is a property of
//!    the gear, so the signal is stationary from its first sample).
//!    Default `T_w` = two revolutions of the damaged gear (≈ 402 units), over
//!    which the free response decays by `e^{−z T_w} ≈ 2·10⁻⁹`.
//! 3. Integrate `[0, (n−1)Δt]` adaptively and evaluate the dense output at
//!    `t_i = i Δt`. The acceleration is computed from the equation of motion
//!    at `(t_i, x_i, ẋ_i)`, never by differencing.
//!
//! The gear angle at `t = 0` is 0°, so the crack hits the signal at 67°,
//! 427°, 787° (phase-locked for any warm-up length).
//!
//! Same configuration, same output, bit for bit (no randomness here; the
//! turbulence is seeded upstream).
//!
//! [`simulate_gear_with_speed`] runs the same protocol with a prescribed
//! varying speed ([`crate::speed`]); `angle_deg` is then `360° Φ(t)/T_rev`
//! (still 0 at `t = 0`), the output grid stays uniform in time.
use crate::error::GearsimError;
use crate::model::{Crack, ExternalForce, GearModel, GearParams, OUTPUT_STEP, PAPER_SAMPLES};
use crate::ode::{integrate, Stats, Tolerances};
use crate::speed::SpeedProfile;

/// Everything the gear simulation needs.
#[derive(Clone, Debug, PartialEq)]
pub struct GearSimConfig {
    /// Model parameters.
    pub params: GearParams,
    /// The cracked tooth, if any.
    pub crack: Option<Crack>,
    /// External force `F_var` (already scaled, on model time), if any.
    pub force: Option<ExternalForce>,
    /// Output samples `n` (40201).
    pub samples: usize,
    /// Output step `Δt` (0.015).
    pub dt: f64,
    /// Warm-up length `T_w` before `t = 0` (two revolutions).
    pub warmup: f64,
    /// Integrator tolerances.
    pub tolerances: Tolerances,
}

impl Default for GearSimConfig {
    fn default() -> Self {
        let params = GearParams::default();
        let warmup = 2.0 * params.revolution_period();
        GearSimConfig {
            params,
            crack: None,
            force: None,
            samples: PAPER_SAMPLES,
            dt: OUTPUT_STEP,
            warmup,
            tolerances: Tolerances::default(),
        }
    }
}

/// A simulated signal on the output grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GearSignal {
    /// Time `t_i = i Δt`.
    pub t: Vec<f64>,
    /// Angle of the damaged gear in degrees, cumulative (0 … ≈1074 at paper scale).
    pub angle_deg: Vec<f64>,
    /// Acceleration `ẍ` from the equation of motion.
    pub acc: Vec<f64>,
    /// Displacement `x` (in backlash half-gaps).
    pub x: Vec<f64>,
    /// Velocity `ẋ`.
    pub v: Vec<f64>,
    /// Integrator counters (warm-up included).
    pub stats: Stats,
}

impl GearSimConfig {
    fn validate(&self) -> Result<(), GearsimError> {
        if self.samples < 2 {
            return Err(GearsimError::InvalidParameter(format!(
                "at least 2 output samples are needed (got {})",
                self.samples
            )));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the output step must be positive (got {})",
                self.dt
            )));
        }
        if !(self.warmup.is_finite() && self.warmup >= 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the warm-up length must be non-negative (got {})",
                self.warmup
            )));
        }
        Ok(())
    }
}

/// Simulates the gear pair (see the module docs for the protocol).
pub fn simulate_gear(cfg: &GearSimConfig) -> Result<GearSignal, GearsimError> {
    simulate_gear_with_speed(cfg, SpeedProfile::Constant)
}

/// Simulates the gear pair driven at the prescribed speed `speed` (module
/// docs; [`SpeedProfile::Constant`] is [`simulate_gear`]).
pub fn simulate_gear_with_speed(
    cfg: &GearSimConfig,
    speed: SpeedProfile,
) -> Result<GearSignal, GearsimError> {
    cfg.validate()?;
    let model =
        GearModel::new(cfg.params.clone(), cfg.crack, cfg.force.clone())?.with_speed(speed)?;
    let n = cfg.samples;
    let dt = cfg.dt;
    let t_end = (n - 1) as f64 * dt;
    let mut y = [1.0 + cfg.params.mean_force, 0.0];
    let mut stats = Stats::default();
    if cfg.warmup > 0.0 {
        let (y_w, s) = integrate(&model, -cfg.warmup, y, 0.0, &cfg.tolerances, |_| {})?;
        y = y_w;
        stats = s;
    }
    let mut out = GearSignal {
        t: Vec::with_capacity(n),
        angle_deg: Vec::with_capacity(n),
        acc: Vec::with_capacity(n),
        x: Vec::with_capacity(n),
        v: Vec::with_capacity(n),
        stats,
    };
    let mut next = 0usize;
    let rev = cfg.params.revolution_period();
    let push = |out: &mut GearSignal, t: f64, x: f64, v: f64, a: f64| {
        out.t.push(t);
        out.angle_deg.push(360.0 * model.phase(t) / rev);
        out.acc.push(a);
        out.x.push(x);
        out.v.push(v);
    };
    let (y_end, s) = integrate(&model, 0.0, y, t_end, &cfg.tolerances, |st| {
        let t_hi = st.t + st.h;
        // Output points in [t, t + h): those at a breakpoint belong to the
        // step that starts there (right-continuous crack window).
        while next < n - 1 {
            let ti = next as f64 * dt;
            if ti >= t_hi {
                break;
            }
            let s = ((ti - st.t) / st.h).clamp(0.0, 1.0);
            let yi = if s == 0.0 { st.y0 } else { st.interpolate(s) };
            let a = model.acceleration(ti, yi[0], yi[1], st.piece);
            push(&mut out, ti, yi[0], yi[1], a);
            next += 1;
        }
    })?;
    // The last sample is the final state.
    let a_end = model.acceleration_at(t_end, y_end[0], y_end[1]);
    while next < n - 1 {
        // Only reachable if rounding put t_{n-2} at the very end.
        let ti = next as f64 * dt;
        let a = model.acceleration_at(ti, y_end[0], y_end[1]);
        push(&mut out, ti, y_end[0], y_end[1], a);
        next += 1;
    }
    push(&mut out, t_end, y_end[0], y_end[1], a_end);
    out.stats.accepted += s.accepted;
    out.stats.rejected += s.rejected;
    out.stats.switches += s.switches;
    out.stats.evaluations += s.evaluations;
    Ok(out)
}
