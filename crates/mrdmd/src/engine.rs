//! The interface of a time-delay mrDMD engine, and the dense engine.
//!
//! Algorithm 2 of the paper needs, from an mrDMD of the Hankel embedding of
//! one signal, only a few things: the residual `r_i` of some snapshots, the
//! per-level components `p_i^l`, and per-bin summaries (rank, eigenvalues,
//! slow modes). An engine computes exactly what a [`Request`] asks for.
//! [`DenseEngine`] materialises the Hankel matrix and runs [`Mrdmd`]; it is
//! the reference that structure-exploiting engines are tested against.

use std::sync::atomic::{AtomicBool, Ordering};

use faer::{c64, Mat};

use crate::error::{Error, Result};
use crate::hankel::{check_signal, embedding_shape, hankel};
use crate::mrdmd::{Bin, Mrdmd, MrdmdOptions};

/// What the caller needs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// Snapshot indices whose residual `r_i` (and components) are wanted.
    pub snapshots: Vec<usize>,
    /// Fit every bin of every level (otherwise only the bins the requested
    /// snapshots depend on).
    pub all_bins: bool,
    /// Also return the per-level components `p_i^l` of the requested snapshots.
    pub components: bool,
    /// Also return the slow modes of every fitted bin (as dense columns).
    pub modes: bool,
}

impl Default for Request {
    /// `r_0` only.
    fn default() -> Self {
        Request {
            snapshots: vec![0],
            all_bins: false,
            components: false,
            modes: false,
        }
    }
}

/// Summary of one fitted bin.
#[derive(Debug, Clone)]
pub struct BinSummary {
    /// Level `l`.
    pub level: usize,
    /// Bin index `j` in the level.
    pub index: usize,
    /// First snapshot of the bin.
    pub start: usize,
    /// Snapshots in the bin.
    pub len: usize,
    /// Retained SVD rank.
    pub rank: usize,
    /// All DMD eigenvalues of the bin.
    pub eigenvalues: Vec<c64>,
    /// Indices into `eigenvalues` of the slow modes.
    pub slow: Vec<usize>,
    /// Amplitudes of the slow modes (same order as `slow`).
    pub slow_amplitudes: Vec<c64>,
    /// The slow modes as columns (`(d+1) × slow.len()`), when requested.
    pub slow_modes: Option<Mat<c64>>,
    /// How the bin's DMD was computed.
    pub fit: Fit,
    /// `σ_r/σ₁`: the smallest retained singular value of the bin's
    /// snapshots `X` relative to the largest (1 when `r ≤ 1`). Rounding
    /// errors of size `ε σ₁` in the data or the SVD turn the fitted
    /// directions by about `ε σ₁/σ_r`, so where this ratio is below
    /// [`ROUNDING_LIMITED_RATIO`] the bin's modes are fitted partly to
    /// rounding errors ([`Decomposition::rounding_limited`]).
    pub sigma_ratio: f64,
}

/// `σ_r/σ₁` below which a bin's fit is called rounding-limited: `ε σ₁/σ_r`
/// above `10⁻⁷`. There two correct implementations (this crate's engines,
/// PyDMD) can give different residuals and slow-mode counts. The README
/// (Accuracy, unusual inputs) shows cases where they differ by up to O(1):
/// noise-free tones, and the full rank on exactly low-rank data.
pub const ROUNDING_LIMITED_RATIO: f64 = f64::EPSILON / 1e-7;

/// `σ_r/σ₁` of retained singular values in descending order (1 when
/// fewer than two, or when `σ₁` is not positive).
pub(crate) fn sigma_ratio(retained: &[f64]) -> f64 {
    match (retained.first(), retained.last()) {
        (Some(&first), Some(&last)) if retained.len() > 1 && first > 0.0 => last / first,
        _ => 1.0,
    }
}

