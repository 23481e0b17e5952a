//! numpy ↔ Rust conversions, in one place: a 1-D float64 array is borrowed
//! when its memory is contiguous and copied otherwise; results are owned
//! vectors handed to numpy without a copy (`into_pyarray`).
use std::borrow::Cow;

use numpy::PyReadonlyArray1;

/// The samples of `a`: borrowed when contiguous, else copied once.
pub fn samples<'a>(a: &'a PyReadonlyArray1<'_, f64>) -> Cow<'a, [f64]> {
    match a.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(a.as_array().iter().copied().collect()),
    }
}
