//! Rotor and drivetrain of the NREL 5-MW reference turbine: wind speed in,
//! high-speed-shaft torque out.
//!
//! # Model
//!
//! A rigid drivetrain with quasi-static aerodynamics and the NREL 5-MW
//! baseline controller (Jonkman, Butterfield, Musial & Scott 2009, *Definition
//! of a 5-MW Reference Wind Turbine for Offshore System Development*,
//! NREL/TP-500-38060, sections 5–7):
//!
//! ```text
//! J ω̇_r = T_aero − N_gb T_gen,       T_aero = ½ ρ π R² V³ C_p(λ, β) / ω_r,   λ = ω_r R / V
//! T_hss = T_gen + J_gen N_gb ω̇_r      (torque carried by the high-speed shaft)
//! ```
//!
//! - `R = 63 m`, `ρ = 1.225 kg/m³`, `N_gb = 97`, `J = 43 784 725 kg m²`
//!   (rotor 38 759 228 + generator 534.116 · 97², cast to the low-speed
//!   shaft, as used for the pitch-controller design in Jonkman et al. §7.3).
//! - Generator-torque law (Jonkman et al. §7.1; DISCON): region 1 below
//!   670 rpm (70.16 rad/s) zero; region 1½ a line to 871 rpm; region 2
//!   `k ω_g²` with `k = 2.332287 N m/(rad/s)² = 0.0255764 N m/rpm²`;
//!   region 2½ a line towards the synchronous speed of a 10 % slip induction
//!   machine; region 3 constant mechanical power 5 296 610 W; torque limited
//!   to 47 402.91 N m and 15 000 N m/s.
//! - Collective pitch (Jonkman et al. §7.2): PI on the filtered generator
//!   speed error against 1173.7 rpm (122.9096 rad/s), `K_P = 0.01882681 s`,
//!   `K_I = 0.008068634`, gain schedule `1/(1 + β/0.1099965 rad)`, 0…90°,
//!   8°/s; speed filter: first order, corner 0.25 Hz.
//! - `C_p(λ, β)`: the analytic Heier form
//!   `C_H(λ, β) = 0.5176 (116/λ_i − 0.4β − 5) e^{−21/λ_i} + 0.0068 λ`,
//!   `1/λ_i = 1/(λ + 0.08β) − 0.035/(β³ + 1)` (Heier 1998, β in degrees),
//!   calibrated as `C_p(λ, β) = a · C_H(λ*_H + s (λ − 7.55) λ*_H/7.55, c_β β)`
//!   with `λ*_H = 8.1001` (the optimum of `C_H`). `a = 1.001991` and
//!   `s = 0.466682` are the least-squares fit to the NREL 5-MW aerodynamic
//!   `C_p` at β = 0 (0.482 at the design tip-speed ratio 7.55, Jonkman et al.
//!   §7.1, and the steady operating points at 4, 5, 6 and 7 m/s below);
//!   `c_β = 0.8976` puts the steady region-3 pitch at 13 m/s at the
//!   published 6.60° (Jonkman et al. table 7-2). The fit script is in the
//!   README (README-gearsim.md).
//!
//! # Reference operating points (the tests check these)
//!
//! The NREL 5-MW generator power curve (NREL `turbine-models` repository,
//! `Offshore/NREL_5MW_126_RWT.csv`, from Jonkman et al. 2009): 403.9 kW
//! electrical at 5 m/s and 5000 kW at 13 m/s, with 94.4 % generator
//! efficiency. With the baseline torque law these give the high-speed-shaft
//! torque `T_hss = P_el / (0.944 ω_g)`: **5.61 kN m at 5 m/s** (ω_g = 76.25
//! rad/s, 7.51 rpm rotor, region 1½) and **43.09 kN m at 13 m/s** (rated,
//! `5 296 610 W / 122.91 rad/s`).
//!
//! # Conventions
//!
//! SI units, speeds in rad/s internally, pitch in radians internally (the
//! `C_p` formula takes degrees). Time step = the wind's sample time; rotor
//! speed by classical RK4 with the wind linearly interpolated in the step and
//! the controller (evaluated once per step, like the DISCON library) held.
//! The wind is the hub-height point speed (no rotor averaging).
use crate::error::GearsimError;
use std::f64::consts::PI;

