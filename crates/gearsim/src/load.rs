//! External load: wind turbulence → NREL 5-MW → high-speed-shaft torque →
//! the dimensionless force `F_var` of the gear model (DESIGN.md §2 "Wind").
//!
//! # Scaling (paper appendix A, eq. (fvar))
//!
//! ```text
//! F_var = (T − mean T) / (N r₁) / (K̄_m b_g)
//! ```
//!
//! with `N = 10` (the paper's normalisation constant), `r₁ = 0.05 m`,
//! `K̄_m = 3.8·10⁸ N/m`, `b_g = 10⁻⁴ m` (`m_c b_g ω_n² = K̄_m b_g`); 1 kN m of
//! torque fluctuation gives `F_var ≈ 0.053`. The mean is taken over the torque
//! samples that fall on the simulated interval `[0, t_end]`.
//!
//! # Time mapping
//!
//! [`TimeMapping::SamplePerStep`] (default): torque sample `i` acts at model
//! time `i Δt` (the paper's evident practice: in physical time three gear
//! revolutions last about 15 ms, over which the wind is constant).
//! [`TimeMapping::Scaled`]: torque time `s` seconds after the first sample acts
//! at model time `s · units_per_second`; physical time is
//! `units_per_second = ω_n = sqrt(K̄_m/m_c) ≈ 40 647 rad/s`
//! ([`NATURAL_FREQUENCY`]). Between samples `F_var` is linear; before `t = 0`
//! (warm-up) it is held at the first value.
//!
//! With the default wind sample time of 0.015 s and one sample per output
//! step, the paper's 40 201 samples carry 603 s of turbine response (the
//! standard 10-minute record).
use crate::error::GearsimError;
use crate::model::ExternalForce;
use crate::turbine::{run_turbine, steady_state};
use crate::turbulence::{generate_wind, Kaimal, TurbulenceClass, TurbulenceConfig};

/// `ω_n = sqrt(K̄_m / m_c)` of the paper's table (rad/s): the physical time of
/// one model time unit is `1/ω_n`.
pub const NATURAL_FREQUENCY: f64 = 40_647.0;

/// Constants of the torque → force scaling (paper appendix A table).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceScaling {
    /// Normalisation constant `N` (10).
    pub normalisation: f64,
    /// Pitch radius of the driving gear `r₁` (0.05 m).
    pub radius: f64,
    /// Mean mesh stiffness `K̄_m` (3.8e8 N/m).
    pub mesh_stiffness: f64,
    /// Backlash half-gap `b_g` (1e-4 m).
    pub half_gap: f64,
}

impl Default for ForceScaling {
    fn default() -> Self {
        ForceScaling {
            normalisation: 10.0,
            radius: 0.05,
            mesh_stiffness: 3.8e8,
            half_gap: 1e-4,
        }
    }
}

impl ForceScaling {
    /// Newton-metres of torque per unit of `F_var`.
    pub fn torque_per_unit_force(&self) -> f64 {
        self.normalisation * self.radius * self.mesh_stiffness * self.half_gap
    }
}

/// How torque time maps onto model time.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum TimeMapping {
    /// One torque sample per output step (default).
    #[default]
    SamplePerStep,
    /// Model time units per second of torque time (e.g. [`NATURAL_FREQUENCY`]).
    Scaled {
        /// Model units per second.
        units_per_second: f64,
    },
}

/// A uniformly sampled torque record (N m).
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueSeries {
    /// Sample time (s).
    pub dt: f64,
    /// Torque samples (N m).
    pub values: Vec<f64>,
}

/// Converts a torque record into `F_var` for a simulation of `samples`
/// output steps of `output_dt` model units.
pub fn torque_to_force(
    torque: &TorqueSeries,
    mapping: TimeMapping,
    scaling: &ForceScaling,
    samples: usize,
    output_dt: f64,
) -> Result<ExternalForce, GearsimError> {
    if torque.values.is_empty() {
        return Err(GearsimError::Torque("the torque record is empty".into()));
    }
    if let Some(v) = torque.values.iter().find(|v| !v.is_finite()) {
        return Err(GearsimError::Torque(format!(
            "the torque record has a non-finite sample ({v})"
        )));
    }
    let spacing = match mapping {
        TimeMapping::SamplePerStep => output_dt,
        TimeMapping::Scaled { units_per_second } => {
            if !(units_per_second.is_finite() && units_per_second > 0.0) {
                return Err(GearsimError::InvalidParameter(format!(
                    "the torque time scale must be positive (got {units_per_second} units per second)"
                )));
            }
            if !(torque.dt.is_finite() && torque.dt > 0.0) {
                return Err(GearsimError::Torque(format!(
                    "a scaled time mapping needs a uniform, positive torque sample time (got {} s)",
                    torque.dt
                )));
            }
            torque.dt * units_per_second
        }
    };
    let t_end = samples.saturating_sub(1) as f64 * output_dt;
    // Samples needed to cover [0, t_end].
    let needed = ((t_end / spacing) * (1.0 - 1e-12)).ceil() as usize + 1;
    if torque.values.len() < needed {
        return Err(GearsimError::Torque(format!(
            "the torque record has {} samples but the simulation needs {} to cover model time 0..{:.3}",
            torque.values.len(),
            needed,
            t_end
        )));
    }
    let used = &torque.values[..needed];
    let mean = used.iter().sum::<f64>() / used.len() as f64;
    let unit = scaling.torque_per_unit_force();
    if !(unit.is_finite() && unit > 0.0) {
        return Err(GearsimError::InvalidParameter(
            "the force-scaling constants must be positive".into(),
        ));
    }
    let values = used.iter().map(|t| (t - mean) / unit).collect();
    ExternalForce::new(spacing, values)
}

