//! A structure-exploiting mrDMD engine for time-delay embeddings
//! (project issue #5; paper sections 3.2–3.4; DESIGN.md §2 and §6).
//!
//! The snapshot matrix of a delay-`d` embedding is the Hankel matrix
//! `H[r, i] = y[r + i]` of one signal (`(d+1) × N`, `N = n − d`), so nothing
//! of size `d × N` is ever formed:
//!
//! - **Data of a level in snapshot space.** The level-`l` data are
//!   `W_l = H M_l` with `M_0 = I`. A bin's slow-mode reconstruction is
//!   `W_l[:, C] F T` (`C` the bin's `X` columns for projected modes, its `Ȳ`
//!   columns for exact ones; `F = V Σ⁻¹ [Re(W_s B_s), −Im(W_s B_s)]`,
//!   `T = [Re λ_s^j; Im λ_s^j]`), so `M_{l+1} = M_l − M_l[:, C] F T`. We keep
//!   `M_l = I − Σ_c E_c Q_cᵀ` with `E_c` supported on its bin's `C` and
//!   `Q_c` on a contiguous range of columns, updated in place.
//! - **Gram matrices from the signal.** For a bin `[s, s+L)`:
//!   `Gᵦ = M_bᵀ HᵀH M_b = G_H − R Qᵀ − Q Rᵀ + Q (EᵀR) Qᵀ` where `G_H` is the
//!   Gram block of the plain Hankel matrix (lagged-product recurrence, see
//!   [`ops`]) and `R = HᵀH E` (FFT). `XᵀX`, `XᵀȲ` and `ȲᵀȲ` are its
//!   blocks `[0..L−1]²`, `[0..L−1]×[1..L]`, `[1..L]²`.
//! - **SVD from the Gram.** `XᵀX = V Σ² Vᵀ` ([`symeig`]: every eigenvalue
//!   for the rank rule, eigenvectors of the top `r` only),
//!   `Ã = Σ⁻¹ Vᵀ (XᵀȲ) V Σ⁻¹`, `Ã W = W Λ` (the dense engine's eigensolver
//!   and normalisation).
//! - **Amplitudes** `b = lstsq(Φ, x₀)` with `Φ = B W`, `B = X V Σ⁻¹`
//!   (projected) or `Ȳ V Σ⁻¹` (exact): from `BᵀB = P diag(μ) Pᵀ`,
//!   `Φ = Q Ψ` with `Q` orthonormal and `Ψ = diag(√μ) Pᵀ W`, so
//!   `b = Ψ⁺ diag(μ^{-½}) Pᵀ Bᵀx₀` with numpy's cut-off
//!   `ε · max(d+1, r) · s_max` on the singular values of `Ψ` (those of `Φ`).
//! - **Outputs** are combinations of snapshot columns: `r_i = H(e_i − g_i)`,
//!   one FFT correlation; per-level components and slow modes likewise.
//!   Only the bins the requested snapshots depend on are fitted (for `r_0`
//!   the first bin of each level), unless [`Request::all_bins`].
//!
//! - **Two shapes** ([`sides`], issue 22). A bin with few rows against
//!   its columns (`d + 1` below about `0.28 L`: the test-rig protocol's
//!   `433 × 15000`) is fitted from the row side instead, the thin SVD of its
//!   explicit data (`solve_wide`, [`Fit::Rows`](crate::engine::Fit::Rows))
//!   with SVD accuracy, when that costs fewer flops and bytes than the Gram
//!   ([`sides::choose_side`]).
//!
//! # Accuracy
//! A Gram matrix squares the condition number: an eigenvalue `σ²` of
//! `XᵀX` carries an absolute error of about `ε‖X‖²`, so `σ_i` has relative
//! error `≈ ε (σ_1/σ_i)²` instead of the SVD's `ε σ_1/σ_i`. Singular values
//! below `√ε·σ_1 ≈ 1.5·10⁻⁸ σ_1` are not resolved at all (they come out as
//! `O(√ε σ_1)`). Level-`l` Grams are differences `G_H − …`: their absolute
//! error is `ε‖H‖²`. Each bin therefore checks what its answer depends on
//! against the estimated eigenvalue error `δ` (`gram_eigenvalue_error`):
//! the rank (`rank_is_resolved`; where it is unresolved, the rank is
//! decided on the deflated Gram below the Gram's leading directions,
//! [`refine`]), the slow-mode boundary and the slow
//! reconstruction (`gram_slow_error`); where the Gram does not resolve
//! the slow reconstruction, it is first refitted by Rayleigh–Ritz on the
//! explicit data in the Gram's own subspace (`solve_in_subspace`,
//! accepted when it agrees with the Gram fit: `confirm_in_gram_subspace`),
//! or, where the Gram's error may turn that subspace too far at the rank
//! cut (a large offset), in the span of more of the Gram's eigenvectors
//! (accepted when refits in two nested spans agree);
//! otherwise, and where the rank or the slow-mode boundary is unresolved,
//! the bin is fitted with SVD accuracy from its explicit data (QR, then the
//! SVD of `R`: `solve_explicit`). When the Gram fits' summed
//! errors are too large against a final residual, further passes refit the
//! fewest and cheapest bins that bring the sum under the tolerance
//! (`refits_needed`).
//!
//! # Memory
//! One `L × L` Gram (the bin's) at a time, `N × (rank)` eigenvectors and
//! `N × (2·slow)` correction factors: `8 N²` bytes at level 0 (538 MB at
//! paper scale), never `8 (d+1) N`. While a large `Ã` is decomposed, the
//! next levels' first bins (half as many columns and fewer: a quarter of
//! the Gram) are fitted beside it, one at a time
//! ([`Speculation`](speculation::Speculation)).
//!
//! # Files
//! One concept each (issue 26), with its own module docs:
//! - [`gram`]: the level data `M_l = I − Σ_c E_c Q_cᵀ` (`Correction`) and a
//!   bin's data and Gram from the signal (`BinData`: `gram`, `gram_apply`,
//!   `explicit`);
//! - [`fit`]: one bin's fit, its path and fallbacks (`fit_bin`), what every
//!   path produces (`Solved`), the rank and slow-mode rules;
//! - [`gram_fit`]: steps 1–3 from the Gram (`solve_by_gram`; the fast
//!   mode's `fast_top`; `atilde_by_shift`);
//! - [`explicit`]: the fits with SVD accuracy (`solve_explicit`,
//!   `solve_wide`, `solve_in_subspace`);
//! - [`acceptance`]: whether a Gram fit is accepted
//!   (`gram_eigenvalue_error`, `rank_is_resolved`, `gram_slow_error`,
//!   `confirm_in_gram_subspace`);
//! - [`amplitudes`]: the amplitudes' least squares and its Cholesky
//!   certificates (`amplitudes`, `well_conditioned_solve`,
//!   `real_form_solve`);
//! - [`speculation`]: the fits beside a large `Ã` (`Speculation`, `Beside`);
//! - [`outputs`]: what a fitted bin subtracts and reconstructs
//!   (`FittedBin`);
//! - [`passes`]: the level loop, the residuals and the later passes
//!   (`decompose_in_passes`, `refits_needed`, `PassSettings`);
//! - [`refine`]: the deflated Gram `P XᵀX P` below the Gram's leading
//!   directions, where the Gram alone does not resolve the rank
//!   (`refine_rank`, `Deflation`);
//! - [`trace`]: `MRDMD_TRACE` (`Trace`, `trace_on`);
//! - below them: products and Gram blocks of `H` ([`ops`]), the two sides
//!   ([`sides`]), the eigensolvers ([`symeig`], [`two_stage`], [`mrrr`],
//!   [`last_merge`], [`kernels`]) and the fast mode's Krylov solvers
//!   ([`krylov`]).

