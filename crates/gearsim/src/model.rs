//! The dimensionless spur-gear pair with backlash, time-varying mesh
//! stiffness, static transmission error, external load and a cracked tooth
//! (paper section 4.1 eq. (dimensionless), appendix A; DESIGN.md §2).
//!
//! # Equation of motion
//!
//! ```text
//! ẍ + 2 z ẋ + K(t) B(x) = F_m + F_te(t) + F_var(t)
//! K(t)    = 1 − Σ_{j=1..3} K_j cos(jΩt) − s · 1[crack window](t)
//! F_te(t) = Σ_{j=1..3} F_tej (jΩ)² cos(jΩt)
//! B(x)    = x − 1 (x ≥ 1),  0 (|x| < 1),  x + 1 (x ≤ −1)
//! ```
//!
//! `x` is the dynamic minus the static transmission error in units of the
//! backlash half-gap `b_g`, time is `t = ω_n t̄` with `ω_n = sqrt(K̄_m/m_c)`.
//!
//! # Conventions
//!
//! - `Ω = Ω_mesh = 0.5` rad per unit time: one mesh period is `2π/Ω = 4π`.
//!   The paper's "T_r = 1/Ω_mesh = 2" contradicts its own model; the mesh
//!   period is `2π/Ω_mesh` (DESIGN.md §2).
//! - **Sign of `F_te`.** Appendix A writes `F_te = −m_c ë` and, one line
//!   later, `−Σ F_tej (jΩ)² cos(jΩt)`. With `e = Σ e_j cos(jΩt)` one has
//!   `ë = −Σ e_j (jΩ)² cos(jΩt)`, so `−m_c ë = +Σ …`: we follow the definition
//!   (plus sign) and treat the printed minus as a typo (DESIGN.md §2). The
//!   choice only shifts the phase of the `F_te` response by π.
//! - The damaged gear (16 teeth) turns at `Ω/16`; its angle is
//!   `θ(t) = (Ω t / 16)` rad, reported in degrees modulo 360. The crack
//!   lowers `K` by the severity `s` (fraction of the nominal `K_m = 1`) while
//!   `θ ∈ [67°, 72°)`: hits at 67°, 427°, 787° of a signal starting at θ = 0.
use crate::error::GearsimError;
use crate::ode::{OdeSystem, Piece};
use crate::speed::SpeedProfile;
use std::f64::consts::PI;

/// Dimensionless mesh frequency `Ω_mesh` of the paper's table.
pub const MESH_FREQUENCY: f64 = 0.5;
/// Teeth of the damaged gear.
pub const TEETH: u32 = 16;
/// Output time step of the paper (`ode45` with a fixed output step 0.015).
pub const OUTPUT_STEP: f64 = 0.015;
/// Samples of the paper's signals (`t = 0, 0.015, …, 603`, ≈ 3 revolutions).
pub const PAPER_SAMPLES: usize = 40201;

/// The three internal-excitation settings of appendix A (`F_te1, F_te2, F_te3`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Excitation {
    /// First setting (the paper's main table): 0.01, 0.004, 0.002.
    #[default]
    First,
    /// Second setting: 0.02, 0.001, 0.009.
    Second,
    /// Third setting: 0.003, 0.002, 0.004.
    Third,
}

impl Excitation {
    /// All settings in the table's order.
    pub const ALL: [Excitation; 3] = [Excitation::First, Excitation::Second, Excitation::Third];

    /// The static-transmission-error harmonics `F_te1..3`.
    pub fn harmonics(self) -> [f64; 3] {
        match self {
            Excitation::First => [0.01, 0.004, 0.002],
            Excitation::Second => [0.02, 0.001, 0.009],
            Excitation::Third => [0.003, 0.002, 0.004],
        }
    }

    /// The setting numbered 1, 2 or 3 as in the paper's table.
    pub fn from_number(n: u32) -> Result<Self, GearsimError> {
        match n {
            1 => Ok(Excitation::First),
            2 => Ok(Excitation::Second),
            3 => Ok(Excitation::Third),
            _ => Err(GearsimError::InvalidParameter(format!(
                "the excitation setting must be 1, 2 or 3 (got {n})"
            ))),
        }
    }

