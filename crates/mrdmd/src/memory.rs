//! Peak resident memory of a time-delay mrDMD, estimated before it runs
//! (project issue 22; paper section 3.3, the Hankel embedding; DESIGN.md §6,
//! where the cost is).
//!
//! The estimate is the largest sum of matrices alive at once in any fitted
//! bin, plus a fixed base, from the shape alone: signal length `n`, delay
//! `d` (`m = d + 1` rows, `N = n − d` snapshots), the bins' widths `L`
//! (the first bin of each level, the only ones `r_0` needs), the rank rule,
//! the mode kind and the engine. With `p = min(m, L − 1)` singular values
//! and a rank `r` (an upper bound from the rule, [`rank_bound`]: the optimal
//! hard threshold keeps fewer than half, since `τ = ω(β)·median(σ)` with
//! `ω(β) ≥ 1.43`; an energy fraction may keep all `p`; a fixed rank `k`
//! keeps `min(k, p)`), in bytes:
//!
//! - **`hankel`, snapshot side** (the bin's `L × L` Gram,
//!   [`sides`](crate::hankel_engine::sides)): during the eigensolver
//!   `8 L² (+ 8 L² for exact modes) + 16 L r` (the eigenvectors and the
//!   back-transformation's copy); during `Ã`'s eigen-decomposition
//!   `8 L r + C_A r²`, and, from rank [`SPECULATE_RANK`], the next level's
//!   first bin fitted beside it (`8 (L/2)² + 8 (L/2) r`).
//! - **`hankel`, row side**: the bin's data and its thin SVD,
//!   `8 (2 m L + (L−1) p + m p) + 8 m r + C_A r²`.
//! - **`dense`**: the Hankel matrix and its working copy `16 m N`, then per
//!   bin the SVD `8 (m (L−1) + m p + (L−1) p)`, the modes and their
//!   least-squares SVD `48 m r + C_A r²`, and the kept bins' modes
//!   `16 m r` per level.
//!
//! plus [`BASE_BYTES`] and `64 n` (signal, FFT plans and buffers). Where
//! the Gram does not resolve a snapshot-side bin, the `hankel` engine refits
//! it in the Gram's subspace (`16 m (2k+1) + 8 L k`, `k = min(r + 64, L−1)`)
//! or from its explicit data (`8 (2 m L + 4 L²)` for `m ≥ L`); whether that
//! happens depends on the signal (low noise, offsets), not the shape, so
//! [`MemoryEstimate::bytes`] leaves it out and
//! [`MemoryEstimate::with_refits`] takes in the refit the engine tries first
//! (in the subspace where that pays, else explicit) at the bin where it is
//! largest (measured on a medium case whose level 0 was refined:
//! `docs/engine.md`). `C_A`
//! ([`ATILDE_BYTES_PER_R2`]) covers `Ã`, its real Schur form and vectors, the
//! complex eigenvectors `W`, their real form and the amplitudes' solve; it
//! was calibrated on the paper-scale runs of the README (`r = 2244` and
//! `2997` of 8200: 0.97 and 1.30 GB, `84 r²` between them). The table in
//! `docs/engine.md` compares the estimate with measured peaks.
//! Slow-mode corrections (`N × 2q` per fitted bin, `q` slow modes, usually
//! tens) are not counted.

use crate::error::{Error, Result};
use crate::hankel::embedding_shape;
use crate::hankel_engine::sides::{choose_side, Side};
use crate::hankel_engine::subspace_refit_pays;
use crate::mrdmd::{array_split, effective_max_level};
use crate::{HankelMode, ModeKind, Rank};

/// Which engine an estimate is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EngineKind {
    /// [`DenseEngine`](crate::DenseEngine).
    Dense,
    /// [`HankelEngine`](crate::HankelEngine) in the given mode.
    Hankel(HankelMode),
}

/// Fixed part of the estimate: the program, its libraries, thread stacks,
/// the allocator's slack (measured: a `detect` of a 3000-sample signal
/// peaks at about 30 MB).
pub const BASE_BYTES: f64 = 40.0e6;

/// Bytes per `r²` while a bin's `Ã` is decomposed (module docs).
pub const ATILDE_BYTES_PER_R2: f64 = 84.0;

/// Smallest retained rank whose `Ã` eigen-decomposition the `hankel`
/// engine runs with the next levels' first bins fitted beside it (its
/// `Speculation`), and from which this estimate counts that fit. faer's
/// real Schur form gains nothing from a second thread (2997 × 2997: 16.4 s
/// on one thread, 16.6 s on two), so the other core is idle during it. At
/// 400 (`Ã` of 611–766 at level 0 of the evaluation grid's
/// every-4th-sample recordings, 0.16–0.22 s) the chain fits level 1's
/// first bin and the smaller ones after it in that time: 17 % less wall
/// time per recording (median of 24, interleaved runs;
/// docs/benchmarks.md). 200 gave the same; 1000, the earlier value, left
/// those recordings' other core idle.
pub const SPECULATE_RANK: usize = 400;

