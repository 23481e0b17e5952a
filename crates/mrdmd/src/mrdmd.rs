//! Multi-resolution DMD (paper section 3.2; Kutz, Fu & Brunton, "Multiresolution
//! dynamic mode decomposition", SIAM J. Appl. Dyn. Syst. 15(2), 2016,
//! doi:10.1137/15M1023543).
//!
//! Semantics of PyDMD's `MrDMD(DMD(svd_rank), max_level, max_cycles)`
//! (DESIGN.md §2): levels `l = 0 … max_level`; level `l` splits the columns
//! into `2^l` bins like `numpy.array_split` (the first `n mod 2^l` bins get one
//! extra column); every bin gets a DMD of its columns; its slow modes
//! `|ln λ| < 2π · max_cycles / n_bin` are kept with their amplitudes (not
//! refitted); their real reconstruction is subtracted from the data before the
//! next level. `max_level` above `trunc(log2(n/4)) + 1` is lowered to that
//! (reported in [`Mrdmd::clamped_from`], never printed).
//!
//! The reconstruction of snapshot `i` is
//! `ŷ_i = Σ_l Σ_{j: i ∈ bin(l,j)} Σ_k b_k^{(l,j)} φ_k^{(l,j)} (λ_k^{(l,j)})^{i − start(l,j)}`
//! (paper eq. (formal_version)); the per-level component of §4.2 is
//! `p_i^l`, the level-`l` term of that sum; the residual is `r_i = ỹ_i − ŷ_i`.

use std::sync::atomic::AtomicBool;

use faer::{Mat, MatRef};
use rayon::prelude::*;

use crate::dmd::{check_finite, eig_ln, Dmd, DmdOptions};
use crate::engine::check_cancel;
use crate::error::{Error, Result};

/// Options of the multi-resolution DMD.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MrdmdOptions {
    /// Options of the DMD in every bin.
    pub dmd: DmdOptions,
    /// Deepest level (inclusive): levels `0 ..= max_level`.
    pub max_level: usize,
    /// Slow-mode threshold in cycles per bin (PyDMD `max_cycles`).
    pub max_cycles: f64,
}

impl Default for MrdmdOptions {
    fn default() -> Self {
        MrdmdOptions {
            dmd: DmdOptions::default(),
            max_level: 2,
            max_cycles: 1.0,
        }
    }
}

impl MrdmdOptions {
    /// Checks the rank rule and `max_cycles`.
    pub fn validate(&self) -> Result<()> {
        self.dmd.rank.validate()?;
        if !(self.max_cycles > 0.0 && self.max_cycles.is_finite()) {
            return Err(Error::InvalidParameter(format!(
                "max_cycles must be a positive number, got {}",
                self.max_cycles
            )));
        }
        Ok(())
    }
}

/// Which bins the requested columns depend on (all when `columns` is None):
/// bottom-up, a bin is needed if it holds a requested column or overlaps a
/// needed bin of the next level. Shared by every engine.
pub(crate) fn needed_bins(
    all: &[Vec<(usize, usize)>],
    columns: Option<&[usize]>,
) -> Vec<Vec<bool>> {
    match columns {
        None => all.iter().map(|b| vec![true; b.len()]).collect(),
        Some(cols) => {
            let mut needed: Vec<Vec<bool>> = all.iter().map(|b| vec![false; b.len()]).collect();
            let mut next: Vec<(usize, usize)> = Vec::new();
            for l in (0..all.len()).rev() {
                for (j, &(s, len)) in all[l].iter().enumerate() {
                    let holds = cols.iter().any(|&c| c >= s && c < s + len);
                    let overlaps = next.iter().any(|&(s2, l2)| s < s2 + l2 && s2 < s + len);
                    needed[l][j] = holds || overlaps;
                }
                next = all[l]
                    .iter()
                    .zip(&needed[l])
                    .filter(|(_, &nd)| nd)
                    .map(|(&b, _)| b)
                    .collect();
            }
            needed
        }
    }
}

/// The bins of level `level` for `n` columns: `numpy.array_split` boundaries
/// as `(start, len)` pairs.
pub fn array_split(n: usize, level: usize) -> Vec<(usize, usize)> {
    let k = 1usize << level;
    let (q, rem) = (n / k, n % k);
    let mut out = Vec::with_capacity(k);
    let mut start = 0;
    for j in 0..k {
        let len = q + usize::from(j < rem);
        out.push((start, len));
        start += len;
    }
    out
}

/// PyDMD's level cap `int(log(n/4)/log(2)) + 1` (truncation towards zero).
pub fn level_cap(n_snapshots: usize) -> i64 {
    ((n_snapshots as f64 / 4.0).ln() / 2f64.ln()) as i64 + 1
}