/// Rotor radius (m).
pub const ROTOR_RADIUS: f64 = 63.0;
/// Air density (kg/m³).
pub const AIR_DENSITY: f64 = 1.225;
/// Gearbox ratio.
pub const GEARBOX_RATIO: f64 = 97.0;
/// Drivetrain inertia cast to the low-speed shaft (kg m²).
pub const DRIVETRAIN_INERTIA: f64 = 43_784_725.0;
/// Generator inertia about the high-speed shaft (kg m²).
pub const GENERATOR_INERTIA: f64 = 534.116;
/// Generator efficiency.
pub const GENERATOR_EFFICIENCY: f64 = 0.944;
/// Rated mechanical power (W).
pub const RATED_POWER: f64 = 5_296_610.0;
/// Rated generator speed for the pitch controller (rad/s, 1173.7 rpm).
pub const RATED_GEN_SPEED: f64 = 122.9096;
/// Rated high-speed-shaft torque (N m).
pub const RATED_TORQUE: f64 = 43_093.55;
/// Cut-in wind speed (m/s).
pub const CUT_IN: f64 = 3.0;
/// Cut-out wind speed (m/s).
pub const CUT_OUT: f64 = 25.0;

// Baseline controller (DISCON) constants.
const VS_CT_IN_SP: f64 = 70.16224;
const VS_RGN2_SP: f64 = 91.21091;
const VS_RGN2_K: f64 = 2.332287;
const VS_RT_GN_SP: f64 = 121.6805;
const VS_SL_PC: f64 = 10.0;
const VS_MAX_TQ: f64 = 47_402.91;
const VS_MAX_RAT: f64 = 15_000.0;
const VS_RGN3_MP: f64 = 0.01745329;
const PC_KP: f64 = 0.01882681;
const PC_KI: f64 = 0.008068634;
const PC_KK: f64 = 0.1099965;
const PC_MIN_PIT: f64 = 0.0;
/// 90° (DISCON writes 1.570796).
const PC_MAX_PIT: f64 = std::f64::consts::FRAC_PI_2;
const PC_MAX_RAT: f64 = 0.1396263;
/// 0.25 Hz in rad/s (DISCON writes 1.570796).
const CORNER_FREQ: f64 = std::f64::consts::FRAC_PI_2;

// C_p calibration (see the module docs).
const HEIER_OPT_TSR: f64 = 8.100_116_9;
const DESIGN_TSR: f64 = 7.55;
const CP_SCALE: f64 = 1.001_991;
const TSR_STRETCH: f64 = 0.466_682;
const PITCH_SCALE: f64 = 0.8976;

/// Heier's analytic power coefficient (β in degrees).
fn heier(lam: f64, beta_deg: f64) -> f64 {
    let inv = 1.0 / (lam + 0.08 * beta_deg) - 0.035 / (beta_deg.powi(3) + 1.0);
    let inv_li = inv;
    0.5176 * (116.0 * inv_li - 0.4 * beta_deg - 5.0) * (-21.0 * inv_li).exp() + 0.0068 * lam
}

/// Calibrated power coefficient `C_p(λ, β)` of the NREL 5-MW (β in radians).
pub fn power_coefficient(tsr: f64, pitch: f64) -> f64 {
    let lam = HEIER_OPT_TSR + TSR_STRETCH * (tsr - DESIGN_TSR) * HEIER_OPT_TSR / DESIGN_TSR;
    if lam <= 0.0 {
        return 0.0;
    }
    CP_SCALE * heier(lam, PITCH_SCALE * pitch.to_degrees())
}