/// What an estimate found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemoryEstimate {
    /// Estimated peak resident memory in bytes.
    pub bytes: f64,
    /// The level whose first bin sets the peak.
    pub level: usize,
    /// Its columns.
    pub len: usize,
    /// The rank assumed there.
    pub rank: usize,
    /// The side that bin is fitted from (`None` for the dense engine).
    pub side: Option<Side>,
    /// The peak if the `hankel` engine's accuracy fallbacks run on the
    /// snapshot side's bins (module docs): at least [`bytes`](Self::bytes).
    pub with_refits: f64,
}

/// The largest rank the rule can keep of `p` singular values.
pub fn rank_bound(rule: &Rank, p: usize) -> usize {
    match *rule {
        Rank::OptimalHardThreshold => (p / 2).max(1).min(p),
        Rank::Energy(_) | Rank::Full => p,
        Rank::Fixed(k) => k.min(p),
    }
}

/// The estimated peak memory of the engine on a signal of `n` samples with
/// delay `delay`, `max_level` (lowered like the engines do) and the rule's
/// largest ranks ([`rank_bound`]).
pub fn estimate_peak_memory(
    n: usize,
    delay: usize,
    max_level: usize,
    rule: &Rank,
    modes: ModeKind,
    engine: EngineKind,
) -> Result<MemoryEstimate> {
    rule.validate()?;
    estimate_peak_memory_at_ranks(n, delay, max_level, modes, engine, &|_, p| {
        rank_bound(rule, p)
    })
}

/// [`estimate_peak_memory`] with the rank of each level's first bin given
/// by `rank_of(level, p)` (for checking the formula against runs whose ranks
/// are known).
pub fn estimate_peak_memory_at_ranks(
    n: usize,
    delay: usize,
    max_level: usize,
    modes: ModeKind,
    engine: EngineKind,
    rank_of: &dyn Fn(usize, usize) -> usize,
) -> Result<MemoryEstimate> {
    let (rows, cols) = embedding_shape(n, delay)?;
    let (max_level, _) = effective_max_level(cols, max_level)?;
    let m = rows as f64;
    let widths: Vec<usize> = (0..=max_level).map(|l| array_split(cols, l)[0].1).collect();
    if widths.iter().any(|&len| len < 2) {
        return Err(Error::InvalidParameter(format!(
            "{cols} snapshots are too few for max_level {max_level}"
        )));
    }
    let exact = modes == ModeKind::Exact;
    let ca = ATILDE_BYTES_PER_R2;
    let base = BASE_BYTES + 64.0 * n as f64;
    let mut best = MemoryEstimate {
        bytes: 0.0,
        level: 0,
        len: widths[0],
        rank: 0,
        side: None,
        with_refits: 0.0,
    };
    let mut worst = 0.0f64;
    // the kept modes of earlier levels (dense engine)
    let mut kept = 0.0;
    for (level, &len) in widths.iter().enumerate() {
        let nx = len - 1;
        let p = rows.min(nx);
        let r = rank_of(level, p).min(p);
        let (l, lx, pf, rf) = (len as f64, nx as f64, p as f64, r as f64);
        let (bytes, side) = match engine {
            EngineKind::Dense => {
                let svd = 8.0 * (m * lx + m * pf + lx * pf);
                let fit = 48.0 * m * rf + ca * rf * rf;
                let b = 16.0 * m * cols as f64 + kept + svd.max(fit + 8.0 * (m + lx) * rf);
                kept += 16.0 * m * rf;
                (b, None)
            }
            EngineKind::Hankel(_) => match choose_side(rows, len, modes) {
                Side::Rows => (
                    8.0 * (2.0 * m * l + lx * pf + m * pf) + 8.0 * m * rf + ca * rf * rf,
                    Some(Side::Rows),
                ),
                Side::Snapshots => {
                    let grams = if exact { 2.0 } else { 1.0 };
                    let eig = grams * 8.0 * l * l + 16.0 * l * rf;
                    let beside = match widths.get(level + 1) {
                        Some(&next) if r >= SPECULATE_RANK => {
                            let h = next as f64;
                            let rn = rank_of(level + 1, rows.min(next - 1)) as f64;
                            8.0 * h * h + 8.0 * h * rn
                        }
                        _ => 0.0,
                    };
                    let atilde = 8.0 * l * rf + ca * rf * rf + beside;
                    // the refit in the Gram's subspace: Z = [XV, ȲV, x₀]
                    // (m × (2k+1), k ≤ r + 64) and its Householder copy;
                    // the explicit refit: the data, its reflectors, R and
                    // the SVD of R_x
                    let k = (r + 64).min(nx) as f64;
                    let refine = 16.0 * m * (2.0 * k + 1.0) + 8.0 * l * k;
                    let explicit = explicit_refit_bytes(rows, len);
                    // the refit the engine takes first
                    let refit = if subspace_refit_pays(len, r) {
                        refine
                    } else {
                        explicit
                    };
                    worst = worst.max(refit);
                    (eig.max(atilde), Some(Side::Snapshots))
                }
            },
        };
        if bytes > best.bytes {
            best = MemoryEstimate {
                bytes,
                level,
                len,
                rank: r,
                side,
                with_refits: 0.0,
            };
        }
    }
    best.with_refits = best.bytes.max(worst) + base;
    best.bytes += base;
    Ok(best)
}

