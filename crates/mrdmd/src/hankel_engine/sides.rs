//! Which side of a bin's Hankel data the `hankel` engine fits from (project
//! issue 22; paper section 3.3, the time-delay embedding; DESIGN.md §6).
//!
//! A bin of a delay-`d` embedding holds `m = d + 1` rows and `L` columns
//! (snapshots); DMD needs the SVD of its `X` (`m × (L−1)`). There are two
//! ways to get it:
//!
//! - **Snapshot side** ([`Side::Snapshots`]): the `L × L` Gram `XᵀX` from the
//!   signal's lagged products and its symmetric eigen-decomposition (the
//!   engine's original path, with its accuracy checks and fallbacks). At
//!   least `4/3 L³` flops (the tridiagonal reduction; the eigenvectors and
//!   the corrections only add) and `8 L²` bytes (`16 L²` for exact modes,
//!   which form the Gram a second time).
//! - **Row side** ([`Side::Rows`]): the bin's materialised data
//!   (`8 m L` bytes) and its thin SVD with SVD accuracy (so none of the
//!   Gram's fallbacks), LAPACK's route for a wide matrix: with `n = L − 1`
//!   and `m ≤ n`, the Householder QR `Xᵀ = Q₁ R₁` (`2 n m²`), the SVD of
//!   the `m × m` `R₁` (`≈ 22 m³`, Golub & Van Loan, *Matrix Computations*,
//!   3rd ed., table 5.4.1), the retained right singular vectors
//!   `V = Q₁ [U_R; 0]` (`≤ 4 n m²`) and `Ȳ V` (`≤ 2 n m²`): `8 n m² + 22 m³`
//!   flops and `8 (2 m L + n m + m²)` bytes (the data, `Xᵀ`, `V`, the SVD).
//!   For `m > n` a Householder QR of the data first (`2 m L² − 2/3 L³`),
//!   the SVD of the `L × (L−1)` factor (`22 n³`) and `R_y V` (`≤ 2 n³`),
//!   `8 (m L + 2 L² + n²)` bytes.
//!
//! The engine takes the row side when it needs both fewer flops and fewer
//! bytes than the snapshot side's least cost ([`choose_side`]), which
//! happens when `d + 1` is below about `0.28 L` (paper's test-rig protocol,
//! Table B: `433 × 15001`, rows for the first bins of levels 0–3 at
//! `L = 15001 … 1876`, the Gram from level 4's `L = 938` on). At the paper's
//! own shape (`32001 × 8201`) every bin is on the snapshot side.

use crate::ModeKind;

/// One side's estimated cost of a bin fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideCost {
    /// Floating-point operations (leading terms).
    pub flops: f64,
    /// Bytes of the largest matrices alive at once.
    pub bytes: f64,
}

/// Where a bin's SVD comes from (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The `L × L` Gram of the bin's snapshots.
    Snapshots,
    /// The thin SVD of the bin's materialised `(d+1) × L` data.
    Rows,
}

/// The snapshot side's least cost for a bin of `len` columns.
pub fn snapshot_side_cost(len: usize, modes: ModeKind) -> SideCost {
    let l = len as f64;
    let grams = match modes {
        ModeKind::Projected => 1.0,
        ModeKind::Exact => 2.0,
    };
    SideCost {
        flops: 4.0 / 3.0 * l * l * l,
        bytes: grams * 8.0 * l * l,
    }
}

/// The row side's cost for a bin of `rows` rows and `len` columns.
pub fn row_side_cost(rows: usize, len: usize) -> SideCost {
    let (m, l) = (rows as f64, len as f64);
    let n = l - 1.0;
    if m <= n {
        SideCost {
            flops: 8.0 * n * m * m + 22.0 * m * m * m,
            bytes: 8.0 * (2.0 * m * l + n * m + m * m),
        }
    } else {
        SideCost {
            flops: 2.0 * m * l * l - 2.0 / 3.0 * l * l * l + 24.0 * n * n * n,
            bytes: 8.0 * (m * l + 2.0 * l * l + n * n),
        }
    }
}

/// The side a bin of `rows` rows (`d + 1`) and `len` columns is fitted
/// from: [`Side::Rows`] when it needs fewer flops and fewer bytes than the
/// snapshot side.
pub fn choose_side(rows: usize, len: usize, modes: ModeKind) -> Side {
    let (s, r) = (snapshot_side_cost(len, modes), row_side_cost(rows, len));
    if r.flops < s.flops && r.bytes < s.bytes {
        Side::Rows
    } else {
        Side::Snapshots
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_test_rig_shape_fits_its_widest_bins_from_the_rows() {
        // 433 × 15001, first bins of levels 0..=8
        let sides: Vec<Side> = (0..=8)
            .map(|l| {
                let len = crate::mrdmd::array_split(15001, l)[0].1;
                choose_side(433, len, ModeKind::Projected)
            })
            .collect();
        assert_eq!(&sides[..4], &[Side::Rows; 4]);
        assert!(sides[4..].iter().all(|&s| s == Side::Snapshots));
        // the paper's shape: every bin from the Gram
        for l in 0..=11 {
            let len = crate::mrdmd::array_split(8201, l)[0].1;
            for modes in [ModeKind::Projected, ModeKind::Exact] {
                assert_eq!(choose_side(32001, len, modes), Side::Snapshots, "{l}");
            }
        }
    }

    #[test]
    fn the_row_side_costs_grow_with_the_rows() {
        // within each route (wide: m ≤ L − 1; tall: a QR of the data first)
        for rows in [[1, 10, 100, 999], [1000, 2000, 10_000, 100_000]] {
            let mut last = row_side_cost(rows[0], 1000);
            for m in &rows[1..] {
                let c = row_side_cost(*m, 1000);
                assert!(c.flops > last.flops && c.bytes > last.bytes, "{m}");
                last = c;
            }
        }
    }
}
