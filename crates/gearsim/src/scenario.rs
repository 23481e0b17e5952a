//! Scenarios: gear parameters + crack + load, the paper's presets and the
//! 18-scenario grid (paper sections 4.3, 5.1 and appendix A).
//!
//! | preset | paper |
//! |---|---|
//! | `steady-healthy`, `steady-cracked` | steady load, Fig. "signal_nowind" a/b |
//! | `wind5-healthy`, `wind5-cracked` | 5 m/s, Figs. "signal_wind5", "wind_5_1080" |
//! | `wind13-healthy`, `wind13-cracked` | 13 m/s, Figs. "signal_wind", "wind_1080" |
//! | `grid-e{1,2,3}-s{10,13,16}-w{5,13}` | the 18 scenarios of appendix A |
//!
//! Cracked presets use severity 0.13 and excitation setting 1. Wind presets
//! use turbulence class A and seed 0, so a healthy and a cracked preset at the
//! same wind see the same torque record and differ only by the damage.
use crate::error::GearsimError;
use crate::load::{torque_to_force, ForceScaling, TimeMapping, TorqueSeries, WindLoad};
use crate::model::{Crack, Excitation, ExternalForce, GearParams, OUTPUT_STEP, PAPER_SAMPLES};
use crate::ode::Tolerances;
use crate::simulate::{simulate_gear_with_speed, GearSignal, GearSimConfig};
use crate::speed::SpeedProfile;

/// The external load of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub enum Load {
    /// `F_var = 0`.
    Steady,
    /// Synthetic Kaimal turbulence through the NREL 5-MW model.
    Wind(WindLoad),
    /// A given torque record (e.g. from an OpenFAST run).
    Torque {
        /// The record (N m).
        series: TorqueSeries,
        /// Its mapping onto model time.
        mapping: TimeMapping,
    },
}

/// A complete simulation request.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Internal-excitation setting.
    pub excitation: Excitation,
    /// Crack severity (`None`: healthy).
    pub severity: Option<f64>,
    /// External load.
    pub load: Load,
    /// Output samples (40201).
    pub samples: usize,
    /// Output step (0.015).
    pub dt: f64,
    /// Integrator tolerances.
    pub tolerances: Tolerances,
    /// Torque → force scaling constants.
    pub scaling: ForceScaling,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            excitation: Excitation::First,
            severity: None,
            load: Load::Steady,
            samples: PAPER_SAMPLES,
            dt: OUTPUT_STEP,
            tolerances: Tolerances::default(),
            scaling: ForceScaling::default(),
        }
    }
}

/// The result of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioOutput {
    /// The gear signal.
    pub signal: GearSignal,
    /// The force `F_var` that drove it, if any.
    pub force: Option<ExternalForce>,
    /// The torque record (N m), if any.
    pub torque: Option<TorqueSeries>,
    /// The hub-height wind (m/s), for synthetic wind.
    pub wind: Option<Vec<f64>>,
}

impl Scenario {
    /// The gear configuration and the load records of this scenario.
    pub fn build(&self) -> Result<(GearSimConfig, ScenarioOutputParts), GearsimError> {
        let crack = match self.severity {
            None => None,
            Some(s) => Some(Crack::new(s)?),
        };
        let (torque, wind) = match &self.load {
            Load::Steady => (None, None),
            Load::Wind(w) => {
                let (wind, tq) = w.torque(self.samples)?;
                (Some(tq), Some(wind))
            }
            Load::Torque { series, .. } => (Some(series.clone()), None),
        };
        let mapping = match &self.load {
            Load::Torque { mapping, .. } => *mapping,
            _ => TimeMapping::SamplePerStep,
        };
        let force = match &torque {
            None => None,
            Some(t) => Some(torque_to_force(
                t,
                mapping,
                &self.scaling,
                self.samples,
                self.dt,
            )?),
        };
        let params = GearParams::with_excitation(self.excitation);
        let warmup = 2.0 * params.revolution_period();
        let cfg = GearSimConfig {
            params,
            crack,
            force: force.clone(),
            samples: self.samples,
            dt: self.dt,
            warmup,
            tolerances: self.tolerances,
        };
        Ok((
            cfg,
            ScenarioOutputParts {
                force,
                torque,
                wind,
            },
        ))
    }

