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
//!   explicit data (`solve_wide`, [`Fit::Rows`]) with SVD accuracy, when
//!   that costs fewer flops and bytes than the Gram ([`sides::choose_side`]).
//!
//! # Accuracy
//! A Gram matrix squares the condition number: an eigenvalue `σ²` of
//! `XᵀX` carries an absolute error of about `ε‖X‖²`, so `σ_i` has relative
//! error `≈ ε (σ_1/σ_i)²` instead of the SVD's `ε σ_1/σ_i`. Singular values
//! below `√ε·σ_1 ≈ 1.5·10⁻⁸ σ_1` are not resolved at all (they come out as
//! `O(√ε σ_1)`). Level-`l` Grams are differences `G_H − …`: their absolute
//! error is `ε‖H‖²`. Each bin therefore checks what its answer depends on
//! against the estimated eigenvalue error `δ` (`gram_eigenvalue_error`):
//! the rank (`rank_is_resolved`), the slow-mode boundary and the slow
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
//! the Gram) are fitted beside it, one at a time ([`Speculation`]).

pub(crate) mod kernels;
pub(crate) mod krylov;
pub(crate) mod last_merge;
pub(crate) mod mrrr;
pub(crate) mod ops;
pub mod sides;
pub(crate) mod symeig;
pub(crate) mod two_stage;

use faer::linalg::matmul::triangular::BlockStructure;
use faer::{c64, Mat, MatRef, Side};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

use crate::dmd::{eig_ln, eig_pow, eigen_unit_real_form, eigen_unit_real_form_on, RealForm};
use crate::engine::{validate, BinSummary, Decomposition, Fit, Request, TimeDelayMrdmd};
use crate::error::{Error, Result};
use crate::mrdmd::{array_split, effective_max_level, needed_bins, MrdmdOptions};
use crate::{ModeKind, Rank};

use ops::HankelOps;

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

/// Relative eigen-residual `‖Gv − θv‖ ≤ tol·θ` accepted by the fast mode.
const FAST_TOL: f64 = 1e-9;

/// Options of the [`HankelEngine`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HankelOptions {
    /// Exact or approximate rank rule.
    pub mode: HankelMode,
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
            options: HankelOptions { mode },
        }
    }
}

/// One factor pair of `M_l = I − Σ_c E_c Q_cᵀ`.
struct Correction {
    /// First row of `e`.
    e_off: usize,
    /// `E_c` on its support (`|C| × k_c`).
    e: Mat<f64>,
    /// First row of `q`.
    q_off: usize,
    /// `Q_c` on its support (contiguous, grows when later bins update it).
    q: Mat<f64>,
    /// `HᵀH E_c` (`N × k_c`).
    r: Mat<f64>,
    /// `H E_c` in row space (`(d+1) × k_c`). For a fit with SVD accuracy
    /// not an FFT product of `E_c` but its modes `Q B W_s` plus the earlier
    /// corrections' share (see [`FittedBin::row_recon`]), so that no bin's
    /// data is formed from `H E_c` by FFT, whose rounding is relative to
    /// `‖y‖ ‖E_c‖`: `E_c = V Σ⁻¹ W_s b_s` reaches the smallest retained `σ`
    /// (at noise `10⁻⁶`, `‖y‖ ‖E_c‖ ≈ 1.4·10⁴ ‖H E_c‖`).
    he: Mat<f64>,
}

impl Correction {
    fn k(&self) -> usize {
        self.e.ncols()
    }
    fn q_range(&self) -> (usize, usize) {
        (self.q_off, self.q_off + self.q.nrows())
    }
    fn overlaps(&self, s: usize, len: usize) -> bool {
        let (a, b) = self.q_range();
        a < s + len && s < b
    }
    /// `Q_c` rows `s..s+len` (zero outside its support).
    fn q_rows(&self, s: usize, len: usize) -> Mat<f64> {
        let (a, b) = self.q_range();
        Mat::from_fn(len, self.k(), |i, c| {
            let g = s + i;
            if g >= a && g < b {
                self.q[(g - a, c)]
            } else {
                0.0
            }
        })
    }
    /// `Q_c[s..s+len] -= upd` (extending the support to cover the rows).
    fn sub_rows(&mut self, s: usize, upd: &Mat<f64>) {
        let (a, b) = self.q_range();
        let (na, nb) = (a.min(s), b.max(s + upd.nrows()));
        if na != a || nb != b {
            let old = std::mem::replace(&mut self.q, Mat::zeros(0, 0));
            self.q = Mat::from_fn(nb - na, old.ncols(), |i, c| {
                let g = na + i;
                if g >= a && g < b {
                    old[(g - a, c)]
                } else {
                    0.0
                }
            });
            self.q_off = na;
        }
        for c in 0..upd.ncols() {
            for i in 0..upd.nrows() {
                self.q[(s + i - self.q_off, c)] -= upd[(i, c)];
            }
        }
    }
}

/// A fitted bin in snapshot space.
struct FittedBin {
    summary: BinSummary,
    /// `M_l[:, C] F` (`N × 2q`): the slow reconstruction at bin column `j` is
    /// `H · recon · [Re λ^j; Im λ^j]`.
    recon: Mat<f64>,
    slow_eigs: Vec<c64>,
    /// What the bin subtracts: `(F, T, first column of C)`.
    update: Option<(Mat<f64>, Mat<f64>, usize)>,
    /// Estimated absolute error of the slow reconstruction (Gram fits).
    slow_error: f64,
    /// For a fit with SVD accuracy, the slow reconstruction's factor in row
    /// space, `Q B [Re(W_s b_s), −Im(W_s b_s)]` (`(d+1) × 2q`): bin column
    /// `j` of the slow reconstruction is `row_recon · [Re λ^j; Im λ^j]`,
    /// accurate to `ε` of the bin's data where `H recon` is accurate to
    /// `ε ‖y‖ ‖recon‖`.
    row_recon: Option<Mat<f64>>,
    /// An accepted Gram fit with slow modes (`slow_error > 0`, the only
    /// fits [`refits_needed`] can name): its [`Solved`], kept until the next
    /// pass, which resumes from it instead of solving the bin's Gram again
    /// when the bin's data are unchanged (see [`HankelEngine`]'s passes).
    gram_fit: Option<Solved>,
}

/// Smallest retained rank whose `Ã` eigen-decomposition runs with the next
/// levels' first bins fitted beside it ([`Speculation`]). faer's real Schur
/// form gains nothing from a second thread (2997 × 2997: 16.4 s on one
/// thread, 16.6 s on two), so from about this order (≈ 1 s) the other core
/// is idle long enough to fit a bin.
const SPECULATE_MIN_RANK: usize = 1000;

/// Speculative fits keyed by `(level, bin)`, in level order.
type SpeculativeFits = Vec<((usize, usize), Result<FittedBin>)>;

/// The next levels' first bins, fitted while this bin's `Ã` is decomposed
/// on one core: level `l+1`'s, then, while the fits subtract nothing,
/// `l+2`'s and so on (a chain that stops after the first fit with slow
/// modes). The fits assume the corrections as they are before this level;
/// the level loop keeps a fit only when no bin of any level before it
/// subtracts anything (no slow modes), i.e. when its data are exactly those
/// it assumed, so the result is the one a later fit would give. `cancel`
/// is set as soon as this bin's eigenvalues show slow modes: the chain then
/// stops at its next check and is discarded.
struct Speculation<'a> {
    /// The chain of speculative fits (`fit_bin` with
    /// [`Beside::Speculative`]).
    fit: &'a (dyn Fn(&AtomicBool) -> SpeculativeFits + Sync),
    /// Its fits, once it has run.
    result: OnceLock<SpeculativeFits>,
    cancel: AtomicBool,
    min_rank: usize,
    /// Whether `cancel` is set on slow modes (off only in a test that
    /// checks the level loop's own check).
    cancel_on_slow: bool,
}

impl Speculation<'_> {
    fn run(&self) {
        self.result.get_or_init(|| (self.fit)(&self.cancel));
    }
}

/// What a bin's fit runs beside it or under.
#[derive(Clone, Copy)]
enum Beside<'a> {
    /// Nothing.
    Nothing,
    /// The next levels' first bins, during a large `Ã`'s
    /// eigen-decomposition.
    Next(&'a Speculation<'a>),
    /// The fit is itself speculative: it stops early (a meaningless result
    /// the caller discards) once the flag is set.
    Speculative(&'a AtomicBool),
}

impl Beside<'_> {
    fn cancelled(&self) -> bool {
        matches!(self, Beside::Speculative(flag) if flag.load(Ordering::Relaxed))
    }
}

impl FittedBin {
    fn contains(&self, i: usize) -> bool {
        i >= self.summary.start && i < self.summary.start + self.summary.len
    }
    /// `[Re λ^j; Im λ^j]` of the slow modes for global column `i`.
    fn dynamics(&self, i: usize) -> Vec<f64> {
        let j = i - self.summary.start;
        let p: Vec<c64> = self.slow_eigs.iter().map(|&l| eig_pow(l, j)).collect();
        p.iter()
            .map(|z| z.re)
            .chain(p.iter().map(|z| z.im))
            .collect()
    }
    /// `recon · [Re λ^j; Im λ^j]` for global column `i` (in the bin).
    fn coefficients(&self, i: usize) -> Vec<f64> {
        mat_vec(&self.recon, &self.dynamics(i))
    }
    /// The slow reconstruction at global column `i` (in the bin): from
    /// [`FittedBin::row_recon`] where the fit has it, else `H ·`
    /// [`FittedBin::coefficients`].
    fn slow_reconstruction_at(&self, ops: &HankelOps, i: usize) -> Vec<f64> {
        match &self.row_recon {
            Some(a) => mat_vec(a, &self.dynamics(i)),
            None => ops.h_mul(&self.coefficients(i)),
        }
    }
}

/// The orthogonal factor `Q` (`m × m`) of a Householder QR, kept as its
/// reflectors (faer's blocked basis and coefficients).
struct HouseholderQ {
    basis: Mat<f64>,
    coeff: Mat<f64>,
}

impl HouseholderQ {
    /// `Q [A; 0]` for `A` with at most `min(m, L)` rows (`m × A.ncols()`).
    fn apply(&self, a: MatRef<'_, f64>) -> Mat<f64> {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::linalg::householder;
        let m = self.basis.nrows();
        let mut out = Mat::<f64>::zeros(m, a.ncols());
        out.as_mut().subrows_mut(0, a.nrows()).copy_from(a);
        let mut buf = MemBuffer::new(
            householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
                m,
                self.coeff.nrows(),
                a.ncols(),
            ),
        );
        householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
            self.basis.as_ref(),
            self.coeff.as_ref(),
            faer::Conj::No,
            out.as_mut(),
            faer::get_global_parallelism(),
            MemStack::new(&mut buf),
        );
        out
    }
}

/// A fit's modes' basis `B` in the coordinates of a QR factor of its data:
/// the modes are `Q B W` (`B`: `min(m, L) × r`; `q` `None` when the factor
/// is the data itself, `Q = I`: a bin with fewer rows than columns).
struct RowSpace {
    q: Option<HouseholderQ>,
    basis: Mat<f64>,
}

/// The data of one bin: `M_b = S_b − E Qᵀ` restricted to the bin.
struct BinData {
    /// Global first column and length of the bin.
    s: usize,
    len: usize,
    /// Relevant corrections (indices).
    rel: Vec<usize>,
    /// Their `Q` rows on the bin (`len × k`).
    qb: Mat<f64>,
    /// Their `R` rows on the bin (`len × k`).
    rb: Mat<f64>,
    /// `Eᵀ HᵀH E` (`k × k`, symmetrised).
    ete: Mat<f64>,
}

impl BinData {
    fn new(corr: &[Correction], s: usize, len: usize) -> BinData {
        let rel: Vec<usize> = (0..corr.len())
            .filter(|&c| corr[c].overlaps(s, len))
            .collect();
        let k: usize = rel.iter().map(|&c| corr[c].k()).sum();
        let mut qb = Mat::<f64>::zeros(len, k);
        let mut rb = Mat::<f64>::zeros(len, k);
        let mut ete = Mat::<f64>::zeros(k, k);
        let mut offs = Vec::with_capacity(rel.len());
        let mut o = 0;
        for &c in &rel {
            offs.push(o);
            let cc = &corr[c];
            let qr = cc.q_rows(s, len);
            for j in 0..cc.k() {
                for i in 0..len {
                    qb[(i, o + j)] = qr[(i, j)];
                    rb[(i, o + j)] = cc.r[(s + i, j)];
                }
            }
            o += cc.k();
        }
        for (a, &ca) in rel.iter().enumerate() {
            for (b, &cb) in rel.iter().enumerate() {
                let (ea, rbm) = (&corr[ca], &corr[cb]);
                for ja in 0..ea.k() {
                    for jb in 0..rbm.k() {
                        let mut acc = 0.0;
                        for t in 0..ea.e.nrows() {
                            acc += ea.e[(t, ja)] * rbm.r[(ea.e_off + t, jb)];
                        }
                        ete[(offs[a] + ja, offs[b] + jb)] = acc;
                    }
                }
            }
        }
        let sym = Mat::from_fn(k, k, |i, j| 0.5 * (ete[(i, j)] + ete[(j, i)]));
        BinData {
            s,
            len,
            rel,
            qb,
            rb,
            ete: sym,
        }
    }

    /// The bin's data `H M_b` (`(d+1) × len`): the plain Hankel columns
    /// minus `(H E) Q_bᵀ` of the overlapping corrections (their row-space
    /// images [`Correction::he`]).
    fn explicit(&self, ops: &HankelOps, corr: &[Correction]) -> Mat<f64> {
        let y = ops.signal();
        let s = self.s;
        let mut m = Mat::from_fn(ops.d + 1, self.len, |r, j| y[s + j + r]);
        if self.qb.ncols() > 0 {
            let he = self.row_images(ops, corr);
            faer::linalg::matmul::matmul(
                m.as_mut(),
                faer::Accum::Add,
                &he,
                self.qb.transpose(),
                -1.0,
                faer::get_global_parallelism(),
            );
        }
        m
    }

    /// The overlapping corrections' `H E_c`, side by side (`(d+1) × k`, in
    /// the order of `qb`).
    fn row_images(&self, ops: &HankelOps, corr: &[Correction]) -> Mat<f64> {
        let mut he = Mat::<f64>::zeros(ops.d + 1, self.qb.ncols());
        let mut o = 0;
        for &c in &self.rel {
            let k = corr[c].k();
            he.as_mut().subcols_mut(o, k).copy_from(&corr[c].he);
            o += k;
        }
        he
    }

    /// `H M_b[:, c0 .. c0 + A.nrows()] A` (`(d+1) × A.ncols()`): the plain
    /// Hankel columns' share by FFT products, the corrections' from their
    /// row-space images, `Σ_c (H E_c) (Q_c[cols]ᵀ A)`.
    fn data_times(
        &self,
        ops: &HankelOps,
        corr: &[Correction],
        c0: usize,
        a: &Mat<f64>,
    ) -> Mat<f64> {
        let g0 = self.s + c0;
        let mut emb = Mat::<f64>::zeros(ops.ncols, a.ncols());
        emb.as_mut()
            .submatrix_mut(g0, 0, a.nrows(), a.ncols())
            .copy_from(a);
        let mut out = ops.h_mul_mat(&emb);
        for &c in &self.rel {
            let cc = &corr[c];
            let coef: Mat<f64> = cc.q_rows(g0, a.nrows()).transpose() * a;
            out -= &cc.he * &coef;
        }
        out
    }

