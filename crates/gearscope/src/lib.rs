//! gearscope: damage detection in wind-turbine gearboxes with the
//! multi-resolution dynamic mode decomposition.
//!
//! This crate composes the numerical core ([`mrdmd`]), signal processing
//! ([`sigproc`]) and the simulator ([`gearsim`]) into the damage-detection
//! pipeline, file I/O, figures and the command-line tool.

pub mod angle;
pub mod batch;
pub mod channels;
pub mod commands;
pub mod detection;
pub mod engines;
pub mod evaluate;
pub mod io;
pub mod memory;
pub mod out_lock;
pub mod pipeline;
pub mod plan;
pub mod plot;
pub mod progress;
pub mod protocol;
pub mod recording;
pub mod report;
pub mod resources;