    /// The number 1, 2 or 3 of this setting.
    pub fn number(self) -> u32 {
        match self {
            Excitation::First => 1,
            Excitation::Second => 2,
            Excitation::Third => 3,
        }
    }
}

/// The backlash nonlinearity `B(x)`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Backlash {
    /// Dead zone of half-width 1 (the model): contact is lost for `|x| < 1`.
    #[default]
    Gap,
    /// Always in contact on the drive side, `B(x) = x − 1` (for checks against
    /// the linear time-varying model).
    AlwaysContact,
}

/// Parameters of the gear pair (defaults: the paper's simulation table).
#[derive(Clone, Debug, PartialEq)]
pub struct GearParams {
    /// Damping ratio `z` (0.05).
    pub damping: f64,
    /// Mean force `F_m` (0.1).
    pub mean_force: f64,
    /// Mesh frequency `Ω_mesh` (0.5).
    pub mesh_frequency: f64,
    /// Stiffness harmonics `K_1..3` (0.2, 0.1, 0.05).
    pub stiffness_harmonics: [f64; 3],
    /// Transmission-error harmonics `F_te1..3` (excitation setting 1).
    pub te_harmonics: [f64; 3],
    /// Teeth of the damaged gear (16).
    pub teeth: u32,
    /// Backlash model.
    pub backlash: Backlash,
}

impl Default for GearParams {
    fn default() -> Self {
        GearParams {
            damping: 0.05,
            mean_force: 0.1,
            mesh_frequency: MESH_FREQUENCY,
            stiffness_harmonics: [0.2, 0.1, 0.05],
            te_harmonics: Excitation::First.harmonics(),
            teeth: TEETH,
            backlash: Backlash::Gap,
        }
    }
}

impl GearParams {
    /// The paper's parameters with the given excitation setting.
    pub fn with_excitation(excitation: Excitation) -> Self {
        GearParams {
            te_harmonics: excitation.harmonics(),
            ..GearParams::default()
        }
    }

    /// One revolution of the damaged gear, `2π · teeth / Ω`, in time units.
    pub fn revolution_period(&self) -> f64 {
        2.0 * PI * self.teeth as f64 / self.mesh_frequency
    }

    /// One mesh period `2π / Ω`.
    pub fn mesh_period(&self) -> f64 {
        2.0 * PI / self.mesh_frequency
    }

    /// Angle of the damaged gear in degrees, modulo 360, at time `t`.
    pub fn gear_angle_deg(&self, t: f64) -> f64 {
        let turns = t / self.revolution_period();
        360.0 * (turns - turns.floor())
    }

    pub(crate) fn validate(&self) -> Result<(), GearsimError> {
        let bad = |what: &str, v: f64| {
            GearsimError::InvalidParameter(format!("{what} must be finite (got {v})"))
        };
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the damping ratio must be finite and non-negative (got {})",
                self.damping
            )));
        }
        if !self.mean_force.is_finite() {
            return Err(bad("the mean force", self.mean_force));
        }
        if !(self.mesh_frequency.is_finite() && self.mesh_frequency > 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the mesh frequency must be positive (got {})",
                self.mesh_frequency
            )));
        }
        for &k in self
            .stiffness_harmonics
            .iter()
            .chain(self.te_harmonics.iter())
        {
            if !k.is_finite() {
                return Err(bad("every stiffness and transmission-error harmonic", k));
            }
        }
        if self.teeth == 0 {
            return Err(GearsimError::InvalidParameter(
                "the damaged gear needs at least one tooth".into(),
            ));
        }
        Ok(())
    }
}

/// A cracked tooth: the stiffness drops by `severity` over an angular window
/// of the damaged gear, once per revolution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crack {
    /// Drop of `K` as a fraction of the nominal `K_m = 1` (paper: 0.13; also 0.10, 0.16).
    pub severity: f64,
    /// Window start in degrees of the damaged gear (67).
    pub start_deg: f64,
    /// Window end in degrees (72, exclusive).
    pub end_deg: f64,
}

impl Crack {
    /// The paper's crack severities.
    pub const SEVERITIES: [f64; 3] = [0.10, 0.13, 0.16];