/// How a bin's DMD was computed (section 3.2 steps 1–3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fit {
    /// The thin SVD of the materialised snapshots (the dense engine).
    Svd,
    /// The `hankel` engine from the bin's Gram matrix.
    Gram,
    /// The `hankel` engine's fast mode: block Krylov on the Gram operator.
    Krylov,
    /// The `hankel` engine from the bin's Gram and, below its strongest
    /// directions, the deflated Gram `P XᵀX P` from FFT products, where the
    /// Gram alone does not resolve the rank
    /// (`crates/mrdmd/src/hankel_engine/refine.rs`).
    Deflated,
    /// The `hankel` engine's Gram fit refined by Rayleigh–Ritz on the
    /// explicit data in the Gram's subspace, where the Gram's own error
    /// estimate is too large and the refit confirms the slow modes.
    Refined,
    /// The `hankel` engine's deflated fit refined by Rayleigh–Ritz in its
    /// own subspace (Cholesky QR of its images), where the deflated fit's
    /// error estimate is too large and the refit confirms the slow modes.
    DeflatedRefined,
    /// The `hankel` engine from the bin's explicit data (QR, then the SVD of
    /// `R`), where the Gram does not resolve the answer.
    ExplicitData,
    /// The `hankel` engine from the bin's explicit data and its thin SVD,
    /// chosen before any Gram because the bin has few rows (`d + 1`) against
    /// its columns and the row side is cheaper
    /// ([`choose_side`](crate::hankel_engine::sides::choose_side)).
    Rows,
}

impl Fit {
    /// A short name (`svd`, `gram`, `krylov`, `deflated`, `refined`,
    /// `deflated-refined`, `explicit`, `rows`).
    pub fn name(self) -> &'static str {
        match self {
            Fit::Svd => "svd",
            Fit::Gram => "gram",
            Fit::Krylov => "krylov",
            Fit::Deflated => "deflated",
            Fit::Refined => "refined",
            Fit::DeflatedRefined => "deflated-refined",
            Fit::ExplicitData => "explicit",
            Fit::Rows => "rows",
        }
    }
}

impl BinSummary {
    /// The summary of a fitted [`Bin`]; the slow modes are copied when `modes`.
    pub fn from_bin(b: &Bin, modes: bool) -> BinSummary {
        BinSummary {
            level: b.level,
            index: b.index,
            start: b.start,
            len: b.len,
            rank: b.dmd.rank(),
            eigenvalues: b.dmd.eigenvalues().to_vec(),
            slow: b.slow.clone(),
            slow_amplitudes: b.slow.iter().map(|&k| b.dmd.amplitudes()[k]).collect(),
            slow_modes: modes.then(|| {
                let phi = b.dmd.modes();
                Mat::from_fn(phi.nrows(), b.slow.len(), |r, c| phi[(r, b.slow[c])])
            }),
            fit: Fit::Svd,
            sigma_ratio: sigma_ratio(&b.dmd.singular_values()[..b.dmd.rank()]),
        }
    }

    /// The slow eigenvalues.
    pub fn slow_eigenvalues(&self) -> Vec<c64> {
        self.slow.iter().map(|&k| self.eigenvalues[k]).collect()
    }
}

/// The result of a time-delay mrDMD.
#[derive(Debug, Clone)]
pub struct Decomposition {
    /// Name of the engine that produced it.
    pub engine: &'static str,
    /// Delay `d`.
    pub delay: usize,
    /// Number of snapshots `n − d`.
    pub n_snapshots: usize,
    /// Effective deepest level.
    pub max_level: usize,
    /// The requested `max_level`, when it was lowered to PyDMD's cap.
    pub clamped_from: Option<usize>,
    /// Fitted bins, per level.
    pub levels: Vec<Vec<BinSummary>>,
    /// `(i, r_i)` for every requested snapshot.
    pub residuals: Vec<(usize, Vec<f64>)>,
    /// `(i, [p_i^0, p_i^1, …])` for every requested snapshot, when requested.
    pub components: Vec<(usize, Vec<Vec<f64>>)>,
}

impl Decomposition {
    /// The fitted bin with the smallest [`BinSummary::sigma_ratio`], when
    /// that ratio is below [`ROUNDING_LIMITED_RATIO`]: its modes are fitted
    /// partly to rounding errors, and the residuals may not be reproducible
    /// by another implementation.
    pub fn rounding_limited(&self) -> Option<&BinSummary> {
        self.levels
            .iter()
            .flatten()
            .filter(|b| b.sigma_ratio < ROUNDING_LIMITED_RATIO)
            .min_by(|a, b| a.sigma_ratio.total_cmp(&b.sigma_ratio))
    }