    /// The size of the terms that cancel in the bin's Gram
    /// `G_H − R Qᵀ − Q Rᵀ + Q (EᵀR) Qᵀ`: `2‖R_b‖‖Q_b‖ + ‖Q_b‖²‖EᵀR‖`, plus
    /// the FFT products' rounding in `R` and `EᵀR`
    /// (`log₂ n · ‖y‖² ‖E‖ (2‖Q_b‖ + ‖E‖‖Q_b‖²)`, Frobenius norms; zero
    /// without corrections). The Gram's rounding is relative to this, not
    /// to its own eigenvalues: a bin whose slow modes were removed keeps
    /// little energy, and `E` (`V Σ⁻¹ W b` of earlier bins) can be large.
    fn cancellation_scale(&self, ops: &HankelOps, corr: &[Correction]) -> f64 {
        if self.qb.ncols() == 0 {
            return 0.0;
        }
        let fro = |m: &Mat<f64>| m.norm_l2();
        let (q, rr, ete) = (fro(&self.qb), fro(&self.rb), fro(&self.ete));
        let e: f64 = self
            .rel
            .iter()
            .map(|&c| corr[c].e.norm_l2().powi(2))
            .sum::<f64>()
            .sqrt();
        let y = ops.signal();
        let energy: f64 = y.iter().map(|v| v * v).sum();
        let fft = (y.len() as f64).log2().max(1.0);
        2.0 * rr * q + q * q * ete + fft * energy * e * (2.0 * q + e * q * q)
    }

    /// The bin's Gram `M_bᵀ HᵀH M_b` (`len × len`).
    fn gram(&self, ops: &HankelOps) -> Mat<f64> {
        let mut g = ops.gram_block(self.s, self.len);
        if self.qb.ncols() > 0 {
            // Z = R − ½ Q (EᵀR);  G −= Z Qᵀ + Q Zᵀ
            let z: Mat<f64> = &self.rb - (&self.qb * &self.ete) * 0.5;
            let par = faer::get_global_parallelism();
            faer::linalg::matmul::matmul(
                g.as_mut(),
                faer::Accum::Add,
                &z,
                self.qb.transpose(),
                -1.0,
                par,
            );
            faer::linalg::matmul::matmul(
                g.as_mut(),
                faer::Accum::Add,
                &self.qb,
                z.transpose(),
                -1.0,
                par,
            );
        }
        g
    }

    /// `Y_aᵀ Y_b V` with `Y_c = H M_b[:, c .. c + nx]` (`c ∈ {0, 1}`: the
    /// bin's `X` or `Ȳ`), by FFT products (no Gram matrix).
    fn gram_apply(
        &self,
        ops: &HankelOps,
        corr: &[Correction],
        a: usize,
        b: usize,
        v: &Mat<f64>,
    ) -> Mat<f64> {
        let nx = self.len - 1;
        let coef = self.embed(corr, ops.ncols, b, v);
        let w = ops.gram_mul(&coef);
        self.embed_t(corr, a, nx, &w)
    }

    /// `M_b[:, c0 .. c0 + rows]ᵀ W` for `W` with `N` rows.
    fn embed_t(&self, corr: &[Correction], c0: usize, rows: usize, w: &Mat<f64>) -> Mat<f64> {
        let g0 = self.s + c0;
        let mut out = Mat::from_fn(rows, w.ncols(), |i, j| w[(g0 + i, j)]);
        for &c in &self.rel {
            let cc = &corr[c];
            let ew: Mat<f64> = cc.e.transpose() * w.as_ref().subrows(cc.e_off, cc.e.nrows());
            let qc = cc.q_rows(g0, rows);
            out -= &qc * &ew;
        }
        out
    }

    /// `trace(XᵀX)` of the bin (`O(L k²)`): the diagonal of `G_H` by the
    /// lagged recurrence, minus the corrections' diagonal.
    fn trace_x(&self, ops: &HankelOps) -> f64 {
        let y = ops.signal();
        let d = ops.d;
        let nx = self.len - 1;
        let mut diag = y[self.s..=self.s + d].iter().map(|v| v * v).sum::<f64>();
        let mut total = 0.0;
        for i in 0..nx {
            if i > 0 {
                diag +=
                    y[self.s + i + d] * y[self.s + i + d] - y[self.s + i - 1] * y[self.s + i - 1];
            }
            total += diag;
        }
        total - self.removed_energy()
    }

    /// The energy the corrections removed from the bin's `X`:
    /// `trace(X_Hᵀ X_H) − trace(XᵀX)`, the trace of `R Qᵀ + Q Rᵀ − Q (EᵀR) Qᵀ`
    /// on the bin's `X` columns (zero without corrections).
    fn removed_energy(&self) -> f64 {
        let k = self.qb.ncols();
        if k == 0 {
            return 0.0;
        }
        let qe: Mat<f64> = &self.qb * &self.ete;
        (0..self.len - 1)
            .map(|i| {
                (0..k)
                    .map(|c| 2.0 * self.rb[(i, c)] * self.qb[(i, c)] - qe[(i, c)] * self.qb[(i, c)])
                    .sum::<f64>()
            })
            .sum()
    }

    /// `M_b[:, cols] A` as an `N`-row coefficient matrix, for `A` indexed by
    /// bin-local columns `c0 .. c0 + A.nrows()`.
    fn embed(&self, corr: &[Correction], ncols: usize, c0: usize, a: &Mat<f64>) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(ncols, a.ncols());
        let g0 = self.s + c0;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                out[(g0 + i, j)] = a[(i, j)];
            }
        }
        for &c in &self.rel {
            let cc = &corr[c];
            let qc = cc.q_rows(g0, a.nrows());
            let coef: Mat<f64> = qc.transpose() * a;
            let contrib: Mat<f64> = &cc.e * &coef;
            for j in 0..a.ncols() {
                for t in 0..cc.e.nrows() {
                    out[(cc.e_off + t, j)] -= contrib[(t, j)];
                }
            }
        }
        out
    }
}

/// `A x` for a dense `A` and a slice `x`.
fn mat_vec(a: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.nrows()];
    for (c, &xc) in x.iter().enumerate() {
        for (row, o) in out.iter_mut().enumerate() {
            *o += a[(row, c)] * xc;
        }
    }
    out
}

/// The unit vector `e_i` of length `n` as an `n × 1` matrix.
fn unit_column(n: usize, i: usize) -> Mat<f64> {
    Mat::from_fn(n, 1, |k, _| if k == i { 1.0 } else { 0.0 })
}

/// `Ã = Σ⁻¹ Vᵀ XᵀȲ V Σ⁻¹` from the eigenvectors alone, with no product by a
/// Gram matrix (`2nr²` flops instead of `2n²r + 2nr²`).
///
/// The bin's shifted snapshots are the unshifted ones moved one column left
/// plus the last snapshot: `Ȳ = X S + x_n e_{n−1}ᵀ` (`S` ones on the
/// sub-diagonal), so `XᵀȲ V = G S V + g eᵀ_{n−1}V` with `g = Xᵀ x_n`
/// (`g_last`, one column of `XᵀȲ`). `V` holds eigenvectors of `G = XᵀX`,
/// `Vᵀ G = Σ² Vᵀ`, hence
/// `Ã = Σ (Vᵀ S V) Σ⁻¹ + (Σ⁻¹ Vᵀ g)(V[n−1, :] Σ⁻¹)`, with
/// `(Vᵀ S V)_{kl} = Σ_{i≥1} V_{ik} V_{i−1,l}`.
///
/// Accuracy: dropping the residual `R = G V − V Σ²` (`‖R‖ ≤ c ε ‖G‖` for a
/// backward-stable eigensolver) perturbs `Ã_{kl}` by `O(ε σ₁² / (σ_k σ_l))`,
/// the same order as the rounding of the product `Vᵀ (XᵀȲ V)` it replaces.
fn atilde_by_shift(v: &Mat<f64>, sigma: &[f64], g_last: &Mat<f64>) -> Mat<f64> {
    let (n, r) = (v.nrows(), v.ncols());
    let vsv: Mat<f64> = v.as_ref().subrows(1, n - 1).transpose() * v.as_ref().subrows(0, n - 1);
    let vg: Mat<f64> = v.transpose() * g_last;
    Mat::from_fn(r, r, |k, l| {
        sigma[k] * vsv[(k, l)] / sigma[l] + vg[(k, 0)] / sigma[k] * v[(n - 1, l)] / sigma[l]
    })
}

/// `Ψ⁻¹ q` by LU when `Ψ` (square) is provably far from numpy's
/// least-squares cut-off, `None` otherwise (then the SVD decides).
///
/// The claim proved is `λ_min(ΨᴴΨ) > t λ_max(ΨᴴΨ)` with
/// `t = max(10⁻¹², (10⁴ ε max(rows, r))²)`: then `σ_min/σ_max > 10⁻⁶` and
/// exceeds `10⁴` times numpy's relative cut-off `ε·max(rows, r)`, no
/// singular value is truncated, and the minimum-norm least-squares solution
/// is the unique solution of `Ψ c = q`. Both are backward stable: they agree
/// to `O(κ ε)` ≤ 10⁻⁹ relative. (At paper scale with 2244 modes this replaces
/// a 39 s complex SVD.) First by a Cholesky factorisation
/// ([`cholesky_certifies`], 0.5 s at `r = 2244`), when that is inconclusive
/// by the eigenvalues of `ΨᴴΨ` (absolute error about `ε‖Ψ‖²`; 4.3 s).
fn well_conditioned_solve(psi: &Mat<c64>, q: &[f64], rows: usize) -> Result<Option<Vec<c64>>> {
    let r = psi.ncols();
    // ΨᴴΨ, lower triangle only
    let mut gram = Mat::<c64>::zeros(r, r);
    faer::linalg::matmul::triangular::matmul(
        gram.as_mut(),
        BlockStructure::TriangularLower,
        faer::Accum::Replace,
        psi.adjoint(),
        BlockStructure::Rectangular,
        psi.as_ref(),
        BlockStructure::Rectangular,
        c64::new(1.0, 0.0),
        faer::get_global_parallelism(),
    );
    let t = certificate_threshold(rows, r);
    if !cholesky_certifies(&gram, t) {
        if trace_on() {
            eprintln!("mrdmd trace: r {r}: the Cholesky certificate is inconclusive, eigenvalues of ΨᴴΨ decide");
        }
        let lam = gram
            .self_adjoint_eigenvalues(Side::Lower)
            .map_err(|_| Error::NoConvergence("the amplitude conditioning check"))?;
        let (lo, hi) = (lam[0], lam[r - 1]);
        if !(hi > 0.0 && lo > t * hi) {
            return Ok(None);
        }
    }
    drop(gram);
    let rhs = Mat::<c64>::from_fn(r, 1, |i, _| c64::new(q[i], 0.0));
    let c = faer::linalg::solvers::Solve::solve(&psi.partial_piv_lu(), &rhs);
    let c: Vec<c64> = (0..r).map(|i| c[(i, 0)]).collect();
    Ok(c.iter()
        .all(|z| z.re.is_finite() && z.im.is_finite())
        .then_some(c))
}

/// Whether a Cholesky factorisation proves `λ_min(G) > t λ_max(G)` for the
/// Hermitian positive semi-definite `G` (lower triangle read).
///
/// With `h = min(‖G‖_∞, ‖G‖_F) ≥ λ_max` and `s = t h + 4(r+1) ε tr(G)`, a
/// completed factorisation `G − sI + E = R̂ᴴR̂` has
/// `‖E‖₂ ≤ γ_{r+1} ‖|R̂|ᴴ|R̂|‖₂ ≤ γ_{r+1} ‖R̂‖_F² ≈ γ_{r+1} tr(G)` (Higham,
/// *Accuracy and Stability*, Thm 10.3; the factor 4 covers complex
/// arithmetic), so `λ_min(G) ≥ s − ‖E‖₂ > t h ≥ t λ_max`. A failed
/// factorisation proves nothing (the caller checks otherwise).
fn cholesky_certifies(g: &Mat<c64>, t: f64) -> bool {
    let r = g.nrows();
    let Some(s) = certificate_shift(r, t, |i, j| g[(i, j)].norm(), |j| g[(j, j)].re) else {
        return false;
    };
    let mut shifted = g.clone();
    for i in 0..r {
        shifted[(i, i)] -= c64::new(s, 0.0);
    }
    shifted.llt(Side::Lower).is_ok()
}

/// [`cholesky_certifies`] for a real symmetric `G`.
fn cholesky_certifies_real(g: &Mat<f64>, t: f64) -> bool {
    let r = g.nrows();
    let Some(s) = certificate_shift(r, t, |i, j| g[(i, j)].abs(), |j| g[(j, j)]) else {
        return false;
    };
    let mut shifted = g.clone();
    for i in 0..r {
        shifted[(i, i)] -= s;
    }
    shifted.llt(Side::Lower).is_ok()
}

/// The shift `s = t h + 4(r+1) ε tr(G)` of [`cholesky_certifies`] from the
/// magnitudes `abs(i, j)` of the lower triangle (`i ≥ j`) and the diagonal
/// `diag(j)`; `None` for a zero or non-finite `G`.
fn certificate_shift(
    r: usize,
    t: f64,
    abs: impl Fn(usize, usize) -> f64,
    diag: impl Fn(usize) -> f64,
) -> Option<f64> {
    let mut rows = vec![0.0f64; r];
    let (mut frob2, mut trace) = (0.0f64, 0.0f64);
    for j in 0..r {
        trace += diag(j);
        for i in j..r {
            let a = abs(i, j);
            rows[i] += a;
            if i != j {
                rows[j] += a;
                frob2 += 2.0 * a * a;
            } else {
                frob2 += a * a;
            }
        }
    }
    let h = rows.iter().copied().fold(0.0, f64::max).min(frob2.sqrt());
    (h > 0.0 && h.is_finite()).then(|| t * h + 4.0 * (r as f64 + 1.0) * f64::EPSILON * trace)
}

/// The least-squares threshold of [`well_conditioned_solve`]:
/// `t = max(10⁻¹², (10⁴ ε max(rows, r))²)`.
fn certificate_threshold(rows: usize, r: usize) -> f64 {
    let cutoff = f64::EPSILON * rows.max(r) as f64;
    1e-12f64.max((1e4 * cutoff).powi(2))
}

