//! Rank rules of the truncated SVD (PyDMD's `svd_rank`).

use crate::error::{Error, Result};

/// How many singular triplets the truncated SVD keeps.
///
/// The rules are those of PyDMD's `svd_rank` argument
/// (`pydmd.utils._compute_rank`), one variant each instead of one overloaded
/// number:
///
/// | variant | PyDMD | rank |
/// |---|---|---|
/// | [`Rank::OptimalHardThreshold`] | `0` | `#{σ_i > τ}`, `τ = ω(β)·median(σ)`, at least 1 |
/// | [`Rank::Energy(f)`](Rank::Energy) | `0 < f < 1` | smallest `r` with `Σ_{i<r} σ_i² / Σ σ_i² ≥ f` (numpy `searchsorted(cum, f) + 1`) |
/// | [`Rank::Fixed(r)`](Rank::Fixed) | integer `r ≥ 1` | `min(r, #σ)` |
/// | [`Rank::Full`] | `-1` | `min(rows, cols)` |
///
/// The optimal hard threshold is Gavish & Donoho, "The optimal hard
/// threshold for singular values is 4/√3", IEEE Trans. Inf. Theory 60(8),
/// 2014, doi:10.1109/TIT.2014.2323359, with the approximation
/// `ω(β) = 0.56β³ − 0.95β² + 1.82β + 1.43` for unknown noise and
/// `β = min(rows, cols) / max(rows, cols)` (DESIGN.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Rank {
    /// Gavish–Donoho optimal hard threshold on the median singular value.
    #[default]
    OptimalHardThreshold,
    /// Smallest rank whose cumulative energy fraction reaches the value in (0, 1).
    Energy(f64),
    /// A fixed rank (capped at the number of singular values).
    Fixed(usize),
    /// No truncation.
    Full,
}

impl Rank {
    /// Parses PyDMD's numeric convention: `0`, a float in `(0, 1)`, an
    /// integer `≥ 1`, or `-1`.
    pub fn from_pydmd(value: f64) -> Result<Rank> {
        if !value.is_finite() {
            return Err(Error::InvalidRank(value.to_string()));
        }
        if value == 0.0 {
            Ok(Rank::OptimalHardThreshold)
        } else if value == -1.0 {
            Ok(Rank::Full)
        } else if value > 0.0 && value < 1.0 {
            Ok(Rank::Energy(value))
        } else if value >= 1.0 && value.fract() == 0.0 {
            Ok(Rank::Fixed(value as usize))
        } else {
            Err(Error::InvalidRank(value.to_string()))
        }
    }

    /// Parses the command-line spelling: PyDMD's numbers or the words
    /// `oht`/`optimal`, `full`/`none`, `energy:F`, `fixed:R`.
    pub fn parse(text: &str) -> Result<Rank> {
        let t = text.trim().to_ascii_lowercase();
        match t.as_str() {
            "oht" | "optimal" | "auto" => return Ok(Rank::OptimalHardThreshold),
            "full" | "none" => return Ok(Rank::Full),
            _ => {}
        }
        if let Some(f) = t.strip_prefix("energy:") {
            let f: f64 = f.parse().map_err(|_| Error::InvalidRank(text.into()))?;
            return match Rank::from_pydmd(f)? {
                r @ Rank::Energy(_) => Ok(r),
                _ => Err(Error::InvalidRank(text.into())),
            };
        }
        if let Some(r) = t.strip_prefix("fixed:") {
            let r: usize = r.parse().map_err(|_| Error::InvalidRank(text.into()))?;
            if r == 0 {
                return Err(Error::InvalidRank(text.into()));
            }
            return Ok(Rank::Fixed(r));
        }
        let v: f64 = t.parse().map_err(|_| Error::InvalidRank(text.into()))?;
        Rank::from_pydmd(v)
    }

    /// Checks the parameter of the rule.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Rank::Energy(f) if !(f > 0.0 && f < 1.0) => Err(Error::InvalidRank(f.to_string())),
            Rank::Fixed(0) => Err(Error::InvalidRank("0 (fixed)".into())),
            _ => Ok(()),
        }
    }

    /// The rank this rule gives for singular values `sigma` (non-increasing)
    /// of a `rows × cols` matrix.
    pub fn select(&self, sigma: &[f64], rows: usize, cols: usize) -> usize {
        let k = sigma.len();
        if k == 0 {
            return 0;
        }
        match *self {
            Rank::OptimalHardThreshold => {
                let tau = optimal_hard_threshold(sigma, rows, cols);
                sigma.iter().filter(|&&s| s > tau).count().max(1)
            }
            Rank::Energy(f) => {
                let total: f64 = sigma.iter().map(|s| s * s).sum();
                if !(total > 0.0) {
                    return 1;
                }
                // numpy: cumsum(s**2 / total); searchsorted(cum, f) + 1
                let mut cum = 0.0;
                let mut below = 0;
                for s in sigma {
                    cum += s * s / total;
                    if cum < f {
                        below += 1;
                    } else {
                        break;
                    }
                }
                (below + 1).min(k)
            }
            Rank::Fixed(r) => r.min(k),
            Rank::Full => rows.min(cols).min(k),
        }
    }
}