pub(crate) mod kernels;
pub(crate) mod krylov;
pub(crate) mod last_merge;
pub(crate) mod mrrr;
pub(crate) mod ops;
pub mod sides;
pub(crate) mod symeig;
pub(crate) mod two_stage;

mod acceptance;
mod amplitudes;
mod explicit;
mod fit;
mod gram;
mod gram_fit;
mod outputs;
mod passes;
mod refine;
mod speculation;
mod trace;

use std::sync::atomic::AtomicBool;

use faer::Mat;

use crate::engine::{Decomposition, Request, TimeDelayMrdmd};
use crate::error::Result;
use crate::mrdmd::MrdmdOptions;
use passes::PassSettings;

pub(crate) use acceptance::subspace_refit_pays;
pub(crate) use trace::trace_on;

/// All eigenvalues (non-increasing) of the symmetric matrix `a` (lower
/// triangle read, `a` consumed) and the eigenvectors of its `r` largest:
/// the engine's Gram solver (two-stage tridiagonalisation from 512 rows up,
/// see `two_stage.rs`), public for benchmarks and checks.
pub fn symmetric_top_eigen(a: Mat<f64>, r: usize) -> Result<(Vec<f64>, Mat<f64>)> {
    // a non-square input: its leading square block
    let n = a.nrows().min(a.ncols());
    symeig::top_eigen(a, n, |v| r.min(v.len()))
}