    /// A crack of the given severity in the paper's window `[67°, 72°)`.
    pub fn new(severity: f64) -> Result<Self, GearsimError> {
        let c = Crack {
            severity,
            start_deg: 67.0,
            end_deg: 72.0,
        };
        c.validate()?;
        Ok(c)
    }

    pub(crate) fn validate(&self) -> Result<(), GearsimError> {
        if !(self.severity.is_finite() && self.severity >= 0.0 && self.severity < 1.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the crack severity must be in [0, 1) as a fraction of the nominal stiffness (got {})",
                self.severity
            )));
        }
        if !(self.start_deg.is_finite()
            && self.end_deg.is_finite()
            && 0.0 <= self.start_deg
            && self.start_deg < self.end_deg
            && self.end_deg <= 360.0)
        {
            return Err(GearsimError::InvalidParameter(format!(
                "the crack window must satisfy 0 <= start < end <= 360 degrees (got {}..{})",
                self.start_deg, self.end_deg
            )));
        }
        Ok(())
    }
}

/// A sampled external force `F_var` on a uniform grid `t_i = i τ`, `i ≥ 0`,
/// linearly interpolated; constant `F_var(0)` before `t = 0` (the warm-up) and
/// constant after the last sample.
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalForce {
    /// Sample spacing `τ` in model time units.
    pub spacing: f64,
    /// Samples `F_var(t_i)` (dimensionless).
    pub values: Vec<f64>,
}

impl ExternalForce {
    /// A force sampled every `spacing` time units.
    pub fn new(spacing: f64, values: Vec<f64>) -> Result<Self, GearsimError> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the force sample spacing must be positive (got {spacing})"
            )));
        }
        if values.is_empty() {
            return Err(GearsimError::InvalidParameter(
                "the external force needs at least one sample".into(),
            ));
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(GearsimError::InvalidParameter(format!(
                "the external force has a non-finite sample ({v})"
            )));
        }
        Ok(ExternalForce { spacing, values })
    }

    /// `F_var(t)`.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        let n = self.values.len();
        if t <= 0.0 || n == 1 {
            return self.values[0];
        }
        let u = t / self.spacing;
        let i = u.floor();
        if i >= (n - 1) as f64 {
            return self.values[n - 1];
        }
        let i0 = i as usize;
        let w = u - i;
        self.values[i0] + w * (self.values[i0 + 1] - self.values[i0])
    }

    fn next_knot(&self, t: f64) -> f64 {
        let n = self.values.len();
        if n == 1 {
            return f64::INFINITY;
        }
        let last = (n - 1) as f64 * self.spacing;
        if t < 0.0 {
            return 0.0;
        }
        if t >= last {
            return f64::INFINITY;
        }
        let i = (t / self.spacing).floor() + 1.0;
        let mut k = i * self.spacing;
        if k <= t {
            k = (i + 1.0) * self.spacing;
        }
        k.min(last)
    }
}

/// The gear model as an ODE system `y = (x, ẋ)`.
#[derive(Clone, Debug)]
pub struct GearModel {
    params: GearParams,
    crack: Option<Crack>,
    force: Option<ExternalForce>,
    /// `(jΩ)² F_tej`.
    te_amp: [f64; 3],
    rev: f64,
    /// Crack window start/end as times within a revolution.
    crack_t: Option<(f64, f64)>,
    /// A prescribed varying speed ([`crate::speed`]); `None` = constant.
    speed: Option<SpeedProfile>,
}

/// State-space pieces of the backlash.
const FREE: u32 = 0;
const DRIVE: u32 = 1;
const BACK: u32 = 2;

impl GearModel {
    /// Builds the model; errors for parameters out of range.
    pub fn new(
        params: GearParams,
        crack: Option<Crack>,
        force: Option<ExternalForce>,
    ) -> Result<Self, GearsimError> {
        params.validate()?;
        if let Some(c) = &crack {
            c.validate()?;
        }
        let w = params.mesh_frequency;
        let te_amp = [
            params.te_harmonics[0] * w * w,
            params.te_harmonics[1] * 4.0 * w * w,
            params.te_harmonics[2] * 9.0 * w * w,
        ];
        let rev = params.revolution_period();
        let crack_t = crack.map(|c| (c.start_deg / 360.0 * rev, c.end_deg / 360.0 * rev));
        Ok(GearModel {
            params,
            crack,
            force,
            te_amp,
            rev,
            crack_t,
            speed: None,
        })
    }