/// The Gavish–Donoho coefficient `ω(β) = 0.56β³ − 0.95β² + 1.82β + 1.43`.
pub fn omega_of_beta(beta: f64) -> f64 {
    0.56 * beta.powi(3) - 0.95 * beta.powi(2) + 1.82 * beta + 1.43
}

/// The hard threshold `τ = ω(β)·median(σ)` with `β = min(rows, cols) / max(rows, cols)`.
///
/// The median is numpy's: the mean of the two central values for an even count.
pub fn optimal_hard_threshold(sigma: &[f64], rows: usize, cols: usize) -> f64 {
    let (a, b) = if rows <= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let beta = a as f64 / b as f64;
    omega_of_beta(beta) * median(sigma)
}

/// numpy's median of a slice (any order).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constructed spectrum: 5 large values over a flat noise floor of 1.
    fn spectrum() -> Vec<f64> {
        let mut s = vec![100.0, 50.0, 20.0, 10.0, 5.0];
        s.extend(std::iter::repeat(1.0).take(95));
        s
    }

    #[test]
    fn optimal_hard_threshold_on_constructed_spectrum() {
        let s = spectrum();
        // square: beta = 1, omega = 0.56 - 0.95 + 1.82 + 1.43 = 2.86, median 1
        assert!((omega_of_beta(1.0) - 2.86).abs() < 1e-15);
        assert_eq!(Rank::OptimalHardThreshold.select(&s, 100, 100), 5);
        // beta = 0.5: omega = 0.07 - 0.2375 + 0.91 + 1.43 = 2.1725; 5 > 2.17
        assert!((omega_of_beta(0.5) - 2.1725).abs() < 1e-14);
        assert_eq!(Rank::OptimalHardThreshold.select(&s, 200, 100), 5);
        // all equal: nothing above threshold, rank forced to 1
        assert_eq!(Rank::OptimalHardThreshold.select(&[1.0; 10], 10, 10), 1);
    }

    #[test]
    fn energy_rank_matches_searchsorted() {
        // energies 16, 9, 4, 1 over 30: cum = .5333, .8333, .9667, 1
        let s = [4.0, 3.0, 2.0, 1.0];
        assert_eq!(Rank::Energy(0.5).select(&s, 4, 4), 1);
        assert_eq!(Rank::Energy(0.6).select(&s, 4, 4), 2);
        assert_eq!(Rank::Energy(0.9).select(&s, 4, 4), 3);
        assert_eq!(Rank::Energy(0.99).select(&s, 4, 4), 4);
        // exactly on a cumulative value: searchsorted(side=left) keeps it
        let s2 = [1.0, 1.0, 1.0, 1.0];
        assert_eq!(Rank::Energy(0.5).select(&s2, 4, 4), 2);
    }

    #[test]
    fn fixed_and_full() {
        let s = spectrum();
        assert_eq!(Rank::Fixed(3).select(&s, 100, 100), 3);
        assert_eq!(Rank::Fixed(1000).select(&s, 100, 100), 100);
        assert_eq!(Rank::Full.select(&s, 100, 300), 100);
    }

    #[test]
    fn parsing_follows_pydmd_numbers() {
        assert_eq!(Rank::from_pydmd(0.0).unwrap(), Rank::OptimalHardThreshold);
        assert_eq!(Rank::from_pydmd(-1.0).unwrap(), Rank::Full);
        assert_eq!(Rank::from_pydmd(0.9).unwrap(), Rank::Energy(0.9));
        assert_eq!(Rank::from_pydmd(12.0).unwrap(), Rank::Fixed(12));
        assert!(Rank::from_pydmd(1.5).is_err());
        assert!(Rank::from_pydmd(-2.0).is_err());
        assert_eq!(Rank::parse("energy:0.99").unwrap(), Rank::Energy(0.99));
        assert_eq!(Rank::parse("fixed:4").unwrap(), Rank::Fixed(4));
        assert_eq!(Rank::parse("oht").unwrap(), Rank::OptimalHardThreshold);
        let e = Rank::parse("banana").unwrap_err().to_string();
        assert!(e.contains("invalid SVD rank banana"), "{e}");
    }

    #[test]
    fn median_is_numpy_median() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
