//! Errors of the Rust core as Python exceptions, in one place: every error
//! of the core is a one-sentence `ValueError` (the core's message, with its
//! causes when it has any); a cancelled computation surfaces as the signal's
//! own exception (`KeyboardInterrupt`, see [`crate::interrupt`]).
use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

/// A `ValueError` with the error's message (`{:#}`: an `anyhow` error's
/// causes joined by `: `).
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{e:#}"))
}
