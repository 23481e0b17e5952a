//! The one error type of the `sigproc` crate.

/// Everything that can go wrong in `sigproc`; each message is one sentence.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The input signal has no samples.
    #[error("the signal is empty")]
    Empty,
    /// The input holds a NaN or an infinity.
    #[error("the signal contains a non-finite value ({value}) at sample {index}")]
    NonFinite {
        /// Index of the first non-finite sample.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The signal is too short for the requested operation.
    #[error("the signal has {len} samples but at least {needed} are needed for {what}")]
    TooShort {
        /// Length of the signal.
        len: usize,
        /// Minimum length needed.
        needed: usize,
        /// What needed them.
        what: &'static str,
    },
    /// A parameter is out of its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// Why the value is invalid.
        reason: String,
    },
    /// The averaging period is longer than the signal.
    #[error("the period ({period} samples) is longer than the signal ({len} samples)")]
    PeriodTooLong {
        /// Period in samples.
        period: f64,
        /// Length of the signal.
        len: usize,
    },
    /// Fewer whole segments than needed for an average.
    #[error("the signal holds {found} whole period(s) but time-synchronous averaging needs at least {needed}")]
    TooFewSegments {
        /// Whole segments found.
        found: usize,
        /// Minimum needed.
        needed: usize,
    },
    /// A constant signal has no oscillation to decompose.
    #[error("the signal is constant (every sample equals {value}), so it has no intrinsic mode functions to extract")]
    ConstantSignal {
        /// The constant value.
        value: f64,
    },
    /// Tachometer pulse times are not strictly increasing or lie outside the signal.
    #[error("invalid tachometer pulses: {reason}")]
    InvalidPulses {
        /// Why the pulses are invalid.
        reason: String,
    },
    /// The spline knots are not strictly increasing or too few.
    #[error("invalid spline knots: {reason}")]
    InvalidKnots {
        /// Why the knots are invalid.
        reason: String,
    },
}

/// Returns `Err(NonFinite)` at the first NaN/Inf and `Err(Empty)` for an empty slice.
pub(crate) fn check_finite(x: &[f64]) -> Result<(), Error> {
    if x.is_empty() {
        return Err(Error::Empty);
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite {
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}

/// Checks a sampling interval: finite and strictly positive.
pub(crate) fn check_dt(dt: f64) -> Result<(), Error> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "dt",
            reason: format!("the sampling interval must be finite and positive, got {dt}"),
        })
    }
}