/// [`well_conditioned_solve`] for projected modes (`Ψ = W`) in real
/// arithmetic: `W = u M` ([`RealForm`]) with `M` block diagonal, and
/// `M = D U` with `D` the real diagonal of `|scale_k|` (`√2 |scale_k|` for
/// both members of a pair: `[[c, c̄], [ic, −ic̄]] = √2 · unitary · |c|`) and
/// `U` unitary, so `W` and `u D` have the same singular values. The Cholesky
/// certificate runs on the real `(uD)ᵀ(uD)` and the solve is a real LU,
/// `y = M b = D (uD)⁻¹ q`, then `b` block by block: `b_k = y_k / c_k`, or
/// for a pair `b_k = (y_k − i y_{k+1}) / 2c_k`,
/// `b_{k+1} = (y_k + i y_{k+1}) / 2c_{k+1}`. A quarter of the complex
/// path's flops (at `r = 2244`: 2.6 s → 0.5 s). `None` when the real
/// certificate is inconclusive (the complex path then decides).
fn real_form_solve(rf: &RealForm, q: &[f64], rows: usize) -> Option<Vec<c64>> {
    let r = rf.u.ncols();
    let mut dsc = vec![0.0f64; r];
    let mut k = 0;
    while k < r {
        if rf.pair_start[k] {
            let v = std::f64::consts::SQRT_2 * rf.scale[k].norm();
            dsc[k] = v;
            dsc[k + 1] = v;
            k += 2;
        } else {
            dsc[k] = rf.scale[k].norm();
            k += 1;
        }
    }
    let ud = Mat::from_fn(r, r, |i, k| rf.u[(i, k)] * dsc[k]);
    let mut gram = Mat::<f64>::zeros(r, r);
    faer::linalg::matmul::triangular::matmul(
        gram.as_mut(),
        BlockStructure::TriangularLower,
        faer::Accum::Replace,
        ud.transpose(),
        BlockStructure::Rectangular,
        ud.as_ref(),
        BlockStructure::Rectangular,
        1.0,
        faer::get_global_parallelism(),
    );
    if !cholesky_certifies_real(&gram, certificate_threshold(rows, r)) {
        return None;
    }
    drop(gram);
    let rhs = Mat::<f64>::from_fn(r, 1, |i, _| q[i]);
    let yd = faer::linalg::solvers::Solve::solve(&ud.partial_piv_lu(), &rhs);
    let y: Vec<f64> = (0..r).map(|i| dsc[i] * yd[(i, 0)]).collect();
    let mut b = vec![c64::new(0.0, 0.0); r];
    let mut k = 0;
    while k < r {
        if rf.pair_start[k] {
            let (yk, yk1) = (y[k], y[k + 1]);
            b[k] = c64::new(yk, -yk1) / (rf.scale[k] * 2.0);
            b[k + 1] = c64::new(yk, yk1) / (rf.scale[k + 1] * 2.0);
            k += 2;
        } else {
            b[k] = c64::new(y[k], 0.0) / rf.scale[k];
            k += 1;
        }
    }
    b.iter()
        .all(|z| z.re.is_finite() && z.im.is_finite())
        .then_some(b)
}

/// Minimum-norm least squares of the bin's modes against `x₀`.
///
/// `sb = BᵀB` (`r × r`; `None` when it is the identity, as for projected
/// modes), `bx = Bᵀx₀`, modes `Φ = B W` (`rf`: `W`'s [`RealForm`]);
/// numpy's cut-off with `rows` the length of a mode.
fn amplitudes(
    sb: Option<&Mat<f64>>,
    bx: &[f64],
    (w, rf): (&Mat<c64>, Option<&RealForm>),
    rows: usize,
) -> Result<Vec<c64>> {
    let r = w.ncols();
    if let (None, Some(rf)) = (sb, rf) {
        if let Some(b) = real_form_solve(rf, bx, rows) {
            return Ok(b);
        }
    }
    // BᵀB = I: P = I, μ = 1 without an eigen-decomposition
    let (mu, p): (Vec<f64>, Mat<f64>) = match sb {
        None => (vec![1.0; r], Mat::identity(r, r)),
        Some(sb) => {
            let evd = sb
                .self_adjoint_eigen(Side::Lower)
                .map_err(|_| Error::NoConvergence("the amplitude Gram eigen-decomposition"))?;
            (
                evd.S().column_vector().iter().copied().collect(),
                evd.U().to_owned(),
            )
        }
    };
    let mu_max = mu.iter().copied().fold(0.0, f64::max);
    let keep: Vec<usize> = (0..mu.len())
        .filter(|&k| mu[k] > mu_max * f64::EPSILON * r as f64)
        .collect();
    let kk = keep.len();
    if kk == 0 {
        return Ok(vec![c64::new(0.0, 0.0); r]);
    }
    // Ψ = diag(√μ) Pᵀ W, qx = diag(μ^-½) Pᵀ bx (Ψ = W, qx = bx when P = I)
    let (psi, qx) = if sb.is_none() {
        (w.clone(), bx.to_vec())
    } else {
        let pk = Mat::<c64>::from_fn(kk, r, |a, t| {
            c64::new(p[(t, keep[a])] * mu[keep[a]].sqrt(), 0.0)
        });
        let psi: Mat<c64> = &pk * w;
        let qx: Vec<f64> = keep
            .iter()
            .map(|&k| (0..r).map(|t| p[(t, k)] * bx[t]).sum::<f64>() / mu[k].sqrt())
            .collect();
        (psi, qx)
    };
    if kk == r {
        if let Some(c) = well_conditioned_solve(&psi, &qx, rows)? {
            return Ok(c);
        }
    }
    let svd = psi
        .thin_svd()
        .map_err(|_| Error::NoConvergence("the least-squares SVD"))?;
    let s: Vec<f64> = svd.S().column_vector().iter().map(|z| z.re).collect();
    let cutoff = f64::EPSILON * (rows.max(r) as f64) * s.first().copied().unwrap_or(0.0);
    let (u, v) = (svd.U(), svd.V());
    let mut c = vec![c64::new(0.0, 0.0); s.len()];
    for q in 0..s.len() {
        if s[q] > cutoff {
            let mut acc = c64::new(0.0, 0.0);
            for a in 0..kk {
                acc += u[(a, q)].conj() * qx[a];
            }
            c[q] = acc / s[q];
        }
    }
    Ok((0..r)
        .map(|j| (0..s.len()).map(|q| v[(j, q)] * c[q]).sum())
        .collect())
}

/// The rank rule on the singular values, never retaining a zero one.
fn retained_rank(rule: &Rank, sigma: &[f64], rows: usize, cols: usize) -> usize {
    let mut r = rule.select(sigma, rows, cols);
    while r > 0 && !(sigma[r - 1] > 0.0) {
        r -= 1;
    }
    r
}

/// `v ↦ XᵀX v` of one bin by FFT products.
struct BinOperator<'a> {
    ops: &'a HankelOps,
    corr: &'a [Correction],
    data: &'a BinData,
}

impl krylov::GramOperator for BinOperator<'_> {
    fn dim(&self) -> usize {
        self.data.len - 1
    }
    fn apply(&self, v: &Mat<f64>) -> Mat<f64> {
        self.data.gram_apply(self.ops, self.corr, 0, 0, v)
    }
}

/// The fast mode's rank and top eigenpairs, or `None` for the exact path
/// (full rank, or a rank above a quarter of the singular values or above
/// [`FAST_MAX_RANK`]).
#[allow(clippy::type_complexity)]
fn fast_top(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    rule: Rank,
    rows: usize,
    nx: usize,
    seed: u64,
) -> Result<Option<(usize, Vec<f64>, Mat<f64>)>> {
    let op = BinOperator { ops, corr, data };
    let n_sigma = rows.min(nx);
    // beyond FAST_MAX_RANK top eigenpairs the exact path (two-stage
    // reduction) is faster than block Krylov with FFT products
    let cap = (n_sigma / 4).min(FAST_MAX_RANK);
    let finish = |top: krylov::TopPairs, r: usize| {
        let sigma: Vec<f64> = top.values[..r].iter().map(|&l| l.max(0.0).sqrt()).collect();
        let mut r = r;
        while r > 0 && !(sigma[r - 1] > 0.0) {
            r -= 1;
        }
        let v = Mat::from_fn(nx, r, |i, k| top.vectors[(i, k)]);
        (r, sigma[..r].to_vec(), v)
    };
    match rule {
        Rank::Full => Ok(None),
        Rank::Fixed(r) => {
            let r = r.min(n_sigma);
            if r > cap {
                return Ok(None);
            }
            let top = krylov::top_eigenpairs(&op, r, FAST_TOL, seed)?;
            let r = r.min(top.values.len());
            Ok(Some(finish(top, r)))
        }
        Rank::Energy(f) => {
            let total = data.trace_x(ops);
            if !(total > 0.0) {
                return Ok(None);
            }
            let mut k = 16usize;
            loop {
                let top = krylov::top_eigenpairs(&op, k.min(n_sigma), FAST_TOL, seed)?;
                let mut cum = 0.0;
                let mut below = 0;
                let mut reached = false;
                for &l in &top.values {
                    cum += l.max(0.0) / total;
                    if cum < f {
                        below += 1;
                    } else {
                        reached = true;
                        break;
                    }
                }
                if reached {
                    let r = (below + 1).min(top.values.len());
                    return Ok(Some(finish(top, r)));
                }
                if k >= cap {
                    return Ok(None);
                }
                k *= 2;
            }
        }
        Rank::OptimalHardThreshold => {
            let (a, b) = if rows <= nx { (rows, nx) } else { (nx, rows) };
            let omega = crate::rank::omega_of_beta(a as f64 / b as f64);
            // a first estimate of the retained rank from the whole spectrum's
            // quadrature: far above what block Krylov can deliver quickly →
            // the exact path at once
            let nodes = krylov::spectral_nodes(&op, &Mat::zeros(nx, 0), 6, 50, seed ^ 0x5A5A)?;
            let med = krylov::quantile_of(&nodes, n_sigma as f64 / 2.0);
            let tau2 = omega * omega * med.max(0.0);
            if krylov::count_above(&nodes, tau2) > cap as f64 {
                return Ok(None);
            }
            let mut k = 16usize;
            loop {
                let top = krylov::top_eigenpairs(&op, k.min(cap.max(1)), FAST_TOL, seed)?;
                let kd = top.values.len();
                let above = n_sigma as f64 / 2.0 - kd as f64;
                let t = krylov::deflated_quantile(&op, &top.vectors, above, 6, 50, seed ^ 0xA5A5)?;
                let tau = omega * t.max(0.0).sqrt();
                let r = top
                    .values
                    .iter()
                    .filter(|&&l| l.max(0.0).sqrt() > tau)
                    .count()
                    .max(1);
                if r < kd {
                    return Ok(Some(finish(top, r)));
                }
                if k >= cap {
                    return Ok(None);
                }
                k *= 2;
            }
        }
    }
}

/// Whether `MRDMD_TRACE` is set: phase timings go to stderr.
pub(crate) fn trace_on() -> bool {
    std::env::var_os("MRDMD_TRACE").is_some()
}

/// Per-bin phase timings on stderr when the environment variable
/// `MRDMD_TRACE` is set (a profiling aid; silent otherwise).
struct Trace {
    on: bool,
    what: (usize, usize, usize),
    t0: std::time::Instant,
    last: std::cell::Cell<std::time::Instant>,
    marks: std::cell::RefCell<Vec<(&'static str, f64)>>,
}

impl Trace {
    fn start(level: usize, index: usize, len: usize) -> Trace {
        let now = std::time::Instant::now();
        Trace {
            on: trace_on(),
            what: (level, index, len),
            t0: now,
            last: std::cell::Cell::new(now),
            marks: Default::default(),
        }
    }
    fn mark(&self, phase: &'static str) {
        if self.on {
            let now = std::time::Instant::now();
            let dt = (now - self.last.get()).as_secs_f64();
            self.last.set(now);
            self.marks.borrow_mut().push((phase, dt));
        }
    }
    fn finish(&self, rank: usize) {
        if self.on {
            let (l, i, len) = self.what;
            let parts: Vec<String> = self
                .marks
                .borrow()
                .iter()
                .map(|(p, t)| format!("{p} {t:.2} s"))
                .collect();
            eprintln!(
                "mrdmd trace: level {l} bin {i} ({len} columns, rank {rank}): {:.2} s = {}",
                self.t0.elapsed().as_secs_f64(),
                parts.join(", ")
            );
        }
    }
}

/// What the first three steps of a bin fit produce: the retained right
/// singular vectors `V` (`L−1 × r`) and singular values, the eigenvalues and
/// unit eigenvectors `W` of `Ã`, and the amplitudes.
struct Solved {
    v: Mat<f64>,
    sigma: Vec<f64>,
    eigenvalues: Vec<c64>,
    w: Mat<c64>,
    amps: Vec<c64>,
    /// From the Gram: the estimated absolute error of its eigenvalues.
    gram_error: Option<f64>,
    /// From the Gram: its largest eigenvalue not retained, `λ_{r+1}` (`0`
    /// when every one is).
    next_eigenvalue: f64,
    /// From a QR of explicit data: the modes in row space.
    row_space: Option<RowSpace>,
}

impl Solved {
    /// A fit from explicit data (no Gram error) factored `Q R`: `dmd` is
    /// `(eigenvalues, W, amplitudes, B)` from [`dmd_in_factor`].
    fn with_svd_accuracy(
        v: Mat<f64>,
        sigma: Vec<f64>,
        (eigenvalues, w, amps, basis): InFactor,
        q: Option<HouseholderQ>,
    ) -> Solved {
        Solved {
            v,
            sigma,
            eigenvalues,
            w,
            amps,
            gram_error: None,
            next_eigenvalue: 0.0,
            row_space: Some(RowSpace { q, basis }),
        }
    }

