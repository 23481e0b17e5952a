//! The mrDMD engines by name, for the command line and the Python bindings.
//!
//! - `dense`: the reference engine (materialised Hankel matrix, one SVD per
//!   bin; PyDMD semantics). Memory `8·(d+1)·(n−d)` bytes and more; out of
//!   reach at paper scale.
//! - `hankel`: the structure-exploiting engine (no Hankel matrix; Gram
//!   matrices from lagged products; only the bins the request needs). Same
//!   answers as `dense` (tested to 1e-6 relative, observed ≤ 1.2e-9), except
//!   that singular values below ≈1.5e-8 of the largest are not resolved.
//! - `hankel-fast`: `hankel` with an estimated rank threshold and iterative
//!   eigenvectors; pays only when few modes are kept (fixed/energy ranks).

use mrdmd::{DenseEngine, HankelEngine, HankelMode, TimeDelayMrdmd};

/// Names accepted by [`by_name`].
pub const NAMES: &[&str] = &["hankel", "dense", "hankel-fast"];

/// The default engine for `detect` and `demo`.
pub const DEFAULT: &str = "hankel";

/// The engine called `name`.
pub fn by_name(name: &str) -> Option<Box<dyn TimeDelayMrdmd>> {
    by_name_within(name, None)
}

/// The engine called `name` whose accuracy fallbacks may allocate at most
/// `fallback_bytes` beyond the estimate checked before the run (`hankel`
/// engines: [`HankelOptions::fallback_memory`](mrdmd::HankelOptions); a
/// larger explicit refit fails with one sentence instead of being killed
/// for memory). `None`: no limit.
pub fn by_name_within(name: &str, fallback_bytes: Option<u64>) -> Option<Box<dyn TimeDelayMrdmd>> {
    match name {
        "dense" => Some(Box::new(DenseEngine)),
        "hankel" => Some(Box::new(
            HankelEngine::new(HankelMode::Exact).with_fallback_memory(fallback_bytes),
        )),
        "hankel-fast" => Some(Box::new(
            HankelEngine::new(HankelMode::Fast).with_fallback_memory(fallback_bytes),
        )),
        _ => None,
    }
}
