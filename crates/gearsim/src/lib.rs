//! Simulator of a single-stage spur-gear pair with backlash, time-varying mesh
//! stiffness, static transmission error, a cracked tooth and wind-turbulence
//! load (paper section 4 and appendix A; DESIGN.md §2 fixes the meanings).
//!
//! - [`model`]: the dimensionless equation of motion and its parameters.
//! - [`ode`]: the adaptive Dormand–Prince 5(4) integrator with dense output
//!   and discontinuity handling.
//! - [`simulate`]: warm-up, output grid, acceleration from the equation.
//! - [`turbulence`]: seeded IEC 61400-1 Kaimal turbulence at hub height.
//! - [`turbine`]: NREL 5-MW rotor, drivetrain and baseline controller.
//! - [`load`]: torque → `F_var` scaling and the torque-time mapping.
//! - [`torque`]: OpenFAST `.out` / `.outb` and CSV torque channels.
//! - [`scenario`]: presets (the paper's figures) and the 18-scenario grid.
//! - [`speed`]: prescribed varying speed of the driving shaft.
//! - [`measurement`]: tachometer, structural transfer path and noise.
//!
//! ```
//! let out = gearsim::scenario::preset("steady-cracked")?.run()?;
//! assert_eq!(out.signal.acc.len(), 40201);
//! # Ok::<(), gearsim::GearsimError>(())
//! ```
#![deny(missing_docs)]

pub mod error;
pub mod load;
pub mod measurement;
pub mod model;
pub mod ode;
pub mod scenario;
pub mod simulate;
pub mod speed;
pub mod torque;
pub mod turbine;
pub mod turbulence;

pub use error::GearsimError;
pub use load::{ForceScaling, TimeMapping, TorqueSeries, WindLoad};
pub use model::{Backlash, Crack, Excitation, ExternalForce, GearModel, GearParams};
pub use ode::Tolerances;
pub use scenario::{preset, presets, Load, Scenario, ScenarioOutput};
pub use simulate::{simulate_gear, simulate_gear_with_speed, GearSignal, GearSimConfig};
pub use speed::SpeedProfile;
pub use turbulence::TurbulenceClass;