/// Aerodynamic rotor torque (N m) at wind `v`, rotor speed `w` (rad/s), pitch (rad).
pub fn aero_torque(v: f64, w: f64, pitch: f64) -> f64 {
    if v <= 0.1 || w <= 1e-6 {
        return 0.0;
    }
    let tsr = w * ROTOR_RADIUS / v;
    0.5 * AIR_DENSITY * PI * ROTOR_RADIUS * ROTOR_RADIUS * v.powi(3) * power_coefficient(tsr, pitch)
        / w
}

fn vs_sysp() -> f64 {
    VS_RT_GN_SP / (1.0 + 0.01 * VS_SL_PC)
}
fn vs_slope15() -> f64 {
    VS_RGN2_K * VS_RGN2_SP * VS_RGN2_SP / (VS_RGN2_SP - VS_CT_IN_SP)
}
fn vs_slope25() -> f64 {
    (RATED_POWER / VS_RT_GN_SP) / (VS_RT_GN_SP - vs_sysp())
}
fn vs_trgnsp() -> f64 {
    let s25 = vs_slope25();
    (s25 - (s25 * (s25 - 4.0 * VS_RGN2_K * vs_sysp())).sqrt()) / (2.0 * VS_RGN2_K)
}

/// Generator torque of the baseline law (N m) at filtered generator speed
/// `wg` (rad/s) and pitch (rad), without rate limit.
pub fn generator_torque_law(wg: f64, pitch: f64) -> f64 {
    let t = if wg >= VS_RT_GN_SP || pitch >= VS_RGN3_MP {
        RATED_POWER / wg
    } else if wg <= VS_CT_IN_SP {
        0.0
    } else if wg < VS_RGN2_SP {
        vs_slope15() * (wg - VS_CT_IN_SP)
    } else if wg < vs_trgnsp() {
        VS_RGN2_K * wg * wg
    } else {
        vs_slope25() * (wg - vs_sysp())
    };
    t.min(VS_MAX_TQ)
}

fn pitch_gain(pitch: f64) -> f64 {
    1.0 / (1.0 + pitch / PC_KK)
}

/// A steady operating point at constant wind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatingPoint {
    /// Wind speed (m/s).
    pub wind: f64,
    /// Rotor speed (rad/s).
    pub rotor_speed: f64,
    /// Blade pitch (rad).
    pub pitch: f64,
    /// Generator (= high-speed-shaft) torque (N m).
    pub hss_torque: f64,
}

impl OperatingPoint {
    /// Electrical power (W).
    pub fn electrical_power(&self) -> f64 {
        self.hss_torque * self.rotor_speed * GEARBOX_RATIO * GENERATOR_EFFICIENCY
    }
    /// Rotor speed in rpm.
    pub fn rotor_rpm(&self) -> f64 {
        self.rotor_speed * 30.0 / PI
    }
}