    /// The same model driven at the prescribed speed `speed`
    /// ([`crate::speed`]): every term periodic in the mesh phase follows
    /// `Ω Φ(t)`. A constant profile leaves the model unchanged.
    pub fn with_speed(mut self, speed: SpeedProfile) -> Result<Self, GearsimError> {
        speed.validate()?;
        self.speed = (!speed.is_constant()).then_some(speed);
        Ok(self)
    }

    /// The nominal-time phase `Φ(t)` (`t` at constant speed).
    #[inline]
    pub fn phase(&self, t: f64) -> f64 {
        match &self.speed {
            None => t,
            Some(s) => s.phase(t),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &GearParams {
        &self.params
    }

    /// The crack, if any.
    pub fn crack(&self) -> Option<&Crack> {
        self.crack.as_ref()
    }

    /// Whether the crack lowers the stiffness at time `t` (angle in `[start, end)`).
    pub fn crack_active(&self, t: f64) -> bool {
        match self.crack_t {
            None => false,
            Some((a, b)) => {
                let p = self.phase(t);
                let tr = p - (p / self.rev).floor() * self.rev;
                tr >= a && tr < b
            }
        }
    }

    /// Mesh stiffness `K(t)` without the crack, and the forcing `F_m + F_te(t) + F_var(t)`.
    #[inline]
    fn stiffness_and_force(&self, t: f64) -> (f64, f64) {
        if let Some(sp) = &self.speed {
            return self.stiffness_and_force_varying(sp, t);
        }
        let c1 = (self.params.mesh_frequency * t).cos();
        let c2 = 2.0 * c1 * c1 - 1.0;
        let c3 = c1 * (4.0 * c1 * c1 - 3.0);
        let k = &self.params.stiffness_harmonics;
        let stiff = 1.0 - k[0] * c1 - k[1] * c2 - k[2] * c3;
        let mut f = self.params.mean_force
            + self.te_amp[0] * c1
            + self.te_amp[1] * c2
            + self.te_amp[2] * c3;
        if let Some(fv) = &self.force {
            f += fv.at(t);
        }
        (stiff, f)
    }

    /// [`Self::stiffness_and_force`] at the prescribed speed `sp`: `K(φ)` and
    /// `F_te = Σ F_tej [(jφ̇)² cos jφ + j φ̈ sin jφ]` ([`crate::speed`]).
    fn stiffness_and_force_varying(&self, sp: &SpeedProfile, t: f64) -> (f64, f64) {
        let w = self.params.mesh_frequency;
        let phi = w * sp.phase(t);
        let (dphi, ddphi) = (w * sp.rate(t), w * sp.rate_derivative(t));
        let (s1, c1) = phi.sin_cos();
        let c2 = 2.0 * c1 * c1 - 1.0;
        let c3 = c1 * (4.0 * c1 * c1 - 3.0);
        let s2 = 2.0 * s1 * c1;
        let s3 = s1 * (3.0 - 4.0 * s1 * s1);
        let k = &self.params.stiffness_harmonics;
        let stiff = 1.0 - k[0] * c1 - k[1] * c2 - k[2] * c3;
        let e = &self.params.te_harmonics;
        let mut f = self.params.mean_force;
        for (j, (c, s)) in [(c1, s1), (c2, s2), (c3, s3)].into_iter().enumerate() {
            let j = (j + 1) as f64;
            f += e[(j as usize) - 1] * ((j * dphi).powi(2) * c + j * ddphi * s);
        }
        if let Some(fv) = &self.force {
            f += fv.at(t);
        }
        (stiff, f)
    }

    /// Mesh stiffness `K(t)` including the crack.
    pub fn stiffness(&self, t: f64) -> f64 {
        let (k, _) = self.stiffness_and_force(t);
        k - self.crack_drop(self.crack_active(t))
    }

    #[inline]
    fn crack_drop(&self, on: bool) -> f64 {
        match (on, &self.crack) {
            (true, Some(c)) => c.severity,
            _ => 0.0,
        }
    }

    /// The backlash function `B(x)` (the model's own definition, no piece freezing).
    pub fn backlash(&self, x: f64) -> f64 {
        match self.params.backlash {
            Backlash::AlwaysContact => x - 1.0,
            Backlash::Gap => {
                if x >= 1.0 {
                    x - 1.0
                } else if x <= -1.0 {
                    x + 1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// `B(x)` with the formula of a backlash piece.
    #[inline]
    fn backlash_piece(&self, x: f64, state: u32) -> f64 {
        match state {
            DRIVE => x - 1.0,
            BACK => x + 1.0,
            _ => 0.0,
        }
    }

    /// The acceleration `ẍ` from the equation of motion on a piece.
    #[inline]
    pub fn acceleration(&self, t: f64, x: f64, v: f64, piece: Piece) -> f64 {
        let (k, f) = self.stiffness_and_force(t);
        let k = k - self.crack_drop(piece.time == 1);
        f - 2.0 * self.params.damping * v - k * self.backlash_piece(x, piece.state)
    }

    /// The acceleration `ẍ` with the model's own pieces (crack by time, `B` by `x`).
    pub fn acceleration_at(&self, t: f64, x: f64, v: f64) -> f64 {
        let (k, f) = self.stiffness_and_force(t);
        let k = k - self.crack_drop(self.crack_active(t));
        f - 2.0 * self.params.damping * v - k * self.backlash(x)
    }
}

/// Tolerance in `x` for deciding on which side of a backlash edge a state
/// sits (the switching root finder lands within about 1e-13 of the edge).
const EDGE_TIE: f64 = 1e-9;

impl OdeSystem<2> for GearModel {
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; 2], piece: Piece) -> [f64; 2] {
        [y[1], self.acceleration(t, y[0], y[1], piece)]
    }

    fn select_piece(&self, t_mid: f64, y: &[f64; 2]) -> Piece {
        let time = u32::from(self.crack_active(t_mid));
        let state = match self.params.backlash {
            Backlash::AlwaysContact => DRIVE,
            Backlash::Gap => {
                let (x, v) = (y[0], y[1]);
                if (x - 1.0).abs() <= EDGE_TIE {
                    if v > 0.0 || (v == 0.0 && x >= 1.0) {
                        DRIVE
                    } else {
                        FREE
                    }
                } else if (x + 1.0).abs() <= EDGE_TIE {
                    if v < 0.0 || (v == 0.0 && x <= -1.0) {
                        BACK
                    } else {
                        FREE
                    }
                } else if x > 1.0 {
                    DRIVE
                } else if x < -1.0 {
                    BACK
                } else {
                    FREE
                }
            }
        };
        Piece { state, time }
    }

    fn margin(&self, piece: Piece, _t: f64, y: &[f64; 2]) -> f64 {
        if self.params.backlash == Backlash::AlwaysContact {
            return f64::INFINITY;
        }
        let x = y[0];
        match piece.state {
            DRIVE => x - 1.0,
            BACK => -1.0 - x,
            _ => (1.0 - x).min(x + 1.0),
        }
    }

    fn next_breakpoint(&self, t: f64) -> f64 {
        let mut next = f64::INFINITY;
        if let Some(sp) = &self.speed {
            // the crack edges in phase, mapped back to time; the profile's kinks
            if let Some((a, b)) = self.crack_t {
                let p = sp.phase(t);
                let base = (p / self.rev).floor() * self.rev;
                let target = [base + a, base + b, base + self.rev + a, base + self.rev + b]
                    .into_iter()
                    .filter(|&c| c > p)
                    .fold(f64::INFINITY, f64::min);
                let tc = sp.time_of_phase(t, target);
                if tc > t {
                    next = next.min(tc);
                }
            }
            for k in sp.breakpoints() {
                if k > t {
                    next = next.min(k);
                }
            }
            if let Some(f) = &self.force {
                next = next.min(f.next_knot(t));
            }
            return next;
        }
        if let Some((a, b)) = self.crack_t {
            let k = (t / self.rev).floor();
            let base = k * self.rev;
            for cand in [base + a, base + b, base + self.rev + a, base + self.rev + b] {
                if cand > t {
                    next = next.min(cand);
                }
            }
        }
        if let Some(f) = &self.force {
            next = next.min(f.next_knot(t));
        }
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crack_window_is_at_67_to_72_degrees() {
        let m =
            GearModel::new(GearParams::default(), Some(Crack::new(0.13).unwrap()), None).unwrap();
        let p = GearParams::default();
        let t_of = |deg: f64| deg / 360.0 * p.revolution_period();
        assert!(!m.crack_active(t_of(66.99)));
        assert!(m.crack_active(t_of(67.01)));
        assert!(m.crack_active(t_of(71.99)));
        assert!(!m.crack_active(t_of(72.01)));
        assert!(m.crack_active(t_of(427.5)));
        assert!(m.crack_active(t_of(787.5)));
        assert!(!m.crack_active(t_of(500.0)));
        // Before t = 0 (warm-up) the pattern continues.
        assert!(m.crack_active(t_of(-290.0)));
        // Breakpoints are the window edges.
        let b = m.next_breakpoint(0.0);
        assert!((b - t_of(67.0)).abs() < 1e-12);
        assert!((m.next_breakpoint(b) - t_of(72.0)).abs() < 1e-12);
        assert!(
            (m.stiffness(t_of(69.0)) + 0.13 - {
                let c = GearModel::new(GearParams::default(), None, None).unwrap();
                c.stiffness(t_of(69.0))
            })
            .abs()
                < 1e-15
        );
    }

    #[test]
    fn revolution_and_mesh_periods() {
        let p = GearParams::default();
        assert!((p.mesh_period() - 4.0 * PI).abs() < 1e-12);
        assert!((p.revolution_period() / OUTPUT_STEP - 13404.13).abs() < 0.01);
        assert!((p.gear_angle_deg(600.0) - (1074.3 - 720.0)).abs() < 0.1);
    }

    #[test]
    fn stiffness_and_force_formulas() {
        let m = GearModel::new(GearParams::default(), None, None).unwrap();
        let t: f64 = 1.234;
        let w: f64 = 0.5;
        let k = 1.0 - 0.2 * (w * t).cos() - 0.1 * (2.0 * w * t).cos() - 0.05 * (3.0 * w * t).cos();
        assert!((m.stiffness(t) - k).abs() < 1e-14);
        let fte = 0.01 * w * w * (w * t).cos()
            + 0.004 * 4.0 * w * w * (2.0 * w * t).cos()
            + 0.002 * 9.0 * w * w * (3.0 * w * t).cos();
        let (_, f) = m.stiffness_and_force(t);
        assert!((f - 0.1 - fte).abs() < 1e-15);
        assert_eq!(m.backlash(0.5), 0.0);
        assert_eq!(m.backlash(1.5), 0.5);
        assert_eq!(m.backlash(-1.5), -0.5);
    }

    #[test]
    fn external_force_interpolates_and_knots() {
        let f = ExternalForce::new(0.5, vec![1.0, 2.0, 4.0]).unwrap();
        assert_eq!(f.at(-3.0), 1.0);
        assert_eq!(f.at(0.25), 1.5);
        assert_eq!(f.at(0.75), 3.0);
        assert_eq!(f.at(7.0), 4.0);
        assert_eq!(f.next_knot(-1.0), 0.0);
        assert_eq!(f.next_knot(0.0), 0.5);
        assert_eq!(f.next_knot(0.6), 1.0);
        assert_eq!(f.next_knot(1.0), f64::INFINITY);
        assert!(ExternalForce::new(0.0, vec![1.0]).is_err());
        assert!(ExternalForce::new(1.0, vec![f64::NAN]).is_err());
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(Crack::new(-0.1).is_err());
        assert!(Crack::new(1.5).is_err());
        assert!(Excitation::from_number(4).is_err());
        let p = GearParams {
            damping: f64::NAN,
            ..GearParams::default()
        };
        assert!(GearModel::new(p, None, None).is_err());
    }
}