/// The effective deepest level and, when it was lowered, the requested one.
pub fn effective_max_level(n_snapshots: usize, requested: usize) -> Result<(usize, Option<usize>)> {
    let cap = level_cap(n_snapshots);
    if cap < 0 {
        return Err(Error::TooFewSnapshots {
            what: "mrDMD".into(),
            snapshots: n_snapshots,
            needed: 2,
        });
    }
    // compared as usize: `requested as i64` is negative from 2^63 on, and a
    // max_level of usize::MAX (a damaged calibration file) went unclamped
    if requested > cap as usize {
        Ok((cap as usize, Some(requested)))
    } else {
        Ok((requested, None))
    }
}

/// The slow-mode rule `|ln λ| < 2π · max_cycles / n_bin`.
pub fn slow_mode_indices(dmd: &Dmd, max_cycles: f64, n_bin: usize) -> Vec<usize> {
    let rho = max_cycles / n_bin as f64;
    dmd.eigenvalues()
        .iter()
        .enumerate()
        .filter(|(_, &l)| eig_ln(l).norm() < rho * 2.0 * std::f64::consts::PI)
        .map(|(k, _)| k)
        .collect()
}

/// One time bin of one level.
#[derive(Debug, Clone)]
pub struct Bin {
    /// Level `l` (0 is the whole window).
    pub level: usize,
    /// Bin index `j` within the level.
    pub index: usize,
    /// First column of the bin.
    pub start: usize,
    /// Number of columns.
    pub len: usize,
    /// The DMD of the bin's (level-residual) data, all modes.
    pub dmd: Dmd,
    /// Indices (into `dmd`) of the slow modes that were subtracted.
    pub slow: Vec<usize>,
}

impl Bin {
    /// Whether column `i` lies in this bin.
    pub fn contains(&self, i: usize) -> bool {
        i >= self.start && i < self.start + self.len
    }
    /// The slow-mode reconstruction at global column `i` (must lie in the bin).
    pub fn slow_column(&self, i: usize) -> Vec<f64> {
        self.dmd.reconstruct_column(&self.slow, i - self.start)
    }
    /// The slow-mode reconstruction of the whole bin (`rows × len`).
    pub fn slow_reconstruction(&self) -> Mat<f64> {
        self.dmd.reconstruct_selected(&self.slow, self.len)
    }
}

/// A fitted multi-resolution DMD.
#[derive(Debug, Clone)]
pub struct Mrdmd {
    levels: Vec<Vec<Bin>>,
    n_rows: usize,
    n_snapshots: usize,
    max_level: usize,
    clamped_from: Option<usize>,
    complete: bool,
}

impl Mrdmd {
    /// Fits every bin of every level (PyDMD's `MrDMD.fit`).
    pub fn fit(data: MatRef<'_, f64>, options: &MrdmdOptions) -> Result<Mrdmd> {
        Self::fit_impl(data, options, None, None)
    }

    /// Fits only the bins that the reconstruction of the given columns
    /// depends on (for `r_0`: the first bin of every level). The results for
    /// those columns equal [`Mrdmd::fit`]'s.
    pub fn fit_for_columns(
        data: MatRef<'_, f64>,
        options: &MrdmdOptions,
        columns: &[usize],
    ) -> Result<Mrdmd> {
        Self::fit_impl(data, options, Some(columns), None)
    }