    /// The residual of snapshot `i`, if it was requested.
    pub fn residual(&self, i: usize) -> Option<&[f64]> {
        self.residuals
            .iter()
            .find(|(k, _)| *k == i)
            .map(|(_, r)| r.as_slice())
    }
}

/// A time-delay mrDMD engine.
pub trait TimeDelayMrdmd: Send + Sync {
    /// A short name for reports.
    fn name(&self) -> &'static str;
    /// Runs the mrDMD of the delay-`delay` Hankel embedding of `signal`.
    fn decompose(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
    ) -> Result<Decomposition>;
    /// [`TimeDelayMrdmd::decompose`] that returns [`Error::Cancelled`] once
    /// `cancel` is set: the engines check it before every level and every
    /// bin, so a cancel takes effect within one bin's fit. A run that is not
    /// cancelled gives, bit for bit, what `decompose` gives. The default
    /// checks only before and after the whole run.
    fn decompose_cancellable(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
        cancel: &AtomicBool,
    ) -> Result<Decomposition> {
        check_cancel(Some(cancel))?;
        let out = self.decompose(signal, delay, options, request)?;
        check_cancel(Some(cancel))?;
        Ok(out)
    }
}

/// `Err(Error::Cancelled)` when `cancel` is given and set.
pub(crate) fn check_cancel(cancel: Option<&AtomicBool>) -> Result<()> {
    match cancel {
        Some(c) if c.load(Ordering::Relaxed) => Err(Error::Cancelled),
        _ => Ok(()),
    }
}

/// Checks signal, delay and requested snapshots; returns `(rows, n_snapshots)`.
pub fn validate(signal: &[f64], delay: usize, request: &Request) -> Result<(usize, usize)> {
    check_signal(signal)?;
    let (rows, cols) = embedding_shape(signal.len(), delay)?;
    if let Some(&i) = request.snapshots.iter().find(|&&i| i >= cols) {
        return Err(Error::InvalidParameter(format!(
            "snapshot {i} requested, but the embedding has only {cols} snapshots"
        )));
    }
    Ok((rows, cols))
}

/// The reference engine: a materialised Hankel matrix and [`Mrdmd`].
///
/// Memory `8 (d+1)(n−d)` bytes for the matrix plus one working copy; time
/// dominated by one thin SVD per fitted bin.
#[derive(Debug, Clone, Copy, Default)]
pub struct DenseEngine;

impl TimeDelayMrdmd for DenseEngine {
    fn name(&self) -> &'static str {
        "dense"
    }

    fn decompose(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
    ) -> Result<Decomposition> {
        self.decompose_impl(signal, delay, options, request, None)
    }

    fn decompose_cancellable(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
        cancel: &AtomicBool,
    ) -> Result<Decomposition> {
        self.decompose_impl(signal, delay, options, request, Some(cancel))
    }
}

impl DenseEngine {
    fn decompose_impl(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
        cancel: Option<&AtomicBool>,
    ) -> Result<Decomposition> {
        let (_, n_snapshots) = validate(signal, delay, request)?;
        check_cancel(cancel)?;
        let data = hankel(signal, delay)?;
        let columns = (!request.all_bins).then_some(request.snapshots.as_slice());
        let fit = Mrdmd::fit_impl(data.as_ref(), options, columns, cancel)?;
        let levels = fit
            .levels()
            .iter()
            .map(|bins| {
                bins.iter()
                    .map(|b| BinSummary::from_bin(b, request.modes))
                    .collect()
            })
            .collect();
        let mut residuals = Vec::new();
        let mut components = Vec::new();
        for &i in &request.snapshots {
            residuals.push((i, fit.residual_column(data.as_ref(), i)?));
            if request.components {
                let per_level = (0..=fit.max_level())
                    .map(|l| fit.level_component(l, i))
                    .collect::<Result<Vec<_>>>()?;
                components.push((i, per_level));
            }
        }
        Ok(Decomposition {
            engine: self.name(),
            delay,
            n_snapshots,
            max_level: fit.max_level(),
            clamped_from: fit.clamped_from(),
            levels,
            residuals,
            components,
        })
    }
}