/// Synthetic wind load: Kaimal turbulence through the NREL 5-MW model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindLoad {
    /// Mean hub-height wind speed (m/s), within the turbine's 3–25 m/s range.
    pub mean_speed: f64,
    /// Turbulence class.
    pub class: TurbulenceClass,
    /// Seed of the turbulence.
    pub seed: u64,
    /// Wind and turbine sample time (s), default 0.015.
    pub dt: f64,
    /// Turbine spin-up discarded before the torque record starts (s), default 60.
    pub spin_up: f64,
    /// Rotor-averaging factor `γ` (default 1.3; 0 disables): the rotor sees
    /// the hub-height wind through a first-order low-pass of time constant
    /// `τ = γ R / V_hub` (R = 63 m), a one-parameter stand-in for the rotor
    /// admittance (spatial averaging over the 126 m disc removes the eddies
    /// smaller than the rotor; cf. Sørensen et al. 2002, Risø-R-1333). Without
    /// it the quasi-static rotor passes point-wind fluctuations up to the
    /// Nyquist frequency straight into the shaft torque.
    pub rotor_averaging: f64,
}

impl WindLoad {
    /// The paper-like wind load at `mean_speed` (class A, seed 0, 0.015 s, 60 s spin-up).
    pub fn new(mean_speed: f64) -> Self {
        WindLoad {
            mean_speed,
            class: TurbulenceClass::A,
            seed: 0,
            dt: 0.015,
            spin_up: 60.0,
            rotor_averaging: 1.3,
        }
    }

    /// The hub-height wind and high-speed-shaft torque records of `samples`
    /// samples (after the spin-up).
    pub fn torque(&self, samples: usize) -> Result<(Vec<f64>, TorqueSeries), GearsimError> {
        if !(self.spin_up.is_finite() && self.spin_up >= 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the turbine spin-up must be non-negative (got {} s)",
                self.spin_up
            )));
        }
        // Validate the operating range before generating anything.
        steady_state(self.mean_speed)?;
        let spin = (self.spin_up / self.dt).round() as usize;
        let wind = generate_wind(&TurbulenceConfig {
            spectrum: Kaimal::new(self.mean_speed, self.class)?,
            dt: self.dt,
            samples: samples + spin,
            seed: self.seed,
        })?;
        if !(self.rotor_averaging.is_finite() && self.rotor_averaging >= 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the rotor-averaging factor must be non-negative (got {})",
                self.rotor_averaging
            )));
        }
        let effective = rotor_effective_wind(&wind, self.dt, self.rotor_averaging, self.mean_speed);
        let resp = run_turbine(&effective, self.dt, self.mean_speed)?;
        Ok((
            wind[spin..].to_vec(),
            TorqueSeries {
                dt: self.dt,
                values: resp.hss_torque[spin..].to_vec(),
            },
        ))
    }
}

/// First-order low-pass `τ u̇_eff = u − u_eff`, `τ = γ R / V_mean`, discretised
/// exactly for piecewise-constant input and started at the mean speed.
pub fn rotor_effective_wind(wind: &[f64], dt: f64, gamma: f64, mean_speed: f64) -> Vec<f64> {
    if gamma == 0.0 {
        return wind.to_vec();
    }
    let tau = gamma * crate::turbine::ROTOR_RADIUS / mean_speed;
    let a = (-dt / tau).exp();
    let mut state = mean_speed;
    wind.iter()
        .map(|&u| {
            state = a * state + (1.0 - a) * u;
            state
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaling_constant() {
        // 10 · 0.05 · 3.8e8 · 1e-4 = 19 000 N m per unit force.
        assert!((ForceScaling::default().torque_per_unit_force() - 19_000.0).abs() < 1e-6);
    }

    #[test]
    fn torque_to_force_per_step_and_scaled() {
        let tq = TorqueSeries {
            dt: 0.01,
            values: vec![1000.0, 2000.0, 3000.0, 4000.0, 5000.0],
        };
        let f = torque_to_force(
            &tq,
            TimeMapping::SamplePerStep,
            &ForceScaling::default(),
            3,
            0.5,
        )
        .unwrap();
        assert_eq!(f.values.len(), 3);
        assert_eq!(f.spacing, 0.5);
        assert!((f.values[0] + 1000.0 / 19_000.0).abs() < 1e-15);
        assert!(f.values.iter().sum::<f64>().abs() < 1e-15);
        // 100 units per second: samples 1 unit apart; t_end = 2 needs 3 samples.
        let g = torque_to_force(
            &tq,
            TimeMapping::Scaled {
                units_per_second: 100.0,
            },
            &ForceScaling::default(),
            5,
            0.5,
        )
        .unwrap();
        assert_eq!(g.values.len(), 3);
        assert!((g.spacing - 1.0).abs() < 1e-12);
        // Too short.
        let e = torque_to_force(
            &tq,
            TimeMapping::SamplePerStep,
            &ForceScaling::default(),
            9,
            0.5,
        )
        .unwrap_err();
        assert!(e.to_string().contains("needs 9"));
    }
}