    /// [`Mrdmd::fit`] (`columns` `None`) or [`Mrdmd::fit_for_columns`],
    /// returning [`Error::Cancelled`] once `cancel` is set (checked before
    /// every level and every bin).
    pub(crate) fn fit_impl(
        data: MatRef<'_, f64>,
        options: &MrdmdOptions,
        columns: Option<&[usize]>,
        cancel: Option<&AtomicBool>,
    ) -> Result<Mrdmd> {
        options.validate()?;
        let (m, n) = data.shape();
        if m == 0 || n == 0 {
            return Err(Error::Empty);
        }
        check_finite(data)?;
        let (max_level, clamped_from) = effective_max_level(n, options.max_level)?;
        let all_bins: Vec<Vec<(usize, usize)>> =
            (0..=max_level).map(|l| array_split(n, l)).collect();
        for (l, bins) in all_bins.iter().enumerate() {
            if let Some((j, &(_, len))) = bins.iter().enumerate().find(|(_, b)| b.1 < 2) {
                return Err(Error::TooFewSnapshots {
                    what: format!("level {l}, bin {j}"),
                    snapshots: len,
                    needed: 2,
                });
            }
        }
        if let Some(cols) = columns {
            if let Some(&c) = cols.iter().find(|&&c| c >= n) {
                return Err(Error::InvalidParameter(format!(
                    "snapshot {c} requested, but there are only {n}"
                )));
            }
        }
        let needed = needed_bins(&all_bins, columns);

        let mut work: Mat<f64> = data.to_owned();
        let mut levels = Vec::with_capacity(max_level + 1);
        for l in 0..=max_level {
            check_cancel(cancel)?;
            let todo: Vec<(usize, usize, usize)> = all_bins[l]
                .iter()
                .enumerate()
                .filter(|(j, _)| needed[l][*j])
                .map(|(j, &(s, len))| (j, s, len))
                .collect();
            let wref = work.as_ref();
            let fitted: Vec<Result<Bin>> = todo
                .par_iter()
                .map(|&(j, start, len)| {
                    check_cancel(cancel)?;
                    let dmd = Dmd::fit_unchecked(wref.subcols(start, len), &options.dmd)?;
                    let slow = slow_mode_indices(&dmd, options.max_cycles, len);
                    Ok(Bin {
                        level: l,
                        index: j,
                        start,
                        len,
                        dmd,
                        slow,
                    })
                })
                .collect();
            let bins: Vec<Bin> = fitted.into_iter().collect::<Result<_>>()?;
            for bin in &bins {
                if bin.slow.is_empty() {
                    continue;
                }
                let rec = bin.slow_reconstruction();
                let mut block = work.as_mut().subcols_mut(bin.start, bin.len);
                block -= &rec;
            }
            levels.push(bins);
        }
        Ok(Mrdmd {
            levels,
            n_rows: m,
            n_snapshots: n,
            max_level,
            clamped_from,
            complete: columns.is_none(),
        })
    }

    /// The effective deepest level.
    pub fn max_level(&self) -> usize {
        self.max_level
    }
    /// The requested `max_level` when it was lowered to the cap.
    pub fn clamped_from(&self) -> Option<usize> {
        self.clamped_from
    }
    /// Rows of the data (snapshot length).
    pub fn n_rows(&self) -> usize {
        self.n_rows
    }
    /// Number of snapshots (columns).
    pub fn n_snapshots(&self) -> usize {
        self.n_snapshots
    }
    /// Whether every bin was fitted (false after [`Mrdmd::fit_for_columns`]).
    pub fn is_complete(&self) -> bool {
        self.complete
    }
    /// The fitted bins of each level (all of them, or the needed ones).
    pub fn levels(&self) -> &[Vec<Bin>] {
        &self.levels
    }
    /// The fitted bins of one level.
    pub fn level(&self, l: usize) -> &[Bin] {
        &self.levels[l]
    }

    /// The per-level component `p_i^l` (paper §4.2): the slow-mode
    /// reconstruction of level `l` at snapshot `i`.
    pub fn level_component(&self, level: usize, i: usize) -> Result<Vec<f64>> {
        let bin = self.levels[level]
            .iter()
            .find(|b| b.contains(i))
            .ok_or_else(|| {
                Error::InvalidParameter(format!("snapshot {i} was not fitted at level {level}"))
            })?;
        Ok(bin.slow_column(i))
    }

    /// The reconstruction `ŷ_i = Σ_l p_i^l`.
    pub fn reconstruct_column(&self, i: usize) -> Result<Vec<f64>> {
        let mut out = vec![0.0; self.n_rows];
        for l in 0..=self.max_level {
            for (o, p) in out.iter_mut().zip(self.level_component(l, i)?) {
                *o += p;
            }
        }
        Ok(out)
    }

    /// The residual `r_i = ỹ_i − ŷ_i` for the data the model was fitted to.
    pub fn residual_column(&self, data: MatRef<'_, f64>, i: usize) -> Result<Vec<f64>> {
        let rec = self.reconstruct_column(i)?;
        Ok(rec
            .iter()
            .enumerate()
            .map(|(r, v)| data[(r, i)] - v)
            .collect())
    }

    /// The partial reconstruction of one level over all snapshots (needs a
    /// complete fit).
    pub fn partial_reconstruction(&self, level: usize) -> Result<Mat<f64>> {
        if !self.complete {
            return Err(Error::InvalidParameter(
                "the partial reconstruction of a level needs a fit of all bins".into(),
            ));
        }
        let mut out = Mat::<f64>::zeros(self.n_rows, self.n_snapshots);
        for bin in &self.levels[level] {
            let rec = bin.slow_reconstruction();
            let mut block = out.as_mut().subcols_mut(bin.start, bin.len);
            block += &rec;
        }
        Ok(out)
    }