    /// A fit that retains no mode (rank 0).
    fn without_modes(v: Mat<f64>, sigma: Vec<f64>, gram_error: Option<f64>) -> Solved {
        Solved {
            v,
            sigma,
            eigenvalues: Vec::new(),
            w: Mat::zeros(0, 0),
            amps: Vec::new(),
            gram_error,
            next_eigenvalue: 0.0,
            row_space: None,
        }
    }
}

/// The first column of the bin's modes' basis `B` in the bin's data: `X`
/// (projected modes) or `Ȳ` (exact modes).
fn basis_column(modes: ModeKind) -> usize {
    match modes {
        ModeKind::Projected => 0,
        ModeKind::Exact => 1,
    }
}

/// Steps 1–3 from the bin's Gram, or `Ok(None)` when the Gram's eigenvalues
/// do not resolve the rank ([`rank_is_resolved`]): then the caller takes
/// [`solve_explicit`]. The slow modes are checked by the caller
/// ([`gram_slow_error`]).
fn solve_by_gram(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    (level, index): (usize, usize),
    (mode, beside): (HankelMode, Beside<'_>),
    trace: &Trace,
) -> Result<Option<Solved>> {
    let rows = ops.d + 1;
    let nx = data.len - 1;
    let n_sigma = rows.min(nx);
    let rank_rule = options.dmd.rank;

    // 1. the rank rule's singular values, eigenvectors of the retained top r
    let fast = if mode == HankelMode::Fast && nx > FAST_MIN_COLUMNS {
        fast_top(
            ops,
            corr,
            data,
            rank_rule,
            rows,
            nx,
            (level as u64) << 32 | index as u64,
        )?
    } else {
        None
    };
    // the Gram's eigenvalue error, when the exact path ran
    let mut resolution: Option<f64> = None;
    let mut next_eigenvalue = 0.0;
    let (r, sigma, v) = match fast {
        Some(t) => t,
        None => {
            let removed = data.removed_energy() + data.cancellation_scale(ops, corr);
            let g = data.gram(ops);
            trace.mark("Gram");
            let mut chosen = 0usize;
            let mut resolved = true;
            let (vals, v) = symeig::top_eigen(g, nx, |vals| {
                if beside.cancelled() {
                    return 0;
                }
                let vals = &vals[..n_sigma];
                let sigma: Vec<f64> = vals.iter().map(|&l| l.max(0.0).sqrt()).collect();
                chosen = retained_rank(&rank_rule, &sigma, rows, nx);
                next_eigenvalue = vals.get(chosen).map_or(0.0, |l| l.max(0.0));
                let delta = gram_eigenvalue_error(vals[0], removed, nx);
                resolution = Some(delta);
                resolved = rank_is_resolved(&rank_rule, vals, rows, nx, delta, chosen);
                if resolved {
                    chosen
                } else {
                    0
                }
            })?;
            if !resolved {
                return Ok(None);
            }
            let sigma: Vec<f64> = vals[..chosen].iter().map(|&l| l.max(0.0).sqrt()).collect();
            (chosen, sigma, v)
        }
    };
    trace.mark("rank rule and top eigenvectors");
    if r == 0 {
        return Ok(Some(Solved::without_modes(v, sigma, resolution)));
    }
    if beside.cancelled() {
        // a discarded speculative fit: stop here
        return Ok(Some(Solved::without_modes(v, Vec::new(), resolution)));
    }
    let use_operator = mode == HankelMode::Fast && nx > FAST_MIN_COLUMNS;

    // 2. Ã = Σ⁻¹ Vᵀ XᵀȲ V Σ⁻¹ (projected modes: `atilde_by_shift`, one FFT
    //    column). Exact modes need `ȲᵀȲ V` too: the Gram again (the
    //    eigensolver consumed the first). The fast mode's products are FFTs
    //    (no Gram matrix).
    let exact_modes = options.dmd.modes == ModeKind::Exact;
    let g = (!use_operator && exact_modes).then(|| data.gram(ops));
    let apply = |a: usize, b: usize, m: &Mat<f64>| -> Mat<f64> {
        match &g {
            Some(g) => g.as_ref().submatrix(a, b, nx, nx) * m,
            None => data.gram_apply(ops, corr, a, b, m),
        }
    };
    // V Σ⁻¹
    let vs = Mat::from_fn(nx, r, |i, k| v[(i, k)] / sigma[k]);
    let atilde: Mat<f64> = if use_operator || exact_modes {
        let gxy_vs = apply(0, 1, &vs);
        vs.transpose() * &gxy_vs
    } else {
        atilde_by_shift(&v, &sigma, &apply(0, 1, &unit_column(nx, nx - 1)))
    };
    trace.mark("XᵀȲ V Σ⁻¹, Ã");
    // 3. amplitudes, their products first (before the eigen-decomposition,
    //    which frees exact modes' second Gram for what runs beside it).
    //    Projected: B = X V Σ⁻¹ = U has orthonormal columns (V holds
    //    eigenvectors of XᵀX), BᵀB = I. Exact: B = Ȳ V Σ⁻¹. Either way
    //    Bᵀx₀ = Σ⁻¹ Vᵀ (column 0 of XᵀX or of ȲᵀX).
    let c0 = basis_column(options.dmd.modes);
    let sb = exact_modes.then(|| {
        let gyy_vs = apply(1, 1, &vs);
        vs.transpose() * &gyy_vs
    });
    let gx0 = apply(c0, 0, &unit_column(nx, 0));
    let bx: Vec<f64> = (0..r)
        .map(|k| (0..nx).map(|i| vs[(i, k)] * gx0[(i, 0)]).sum())
        .collect();
    drop(g);
    trace.mark("products for the amplitudes");
    let (eigenvalues, w, rf) = match beside {
        Beside::Next(next) if r >= next.min_rank && next.result.get().is_none() => {
            let (eig, ()) = rayon::join(
                || {
                    let eig = eigen_unit_real_form_on(atilde.as_ref(), faer::Par::Seq);
                    if let Ok((vals, ..)) = &eig {
                        if next.cancel_on_slow
                            && !slow_indices(vals, options.max_cycles, data.len).is_empty()
                        {
                            next.cancel.store(true, Ordering::Relaxed);
                        }
                    }
                    eig
                },
                || next.run(),
            );
            trace.mark("eigen-decomposition of Ã (the next levels' first bins beside it)");
            eig?
        }
        _ => {
            let eig = eigen_unit_real_form(atilde.as_ref())?;
            trace.mark("eigen-decomposition of Ã");
            eig
        }
    };
    let amps = amplitudes(sb.as_ref(), &bx, (&w, Some(&rf)), rows)?;
    trace.mark("amplitudes");
    Ok(Some(Solved {
        v,
        sigma,
        eigenvalues,
        w,
        amps,
        gram_error: resolution,
        next_eigenvalue,
        row_space: None,
    }))
}

/// The Householder QR `D = Q R` of a bin's data `D` (`m × L`): `R`
/// (`min(m, L) × L`, upper trapezoidal) and `Q` as its reflectors (never
/// formed). `D` is consumed (the factorisation runs in place; its storage
/// becomes the reflectors').
fn data_qr(mut full: Mat<f64>) -> (Mat<f64>, HouseholderQ) {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::qr::no_pivoting::factor;
    let (m, n) = full.shape();
    let size = m.min(n);
    let par = faer::get_global_parallelism();
    let bs = factor::recommended_block_size::<f64>(m, n);
    let mut coeff = Mat::<f64>::zeros(bs, size);
    let mut buf = MemBuffer::new(factor::qr_in_place_scratch::<f64>(
        m,
        n,
        bs,
        par,
        Default::default(),
    ));
    factor::qr_in_place(
        full.as_mut(),
        coeff.as_mut(),
        par,
        MemStack::new(&mut buf),
        Default::default(),
    );
    let r = Mat::from_fn(size, n, |i, j| if i <= j { full[(i, j)] } else { 0.0 });
    let mut basis = if n > size {
        full.as_ref().subcols(0, size).to_owned()
    } else {
        full
    };
    for j in 0..size {
        for i in 0..j {
            basis[(i, j)] = 0.0;
        }
        basis[(j, j)] = 1.0;
    }
    (r, HouseholderQ { basis, coeff })
}

/// Steps 1–3 as the dense engine takes them, with SVD accuracy: for bins
/// whose answer the Gram cannot resolve, and for bins fitted from the row
/// side ([`sides`]). The bin's data `D = H M_b` (`(d+1) × L`, the plain
/// Hankel columns and the corrections' row-space images) is factored
/// `D = Q R` (Householder, backward stable; a bin with no more rows than
/// `X` has columns goes to [`solve_wide`] instead); then
/// `X = Q R_x`, `Ȳ = Q R_y`, `x₀ = Q r₀` with `R_x`,
/// `R_y` the first and last `L−1` columns of `R` and `r₀` its first, so
/// with the thin SVD `R_x = U_R Σ Vᵀ` (the SVD of `X` is `(Q U_R) Σ Vᵀ`):
/// `Ã = U_Rᵀ R_y V Σ⁻¹`, projected amplitudes from `Bᵀx₀ = U_Rᵀ r₀`
/// (`BᵀB = I`), exact ones from `B = R_y V Σ⁻¹` (`BᵀB` and `Bᵀx₀` are
/// invariant under `Q`). `2 (d+1) L²` flops for the QR of a tall bin,
/// `8 (d+1) L` bytes.
fn solve_explicit(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    trace: &Trace,
) -> Result<Solved> {
    let rows = ops.d + 1;
    let nx = data.len - 1;
    let full = data.explicit(ops, corr);
    if rows <= nx {
        return solve_wide(full, options, trace);
    }
    let (r_full, q) = data_qr(full);
    let rx = r_full.as_ref().subcols(0, nx);
    let ry = r_full.as_ref().subcols(1, nx);
    let svd = rx.thin_svd().map_err(|_| Error::NoConvergence("the SVD"))?;
    let sigma_all: Vec<f64> = svd.S().column_vector().iter().copied().collect();
    let r = retained_rank(&options.dmd.rank, &sigma_all, rows, nx);
    trace.mark("explicit data, QR and SVD");
    let v = svd.V().subcols(0, r).to_owned();
    let sigma = sigma_all[..r].to_vec();
    if r == 0 {
        return Ok(Solved::without_modes(v, sigma, None));
    }
    let u = svd.U().subcols(0, r);
    let yv: Mat<f64> = ry * &v;
    let x0 = r_full.as_ref().col(0);
    let dmd = dmd_in_factor(u, yv, &sigma, x0, options.dmd.modes, rows)?;
    trace.mark("Ã, its eigen-decomposition and the amplitudes");
    Ok(Solved::with_svd_accuracy(v, sigma, dmd, Some(q)))
}

/// [`solve_explicit`] for a bin's data `D` (`m × L`) with no more rows
/// than `X` has columns (`m ≤ L − 1`), the row side's fit ([`sides`]): the
/// Householder QR of `Xᵀ = Q₁ R₁` (`R₁` `m × m`, `2 (L−1) m²` flops) and
/// the SVD `R₁ = U_R Σ W_Rᵀ` give the thin SVD `X = W_R Σ (Q₁ U_R)ᵀ` with
/// SVD accuracy (LAPACK's route for a wide matrix), so `U = W_R`,
/// `V = Q₁ [U_R; 0]`, of which only the retained `r` columns are formed.
/// The modes are in row space already (`Q = I`): `Ã = Uᵀ (Ȳ V) Σ⁻¹` and the
/// amplitudes as in [`dmd_in_factor`].
fn solve_wide(full: Mat<f64>, options: &MrdmdOptions, trace: &Trace) -> Result<Solved> {
    let (rows, len) = full.shape();
    let nx = len - 1;
    let xt = full.as_ref().subcols(0, nx).transpose().to_owned();
    let (r1, q1) = data_qr(xt);
    let svd = r1.thin_svd().map_err(|_| Error::NoConvergence("the SVD"))?;
    let sigma_all: Vec<f64> = svd.S().column_vector().iter().copied().collect();
    let r = retained_rank(&options.dmd.rank, &sigma_all, rows, nx);
    let v = q1.apply(svd.U().subcols(0, r));
    trace.mark("explicit data, QR of Xᵀ, SVD of R, V");
    let sigma = sigma_all[..r].to_vec();
    if r == 0 {
        return Ok(Solved::without_modes(v, sigma, None));
    }
    let yv: Mat<f64> = full.as_ref().subcols(1, nx) * &v;
    let dmd = dmd_in_factor(
        svd.V().subcols(0, r),
        yv,
        &sigma,
        full.as_ref().col(0),
        options.dmd.modes,
        rows,
    )?;
    trace.mark("Ã, its eigen-decomposition and the amplitudes");
    Ok(Solved::with_svd_accuracy(v, sigma, dmd, None))
}

/// What [`dmd_in_factor`] gives: eigenvalues, `W`, amplitudes, and the
/// modes' basis `B` in the factor's coordinates.
type InFactor = (Vec<c64>, Mat<c64>, Vec<c64>, Mat<f64>);

/// Steps 2–3 in the coordinates of a QR factor: with `X V = Q U Σ` (`U`
/// orthonormal columns), `Ȳ V = Q yv` and `x₀ = Q x0`,
/// `Ã = Uᵀ yv Σ⁻¹`; projected amplitudes from `Bᵀx₀ = Uᵀ x0` (`B = U`),
/// exact ones from `B = yv Σ⁻¹` (`BᵀB`, `Bᵀx₀` are invariant under `Q`).
fn dmd_in_factor(
    u: faer::MatRef<'_, f64>,
    mut yv: Mat<f64>,
    sigma: &[f64],
    x0: faer::ColRef<'_, f64>,
    modes: ModeKind,
    rows: usize,
) -> Result<InFactor> {
    let r = sigma.len();
    for (k, &s) in sigma.iter().enumerate() {
        let inv = 1.0 / s;
        for i in 0..yv.nrows() {
            yv[(i, k)] *= inv;
        }
    }
    let atilde: Mat<f64> = u.transpose() * &yv;
    let (eigenvalues, w, rf) = eigen_unit_real_form(atilde.as_ref())?;
    let (sb, basis) = match modes {
        ModeKind::Projected => (None, u),
        ModeKind::Exact => (Some(yv.transpose() * &yv), yv.as_ref()),
    };
    let bx: Vec<f64> = (0..r).map(|k| basis.col(k).transpose() * x0).collect();
    let amps = amplitudes(sb.as_ref(), &bx, (&w, Some(&rf)), rows)?;
    let basis = basis.to_owned();
    Ok((eigenvalues, w, amps, basis))
}

/// A Gram fit refined in a subspace of the Gram's right singular vectors
/// (Rayleigh–Ritz on the explicit data): `basis` (`nx × k`, orthonormal
/// columns, `k ≥ r`: the Gram fit's `V`, or the Gram's top `k`
/// eigenvectors) spans the subspace; `Z = [X V, Ȳ V, x₀]` (`(d+1) ×
/// (2k+1)`, FFT products, `V` the basis) is factored `Z = Q R`
/// (Householder, `Q` never formed), and the top `r` triplets of the SVD
/// `R_xv = U_R Σ' W_Rᵀ` of its first `k` columns give `X V W_R = (Q U_R) Σ'`:
/// the singular triplets of `X` restricted to the subspace, with SVD
/// accuracy, `V' = V W_R`. Then as [`solve_explicit`] with
/// `R_y = R_yv W_R`. What the Gram fit gets wrong inside the subspace (its
/// `Σ⁻¹`-weighted mixing, `δ/(σ_l σ_m)`) this does not; the subspace itself
/// is the Gram's. `2 (d+1) (2k+1)²` flops instead of [`solve_explicit`]'s
/// `2 (d+1) L²` and an `L × L` SVD.
fn solve_in_subspace(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    basis: &Mat<f64>,
    r: usize,
) -> Result<Solved> {
    let rows = ops.d + 1;
    let nx = data.len - 1;
    let k = basis.ncols();
    debug_assert!(r <= k);
    let e0 = unit_column(nx, 0);
    let mut z = Mat::<f64>::zeros(rows, 2 * k + 1);
    for (c, a, c0) in [(0, basis, 0), (k, basis, 1), (2 * k, &e0, 0)] {
        z.as_mut()
            .subcols_mut(c, a.ncols())
            .copy_from(data.data_times(ops, corr, c0, a));
    }
    let (rz, q) = data_qr(z);
    let svd = rz
        .as_ref()
        .subcols(0, k)
        .thin_svd()
        .map_err(|_| Error::NoConvergence("the SVD"))?;
    let sigma: Vec<f64> = svd.S().column_vector().iter().take(r).copied().collect();
    if sigma.len() < r || sigma.iter().any(|&s| !(s > 0.0)) {
        return Err(Error::NoConvergence("the refit in the Gram's subspace"));
    }
    let wr = svd.V().subcols(0, r);
    let v: Mat<f64> = basis * wr;
    let yv: Mat<f64> = rz.as_ref().subcols(k, k) * wr;
    let x0 = rz.as_ref().col(2 * k);
    let dmd = dmd_in_factor(
        svd.U().subcols(0, r),
        yv,
        &sigma,
        x0,
        options.dmd.modes,
        rows,
    )?;
    Ok(Solved::with_svd_accuracy(v, sigma, dmd, Some(q)))
}

/// The slow reconstruction of bin column `j`, `H M_b[:, c0..] V Σ⁻¹
/// Re(W_s Λ_s^j b_s)` (`(d+1)` values), of a fit with slow modes `slow`.
fn slow_reconstruction(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    solved: &Solved,
    slow: &[usize],
    j: usize,
) -> Vec<f64> {
    let r = solved.sigma.len();
    let coef: Mat<f64> = Mat::from_fn(r, 1, |t, _| {
        slow.iter()
            .map(|&k| (solved.w[(t, k)] * solved.amps[k] * eig_pow(solved.eigenvalues[k], j)).re)
            .sum::<f64>()
            / solved.sigma[t]
    });
    let f: Mat<f64> = &solved.v * &coef;
    let c0 = basis_column(options.dmd.modes);
    ops.h_mul(data.embed(corr, ops.ncols, c0, &f).col_as_slice(0))
}

/// Factor of `ε √L ‖G‖` in the estimated absolute error of a bin Gram's
/// eigenvalues (backward-stable reduction of an `L × L` matrix; the
/// lagged-product Gram's own rounding is smaller).
const GRAM_ERROR_FACTOR: f64 = 4.0;

/// Estimated absolute error of the eigenvalues of a bin's Gram whose largest
/// eigenvalue is `lambda1`: `c ε √L (λ₁ + removed)`, with `removed` the
/// size of what cancels in it (the energy the earlier levels' slow modes
/// took out of the bin and [`BinData::cancellation_scale`]: a level-`l`
/// Gram is a difference `G_H − …`, rounded relative to its terms).
fn gram_eigenvalue_error(lambda1: f64, removed: f64, nx: usize) -> f64 {
    GRAM_ERROR_FACTOR * f64::EPSILON * (nx as f64).sqrt() * (lambda1.max(0.0) + removed.max(0.0))
}

/// Whether the rank rule gives the same rank for every spectrum within
/// `±delta` of the Gram's eigenvalues `vals` (non-increasing), and the
/// retained `chosen` ones stay above `delta` (no retained singular value
/// could be zero). A fixed rank is decided without the spectrum; the full
/// rank needs every eigenvalue resolved.
fn rank_is_resolved(
    rule: &Rank,
    vals: &[f64],
    rows: usize,
    cols: usize,
    delta: f64,
    chosen: usize,
) -> bool {
    if chosen > 0 && !(vals[chosen - 1] > delta) {
        return false;
    }
    let lo: Vec<f64> = vals.iter().map(|&l| (l - delta).max(0.0).sqrt()).collect();
    let hi: Vec<f64> = vals.iter().map(|&l| (l + delta).max(0.0).sqrt()).collect();
    match *rule {
        Rank::OptimalHardThreshold => {
            let tau_lo = crate::rank::optimal_hard_threshold(&lo, rows, cols);
            let tau_hi = crate::rank::optimal_hard_threshold(&hi, rows, cols);
            let r_min = lo.iter().filter(|&&s| s > tau_hi).count().max(1);
            let r_max = hi.iter().filter(|&&s| s > tau_lo).count().max(1);
            r_min == r_max
        }
        Rank::Energy(f) => {
            // F_k = S_k / (S_k + rest_k) with every eigenvalue within ±δ:
            // the first k reaching f under the bounds brackets the rank
            let n = vals.len();
            let total: f64 = vals.iter().map(|&l| l.max(0.0)).sum();
            let mut head = 0.0;
            let (mut r_min, mut r_max) = (None, None);
            for (k, &l) in vals.iter().enumerate() {
                head += l.max(0.0);
                let rest = (total - head).max(0.0);
                let (kk, nk) = ((k + 1) as f64 * delta, (n - k - 1) as f64 * delta);
                let up = (head + kk) / (head + kk + (rest - nk).max(0.0)).max(f64::MIN_POSITIVE);
                let down = (head - kk).max(0.0) / (head - kk + rest + nk).max(f64::MIN_POSITIVE);
                if r_min.is_none() && up >= f {
                    r_min = Some(k);
                }
                if down >= f {
                    r_max = Some(k);
                    break;
                }
            }
            r_min.is_some() && r_min == r_max
        }
        Rank::Fixed(_) => true,
        Rank::Full => vals.iter().all(|&l| l > delta),
    }
}

/// Estimated relative error of `r_0` above which Gram fits with slow modes
/// are redone from their bins' explicit data. The issue's bound is `10⁻⁶`.
/// Calibration (720 random low-noise cases, noise `10⁻²`–`10⁻⁶`, six rank
/// rules, against the dense engine): where the summed estimate stayed below
/// `10⁻⁹` (100 cases) the actual difference was at most `8.4·10⁻¹⁰`; below
/// `10⁻⁸` (160 cases) at most `1.5·10⁻⁹`; the largest actual/estimate ratio
/// seen anywhere was 19. So `10⁻⁹` leaves a factor `10³` to the bound. At
/// `10⁻¹¹` a signal on a DC offset refitted its level-0 bin for nothing
/// (paper scale: minutes and gigabytes; the Gram fit was `2·10⁻¹²` from
/// the dense engine on the medium one).
const SLOW_MODE_TOLERANCE: f64 = 1e-9;

/// Multiple of `Ã`'s estimated relative error kept between every
/// eigenvalue's `|ln λ|` and the slow-mode boundary.
const SLOW_EDGE_FACTOR: f64 = 10.0;

/// How far a later pass pushes a bin with slow modes past its Gram fit
/// ([`refits_needed`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Force {
    /// The Gram fit where its estimate resolves the slow modes.
    No,
    /// At least the refit in the Gram's subspace ([`solve_in_subspace`]).
    Refine,
    /// The explicit data ([`solve_explicit`]).
    Explicit,
}

/// What [`gram_slow_error`] finds of a Gram fit's slow modes.
enum SlowCheck {
    /// Resolved: the estimated absolute error of the slow reconstruction of
    /// the bin's first column (`0` without slow modes).
    Resolved(f64),
    /// An eigenvalue within its error of the slow-mode boundary.
    Boundary,
    /// The estimated error exceeds the tolerance, or the bin is forced.
    TooLarge,
}

/// The estimated absolute error of a Gram fit's slow reconstruction of the
/// bin's first column (`0` without slow modes), or why the Gram does not
/// resolve the bin's slow modes (`TooLarge` also when `force` and there
/// are slow modes). `δ` is the Gram's eigenvalue error; `Ã`'s entries and the
/// retained triplets then carry relative errors up to `δ/(σ_l σ_m)`.
/// Unresolved when an eigenvalue lies within `SLOW_EDGE_FACTOR` times its
/// first-order error `δ (Σ_l |w_lk|/σ_l)²` of the slow-mode boundary
/// `|ln λ| = 2π max_cycles / L` (the slow-mode count could differ), or when
/// there are slow modes and `rel · ‖x₀‖` (`rel` the largest first-order
/// error of a slow eigenvalue or amplitude, through its left and right
/// eigenvectors; carried into the residual of the bin's first column)
/// exceeds [`SLOW_MODE_TOLERANCE`] of that residual `‖x₀ − x̂₀‖`. Later
/// levels can shrink the residual further: [`HankelEngine`] compares the sum
/// of these errors with the final `r_i` too.
fn gram_slow_error(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    solved: &Solved,
    (delta, force): (f64, bool),
) -> SlowCheck {
    let r = solved.sigma.len();
    if r == 0 {
        return SlowCheck::Resolved(0.0);
    }
    // first-order error of eigenvalue k: |w_kᴴ δÃ w_k| with
    // |δÃ_lm| ≤ δ/(σ_l σ_m), at most δ (Σ_l |w_lk|/σ_l)² (the typical
    // δ ‖Σ⁻¹ w_k‖² let low-noise mismatches through)
    let weight = |k: usize| {
        let s: f64 = (0..r)
            .map(|l| solved.w[(l, k)].norm() / solved.sigma[l])
            .sum();
        delta * s * s
    };
    let edge = 2.0 * std::f64::consts::PI * options.max_cycles / data.len as f64;
    if (0..solved.eigenvalues.len()).any(|k| {
        (eig_ln(solved.eigenvalues[k]).norm() - edge).abs() <= SLOW_EDGE_FACTOR * weight(k)
    }) {
        return SlowCheck::Boundary;
    }
    let slow = slow_indices(&solved.eigenvalues, options.max_cycles, data.len);
    if slow.is_empty() {
        return SlowCheck::Resolved(0.0);
    }
    // a slow mode's eigenvalue and amplitude through its left eigenvector
    // z_k (row k of W⁻¹, which can reach the smallest σ): first order
    // |δλ_k| ≤ δ (Σ_l |z_lk|/σ_l)(Σ_m |w_mk|/σ_m), and
    // |δb_k| ≤ δ Σ_l |z_lk| |c_l| / σ_l² relative to |b_k| (c = W b = Bᵀx₀,
    // whose entries carry the retained triplets' relative errors δ/σ_l²)
    let (z, c) = left_eigenvectors_and_coefficients(solved, &slow);
    let mut rel = 0.0f64;
    for (col, &k) in slow.iter().enumerate() {
        let (mut zs, mut ws, mut amp) = (0.0, 0.0, 0.0);
        for l in 0..r {
            let s = solved.sigma[l];
            zs += z[(l, col)].norm() / s;
            ws += solved.w[(l, k)].norm() / s;
            amp += z[(l, col)].norm() * c[l].norm() / (s * s);
        }
        let bk = solved.amps[k].norm().max(f64::MIN_POSITIVE);
        let e = (delta * zs * ws).max(delta * amp / bk);
        rel = rel.max(if e.is_finite() { e } else { f64::INFINITY });
    }
    if force || rel > SLOW_MODE_TOLERANCE {
        return SlowCheck::TooLarge;
    }
    // x̂₀ = B Re(W_s b_s) (λ⁰ = 1), B = data columns c0.. times V Σ⁻¹
    let (x0, recon) = (
        first_column(ops, corr, data),
        slow_reconstruction(ops, corr, data, options, solved, &slow, 0),
    );
    let nres = l2_distance(&x0, &recon);
    let nx0 = l2_norm(&x0);
    if rel * nx0 <= SLOW_MODE_TOLERANCE * nres {
        SlowCheck::Resolved(rel * nx0)
    } else {
        SlowCheck::TooLarge
    }
}

/// Whether [`solve_in_subspace`] is worth trying before
/// [`solve_explicit`] for a bin of `len` columns and rank `r`: its QR has
/// `2r + 1` columns against `L` (and it needs no `L × L` SVD).
pub(crate) fn subspace_refit_pays(len: usize, r: usize) -> bool {
    len > 64 && 10 * (2 * r + 1) < 7 * len
}

/// The rank `k > r` of the enlarged subspace of [`confirm_in_gram_subspace`]
/// for a bin of `len` columns (`nx = len − 1` eigenvalues) and rank `r`:
/// `r/8` more eigenvectors, at least 16 and at most 64, when the refit
/// still pays ([`subspace_refit_pays`]). At the benchmark's paper scale
/// (rank 537 of 8200, noise-level eigenvalues at the cut), 64 more widen
/// the gap `σ_r² − λ_{k+1}` 25–350 times over `σ_r² − λ_{r+1}` (the
/// eigenvalues at ranks 536–538).
fn enlarged_rank(len: usize, r: usize) -> Option<usize> {
    let k = (r + (r / 8).clamp(16, 64)).min(len - 1);
    (k > r && subspace_refit_pays(len, k)).then_some(k)
}

/// The refit in the Gram's subspace ([`solve_in_subspace`]) of a Gram fit
/// whose estimated slow-mode error is too large, when it is confirmed;
/// `None` otherwise (then the caller takes [`solve_explicit`]). Two ways:
///
/// - **In the Gram fit's subspace** `V`, where the Gram resolves it (the
///   angle at the rank cut, [`gram_cut_angle`], at most
///   [`CUT_ANGLE_LIMIT`]): confirmed when it agrees with the Gram fit
///   ([`slow_fits_agree`]). The difference measures what the Gram's error
///   estimate bounds — its `Σ⁻¹`-weighted mixing inside the subspace, which
///   the refit does not have; the angle, what the refit shares with the
///   Gram fit.
/// - **In a wider subspace**, where the Gram's error may turn `V` too far
///   towards the discarded directions (the angle above the limit, as for a
///   large offset, whose energy sets the Gram's error): the Gram's top `k`
///   eigenvectors ([`enlarged_rank`]; the Gram is decomposed again), whose
///   angle `δ/(σ_r² − λ_{k+1})` to the data's top-`r` subspace must be at
///   most the limit. The refit takes the top `r` triplets in that span and
///   is confirmed when it agrees with the refit in the span of the first
///   `(r + k)/2` (a subspace error would differ between the two; the Gram
///   fit itself is what the check found inaccurate). At the benchmark's
///   paper scale on an offset of 50 (angle 3.8·10⁻² at rank 537): refits
///   at `k` = 569, 601 and 665 agree to 6·10⁻¹¹ in `r_0` and are
///   9·10⁻¹⁰ from the explicit fit's.
///
/// The refit then counts as an SVD fit (no slow error for
/// [`refits_needed`]: the explicit path would have the same rounding).
fn confirm_in_gram_subspace(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    gram: &Solved,
) -> Option<Solved> {
    let r = gram.sigma.len();
    let angle = gram_cut_angle(gram, gram.next_eigenvalue);
    if trace_on() {
        eprintln!(
            "mrdmd trace: refit in the Gram's subspace ({} columns): angle at the rank cut {angle:.1e} (limit {CUT_ANGLE_LIMIT:.0e})",
            data.len
        );
    }
    if angle <= CUT_ANGLE_LIMIT {
        let refit = solve_in_subspace(ops, corr, data, options, &gram.v, r).ok()?;
        return slow_fits_agree(ops, corr, data, options, gram, &refit, "the Gram fit's")
            .then_some(refit);
    }
    let Some(k) = enlarged_rank(data.len, r) else {
        if trace_on() {
            eprintln!("mrdmd trace: no wider subspace pays");
        }
        return None;
    };
    let (vals, ve) = symeig::top_eigen(data.gram(ops), data.len - 1, |_| k).ok()?;
    if ve.ncols() != k {
        return None;
    }
    let angle = gram_cut_angle(gram, vals.get(k).map_or(0.0, |l| l.max(0.0)));
    if trace_on() {
        eprintln!("mrdmd trace: the Gram's top {k} eigenvectors: angle {angle:.1e}");
    }
    if !(angle <= CUT_ANGLE_LIMIT) {
        return None;
    }
    let wide = solve_in_subspace(ops, corr, data, options, &ve, r).ok()?;
    let half = ve.subcols(0, (r + k) / 2).to_owned();
    let narrow = solve_in_subspace(ops, corr, data, options, &half, r).ok()?;
    let what = format!("the refit's in {} eigenvectors", half.ncols());
    slow_fits_agree(ops, corr, data, options, &narrow, &wide, &what).then_some(wide)
}

/// Whether the refit `refit` confirms the fit `other` of the same bin: the
/// same slow-mode count and slow reconstructions (bin columns `0` and
/// `L − 1`) within [`SLOW_MODE_TOLERANCE`] of the refit's first-column
/// residual. `what` names `other` in the trace.
fn slow_fits_agree(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    other: &Solved,
    refit: &Solved,
    what: &str,
) -> bool {
    let slow_o = slow_indices(&other.eigenvalues, options.max_cycles, data.len);
    let slow_r = slow_indices(&refit.eigenvalues, options.max_cycles, data.len);
    if slow_o.len() != slow_r.len() {
        if trace_on() {
            eprintln!("mrdmd trace: refit: slow-mode counts differ from {what}");
        }
        return false;
    }
    let at = |j: usize| {
        (
            slow_reconstruction(ops, corr, data, options, other, &slow_o, j),
            slow_reconstruction(ops, corr, data, options, refit, &slow_r, j),
        )
    };
    let (o0, r0) = at(0);
    let (ol, rl) = at(data.len - 1);
    let measured = l2_distance(&o0, &r0).max(l2_distance(&ol, &rl));
    let x0 = first_column(ops, corr, data);
    let nres = l2_distance(&x0, &r0);
    let bound = SLOW_MODE_TOLERANCE * nres;
    if trace_on() {
        eprintln!(
            "mrdmd trace: refit in the Gram's subspace ({} columns, rank {}): slow reconstructions differ from {what} by {measured:.1e} (tolerance {bound:.1e})",
            data.len,
            refit.sigma.len()
        );
    }
    measured <= bound
}

/// Largest angle by which the Gram's eigenvalue error `δ` can turn the
/// top-`r` right singular subspace of the data out of the span of the
/// Gram's top eigenvectors up to the next eigenvalue `next` (Davis–Kahan):
/// `δ/(σ_r² − next)` (`next = λ_{r+1}`: the Gram fit's own subspace),
/// infinite when the gap is not positive.
fn gram_cut_angle(gram: &Solved, next: f64) -> f64 {
    let (Some(delta), Some(&s)) = (gram.gram_error, gram.sigma.last()) else {
        return f64::INFINITY;
    };
    let gap = s * s - next;
    if gap > 0.0 {
        delta / gap
    } else {
        f64::INFINITY
    }
}

/// Largest [`gram_cut_angle`] at which a refit in the Gram's subspace is
/// trusted. Measured (randomised low-noise cases and signals on offsets and
/// trends): where a refit confirmed the Gram fit but missed the dense
/// engine by `10⁻⁸`–`10⁻³` (a fixed rank cutting a cluster of noise-level
/// eigenvalues), the angle was 0.6 and 3.5; where refits matched, up to
/// `6·10⁻⁴`.
const CUT_ANGLE_LIMIT: f64 = 1e-2;

/// The left eigenvectors `z_k` of the slow modes (columns: rows `k` of
/// `W⁻¹`) and `c = W b` (`= Bᵀx₀`).
fn left_eigenvectors_and_coefficients(solved: &Solved, slow: &[usize]) -> (Mat<c64>, Vec<c64>) {
    let r = solved.sigma.len();
    let sel = Mat::<c64>::from_fn(r, slow.len(), |i, c| {
        c64::new(if i == slow[c] { 1.0 } else { 0.0 }, 0.0)
    });
    let z = faer::linalg::solvers::Solve::solve_transpose(&solved.w.partial_piv_lu(), &sel);
    let c: Vec<c64> = (0..r)
        .map(|l| (0..r).map(|j| solved.w[(l, j)] * solved.amps[j]).sum())
        .collect();
    (z, c)
}

/// The bin's first data column `x₀ = H M_b e₀`.
fn first_column(ops: &HankelOps, corr: &[Correction], data: &BinData) -> Vec<f64> {
    let e0 = data.embed(corr, ops.ncols, 0, &unit_column(data.len - 1, 0));
    ops.h_mul(e0.col_as_slice(0))
}

fn l2_norm(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn l2_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The slow modes: `|ln λ| < 2π max_cycles / L` (PyDMD's `mrDMD` rule).
fn slow_indices(eigenvalues: &[c64], max_cycles: f64, len: usize) -> Vec<usize> {
    let rho = max_cycles / len as f64;
    eigenvalues
        .iter()
        .enumerate()
        .filter(|(_, &l)| eig_ln(l).norm() < rho * 2.0 * std::f64::consts::PI)
        .map(|(k, _)| k)
        .collect()
}

/// Fits the DMD of one bin: from its Gram ([`solve_by_gram`]), or from its
/// explicit data where the Gram does not resolve the answer
/// ([`solve_explicit`]).
fn fit_bin(
    ops: &HankelOps,
    corr: &[Correction],
    options: &MrdmdOptions,
    (level, index, s, len): (usize, usize, usize, usize),
    want_modes: bool,
    (mode, force): (HankelMode, Force),
    prior_gram: Option<Solved>,
    beside: Beside<'_>,
) -> Result<FittedBin> {
    let trace = Trace::start(level, index, len);
    let data = BinData::new(corr, s, len);
    let rows = ops.d + 1;
    let nx = len - 1;
    let explicit = |why: &str| {
        if trace_on() {
            eprintln!("mrdmd trace: level {level} bin {index}: {why}; explicit data, QR and SVD");
        }
        solve_explicit(ops, corr, &data, options, &trace)
    };
    let mut slow_error = 0.0;
    // a bin with few rows against its columns: the row side, with SVD
    // accuracy, is cheaper than any Gram fit (`sides`)
    let side = sides::choose_side(rows, len, options.dmd.modes);
    let (solved, fit) = if side == sides::Side::Rows && prior_gram.is_none() {
        if trace_on() {
            eprintln!(
                "mrdmd trace: level {level} bin {index}: row side ({rows} rows, {len} columns); explicit data and its SVD"
            );
        }
        (
            solve_explicit(ops, corr, &data, options, &trace)?,
            Fit::Rows,
        )
    } else {
        // the previous pass's Gram fit of this bin, when its data are unchanged
        // (the same solution, so the same decisions from it)
        let gram = match prior_gram {
            Some(solved) => {
                trace.mark("Gram fit of the previous pass");
                Some(solved)
            }
            None => solve_by_gram(
                ops,
                corr,
                &data,
                options,
                (level, index),
                (mode, beside),
                &trace,
            )?,
        };
        // a cancelled speculative fit ends here (as a bin without modes, which
        // the caller discards)
        let gram = if beside.cancelled() {
            Some(Solved::without_modes(
                Mat::zeros(nx, 0),
                Vec::new(),
                Some(0.0),
            ))
        } else {
            gram
        };
        match gram {
            None => (
                explicit("the Gram's eigenvalues do not resolve the rank")?,
                Fit::ExplicitData,
            ),
            Some(solved) => match solved.gram_error {
                None => (solved, Fit::Krylov),
                Some(delta) => {
                    let check = (delta, force > Force::No);
                    match gram_slow_error(ops, corr, &data, options, &solved, check) {
                    SlowCheck::Resolved(e) => {
                        slow_error = e;
                        (solved, Fit::Gram)
                    }
                    SlowCheck::Boundary => (
                        explicit("an eigenvalue of Ã is within the Gram's error of the slow-mode boundary")?,
                        Fit::ExplicitData,
                    ),
                    SlowCheck::TooLarge
                        if force == Force::Explicit
                            || !subspace_refit_pays(len, solved.sigma.len()) =>
                    {
                        (
                            explicit("the Gram does not resolve the slow modes")?,
                            Fit::ExplicitData,
                        )
                    }
                    SlowCheck::TooLarge => {
                        let refined = confirm_in_gram_subspace(ops, corr, &data, options, &solved);
                        trace.mark("refit in the Gram's subspace");
                        match refined {
                            Some(refit) => (refit, Fit::Refined),
                            None => (
                                explicit("the refit in the Gram's subspace does not confirm the slow modes")?,
                                Fit::ExplicitData,
                            ),
                        }
                    }
                }
                }
            },
        }
    };
    let Solved {
        v,
        sigma,
        eigenvalues,
        w,
        amps,
        row_space,
        ..
    } = &solved;
    let r = sigma.len();
    if r == 0 {
        return Ok(FittedBin {
            summary: BinSummary {
                level,
                index,
                start: s,
                len,
                rank: 0,
                eigenvalues: Vec::new(),
                slow: Vec::new(),
                slow_amplitudes: Vec::new(),
                slow_modes: want_modes.then(|| Mat::zeros(rows, 0)),
                fit,
                sigma_ratio: 1.0,
            },
            recon: Mat::zeros(ops.ncols, 0),
            slow_eigs: Vec::new(),
            update: None,
            slow_error: 0.0,
            row_recon: None,
            gram_fit: None,
        });
    }
    let c0 = basis_column(options.dmd.modes);
    let vs = Mat::from_fn(nx, r, |i, k| v[(i, k)] / sigma[k]);

    // 4. slow modes
    let slow = slow_indices(&eigenvalues, options.max_cycles, len);
    let q = slow.len();
    let slow_eigs: Vec<c64> = slow.iter().map(|&k| eigenvalues[k]).collect();
    // F = V Σ⁻¹ [Re(W_s b_s), −Im(W_s b_s)],  T = [Re λ^j; Im λ^j]
    let wd = Mat::<c64>::from_fn(r, q, |t, c| w[(t, slow[c])] * amps[slow[c]]);
    let wd_split = Mat::from_fn(r, 2 * q, |t, c| {
        if c < q {
            wd[(t, c)].re
        } else {
            -wd[(t, c - q)].im
        }
    });
    let f: Mat<f64> = &vs * &wd_split;
    let recon = data.embed(corr, ops.ncols, c0, &f);
    // the modes in row space, for fits with SVD accuracy
    let in_row_space = |a: &Mat<f64>| -> Option<Mat<f64>> {
        let rs = row_space.as_ref()?;
        let b: Mat<f64> = &rs.basis * a;
        Some(match &rs.q {
            Some(q) => q.apply(b.as_ref()),
            None => b,
        })
    };
    let row_recon = if q == 0 {
        None
    } else {
        in_row_space(&wd_split)
    };
    let update = (q > 0).then(|| {
        let t = Mat::from_fn(2 * q, len, |c, j| {
            let p = eig_pow(slow_eigs[c % q], j);
            if c < q {
                p.re
            } else {
                p.im
            }
        });
        (f, t, s + c0)
    });
    let slow_modes = want_modes.then(|| {
        let ws = Mat::from_fn(r, 2 * q, |t, c| {
            if c < q {
                w[(t, slow[c])].re
            } else {
                w[(t, slow[c - q])].im
            }
        });
        let h = match in_row_space(&ws) {
            Some(exact) => exact,
            None => data.data_times(ops, corr, c0, &(&vs * &ws)),
        };
        Mat::from_fn(rows, q, |i, c| c64::new(h[(i, c)], h[(i, q + c)]))
    });
    trace.mark("slow modes and reconstruction");
    trace.finish(r);
    Ok(FittedBin {
        summary: BinSummary {
            level,
            index,
            start: s,
            len,
            rank: r,
            eigenvalues: eigenvalues.clone(),
            slow_amplitudes: slow.iter().map(|&k| amps[k]).collect(),
            slow,
            slow_modes,
            fit,
            sigma_ratio: crate::engine::sigma_ratio(sigma),
        },
        recon,
        slow_eigs,
        update,
        slow_error,
        row_recon,
        gram_fit: (fit == Fit::Gram && slow_error > 0.0).then_some(solved),
    })
}

/// One pass of [`HankelEngine`]'s decomposition: the fitted levels and the
/// requested residuals and components.
type Pass = (
    Vec<Vec<FittedBin>>,
    Vec<(usize, Vec<f64>)>,
    Vec<(usize, Vec<Vec<f64>>)>,
);

/// The Gram fits to push one step further (to the refit in their subspace
/// where that pays, else to the explicit data) so that, for every requested
/// residual `r_i`, the summed estimated slow-reconstruction errors of the
/// fits containing snapshot `i` stay within
/// [`SLOW_MODE_TOLERANCE`]` · ‖r_i‖`: where the sum exceeds it, bins are
/// taken in order of error per cost of the step (`∝ (2r+1)²` or `∝ L²`,
/// the QR it needs) until what is left is at most half the tolerance (a
/// refit changes the later levels' fits). Only accepted Gram fits carry a
/// slow error, and a forced bin is never one, so the bins named are never
/// forced already. Empty when every residual is resolved.
fn refits_needed(
    levels: &[Vec<FittedBin>],
    residuals: &[(usize, Vec<f64>)],
) -> Vec<((usize, usize), Force)> {
    let next = |b: &FittedBin| {
        let (len, r) = (b.summary.len, b.summary.rank);
        if subspace_refit_pays(len, r) {
            (Force::Refine, ((2 * r + 1) as f64).powi(2))
        } else {
            (Force::Explicit, (len as f64).powi(2))
        }
    };
    let mut out: Vec<((usize, usize), Force)> = Vec::new();
    for (i, resid) in residuals {
        let norm = l2_norm(resid);
        let mut gram: Vec<&FittedBin> = levels
            .iter()
            .flatten()
            .filter(|b| b.contains(*i) && b.slow_error > 0.0)
            .collect();
        let mut left: f64 = gram.iter().map(|b| b.slow_error).sum();
        if !(left > SLOW_MODE_TOLERANCE * norm) {
            continue;
        }
        let per_cost = |b: &FittedBin| b.slow_error / next(b).1;
        gram.sort_by(|a, b| per_cost(b).total_cmp(&per_cost(a)));
        for b in gram {
            if !(left > 0.5 * SLOW_MODE_TOLERANCE * norm) {
                break;
            }
            left -= b.slow_error;
            let key = (b.summary.level, b.summary.index);
            if !out.iter().any(|(k, _)| *k == key) {
                out.push((key, next(b).0));
            }
        }
    }
    out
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
}

/// How [`HankelEngine::decompose_in_passes`] runs: always the defaults, but
/// for tests that check the result does not depend on them.
#[derive(Debug, Clone, Copy)]
struct PassSettings {
    /// Whether a later pass resumes from the previous pass's fits at its
    /// first forced level.
    reuse: bool,
    /// Smallest rank whose `Ã` eigen-decomposition has the next level's
    /// first bin fitted beside it ([`SPECULATE_MIN_RANK`]; `usize::MAX`:
    /// never).
    speculate_min_rank: usize,
    /// Whether a speculation is cancelled as soon as its level's
    /// eigenvalues show slow modes (otherwise only the level loop's check
    /// discards its fits).
    cancel_on_slow: bool,
}

impl Default for PassSettings {
    fn default() -> PassSettings {
        PassSettings {
            reuse: true,
            speculate_min_rank: SPECULATE_MIN_RANK,
            cancel_on_slow: true,
        }
    }
}

/// What [`HankelEngine::decompose_in_passes`] did besides its result.
#[derive(Debug, Default, Clone, Copy)]
struct PassStats {
    /// Speculative fits of a next level's first bin that were kept.
    speculative_kept: usize,
    /// Those discarded (a level before subtracted slow modes).
    speculative_discarded: usize,
    /// Chains cancelled because their level's eigenvalues showed slow modes
    /// (their fits, if any had started, count as discarded).
    speculations_cancelled: usize,
}

impl HankelEngine {
    /// [`TimeDelayMrdmd::decompose`] under the given settings.
    fn decompose_in_passes(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
        settings: PassSettings,
    ) -> Result<(Decomposition, PassStats)> {
        let (_, n_snapshots) = validate(signal, delay, request)?;
        options.validate()?;
        let (max_level, clamped_from) = effective_max_level(n_snapshots, options.max_level)?;
        let all: Vec<Vec<(usize, usize)>> = (0..=max_level)
            .map(|l| array_split(n_snapshots, l))
            .collect();
        for (l, bins) in all.iter().enumerate() {
            if let Some((j, &(_, len))) = bins.iter().enumerate().find(|(_, b)| b.1 < 2) {
                return Err(Error::TooFewSnapshots {
                    what: format!("level {l}, bin {j}"),
                    snapshots: len,
                    needed: 2,
                });
            }
        }
        let needed = needed_bins(
            &all,
            (!request.all_bins).then_some(request.snapshots.as_slice()),
        );
        let ops = HankelOps::new(signal, delay);
        // One pass fits every needed bin (the Gram where it resolves the
        // bin, `forced` bins from their explicit data). When the Gram fits'
        // estimated slow-reconstruction errors are too large against a final
        // residual, another pass refits the bins `refits_needed` names.
        // `prior`: the previous pass's levels (`was_forced` its forced bins),
        // reused below the first forced level (their data and decisions are
        // unchanged). At the first forced level the data are unchanged too:
        // a bin forced as before is reused, a newly forced one resumes from
        // its Gram fit of the previous pass (`reuse`; off only in a test
        // that checks the result is the same). In the first pass, a level
        // with one bin to fit fits the next levels' first bins beside a large
        // `Ã`'s eigen-decomposition ([`Speculation`]), each kept when the
        // levels before it subtract nothing.
        let force_of = |list: &[((usize, usize), Force)], key: (usize, usize)| {
            list.iter()
                .find(|(k, _)| *k == key)
                .map_or(Force::No, |f| f.1)
        };
        let stats = std::cell::Cell::new(PassStats::default());
        let count = |f: &dyn Fn(&mut PassStats)| {
            let mut s = stats.get();
            f(&mut s);
            stats.set(s);
        };
        let pass = |forced: &[((usize, usize), Force)],
                    was_forced: &[((usize, usize), Force)],
                    prior: Vec<Vec<FittedBin>>|
         -> Result<Pass> {
            let first_forced = forced.iter().map(|b| b.0 .0).min().unwrap_or(max_level + 1);
            let mut corr: Vec<Correction> = Vec::new();
            let mut levels: Vec<Vec<FittedBin>> = Vec::with_capacity(max_level + 1);
            let mut prior = prior.into_iter();
            // speculative fits of this and the next levels' first bins, from
            // a level before
            let mut carried: SpeculativeFits = Vec::new();
            for l in 0..=max_level {
                let before = prior.next();
                let todo: Vec<(usize, usize, usize, usize)> = all[l]
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| needed[l][*j])
                    .map(|(j, &(s, len))| (l, j, s, len))
                    .collect();
                let fitted: Vec<FittedBin> = match before {
                    Some(bins) if l < first_forced => bins,
                    before => {
                        let mut before: Vec<Option<FittedBin>> = match before {
                            Some(bins) if l == first_forced && settings.reuse => {
                                bins.into_iter().map(Some).collect()
                            }
                            _ => Vec::new(),
                        };
                        before.resize_with(todo.len(), || None);
                        // this level's first bin, fitted beside a level
                        // before's
                        let mine: Option<Result<FittedBin>> = carried
                            .first()
                            .is_some_and(|(k, _)| Some(*k) == todo.first().map(|b| (b.0, b.1)))
                            .then(|| carried.remove(0).1);
                        // the next levels' first bins, fitted beside this
                        // level's only one (first pass)
                        let chain: Vec<(usize, usize, usize, usize)> = if forced.is_empty()
                            && todo.len() == 1
                            && mine.is_none()
                            && settings.speculate_min_rank < usize::MAX
                        {
                            (l + 1..=max_level)
                                .filter_map(|k| {
                                    all[k]
                                        .iter()
                                        .enumerate()
                                        .find(|(j, _)| needed[k][*j])
                                        .map(|(j, &(s, len))| (k, j, s, len))
                                })
                                .collect()
                        } else {
                            Vec::new()
                        };
                        let speculative_fit = |cancel: &AtomicBool| {
                            let mut out: SpeculativeFits = Vec::new();
                            for &b in &chain {
                                if cancel.load(Ordering::Relaxed) {
                                    break;
                                }
                                let fit = fit_bin(
                                    &ops,
                                    &corr,
                                    options,
                                    b,
                                    request.modes,
                                    (self.options.mode, Force::No),
                                    None,
                                    Beside::Speculative(cancel),
                                );
                                // the chain's next fit assumes this one
                                // subtracts nothing
                                let stop = !matches!(&fit, Ok(f) if f.update.is_none());
                                out.push(((b.0, b.1), fit));
                                if stop {
                                    break;
                                }
                            }
                            out
                        };
                        let speculation = (!chain.is_empty()).then(|| Speculation {
                            fit: &speculative_fit,
                            result: OnceLock::new(),
                            cancel: AtomicBool::new(false),
                            min_rank: settings.speculate_min_rank,
                            cancel_on_slow: settings.cancel_on_slow,
                        });
                        let beside = speculation.as_ref().map_or(Beside::Nothing, Beside::Next);
                        if mine.is_some() {
                            count(&|s| s.speculative_kept += 1);
                        }
                        let mut done: Vec<Option<Result<FittedBin>>> = vec![mine];
                        done.resize_with(todo.len(), || None);
                        // Large bins parallelise inside (faer, FFT columns);
                        // many small bins parallelise across bins.
                        let fitted = todo
                            .par_iter()
                            .zip(before.into_par_iter())
                            .zip(done.into_par_iter())
                            .with_max_len(1)
                            .map(|((&b, old), done)| {
                                if let Some(done) = done {
                                    return done;
                                }
                                let key = (b.0, b.1);
                                let force = force_of(forced, key);
                                match old {
                                    Some(old) if force == force_of(was_forced, key) => Ok(old),
                                    old => fit_bin(
                                        &ops,
                                        &corr,
                                        options,
                                        b,
                                        request.modes,
                                        (self.options.mode, force),
                                        old.and_then(|o| o.gram_fit),
                                        beside,
                                    ),
                                }
                            })
                            .collect::<Result<Vec<_>>>();
                        if let Some(sp) = speculation {
                            let cancelled = sp.cancel.load(Ordering::Relaxed);
                            match sp.result.into_inner() {
                                Some(fits) if cancelled => count(&|s| {
                                    s.speculations_cancelled += 1;
                                    s.speculative_discarded += fits.len();
                                }),
                                Some(fits) => carried = fits,
                                None => {}
                            }
                        }
                        fitted?
                    }
                };
                // apply the level's subtractions: update old Q's, add new pairs
                let mut new_corr = Vec::new();
                for fb in &fitted {
                    let Some((f, t, c0)) = &fb.update else {
                        continue;
                    };
                    let (s, len) = (fb.summary.start, fb.summary.len);
                    // H E_new = H M_b[:, cols] F + Σ_c (H E_c)(Q_c[cols]ᵀ F):
                    // with `row_recon` for the first term, the data after the
                    // subtraction is the data before it minus `row_recon T`
                    // (only a fit with `row_recon` needs the share)
                    let mut share = fb
                        .row_recon
                        .as_ref()
                        .map(|_| Mat::<f64>::zeros(ops.d + 1, f.ncols()));
                    for cc in corr.iter_mut() {
                        if !cc.overlaps(s, len) {
                            continue;
                        }
                        let qc = cc.q_rows(*c0, f.nrows());
                        let coef: Mat<f64> = f.transpose() * &qc;
                        if let Some(share) = share.as_mut() {
                            *share += &cc.he * coef.transpose();
                        }
                        let upd: Mat<f64> = t.transpose() * &coef;
                        cc.sub_rows(s, &upd);
                    }
                    let mut e_emb = Mat::<f64>::zeros(ops.ncols, f.ncols());
                    e_emb
                        .as_mut()
                        .submatrix_mut(*c0, 0, f.nrows(), f.ncols())
                        .copy_from(f);
                    let he = match (&fb.row_recon, &share) {
                        (Some(a), Some(share)) => a + share,
                        _ => ops.h_mul_mat(&e_emb),
                    };
                    new_corr.push(Correction {
                        e_off: *c0,
                        e: f.clone(),
                        q_off: s,
                        q: t.transpose().to_owned(),
                        r: ops.gram_mul(&e_emb),
                        he,
                    });
                }
                // the speculative fits assumed the corrections unchanged
                if !new_corr.is_empty() {
                    let dropped = carried.drain(..).count();
                    count(&|s| s.speculative_discarded += dropped);
                }
                if trace_on() {
                    if let Some(((l1, j), _)) = carried.first() {
                        eprintln!("mrdmd trace: level {l1} bin {j}: the fit beside an earlier level's is kept (level {l} subtracts nothing)");
                    }
                }
                corr.extend(new_corr);
                levels.push(fitted);
            }

            let mut residuals = Vec::new();
            let mut components = Vec::new();
            // r_i is the data a further level would fit at snapshot i: each
            // fit subtracts from its bin's data exactly what it reconstructs
            for &i in &request.snapshots {
                let mut per_level = Vec::new();
                for (l, bins) in levels.iter().enumerate() {
                    let bin = bins.iter().find(|b| b.contains(i)).ok_or_else(|| {
                        Error::InvalidParameter(format!("snapshot {i} was not fitted at level {l}"))
                    })?;
                    if request.components {
                        per_level.push(if bin.slow_eigs.is_empty() {
                            vec![0.0; delay + 1]
                        } else {
                            bin.slow_reconstruction_at(&ops, i)
                        });
                    }
                }
                let resid = BinData::new(&corr, i, 1).explicit(&ops, &corr);
                residuals.push((i, resid.col_as_slice(0).to_vec()));
                if request.components {
                    components.push((i, per_level));
                }
            }
            Ok((levels, residuals, components))
        };
        let mut forced: Vec<((usize, usize), Force)> = Vec::new();
        let (mut levels, mut residuals, mut components) = pass(&forced, &[], Vec::new())?;
        loop {
            let more = refits_needed(&levels, &residuals);
            if more.is_empty() {
                break;
            }
            if trace_on() {
                let list: Vec<String> = more
                    .iter()
                    .map(|((l, j), f)| format!("level {l} bin {j} ({f:?})"))
                    .collect();
                eprintln!(
                    "mrdmd trace: the slow modes' errors do not resolve the residual; refitting {}",
                    list.join(", ")
                );
            }
            let was_forced = forced.clone();
            forced.extend(more);
            (levels, residuals, components) = pass(&forced, &was_forced, levels)?;
        }
        let levels = levels
            .into_iter()
            .map(|bins| bins.into_iter().map(|b| b.summary).collect())
            .collect();
        Ok((
            Decomposition {
                engine: self.name(),
                delay,
                n_snapshots,
                max_level,
                clamped_from,
                levels,
                residuals,
                components,
            },
            stats.get(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rnd(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed | 1;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// `Q [R; 0]` of [`data_qr`] is the factored data (tall, square and
    /// wide), and `Q` keeps norms.
    #[test]
    fn householder_q_reproduces_the_data() {
        let mut next = rnd(11);
        for (m, n) in [(40, 12), (12, 40), (25, 25), (1, 3)] {
            let d = Mat::from_fn(m, n, |_, _| next());
            let (r, q) = data_qr(d.clone());
            let back = q.apply(r.as_ref());
            let err = (&back - &d).norm_l2() / d.norm_l2();
            assert!(err < 1e-14, "{m} x {n}: {err:e}");
            let x = Mat::from_fn(m.min(n), 3, |_, _| next());
            let qx = q.apply(x.as_ref());
            assert_eq!(qx.nrows(), m);
            assert!((qx.norm_l2() - x.norm_l2()).abs() < 1e-14 * x.norm_l2());
        }
    }

    /// `Ã` by the shift identity equals `Σ⁻¹ Vᵀ XᵀȲ V Σ⁻¹` formed from the
    /// snapshots, for well and badly conditioned spectra (sinusoids plus
    /// noise of 10⁻¹ … 10⁻⁵), every retained rank up to 40.
    #[test]
    fn rank_resolution_brackets_the_rule_under_the_gram_error() {
        let (rows, cols) = (601, 300);
        // a clear gap: 5 signal eigenvalues far above a noise floor
        let mut vals: Vec<f64> = (0..cols)
            .map(|i| 1e-6 * (1.0 + 0.5 * (i as f64 / cols as f64)))
            .collect();
        for (i, v) in [1.0, 0.5, 0.2, 0.1, 0.05].iter().enumerate() {
            vals[i] = *v;
        }
        vals.sort_by(|a, b| b.total_cmp(a));
        let sigma: Vec<f64> = vals.iter().map(|l| l.sqrt()).collect();
        let delta = gram_eigenvalue_error(vals[0], 0.0, cols);
        for rule in [
            Rank::OptimalHardThreshold,
            Rank::Energy(0.9),
            Rank::Fixed(7),
            Rank::Full,
        ] {
            let r = retained_rank(&rule, &sigma, rows, cols);
            assert!(
                rank_is_resolved(&rule, &vals, rows, cols, delta, r),
                "{rule:?}"
            );
        }
        // the same spectrum with the floor at rounding level: the median, the
        // full rank and a fixed rank reaching into the floor are unresolved
        let floor: Vec<f64> = vals
            .iter()
            .map(|&l| if l < 1e-3 { l * 1e-10 } else { l })
            .collect();
        let s2: Vec<f64> = floor.iter().map(|l| l.sqrt()).collect();
        for rule in [Rank::OptimalHardThreshold, Rank::Full, Rank::Fixed(7)] {
            let r = retained_rank(&rule, &s2, rows, cols);
            assert!(
                !rank_is_resolved(&rule, &floor, rows, cols, delta, r),
                "{rule:?}"
            );
        }
        // a fixed rank inside the resolved part stays resolved
        assert!(rank_is_resolved(
            &Rank::Fixed(5),
            &floor,
            rows,
            cols,
            delta,
            5
        ));
        // an energy fraction reached exactly at an eigenvalue within δ of
        // the boundary is unresolved; one far from it is resolved
        let e = [0.5, 0.25, 0.25];
        let d = 1e-12;
        assert!(!rank_is_resolved(&Rank::Energy(0.75), &e, 3, 3, d, 2));
        assert!(rank_is_resolved(&Rank::Energy(0.6), &e, 3, 3, d, 2));
    }

    #[test]
    fn atilde_by_shift_matches_the_direct_product() {
        for (noise, seed) in [(1e-1, 4u64), (1e-3, 5), (1e-5, 6)] {
            let mut g = rnd(seed);
            let (rows, cols) = (300usize, 81usize);
            let x: Vec<f64> = (0..rows + cols)
                .map(|t| {
                    let t = t as f64;
                    (0.05 * t).sin()
                        + 0.5 * (0.31 * t + 1.0).cos()
                        + 0.2 * (1.7 * t).sin()
                        + noise * g()
                })
                .collect();
            let nx = cols - 1;
            let xm = Mat::from_fn(rows, nx, |i, j| x[i + j]);
            let ym = Mat::from_fn(rows, nx, |i, j| x[i + j + 1]);
            let gram: Mat<f64> = xm.transpose() * &xm;
            let evd = gram.self_adjoint_eigen(faer::Side::Lower).unwrap();
            let lam: Vec<f64> = evd.S().column_vector().iter().copied().collect();
            let mut idx: Vec<usize> = (0..nx).collect();
            idx.sort_by(|&a, &b| lam[b].total_cmp(&lam[a]));
            let top = lam[idx[0]];
            for r in [1usize, 6, 20, 40] {
                if lam[idx[r - 1]] < 1e-20 * top {
                    continue;
                }
                let v = Mat::from_fn(nx, r, |i, k| evd.U()[(i, idx[k])]);
                let sigma: Vec<f64> = (0..r).map(|k| lam[idx[k]].sqrt()).collect();
                let vs = Mat::from_fn(nx, r, |i, k| v[(i, k)] / sigma[k]);
                let direct: Mat<f64> = vs.transpose() * (xm.transpose() * &ym) * &vs;
                let g_last: Mat<f64> = xm.transpose() * Mat::from_fn(rows, 1, |i, _| x[i + nx]);
                let by_shift = atilde_by_shift(&v, &sigma, &g_last);
                let err = (&by_shift - &direct).norm_l2() / direct.norm_l2();
                // both carry rounding of order ε σ₁²/σ_r² relative
                let bound = 1e-12 * (top / lam[idx[r - 1]]).max(1.0);
                assert!(
                    err < bound.max(1e-12),
                    "noise {noise:e} r {r}: {err:e} vs {bound:e}"
                );
            }
        }
    }

    /// The Cholesky certificate never claims a conditioning bound that does
    /// not hold and decides the clear cases.
    #[test]
    fn cholesky_certificate_is_sound_and_decides_clear_cases() {
        // Ψ = U diag(σ) Vᴴ with σ log-spaced from 1 to σ_min: κ(ΨᴴΨ) = σ_min⁻²
        let r = 60;
        let mut g = rnd(21);
        let unitary = |g: &mut dyn FnMut() -> f64| {
            let a = Mat::<c64>::from_fn(r, r, |_, _| c64::new(g(), g()));
            a.qr().compute_Q()
        };
        let (u, v) = (unitary(&mut g), unitary(&mut g));
        let t = 1e-12;
        for smin in [1e-2f64, 1e-4, 1e-5, 3e-6, 1.2e-6, 9e-7, 1e-7, 1e-9] {
            let sig = Mat::<c64>::from_fn(r, r, |i, j| {
                let x = if i == j {
                    smin.powf(i as f64 / (r - 1) as f64)
                } else {
                    0.0
                };
                c64::new(x, 0.0)
            });
            let psi: Mat<c64> = &u * &sig * v.adjoint();
            let gram: Mat<c64> = psi.adjoint() * &psi;
            let ratio = smin * smin;
            let ok = cholesky_certifies(&gram, t);
            // sound: never claims a ratio at or below t
            if ratio <= t {
                assert!(!ok, "σ_min {smin:e}: certified a ratio {ratio:e} ≤ {t:e}");
            }
            // decides clear cases: ratio ≥ 100 t
            if ratio >= 100.0 * t {
                assert!(ok, "σ_min {smin:e}: ratio {ratio:e} not certified");
            }
        }
        // zero and non-finite Grams are never certified
        assert!(!cholesky_certifies(&Mat::<c64>::zeros(4, 4), t));
        let mut bad = Mat::<c64>::identity(4, 4);
        bad[(2, 1)] = c64::new(f64::NAN, 0.0);
        assert!(!cholesky_certifies(&bad, t));
    }

    /// `‖a − b‖ / ‖b‖`.
    fn rel_diff(a: &[c64], b: &[c64]) -> f64 {
        let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).norm_sqr()).sum();
        let den: f64 = b.iter().map(|y| y.norm_sqr()).sum();
        (num / den).sqrt()
    }

    /// The real-arithmetic solve gives the complex LU's amplitudes, its
    /// layout reproduces `W`, and it declines for a defective matrix.
    #[test]
    fn real_form_amplitudes_match_the_complex_path() {
        for (r, seed) in [(7usize, 4u64), (60, 5), (200, 6)] {
            let mut g = rnd(seed);
            let a = Mat::<f64>::from_fn(r, r, |_, _| g());
            let (vals, w, rf) = eigen_unit_real_form(a.as_ref()).unwrap();
            assert!(rf.pair_start.iter().any(|&p| p), "r {r}: no complex pair");
            for k in 0..r {
                let first = k > 0 && rf.pair_start[k - 1];
                for i in 0..r {
                    let want = if rf.pair_start[k] {
                        c64::new(rf.u[(i, k)], rf.u[(i, k + 1)])
                    } else if first {
                        c64::new(rf.u[(i, k - 1)], -rf.u[(i, k)])
                    } else {
                        c64::new(rf.u[(i, k)], 0.0)
                    } * rf.scale[k];
                    assert!((w[(i, k)] - want).norm() < 1e-14, "r {r} ({i}, {k})");
                }
                if first {
                    assert!((rf.scale[k] - rf.scale[k - 1].conj()).norm() < 1e-15);
                    assert!((vals[k] - vals[k - 1].conj()).norm() == 0.0);
                }
            }
            let bx: Vec<f64> = (0..r).map(|_| g()).collect();
            let real = real_form_solve(&rf, &bx, 1000).expect("certified");
            let complex = well_conditioned_solve(&w, &bx, 1000).unwrap().unwrap();
            let diff = rel_diff(&real, &complex);
            assert!(diff < 1e-11, "r {r}: {diff:e}");
        }
        // a Jordan block: parallel eigenvectors, nothing certified
        let mut a = Mat::<f64>::identity(6, 6);
        for i in 0..5 {
            a[(i, i + 1)] = 1.0;
        }
        let (_, w, rf) = eigen_unit_real_form(a.as_ref()).unwrap();
        let q = vec![1.0; 6];
        assert!(real_form_solve(&rf, &q, 1000).is_none());
        let b = amplitudes(None, &q, (&w, Some(&rf)), 1000).unwrap();
        assert!(b.iter().all(|z| z.re.is_finite() && z.im.is_finite()));
    }

    /// The LU shortcut gives the SVD path's amplitudes when `W` is well
    /// conditioned, and declines when a singular value is near the cut-off.
    #[test]
    fn amplitudes_by_lu_match_the_svd_path() {
        for (r, seed) in [(5usize, 1u64), (40, 2), (120, 3)] {
            let mut g = rnd(seed);
            let w = Mat::<c64>::from_fn(r, r, |_, _| c64::new(g(), g()));
            let bx: Vec<f64> = (0..r).map(|_| g()).collect();
            let fast = amplitudes(None, &bx, (&w, None), 1000).unwrap();
            assert!(well_conditioned_solve(&w, &bx, 1000).unwrap().is_some());
            // the minimum-norm least-squares solution by the SVD
            let svd = w.thin_svd().unwrap();
            let (u, sv, v) = (svd.U(), svd.S().column_vector(), svd.V());
            let slow: Vec<c64> = (0..r)
                .map(|j| {
                    (0..r)
                        .map(|q| {
                            let uq: c64 = (0..r).map(|a| u[(a, q)].conj() * bx[a]).sum();
                            v[(j, q)] * uq / sv[q].re
                        })
                        .sum()
                })
                .collect();
            let diff = rel_diff(&fast, &slow);
            assert!(diff < 1e-10, "r {r}: {diff:e}");
            // W Φ-solve residual: W c = bx
            for i in 0..r {
                let mut acc = c64::new(0.0, 0.0);
                for j in 0..r {
                    acc += w[(i, j)] * fast[j];
                }
                assert!((acc - c64::new(bx[i], 0.0)).norm() < 1e-9);
            }
        }
        // a rank-deficient W: the shortcut declines, the SVD path truncates
        let r = 30;
        let mut g = rnd(9);
        let u = Mat::<c64>::from_fn(r, 2, |_, _| c64::new(g(), g()));
        let v = Mat::<c64>::from_fn(2, r, |_, _| c64::new(g(), g()));
        let w: Mat<c64> = &u * &v;
        let q: Vec<f64> = (0..r).map(|_| g()).collect();
        assert!(well_conditioned_solve(&w, &q, 1000).unwrap().is_none());
        let a = amplitudes(None, &q, (&w, None), 1000).unwrap();
        assert!(a.iter().all(|z| z.re.is_finite() && z.im.is_finite()));
    }

    /// Two tones and noise on an offset (the slow mode that makes later
    /// passes refit bins).
    fn tones_on_offset(n: usize, offset: f64) -> Vec<f64> {
        let w = 2.0 * std::f64::consts::PI / 83.776;
        let mut next = rnd(7);
        (0..n)
            .map(|i| {
                let t = i as f64;
                (w * t).cos() + 0.5 * (2.0 * w * t).cos() + 0.1 * next() + offset
            })
            .collect()
    }

    /// A later pass that resumes from the previous pass's fits at its first
    /// forced level (the forced bins from their Gram fits, the others as
    /// they were) gives, bit for bit, what fitting that level again gives:
    /// on signals whose second pass refines level 0 or takes a deeper bin
    /// to its explicit data, for `r_0` and for every bin with components.
    #[test]
    fn later_passes_resume_from_the_previous_fits_without_changing_the_result() {
        let opts = MrdmdOptions {
            dmd: crate::DmdOptions {
                rank: Rank::OptimalHardThreshold,
                modes: ModeKind::Projected,
            },
            max_level: 6,
            max_cycles: 1.0,
        };
        let every_bin = Request {
            snapshots: vec![0, 500, 799],
            all_bins: true,
            components: true,
            modes: false,
        };
        let mut refined_level0 = 0;
        for (n, d, offset, request) in [
            (2000, 1200, 5.0, Request::default()),
            (2000, 1200, 50.0, Request::default()),
            (3000, 2000, 5.0, Request::default()),
            (2000, 1200, 10.0, every_bin),
        ] {
            let y = tones_on_offset(n, offset);
            let what = format!("n {n} d {d} offset {offset} all bins {}", request.all_bins);
            let engine = HankelEngine::default();
            let resumed = engine
                .decompose_in_passes(&y, d, &opts, &request, PassSettings::default())
                .unwrap()
                .0;
            let again = engine
                .decompose_in_passes(
                    &y,
                    d,
                    &opts,
                    &request,
                    PassSettings {
                        reuse: false,
                        ..PassSettings::default()
                    },
                )
                .unwrap()
                .0;
            assert_eq!(resumed.levels.len(), again.levels.len(), "{what}");
            let mut forced = 0;
            for (a, b) in resumed
                .levels
                .iter()
                .flatten()
                .zip(again.levels.iter().flatten())
            {
                assert_eq!(
                    (a.level, a.index, a.rank, a.fit),
                    (b.level, b.index, b.rank, b.fit),
                    "{what}"
                );
                assert_eq!(
                    a.eigenvalues, b.eigenvalues,
                    "{what}: level {} bin {}",
                    a.level, a.index
                );
                assert_eq!(a.slow, b.slow, "{what}");
                assert_eq!(a.slow_amplitudes, b.slow_amplitudes, "{what}");
                forced += usize::from(matches!(a.fit, Fit::Refined | Fit::ExplicitData));
                refined_level0 += usize::from(a.level == 0 && a.fit == Fit::Refined);
            }
            assert!(forced > 0, "{what}: no later pass");
            assert_eq!(resumed.residuals, again.residuals, "{what}");
            assert_eq!(resumed.components, again.components, "{what}");
        }
        assert!(
            refined_level0 >= 2,
            "level 0 was refined in {refined_level0} cases"
        );
    }

    /// Runs `y` with the next levels' first bins fitted beside every `Ã`
    /// (rank threshold 1), once with speculations cancelled on slow modes
    /// and once left to the level loop's check alone, and without them;
    /// asserts the three results are the same bit for bit and returns what
    /// the two speculating runs did.
    fn same_with_and_without_fits_beside(
        engine: HankelEngine,
        (y, d): (&[f64], usize),
        opts: &MrdmdOptions,
        request: &Request,
        what: &str,
    ) -> (PassStats, PassStats) {
        let run = |speculate_min_rank: usize, cancel_on_slow: bool| {
            let settings = PassSettings {
                speculate_min_rank,
                cancel_on_slow,
                ..PassSettings::default()
            };
            engine
                .decompose_in_passes(y, d, opts, request, settings)
                .unwrap()
        };
        let (after, none) = run(usize::MAX, true);
        assert_eq!(
            none.speculative_kept + none.speculative_discarded + none.speculations_cancelled,
            0
        );
        let mut stats = Vec::new();
        for cancel_on_slow in [true, false] {
            let (beside, s) = run(1, cancel_on_slow);
            let what = format!("{what} (cancel on slow modes: {cancel_on_slow})");
            assert_eq!(beside.levels.len(), after.levels.len(), "{what}");
            for (a, b) in beside
                .levels
                .iter()
                .flatten()
                .zip(after.levels.iter().flatten())
            {
                let at = format!("{what}: level {} bin {}", a.level, a.index);
                assert_eq!(
                    (a.level, a.index, a.rank, a.fit),
                    (b.level, b.index, b.rank, b.fit),
                    "{at}"
                );
                assert_eq!(a.eigenvalues, b.eigenvalues, "{at}");
                assert_eq!(a.slow, b.slow, "{at}");
                assert_eq!(a.slow_amplitudes, b.slow_amplitudes, "{at}");
                assert_eq!(a.slow_modes, b.slow_modes, "{at}");
            }
            assert_eq!(beside.residuals, after.residuals, "{what}");
            assert_eq!(beside.components, after.components, "{what}");
            stats.push(s);
        }
        (stats[0], stats[1])
    }

    /// Fitting the next levels' first bins beside a bin's `Ã`
    /// eigen-decomposition ([`Speculation`], here from rank 1 on) gives, bit
    /// for bit, what fitting them afterwards gives: kept where the levels
    /// before subtract nothing (two tones and noise), cancelled or discarded
    /// where one has slow modes (the same on an offset), for `r_0` and for
    /// every bin with components, projected and exact modes. Fails when the
    /// level loop keeps a fit although a level before it subtracted slow
    /// modes.
    #[test]
    fn fits_beside_the_eigen_decomposition_change_nothing() {
        let every_bin = Request {
            snapshots: vec![0, 500, 799],
            all_bins: true,
            components: true,
            modes: true,
        };
        let (mut kept, mut discarded) = (0, 0);
        for (offset, modes, request) in [
            (0.0, ModeKind::Projected, Request::default()),
            (0.0, ModeKind::Exact, every_bin.clone()),
            (5.0, ModeKind::Projected, Request::default()),
            (5.0, ModeKind::Exact, every_bin),
        ] {
            let opts = MrdmdOptions {
                dmd: crate::DmdOptions {
                    rank: Rank::OptimalHardThreshold,
                    modes,
                },
                max_level: 6,
                max_cycles: 1.0,
            };
            let y = tones_on_offset(2000, offset);
            let what = format!("offset {offset} {modes:?} all bins {}", request.all_bins);
            let (stats, checked) = same_with_and_without_fits_beside(
                HankelEngine::default(),
                (&y, 1200),
                &opts,
                &request,
                &what,
            );
            kept += stats.speculative_kept;
            discarded += checked.speculative_discarded;
            if offset == 0.0 {
                assert!(stats.speculative_kept > 0, "{what}: {stats:?}");
            } else {
                // level 0 has the offset's slow mode
                assert!(stats.speculations_cancelled > 0, "{what}: {stats:?}");
                assert!(checked.speculative_discarded > 0, "{what}: {checked:?}");
            }
        }
        assert!(
            kept >= 2 && discarded >= 2,
            "kept {kept}, discarded {discarded}"
        );
    }

    /// The same on random signals: three damped or growing tones, noise of
    /// 10⁻² … 10⁻⁵, a random offset or trend, every rank rule, projected
    /// and exact modes, the exact and the fast engine (level 0 above
    /// `FAST_MIN_COLUMNS`), `max_cycles` 1 and 2.
    #[test]
    fn fits_beside_on_random_signals_change_nothing() {
        let mut next = rnd(2024);
        let (mut kept, mut discarded) = (0, 0);
        let rules = [
            Rank::OptimalHardThreshold,
            Rank::Fixed(12),
            Rank::Energy(0.999),
            Rank::Full,
        ];
        for case in 0..12 {
            let (n, d) = if case % 4 == 3 {
                (3000, 1000)
            } else {
                (1500, 900)
            };
            let noise = 10f64.powi(-2 - (case % 4) as i32);
            let (offset, trend) = match case % 3 {
                0 => (0.0, 0.0),
                1 => (10.0 * next(), 0.0),
                _ => (0.0, 4.0 * next()),
            };
            let tones: Vec<(f64, f64, f64)> = (0..3)
                .map(|_| (0.02 + 0.3 * (next() + 0.5), 1e-4 * next(), next() + 0.5))
                .collect();
            let y: Vec<f64> = (0..n)
                .map(|i| {
                    let t = i as f64;
                    let s: f64 = tones
                        .iter()
                        .map(|&(w, g, a)| a * (g * t).exp() * (w * t).cos())
                        .sum();
                    s + offset + trend * t / n as f64 + noise * next()
                })
                .collect();
            let opts = MrdmdOptions {
                dmd: crate::DmdOptions {
                    rank: rules[(case + 1 + case / 4) % rules.len()],
                    modes: if case % 2 == 0 {
                        ModeKind::Projected
                    } else {
                        ModeKind::Exact
                    },
                },
                max_level: 5,
                max_cycles: 1.0 + (case % 5 == 4) as u8 as f64,
            };
            let engine = HankelEngine::new(if case % 4 == 3 {
                HankelMode::Fast
            } else {
                HankelMode::Exact
            });
            let what = format!(
                "case {case}: n {n} noise {noise:e} offset {offset:.2} trend {trend:.2} {opts:?}"
            );
            let (stats, checked) = same_with_and_without_fits_beside(
                engine,
                (&y, d),
                &opts,
                &Request::default(),
                &what,
            );
            kept += stats.speculative_kept;
            discarded += checked.speculative_discarded;
        }
        assert!(
            kept >= 6 && discarded >= 2,
            "kept {kept}, discarded {discarded}"
        );
    }
}
