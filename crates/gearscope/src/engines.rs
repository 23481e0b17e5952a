//! The mrDMD engines by name, for the command line and the Python bindings.
//!
//! - `dense`: the reference engine (materialised Hankel matrix, one SVD per
//!   bin; PyDMD semantics).

use mrdmd::{DenseEngine, TimeDelayMrdmd};

/// Names accepted by [`by_name`].
pub const NAMES: &[&str] = &["dense"];

/// The default engine for `detect`.
pub const DEFAULT: &str = "dense";

/// The engine called `name`.
pub fn by_name(name: &str) -> Option<Box<dyn TimeDelayMrdmd>> {
    match name {
        "dense" => Some(Box::new(DenseEngine)),
        _ => None,
    }
}