    /// The full slow-mode reconstruction `Σ_l` (needs a complete fit).
    pub fn reconstruction(&self) -> Result<Mat<f64>> {
        let mut out = Mat::<f64>::zeros(self.n_rows, self.n_snapshots);
        for l in 0..=self.max_level {
            out += self.partial_reconstruction(l)?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dmd::eig_pow;
    use crate::rank::Rank;
    use faer::c64;

    #[test]
    fn array_split_matches_numpy() {
        assert_eq!(array_split(10, 2), vec![(0, 3), (3, 3), (6, 2), (8, 2)]);
        assert_eq!(array_split(7, 1), vec![(0, 4), (4, 3)]);
        assert_eq!(array_split(8, 0), vec![(0, 8)]);
    }

    #[test]
    fn level_cap_matches_pydmd() {
        // int(np.log(n / 4.0) / np.log(2.0)) + 1
        assert_eq!(level_cap(8201), 12);
        assert_eq!(level_cap(1001), 8);
        assert_eq!(level_cap(16), 3);
        assert_eq!(level_cap(4), 1);
        assert_eq!(level_cap(3), 1);
        assert_eq!(level_cap(1), -1);
    }

    fn multiscale(m: usize, n: usize) -> Mat<f64> {
        let ls = [
            c64::from_polar(1.0, 0.004),
            c64::from_polar(0.999, 0.05),
            c64::from_polar(1.0, 0.9),
        ];
        Mat::from_fn(m, n, |i, j| {
            let mut v = 0.0;
            for (k, &l) in ls.iter().enumerate() {
                let p = eig_pow(l, j + i);
                v += (k as f64 + 1.0) * p.re;
            }
            v + 0.01 * (((i * 31 + j * 17) % 13) as f64 - 6.0)
        })
    }

    #[test]
    fn reconstruction_plus_residual_is_the_data() {
        let data = multiscale(30, 200);
        for rank in [
            Rank::OptimalHardThreshold,
            Rank::Fixed(6),
            Rank::Energy(0.999_999_9),
            Rank::Full,
        ] {
            let opts = MrdmdOptions {
                dmd: DmdOptions {
                    rank,
                    ..Default::default()
                },
                max_level: 4,
                max_cycles: 1.0,
            };
            let fit = Mrdmd::fit(data.as_ref(), &opts).unwrap();
            let rec = fit.reconstruction().unwrap();
            for i in [0, 57, 199] {
                let r = fit.residual_column(data.as_ref(), i).unwrap();
                for row in 0..30 {
                    let back = rec[(row, i)] + r[row];
                    assert!((back - data[(row, i)]).abs() < 1e-12 * data.norm_max().max(1.0));
                }
            }
            // some slow modes were removed at level 0 (the very slow tone)
            let b = &fit.level(0)[0];
            assert!(
                !b.slow.is_empty(),
                "{rank:?} rank {} eigs {:?}",
                b.dmd.rank(),
                b.dmd
                    .eigenvalues()
                    .iter()
                    .map(|l| (l.norm(), l.arg()))
                    .collect::<Vec<_>>()
            );
        }
    }

    #[test]
    fn pruned_fit_equals_full_fit_on_its_columns() {
        let data = multiscale(25, 301);
        let opts = MrdmdOptions {
            max_level: 5,
            ..Default::default()
        };
        let full = Mrdmd::fit(data.as_ref(), &opts).unwrap();
        for cols in [vec![0usize], vec![150], vec![0, 300]] {
            let part = Mrdmd::fit_for_columns(data.as_ref(), &opts, &cols).unwrap();
            assert!(
                part.levels().iter().map(|l| l.len()).sum::<usize>()
                    < full.levels().iter().map(|l| l.len()).sum::<usize>()
            );
            for &c in &cols {
                let a = full.residual_column(data.as_ref(), c).unwrap();
                let b = part.residual_column(data.as_ref(), c).unwrap();
                for (x, y) in a.iter().zip(&b) {
                    assert!((x - y).abs() < 1e-12, "{x} {y}");
                }
            }
        }
    }

    #[test]
    fn max_level_is_clamped_and_reported() {
        let data = multiscale(10, 40);
        let fit = Mrdmd::fit(
            data.as_ref(),
            &MrdmdOptions {
                max_level: 9,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(fit.max_level(), 4);
        assert_eq!(fit.clamped_from(), Some(9));
        assert_eq!(fit.levels().len(), 5);
    }

    #[test]
    fn too_few_snapshots_is_an_error() {
        let data = Mat::<f64>::zeros(3, 1);
        let e = Mrdmd::fit(data.as_ref(), &MrdmdOptions::default()).unwrap_err();
        assert!(e.to_string().contains("too few"), "{e}");
        let data = Mat::<f64>::zeros(3, 3);
        let e = Mrdmd::fit(
            data.as_ref(),
            &MrdmdOptions {
                max_level: 1,
                ..Default::default()
            },
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "level 1, bin 1: 1 snapshot(s) are too few, at least 2 are needed"
        );
    }
}