fn bisect(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let flo = f(lo);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let fm = f(mid);
        if (fm > 0.0) == (flo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-13 * hi.abs().max(1e-300) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The steady operating point of the controlled turbine at constant wind `v`.
pub fn steady_state(v: f64) -> Result<OperatingPoint, GearsimError> {
    if !(v.is_finite() && (CUT_IN..=CUT_OUT).contains(&v)) {
        return Err(GearsimError::Turbine(format!(
            "the mean wind speed {v} m/s is outside the operating range {CUT_IN}..{CUT_OUT} m/s"
        )));
    }
    let n = GEARBOX_RATIO;
    let residual =
        |wr: f64, pitch: f64| aero_torque(v, wr, pitch) - n * generator_torque_law(n * wr, pitch);
    let w_lo = VS_CT_IN_SP / n * (1.0 + 1e-9);
    let w_rt = VS_RT_GN_SP / n;
    if residual(w_lo, 0.0) <= 0.0 {
        return Err(GearsimError::Turbine(format!(
            "no operating point at {v} m/s: the rotor cannot reach the cut-in generator speed"
        )));
    }
    if residual(w_rt * (1.0 - 1e-12), 0.0) <= 0.0 {
        // Regions 1½ – 2½, pitch at 0.
        let wr = bisect(w_lo, w_rt * (1.0 - 1e-12), |w| residual(w, 0.0));
        return Ok(OperatingPoint {
            wind: v,
            rotor_speed: wr,
            pitch: 0.0,
            hss_torque: generator_torque_law(n * wr, 0.0),
        });
    }
    let w_ref = RATED_GEN_SPEED / n;
    if residual(w_ref, 0.0) <= 0.0 {
        // Between the region-3 torque switch and the pitch set point.
        let wr = bisect(w_rt, w_ref, |w| residual(w, 0.0));
        return Ok(OperatingPoint {
            wind: v,
            rotor_speed: wr,
            pitch: 0.0,
            hss_torque: generator_torque_law(n * wr, 0.0),
        });
    }
    // Region 3: speed at the set point, pitch balances the rated torque.
    let t_gen = RATED_POWER / RATED_GEN_SPEED;
    let f = |p: f64| aero_torque(v, w_ref, p) - n * t_gen;
    let p_hi = 45f64.to_radians();
    if f(p_hi) > 0.0 {
        return Err(GearsimError::Turbine(format!(
            "no region-3 pitch balances the rotor at {v} m/s"
        )));
    }
    let pitch = bisect(0.0, p_hi, f);
    Ok(OperatingPoint {
        wind: v,
        rotor_speed: w_ref,
        pitch,
        hss_torque: t_gen,
    })
}

/// Time series of the turbine response.
#[derive(Clone, Debug, PartialEq)]
pub struct TurbineResponse {
    /// High-speed-shaft torque `T_gen + J_gen N ω̇_r` (N m).
    pub hss_torque: Vec<f64>,
    /// Generator torque (N m).
    pub generator_torque: Vec<f64>,
    /// Rotor speed (rad/s).
    pub rotor_speed: Vec<f64>,
    /// Blade pitch (rad).
    pub pitch: Vec<f64>,
}

/// Runs the controlled turbine through the wind record `wind` (m/s, sample
/// time `dt` s), starting from the steady operating point at `initial_wind`.
pub fn run_turbine(
    wind: &[f64],
    dt: f64,
    initial_wind: f64,
) -> Result<TurbineResponse, GearsimError> {
    if !(dt.is_finite() && dt > 0.0 && dt <= 0.5) {
        return Err(GearsimError::InvalidParameter(format!(
            "the turbine time step must be in (0, 0.5] s (got {dt})"
        )));
    }
    if let Some(v) = wind.iter().find(|v| !v.is_finite()) {
        return Err(GearsimError::InvalidParameter(format!(
            "the wind record has a non-finite sample ({v})"
        )));
    }
    let op = steady_state(initial_wind)?;
    let n = GEARBOX_RATIO;
    let mut wr = op.rotor_speed;
    let mut wg_filt = n * wr;
    let mut pitch = op.pitch;
    let mut int_err = (op.pitch / (pitch_gain(op.pitch) * PC_KI)).clamp(
        PC_MIN_PIT / (pitch_gain(pitch) * PC_KI),
        PC_MAX_PIT / (pitch_gain(pitch) * PC_KI),
    );
    let mut t_gen = generator_torque_law(wg_filt, pitch);
    let alpha = (-dt * CORNER_FREQ).exp();
    let len = wind.len();
    let mut out = TurbineResponse {
        hss_torque: Vec::with_capacity(len),
        generator_torque: Vec::with_capacity(len),
        rotor_speed: Vec::with_capacity(len),
        pitch: Vec::with_capacity(len),
    };
    let accel =
        |v: f64, w: f64, p: f64, tg: f64| (aero_torque(v, w, p) - n * tg) / DRIVETRAIN_INERTIA;
    for i in 0..len {
        // Controller at t_i (DISCON once per step), on the filtered speed.
        if i > 0 {
            wg_filt = (1.0 - alpha) * n * wr + alpha * wg_filt;
            let t_cmd = generator_torque_law(wg_filt, pitch);
            let max_d = VS_MAX_RAT * dt;
            t_gen += (t_cmd - t_gen).clamp(-max_d, max_d);
            let gk = pitch_gain(pitch);
            let err = wg_filt - RATED_GEN_SPEED;
            int_err =
                (int_err + err * dt).clamp(PC_MIN_PIT / (gk * PC_KI), PC_MAX_PIT / (gk * PC_KI));
            let cmd = (gk * PC_KP * err + gk * PC_KI * int_err).clamp(PC_MIN_PIT, PC_MAX_PIT);
            let max_p = PC_MAX_RAT * dt;
            pitch += (cmd - pitch).clamp(-max_p, max_p);
        }
        let v0 = wind[i];
        let a0 = accel(v0, wr, pitch, t_gen);
        out.hss_torque.push(t_gen + GENERATOR_INERTIA * n * a0);
        out.generator_torque.push(t_gen);
        out.rotor_speed.push(wr);
        out.pitch.push(pitch);
        if i + 1 < len {
            let v1 = wind[i + 1];
            let vm = 0.5 * (v0 + v1);
            let k1 = a0;
            let k2 = accel(vm, wr + 0.5 * dt * k1, pitch, t_gen);
            let k3 = accel(vm, wr + 0.5 * dt * k2, pitch, t_gen);
            let k4 = accel(v1, wr + dt * k3, pitch, t_gen);
            wr += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            if wr < 0.0 {
                wr = 0.0;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cp_calibration_points() {
        // Design point: 0.482 at λ = 7.55, β = 0 (Jonkman et al. 2009 §7.1), within 0.5 %.
        assert!((power_coefficient(7.55, 0.0) / 0.482 - 1.0).abs() < 0.005);
        // Pitching reduces C_p.
        assert!(power_coefficient(6.14, 0.1) < power_coefficient(6.14, 0.0));
    }

    #[test]
    fn torque_law_regions() {
        assert_eq!(generator_torque_law(60.0, 0.0), 0.0);
        // Region 2: k ω² (0.0255764 N m/rpm² at 1000 rpm = 25 576 N m).
        let w = 1000.0 * PI / 30.0;
        assert!((generator_torque_law(w, 0.0) - 25576.4).abs() < 5.0);
        // Rated: 5 296 610 / 122.9096 = 43 093.6 N m.
        assert!((generator_torque_law(RATED_GEN_SPEED, 0.1) - RATED_TORQUE).abs() < 1.0);
        // Region 2½ meets region 2 continuously (≈ 1136.5 rpm).
        let tr = vs_trgnsp();
        assert!((tr * 30.0 / PI - 1136.5).abs() < 0.5);
    }

    #[test]
    fn steady_pitch_at_13_mps_is_calibrated() {
        let op = steady_state(13.0).unwrap();
        assert!(
            (op.pitch.to_degrees() - 6.60).abs() < 0.05,
            "{}",
            op.pitch.to_degrees()
        );
        assert!((op.hss_torque - RATED_TORQUE).abs() < 1.0);
    }

    #[test]
    fn out_of_range_winds_are_errors() {
        assert!(steady_state(2.0).is_err());
        assert!(steady_state(30.0).is_err());
        assert!(steady_state(f64::NAN).is_err());
    }

    #[test]
    fn constant_wind_stays_at_the_operating_point() {
        for v in [5.0, 9.0, 13.0, 20.0] {
            let op = steady_state(v).unwrap();
            let r = run_turbine(&vec![v; 2000], 0.05, v).unwrap();
            let last = *r.hss_torque.last().unwrap();
            assert!(
                (last / op.hss_torque - 1.0).abs() < 1e-3,
                "{v}: {last} vs {}",
                op.hss_torque
            );
        }
    }
}