    /// Runs the scenario.
    pub fn run(&self) -> Result<ScenarioOutput, GearsimError> {
        self.run_with_speed(SpeedProfile::Constant)
    }

    /// Runs the scenario with the driving shaft at the prescribed speed
    /// `speed` ([`crate::speed`]).
    pub fn run_with_speed(&self, speed: SpeedProfile) -> Result<ScenarioOutput, GearsimError> {
        let (cfg, parts) = self.build()?;
        let signal = simulate_gear_with_speed(&cfg, speed)?;
        Ok(ScenarioOutput {
            signal,
            force: parts.force,
            torque: parts.torque,
            wind: parts.wind,
        })
    }
}

/// The load records of a built scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioOutputParts {
    /// `F_var`.
    pub force: Option<ExternalForce>,
    /// Torque (N m).
    pub torque: Option<TorqueSeries>,
    /// Wind (m/s).
    pub wind: Option<Vec<f64>>,
}

/// A named preset.
#[derive(Clone, Debug, PartialEq)]
pub struct Preset {
    /// Its name.
    pub name: String,
    /// One line saying what it is.
    pub description: String,
    /// The scenario.
    pub scenario: Scenario,
}

fn wind_scenario(speed: Option<f64>, severity: Option<f64>, excitation: Excitation) -> Scenario {
    Scenario {
        excitation,
        severity,
        load: match speed {
            None => Load::Steady,
            Some(v) => Load::Wind(WindLoad::new(v)),
        },
        ..Scenario::default()
    }
}

/// All presets: the six headline scenarios, then the 18-scenario grid.
pub fn presets() -> Vec<Preset> {
    let mut out = Vec::new();
    for (tag, speed, what) in [
        ("steady", None, "steady load"),
        ("wind5", Some(5.0), "turbulent wind 5 m/s (class A, seed 0)"),
        (
            "wind13",
            Some(13.0),
            "turbulent wind 13 m/s (class A, seed 0)",
        ),
    ] {
        for (health, sev) in [("healthy", None), ("cracked", Some(0.13))] {
            out.push(Preset {
                name: format!("{tag}-{health}"),
                description: format!(
                    "{what}, {}",
                    if sev.is_some() {
                        "cracked tooth (severity 0.13)"
                    } else {
                        "healthy gear"
                    }
                ),
                scenario: wind_scenario(speed, sev, Excitation::First),
            });
        }
    }
    out.extend(scenario_grid());
    out
}

/// The 18 scenarios of appendix A: 3 excitation settings × 3 severities × 2 winds.
pub fn scenario_grid() -> Vec<Preset> {
    let mut out = Vec::new();
    for e in Excitation::ALL {
        for s in Crack::SEVERITIES {
            for w in [5.0, 13.0] {
                out.push(Preset {
                    name: format!(
                        "grid-e{}-s{:02}-w{}",
                        e.number(),
                        (s * 100.0).round() as u32,
                        w as u32
                    ),
                    description: format!(
                        "grid: excitation setting {}, severity {s:.2}, wind {w} m/s",
                        e.number()
                    ),
                    scenario: wind_scenario(Some(w), Some(s), e),
                });
            }
        }
    }
    out
}

/// The preset called `name`.
pub fn preset(name: &str) -> Result<Scenario, GearsimError> {
    let all = presets();
    all.iter()
        .find(|p| p.name == name)
        .map(|p| p.scenario.clone())
        .ok_or_else(|| GearsimError::UnknownPreset {
            name: name.to_string(),
            known: {
                let mut names: Vec<String> = all.iter().take(6).map(|p| p.name.clone()).collect();
                names.push("grid-e{1,2,3}-s{10,13,16}-w{5,13}".into());
                names.join(", ")
            },
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_and_grid() {
        let all = presets();
        assert_eq!(all.len(), 6 + 18);
        assert_eq!(scenario_grid().len(), 18);
        let g = preset("grid-e2-s16-w13").unwrap();
        assert_eq!(g.excitation, Excitation::Second);
        assert_eq!(g.severity, Some(0.16));
        assert!(matches!(g.load, Load::Wind(w) if w.mean_speed == 13.0));
        let e = preset("nope").unwrap_err().to_string();
        assert!(
            e.contains("unknown preset 'nope'") && e.contains("steady-healthy"),
            "{e}"
        );
        // Names are unique.
        let mut names: Vec<_> = all.iter().map(|p| p.name.clone()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 24);
    }
}
