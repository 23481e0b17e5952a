//! The error type of the `mrdmd` crate.

/// Everything that can go wrong in DMD, mrDMD and the time-delay embedding.
///
/// Every message is one sentence that names the offending quantity.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The input holds no data.
    #[error("the input is empty")]
    Empty,
    /// A sample is NaN or infinite.
    #[error("sample {index} is not a finite number ({value})")]
    NonFinite {
        /// Position of the first non-finite value (flat, column-major for matrices).
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The delay leaves no room for snapshots.
    #[error("the delay {delay} must be smaller than the signal length {len} minus one (at least two snapshots are needed)")]
    DelayTooLong {
        /// Requested delay `d`.
        delay: usize,
        /// Signal length `n`.
        len: usize,
    },
    /// DMD needs at least two snapshots in every window.
    #[error("{what}: {snapshots} snapshot(s) are too few, at least {needed} are needed")]
    TooFewSnapshots {
        /// Which window ran short (e.g. "level 3, bin 0").
        what: String,
        /// Snapshots available.
        snapshots: usize,
        /// Snapshots needed.
        needed: usize,
    },
    /// An SVD rank rule that makes no sense.
    #[error("invalid SVD rank {0}: use 0 (optimal hard threshold), a fraction in (0, 1) (energy), an integer >= 1 (fixed rank) or -1 (no truncation)")]
    InvalidRank(String),
    /// An invalid mrDMD parameter.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A linear-algebra kernel did not converge.
    #[error("{0} did not converge")]
    NoConvergence(&'static str),
    /// The caller's cancel flag was set
    /// ([`crate::TimeDelayMrdmd::decompose_cancellable`]); checked between bins.
    #[error("the mrDMD was cancelled")]
    Cancelled,
    /// A fallback would allocate more than the engine's fallback allowance
    /// ([`crate::HankelOptions::fallback_memory`]); nothing is allocated.
    #[error("{what} needs its explicit data (a {rows} × {cols} matrix, about {} more) because the Gram does not resolve it, more than the {} the memory budget leaves for it", bytes(*need), bytes(*allowed))]
    MemoryBudget {
        /// Which bin (e.g. "level 0, bin 0").
        what: String,
        /// Its rows `d + 1`.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// The bytes it needs.
        need: u64,
        /// The allowance in bytes.
        allowed: u64,
    },
}

/// `bytes` in decimal units for messages (`12 kB`, `3.4 MB`, `6.35 GB`).
pub fn bytes(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= 1e9 {
        format!("{:.2} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", b / 1e3)
    }
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, Error>;
