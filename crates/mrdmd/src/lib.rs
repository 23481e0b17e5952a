//! Dynamic mode decomposition (DMD), its multi-resolution variant (mrDMD) and
//! time-delay (Hankel) embeddings of scalar signals.
//!
//! Paper sections 3.1-3.3 (Algorithms 1 and 2); semantics follow PyDMD's
//! `DMD` and `MrDMD` as fixed in DESIGN.md section 2.
//!
//! - [`Dmd`]: one DMD ([`Rank`] rules, projected or exact modes).
//! - [`Mrdmd`]: the multi-resolution DMD of a snapshot matrix.
//! - [`hankel`]: the time-delay embedding of a scalar signal.
//! - [`memory`]: a time-delay mrDMD's peak memory, estimated before it runs.
//! - [`TimeDelayMrdmd`]: the engine interface used by the damage pipeline;
//!   [`DenseEngine`] is the reference implementation.
#![deny(missing_docs)]

pub mod compat;
pub mod dmd;
pub mod engine;
pub mod error;
pub mod hankel;
pub mod hankel_engine;
pub mod memory;
pub mod mrdmd;
pub mod rank;

pub use dmd::{Dmd, DmdOptions, ModeKind};
pub use engine::{
    BinSummary, Decomposition, DenseEngine, Fit, Request, TimeDelayMrdmd, ROUNDING_LIMITED_RATIO,
};
pub use error::{Error, Result};
pub use hankel::hankel;
pub use hankel_engine::{HankelEngine, HankelMode, HankelOptions};
pub use memory::{estimate_peak_memory, EngineKind, MemoryEstimate};
pub use mrdmd::{Bin, Mrdmd, MrdmdOptions};
pub use rank::Rank;

/// Complex double, as used for eigenvalues, modes and amplitudes.
pub use faer::c64;