/// How the rank rule and the top singular vectors are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum HankelMode {
    /// Every eigenvalue of every bin's Gram (tridiagonalisation, `O(L³)`),
    /// exactly the dense engine's rank rule.
    #[default]
    Exact,
    /// Bins wider than [`FAST_MIN_COLUMNS`] form no Gram matrix: the top
    /// eigenpairs come from block Krylov iteration on `v ↦ XᵀX v` (FFT
    /// products), the optimal hard threshold's median singular value from
    /// stochastic Lanczos quadrature of the deflated spectrum (an estimate),
    /// the energy rule from `trace(XᵀX)` (exact up to the Krylov tolerance),
    /// a fixed rank exactly. [`Rank::Full`](crate::Rank::Full), and ranks
    /// above a quarter of the bin or above [`FAST_MAX_RANK`], use the exact
    /// path. Narrower bins use the exact path too.
    Fast,
}

/// Bins with more `X` columns than this use the Krylov path in
/// [`HankelMode::Fast`].
pub const FAST_MIN_COLUMNS: usize = 1024;

/// Largest number of top eigenpairs the fast mode computes by block Krylov
/// iteration with FFT products; a rank rule that needs more falls back to
/// the exact path. Measured on the project machine: Krylov for rank 108 of a
/// 1026-column bin took 3.8 s against 0.2 s exact; 14 s of attempts up to
/// 128 vectors preceded the exact path at 2051 columns; only ranks of a few
/// tens at thousands of columns pay (`fixed:20` at paper scale: 6.6 s
/// against ≈ 35 s exact).
pub const FAST_MAX_RANK: usize = 32;

/// Options of the [`HankelEngine`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HankelOptions {
    /// Exact or approximate rank rule.
    pub mode: HankelMode,
    /// Bytes an explicit refit (a bin whose Gram does not resolve it) may
    /// allocate ([`crate::memory::explicit_refit_bytes`]); a larger one
    /// fails with [`crate::Error::MemoryBudget`] before it allocates.
    /// `None`: no limit.
    pub fallback_memory: Option<u64>,
}

/// The structure-exploiting time-delay mrDMD engine (see the module docs).
#[derive(Debug, Clone, Copy, Default)]
pub struct HankelEngine {
    /// Its options.
    pub options: HankelOptions,
}

impl HankelEngine {
    /// An engine with the given mode.
    pub fn new(mode: HankelMode) -> HankelEngine {
        HankelEngine {
            options: HankelOptions {
                mode,
                fallback_memory: None,
            },
        }
    }

    /// The engine with [`HankelOptions::fallback_memory`] set.
    pub fn with_fallback_memory(mut self, bytes: Option<u64>) -> HankelEngine {
        self.options.fallback_memory = bytes;
        self
    }
}

impl TimeDelayMrdmd for HankelEngine {
    fn name(&self) -> &'static str {
        match self.options.mode {
            HankelMode::Exact => "hankel",
            HankelMode::Fast => "hankel-fast",
        }
    }

    fn decompose(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
    ) -> Result<Decomposition> {
        self.decompose_in_passes(signal, delay, options, request, PassSettings::default())
            .map(|(decomposition, _)| decomposition)
    }

    fn decompose_cancellable(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
        cancel: &AtomicBool,
    ) -> Result<Decomposition> {
        let settings = PassSettings::cancellable(cancel);
        self.decompose_in_passes(signal, delay, options, request, settings)
            .map(|(decomposition, _)| decomposition)
    }
}

/// Seeded inputs shared by the unit tests of the engine's files.
#[cfg(test)]
mod test_signals {
    pub(super) fn rnd(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed | 1;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// Two tones and noise on an offset (the slow mode that makes later
    /// passes refit bins).
    pub(super) fn tones_on_offset(n: usize, offset: f64) -> Vec<f64> {
        let w = 2.0 * std::f64::consts::PI / 83.776;
        let mut next = rnd(7);
        (0..n)
            .map(|i| {
                let t = i as f64;
                (w * t).cos() + 0.5 * (2.0 * w * t).cos() + 0.1 * next() + offset
            })
            .collect()
    }
}
