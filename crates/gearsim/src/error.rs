//! The error type of the `gearsim` crate.
use std::path::PathBuf;

/// Everything that can go wrong in `gearsim`; every message is one sentence.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GearsimError {
    /// A parameter is out of its valid range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A scenario preset name is not known.
    #[error("unknown preset '{name}' (known presets: {known})")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// The known names, comma separated.
        known: String,
    },
    /// The integrator could not proceed.
    #[error("integration failed: {0}")]
    Integration(String),
    /// A torque file could not be read or understood.
    #[error("cannot read torque file {path}: {reason}")]
    TorqueFile {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The torque series does not fit the simulation.
    #[error("torque series unusable: {0}")]
    Torque(String),
    /// The turbine model has no operating point for the request.
    #[error("turbine model: {0}")]
    Turbine(String),
}