/// Bytes the `hankel` engine's explicit refit of a bin allocates (`rows =
/// d + 1`, `len` columns `L`): the data, its reflectors, `R` and the SVD of
/// `R_x` on the snapshot side, `8 (2 m L + 4 L²)`; the data and the SVD of
/// the `m × (L−1)` matrix on the row side, `8 (2 m L + (L−1) p + m p)`,
/// `p = min(m, L−1)`.
pub fn explicit_refit_bytes(rows: usize, len: usize) -> f64 {
    let (m, l, lx) = (rows as f64, len as f64, (len - 1) as f64);
    if rows > len - 1 {
        8.0 * (2.0 * m * l + 4.0 * l * l)
    } else {
        8.0 * (2.0 * m * l + lx * m.min(lx) + m * m.min(lx))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(n: usize, d: usize, l: usize, rule: Rank, engine: EngineKind) -> MemoryEstimate {
        estimate_peak_memory(n, d, l, &rule, ModeKind::Projected, engine).unwrap()
    }

    #[test]
    fn the_rank_bound_follows_the_rule() {
        assert_eq!(rank_bound(&Rank::OptimalHardThreshold, 8200), 4100);
        assert_eq!(rank_bound(&Rank::OptimalHardThreshold, 1), 1);
        assert_eq!(rank_bound(&Rank::Fixed(20), 8200), 20);
        assert_eq!(rank_bound(&Rank::Fixed(20), 7), 7);
        assert_eq!(rank_bound(&Rank::Energy(0.9), 433), 433);
        assert_eq!(rank_bound(&Rank::Full, 433), 433);
    }

    #[test]
    fn paper_scale_is_set_by_level_0_and_the_fixed_rank_lowers_it() {
        let h = EngineKind::Hankel(HankelMode::Exact);
        let oht = est(40201, 32000, 11, Rank::OptimalHardThreshold, h);
        assert_eq!(
            (oht.level, oht.len, oht.side),
            (0, 8201, Some(Side::Snapshots))
        );
        // at least the Gram, at most a few of them
        assert!(
            oht.bytes > 8.0 * 8201f64.powi(2) && oht.bytes < 5e9,
            "{oht:?}"
        );
        assert!(oht.with_refits >= oht.bytes);
        let fixed = est(40201, 32000, 11, Rank::Fixed(20), h);
        assert!(fixed.bytes < oht.bytes);
        // the dense engine holds the 2 GB Hankel matrix twice
        let dense = est(
            40201,
            32000,
            11,
            Rank::OptimalHardThreshold,
            EngineKind::Dense,
        );
        assert!(dense.bytes > 16.0 * 32001.0 * 8201.0);
    }

    #[test]
    fn the_row_side_shape_needs_no_gram() {
        let h = EngineKind::Hankel(HankelMode::Exact);
        let e = est(15432, 432, 8, Rank::OptimalHardThreshold, h);
        assert_eq!(e.side, Some(Side::Rows));
        // far below the 1.8 GB of its level-0 Gram
        assert!(e.bytes < 0.4e9, "{e:?}");
        // fewer levels, fewer rows: less memory
        assert!(est(15432, 200, 8, Rank::OptimalHardThreshold, h).bytes < e.bytes);
    }

    #[test]
    fn impossible_shapes_are_errors() {
        let h = EngineKind::Hankel(HankelMode::Exact);
        let rule = Rank::OptimalHardThreshold;
        assert!(estimate_peak_memory(100, 99, 3, &rule, ModeKind::Projected, h).is_err());
        assert!(
            estimate_peak_memory(100, 10, 3, &Rank::Energy(2.0), ModeKind::Projected, h).is_err()
        );
    }
}
