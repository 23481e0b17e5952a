//! Time-delay (Hankel) embedding of a scalar signal (paper section 3.3,
//! eq. (time-delay-snapshots)).
//!
//! With delay `d`, snapshot `i` is `ỹ_i = [y_i, y_{i+1}, …, y_{i+d}]ᵀ`
//! (length `d + 1`) for `i = 0 … n − d − 1`, so `n − d` snapshots
//! (DESIGN.md §2; paper App. B: length = delay + 15000 gives 15000 snapshots).

use faer::Mat;

use crate::error::{Error, Result};

/// Shape `(rows, snapshots) = (d + 1, n − d)` of the embedding, or an error
/// when fewer than two snapshots remain.
pub fn embedding_shape(len: usize, delay: usize) -> Result<(usize, usize)> {
    if len == 0 {
        return Err(Error::Empty);
    }
    if delay + 2 > len {
        return Err(Error::DelayTooLong { delay, len });
    }
    Ok((delay + 1, len - delay))
}

/// Checks a signal for non-finite samples.
pub fn check_signal(signal: &[f64]) -> Result<()> {
    if signal.is_empty() {
        return Err(Error::Empty);
    }
    if let Some((index, &value)) = signal.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFinite { index, value });
    }
    Ok(())
}

/// The Hankel matrix `H[r, i] = y[i + r]` of shape `(d + 1) × (n − d)`.
pub fn hankel(signal: &[f64], delay: usize) -> Result<Mat<f64>> {
    check_signal(signal)?;
    let (rows, cols) = embedding_shape(signal.len(), delay)?;
    Ok(Mat::from_fn(rows, cols, |r, i| signal[i + r]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_and_entries() {
        let y: Vec<f64> = (0..10).map(|v| v as f64).collect();
        let h = hankel(&y, 6).unwrap();
        assert_eq!((h.nrows(), h.ncols()), (7, 4));
        assert_eq!(h[(0, 0)], 0.0);
        assert_eq!(h[(6, 3)], 9.0);
        assert_eq!(h[(2, 1)], 3.0);
    }

    #[test]
    fn delay_too_long() {
        let y = [1.0; 10];
        assert!(hankel(&y, 8).is_ok());
        let e = hankel(&y, 9).unwrap_err().to_string();
        assert_eq!(e, "the delay 9 must be smaller than the signal length 10 minus one (at least two snapshots are needed)");
        let e = hankel(&[1.0, f64::INFINITY, 2.0], 0)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "sample 1 is not a finite number (inf)");
    }
}
