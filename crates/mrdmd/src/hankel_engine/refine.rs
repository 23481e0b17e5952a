//! The deflated Gram: singular values of a bin's `X` below its strongest
//! directions with far more than the Gram's accuracy, for the bins whose
//! Gram eigenvalues do not resolve the rank rule (DMD step 1, the SVD
//! `X = U Σ Vᵀ` and the optimal hard threshold `τ = ω(β) median(σ)`).
//!
//! The Gram `G = XᵀX` gives every `σ_i²` only to `± δ` (`δ ≈ 4 ε √L λ₁`,
//! [`super::acceptance::gram_eigenvalue_error`]): where the rank is cut deep in a
//! noise floor, thousands of `σ_i²` lie within `δ` of each other and the
//! median itself is uncertain. Split the Gram's eigenvectors at a level `T`
//! far above the cut: the `k` directions `V_S` with `λ_i > T` keep their
//! Gram values (relative error `δ/λ_i < δ/T`), and the rest of the spectrum
//! comes from the *deflated Gram*
//!
//! `A' = P XᵀX P`,  `P = I − V_S V_Sᵀ`,
//!
//! formed column by column from FFT products, `P Xᵀ (X (P e_j))`, never
//! from `G`. The rounding of the inner product `X (P e_j)` (about
//! `ε log₂N ‖y‖`) reaches `A'` only through `P Xᵀ = (X P)ᵀ`, whose norm is
//! `σ_{k+1}`, not `σ₁`: `A'`'s entries carry errors of order
//! `ε log₂N ‖y‖ σ_{k+1}` instead of `ε σ₁²`.
//!
//! **Why the split is sound.** In the basis `[V_S, V_W]` (`V_W` spanning
//! `range P`) the exact Gram is `[[A_SS, C], [Cᵀ, A_WW]]` with `‖C‖ ≤ δ`
//! (the residual of the Gram's eigenvectors) and `A_WW` the exact deflated
//! Gram; by Sylvester's law of inertia, for `t` below `λ_min(A_SS)` the
//! number of eigenvalues above `t` is `k` plus that of the Schur complement
//! `A_WW − C ᵀ(A_SS − t)⁻¹C − t`, which differs from `A_WW − t` by at most
//! `δ²/(λ_k − δ − t)`. So every eigenvalue of `XᵀX` below `T` is within
//! `δ₂ = ‖A' − A_WW‖ + δ²/(λ_k − δ − t)` of the sorted `A'` eigenvalues
//! ([`deflated_error`]), and the rank rule is decided on the merged spectrum
//! with an error per eigenvalue ([`rank_with_errors`]). `T` balances the two
//! terms: `T = δ^{2/3} λ₁^{1/3}` ([`split`]).
//!
//! Touches only the bin's data through [`BinData::gram_apply`]; allocates the
//! `L × L` deflated Gram (the same size as the Gram it follows, which the
//! eigensolver has consumed by then).

use faer::Mat;
use rayon::prelude::*;

use super::acceptance::GRAM_ERROR_FACTOR;
use super::gram::{BinData, Correction};
use super::ops::HankelOps;
use crate::Rank;

/// Columns of `A'` formed per block of FFT products (bounds the `N × b`
/// coefficient matrix: 80 MB at paper scale).
const BLOCK: usize = 256;

/// Least ratio between the split level `T` and the largest squared
/// threshold the rank rule could choose: the Schur complement's bound
/// needs `t` well below `λ_k`.
const SPLIT_MARGIN: f64 = 64.0;

/// The number `k` of the Gram's leading eigenvectors kept as the signal
/// subspace, for eigenvalues `vals` (non-increasing) with error `delta`,
/// when the squared threshold of the rank rule is at most `t_max`: the
/// directions above `T = max(δ^{2/3} λ₁^{1/3}, SPLIT_MARGIN · t_max)`.
/// `None` when the split would leave nothing to refine (no eigenvalue above
/// `T`, or fewer than half below it: the median must lie in the deflated
/// part).
pub(super) fn split(vals: &[f64], delta: f64, t_max: f64) -> Option<usize> {
    let l1 = vals.first().copied().unwrap_or(0.0).max(0.0);
    if !(l1 > 0.0) || !(delta > 0.0) {
        return None;
    }
    let t = (delta.powf(2.0 / 3.0) * l1.powf(1.0 / 3.0)).max(SPLIT_MARGIN * t_max);
    let k = vals.iter().take_while(|&&l| l > t).count();
    (k > 0 && 2 * k < vals.len() && vals[k - 1] - delta > t).then_some(k)
}

/// `A' = P XᵀX P` (`L−1 × L−1`, symmetrised), `P = I − V_S V_Sᵀ`, by FFT
/// products: `P Xᵀ (X (P e_j))` for every column `j`; and the coupling
/// `C_P = V_Sᵀ XᵀX P` (`k × L−1`) of the same products, whose rounding is
/// of order `ε log₂N ‖y‖ σ_s` in row `s` ([`couple`] divides it by `λ_s`).
pub(super) fn deflated_gram(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    vs: &Mat<f64>,
) -> (Mat<f64>, Mat<f64>) {
    let nx = data.len - 1;
    let k = vs.ncols();
    let starts: Vec<usize> = (0..nx).step_by(BLOCK).collect();
    let mut a = Mat::<f64>::zeros(nx, nx);
    let mut c = Mat::<f64>::zeros(k, nx);
    // as many blocks at once as there are threads, each copied into `A'`
    // and `C_P` before the next group (at paper scale the blocks of all
    // columns at once were another 600 MB beside `A'`)
    for group in starts.chunks(rayon::current_num_threads().max(1)) {
        let blocks: Vec<(Mat<f64>, Mat<f64>)> = group
            .par_iter()
            .map(|&j0| {
                let b = BLOCK.min(nx - j0);
                // P e_j = e_j − V_S V_S[j, :]ᵀ
                let vs_rows = vs.as_ref().subrows(j0, b);
                let mut p: Mat<f64> = -(vs * vs_rows.transpose());
                for c in 0..b {
                    p[(j0 + c, c)] += 1.0;
                }
                let z = data.gram_apply(ops, corr, 0, 0, &p);
                // V_Sᵀ XᵀX P e_j (the coupling), then P z
                let proj: Mat<f64> = vs.transpose() * &z;
                let pz = &z - vs * &proj;
                (pz, proj)
            })
            .collect();
        for (&j0, (blk, proj)) in group.iter().zip(&blocks) {
            a.as_mut()
                .submatrix_mut(0, j0, nx, blk.ncols())
                .copy_from(blk);
            c.as_mut()
                .submatrix_mut(0, j0, k, proj.ncols())
                .copy_from(proj);
        }
    }
    for j in 0..nx {
        for i in j + 1..nx {
            let s = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = s;
            a[(j, i)] = s;
        }
    }
    (a, c)
}

/// `δ₂`: the error of every eigenvalue of `XᵀX` below the split, as given
/// by the deflated Gram's eigenvalues. `next` is the Gram's largest
/// eigenvalue below the split (`λ_{k+1}`), `lambda_k` its smallest above,
/// `delta` the Gram's error, `t_max` the largest squared threshold,
/// `scale` the size of the bin's data in the FFT products
/// (`‖y‖ (1 + ‖E‖ ‖Q_b‖)`), `nfft` the FFT length, `nx` the columns.
///
/// Three terms: the FFT rounding reaching `A'` through `(X P)ᵀ`
/// (`2 log₂N ε scale σ_W` per column, `σ_W² ≤ λ_{k+1} + δ`), the
/// eigensolver's `ε ‖A'‖` and the Schur complement's `δ²/(λ_k − δ − t)`,
/// each column bound summed over `√L` columns, with the Gram's safety
/// factor. Also the three terms as summed (the trace prints them: which
/// one sets `δ₂`).
#[allow(clippy::too_many_arguments)]
pub(super) fn deflated_error(
    next: f64,
    lambda_k: f64,
    delta: f64,
    t_max: f64,
    scale: f64,
    nfft: usize,
    nx: usize,
) -> (f64, [f64; 3]) {
    let eps = f64::EPSILON;
    let sw2 = next.max(0.0) + delta;
    let columns = GRAM_ERROR_FACTOR * (nx as f64).sqrt();
    let fft = (nfft as f64).log2().max(1.0);
    let products = 2.0 * fft * eps * scale * sw2.sqrt();
    let solver = eps * sw2;
    let schur = delta * delta / (lambda_k - delta - t_max).max(f64::MIN_POSITIVE);
    (
        columns * (products + solver) + schur,
        [columns * products, columns * solver, schur],
    )
}

/// The rank rule on a spectrum given with an error per eigenvalue:
/// `Some(r)` when every spectrum within `±errors[i]` of `vals[i]` gives the
/// same rank `r` and the retained eigenvalues stay above their errors,
/// `None` otherwise. The optimal hard threshold brackets the median and the
/// count as [`super::acceptance::rank_is_resolved`] does; a fixed rank needs nothing;
/// the full rank needs every eigenvalue resolved; the energy rule is not
/// refined (`None`).
pub(super) fn rank_with_errors(
    rule: &Rank,
    vals: &[f64],
    errors: &[f64],
    rows: usize,
    cols: usize,
) -> Option<usize> {
    debug_assert_eq!(vals.len(), errors.len());
    let sigma: Vec<f64> = vals.iter().map(|&l| l.max(0.0).sqrt()).collect();
    let r = super::fit::retained_rank(rule, &sigma, rows, cols);
    if r > 0 && !(vals[r - 1] > errors[r - 1]) {
        return None;
    }
    let lo: Vec<f64> = vals
        .iter()
        .zip(errors)
        .map(|(&l, &e)| (l - e).max(0.0).sqrt())
        .collect();
    let hi: Vec<f64> = vals
        .iter()
        .zip(errors)
        .map(|(&l, &e)| (l + e).max(0.0).sqrt())
        .collect();
    match *rule {
        Rank::OptimalHardThreshold => {
            let (r_min, r_max) = super::acceptance::oht_bracket(&lo, &hi, rows, cols);
            (r_min == r_max && r_min == r).then_some(r)
        }
        Rank::Fixed(_) => Some(r),
        Rank::Full => vals.iter().zip(errors).all(|(&l, &e)| l > e).then_some(r),
        Rank::Energy(_) => None,
    }
}

/// The largest squared threshold the optimal hard threshold could choose
/// for eigenvalues `vals` known to `± delta` (`0` for the other rules).
pub(super) fn max_squared_threshold(
    rule: &Rank,
    vals: &[f64],
    delta: f64,
    rows: usize,
    cols: usize,
) -> f64 {
    match rule {
        Rank::OptimalHardThreshold => {
            let hi: Vec<f64> = vals.iter().map(|&l| (l + delta).max(0.0).sqrt()).collect();
            crate::rank::optimal_hard_threshold(&hi, rows, cols).powi(2)
        }
        _ => 0.0,
    }
}

/// The merged spectrum: the Gram's `k` leading eigenvalues (error `delta`)
/// above the deflated Gram's leading `L − 1 − k` (error `delta2`), with
/// their errors.
pub(super) fn merged(
    gram: &[f64],
    k: usize,
    delta: f64,
    deflated: &[f64],
    delta2: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = gram.len();
    let mut vals: Vec<f64> = gram[..k].to_vec();
    vals.extend_from_slice(&deflated[..n - k]);
    let mut errors = vec![delta; k];
    errors.resize(n, delta2);
    (vals, errors)
}

/// Pairs `(s, w)` whose first-order coupling `|C_sw|/(λ_s − μ_w)` may
/// exceed this are left uncorrected by [`couple`] (their error stays the
/// Gram's `δ`).
const COUPLING_LIMIT: f64 = 1e-3;

/// The error model of a fit from the deflated Gram: first-order bounds on
/// the errors of `Ã = Σ⁻¹ F Σ⁻¹` in the basis `[V_S, W]` (`k` Gram
/// directions, then the deflated Gram's), by blocks of the error `E` of the
/// basis' own Gram `[V_S, W]ᵀ XᵀX [V_S, W] − Σ²` (the eigenvalues of `Ã`
/// are those of the pencil `(F, Σ²)`, so an eigenvalue with right and left
/// eigenvectors `w`, `z` of `Ã`, `zᴴw = 1`, moves by `λ zᴴ Σ⁻¹ E Σ⁻¹ w` to
/// first order), which [`super::acceptance::gram_slow_error`] sums against
/// the eigenvectors:
///
/// - both in `V_S`: `‖E_SS‖₂ ≤ δ` — the `V_S` are eigenvectors of the
///   Gram computed with backward error `δ`, so `E_SS = −V_Sᵀ ΔG V_S`. A
///   spectral-norm bound, so it enters as `δ ‖Σ_S⁻¹ z_S‖ ‖Σ_S⁻¹ w_S‖`, not
///   as the entrywise `δ/(σ_l σ_m)` summed (which counts every one of the
///   `k²` entries at its worst at once: at paper scale 380 times more on a
///   physical mode, and enough to send level 0 to the explicit data);
/// - both in `W`: `δ₂/(σ_l σ_m)` entrywise ([`deflated_error`]), summed;
/// - one of each: column `w` of `Σ_S⁻¹ E_SW` is the FFT rounding of the
///   coupling `C = V_Sᵀ XᵀX W` that [`couple`] removes, `U_Sᵀ e_w` with
///   `‖e_w‖ ≤ ζ` (`ζ σ_s` in row `s`: the same Cauchy–Schwarz bound), plus
///   `Σ_S⁻¹` times what remains of the coupling after the correction, whose
///   column norm is at most `h_w`: the second-order
///   `δ²/(λ_k − δ − μ_w) + δ (μ_w + δ)/(λ_k − δ)`, or `δ` where the
///   direction was not corrected (`‖C‖₂ ≤ δ`). Both are column norms, so
///   the `V_S` side enters through Euclidean norms too.
#[derive(Debug, Clone)]
pub(super) struct Deflation {
    pub k: usize,
    pub delta: f64,
    pub delta2: f64,
    pub zeta: f64,
    pub h: Vec<f64>,
}

impl Deflation {
    /// `‖x_S‖` over the Gram directions.
    fn s_norm(&self, x: &[f64]) -> f64 {
        x[..self.k].iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    /// `‖Σ_S⁻¹ x_S‖` over the Gram directions.
    fn s_norm_over(&self, x: &[f64], sigma: &[f64]) -> f64 {
        (0..self.k)
            .map(|l| (x[l] / sigma[l]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// `Σ_l x_l / σ_l` over the deflated directions.
    fn w_over(&self, x: &[f64], sigma: &[f64]) -> f64 {
        (self.k..sigma.len()).map(|l| x[l] / sigma[l]).sum()
    }

    /// The Gram block's term `δ ‖Σ_S⁻¹ a_S‖ ‖Σ_S⁻¹ b_S‖`.
    fn gram_block(&self, a: &[f64], b: &[f64], sigma: &[f64]) -> f64 {
        self.delta * self.s_norm_over(a, sigma) * self.s_norm_over(b, sigma)
    }

    /// The deflated block's term `δ₂ (Σ_W a/σ)(Σ_W b/σ)`.
    fn deflated_block(&self, a: &[f64], b: &[f64], sigma: &[f64]) -> f64 {
        self.delta2 * self.w_over(a, sigma) * self.w_over(b, sigma)
    }

    /// The terms across the two parts, both ways:
    /// `ζ ‖a_S‖ Σ_W b/σ + ‖Σ_S⁻¹ a_S‖ Σ_W b h/σ` and the same with `a`, `b`
    /// exchanged.
    fn mixed(&self, a: &[f64], b: &[f64], sigma: &[f64]) -> f64 {
        let k = self.k;
        let w_h = |x: &[f64]| {
            (k..sigma.len())
                .map(|l| x[l] * self.h[l - k] / sigma[l])
                .sum::<f64>()
        };
        self.zeta
            * (self.s_norm(a) * self.w_over(b, sigma) + self.w_over(a, sigma) * self.s_norm(b))
            + self.s_norm_over(a, sigma) * w_h(b)
            + w_h(a) * self.s_norm_over(b, sigma)
    }

    /// The first-order bound on `|zᴴ Σ⁻¹ E Σ⁻¹ w|` for non-negative `a ≥
    /// |z|`, `b ≥ |w|` (length `r`), block by block.
    pub fn bilinear(&self, a: &[f64], b: &[f64], sigma: &[f64]) -> f64 {
        self.gram_block(a, b, sigma) + self.deflated_block(a, b, sigma) + self.mixed(a, b, sigma)
    }

    /// The three terms of [`Deflation::bilinear`] (Gram block, deflated
    /// block, across), for the trace.
    pub fn terms(&self, a: &[f64], b: &[f64], sigma: &[f64]) -> [f64; 3] {
        [
            self.gram_block(a, b, sigma),
            self.deflated_block(a, b, sigma),
            self.mixed(a, b, sigma),
        ]
    }

    /// `Σ_l a_l b_l e_ll` plus the mixed terms of [`Deflation::bilinear`]:
    /// the amplitudes' bound (their coefficients carry the triplets' own
    /// errors `e_ll`, and the coupling's between the two parts).
    pub fn diagonal_and_mixed(&self, a: &[f64], b: &[f64], sigma: &[f64]) -> f64 {
        let diag: f64 = (0..sigma.len())
            .map(|l| {
                let e = if l < self.k { self.delta } else { self.delta2 };
                e * a[l] * b[l] / (sigma[l] * sigma[l])
            })
            .sum();
        diag + self.mixed(a, b, sigma)
    }
}

/// First-order decoupling of the two parts: the exact Gram in the basis
/// `[V_S, W]` is `[[Λ_S + E, C], [Cᵀ, diag μ]]` with `C = C_P W`
/// ([`deflated_gram`]); its eigenvectors are, to first order in
/// `C_sw/(λ_s − μ_w)`, `w − Σ_s v_s C_sw/(λ_s − μ_w)` and
/// `v_s + Σ_w w C_sw/(λ_s − μ_w)` (orthogonal to first order). Directions
/// `w` with `δ/(λ_k − δ − μ_w) > COUPLING_LIMIT` are left as they are.
/// Returns the corrected `[V_S, W]` and the residual couplings `h_w`.
fn couple(
    vs: &Mat<f64>,
    lambda_s: &[f64],
    w: Mat<f64>,
    mu: &[f64],
    cp: &Mat<f64>,
    delta: f64,
) -> (Mat<f64>, Vec<f64>) {
    let (nx, k) = vs.shape();
    let q = w.ncols();
    let lambda_k = lambda_s[k - 1];
    let corrected: Vec<bool> = (0..q)
        .map(|j| delta / (lambda_k - delta - mu[j]).max(f64::MIN_POSITIVE) <= COUPLING_LIMIT)
        .collect();
    let h: Vec<f64> = (0..q)
        .map(|j| {
            if corrected[j] {
                let gap = (lambda_k - delta - mu[j]).max(f64::MIN_POSITIVE);
                (delta * delta / gap + delta * (mu[j].max(0.0) + delta) / (lambda_k - delta))
                    .min(delta)
            } else {
                delta
            }
        })
        .collect();
    // C = C_P W (k × q), scaled by 1/(λ_s − μ_w) where corrected
    let c: Mat<f64> = cp * &w;
    let theta = Mat::from_fn(k, q, |s, j| {
        if corrected[j] {
            c[(s, j)] / (lambda_s[s] - mu[j])
        } else {
            0.0
        }
    });
    let mut v = Mat::<f64>::zeros(nx, k + q);
    // v_s + W θ_sᵀ
    let vs_new: Mat<f64> = vs + &w * theta.transpose();
    v.as_mut().subcols_mut(0, k).copy_from(&vs_new);
    // w − V_S θ
    let w_new: Mat<f64> = &w - vs * &theta;
    v.as_mut().subcols_mut(k, q).copy_from(&w_new);
    (v, h)
}

/// What [`refine_rank`] gives: the rank `r`, the retained singular values,
/// the right singular vectors (`L−1 × r`), `λ_{r+1}` and the error model.
pub(super) type Refined = (usize, Vec<f64>, Mat<f64>, f64, Deflation);

/// The rank rule's `r`, singular values, right singular vectors and
/// `λ_{r+1}` of a bin whose Gram eigenvalues `vals` (error `delta`) did not
/// resolve the rank, from the Gram's `k` leading eigenvectors `vs`
/// ([`split`]) and the deflated Gram ([`deflated_gram`]); `None` when the
/// merged spectrum does not resolve the rank either (then the caller takes
/// the explicit data). The retained vectors are `[V_S, W]` with `W` the
/// deflated Gram's leading `r − k` eigenvectors, decoupled ([`couple`]).
#[allow(clippy::too_many_arguments)]
pub(super) fn refine_rank(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    rule: &Rank,
    vals: &[f64],
    delta: f64,
    vs: Mat<f64>,
    (rows, where_): (usize, (usize, usize)),
) -> crate::error::Result<Option<Refined>> {
    let nx = data.len - 1;
    let k = vs.ncols();
    let (a, cp) = deflated_gram(ops, corr, data, &vs);
    let t_max = max_squared_threshold(rule, vals, delta, rows, nx);
    let scale = data.fft_scale(ops, corr);
    let nfft = 2 * ops.signal().len();
    let (delta2, [products, solver, schur]) =
        deflated_error(vals[k], vals[k - 1], delta, t_max, scale, nfft, nx);
    let zeta =
        GRAM_ERROR_FACTOR * (nx as f64).sqrt() * 2.0 * (nfft as f64).log2() * f64::EPSILON * scale;
    if super::trace::trace_on() {
        eprintln!(
            "mrdmd trace: level {} bin {}: the deflated Gram's error's terms: FFT products {products:.2e}, eigensolver {solver:.2e}, Schur complement {schur:.2e} (the Gram's error {delta:.2e}, λ_k {:.3e}, λ_k+1 {:.3e}, data scale {scale:.3e})",
            where_.0,
            where_.1,
            vals[k - 1],
            vals[k],
        );
    }
    let mut decided: Option<(usize, Vec<f64>)> = None;
    let (mu, w) = super::symeig::top_eigen(a, nx, |mu| {
        let (merged_vals, errors) = merged(vals, k, delta, mu, delta2);
        match rank_with_errors(rule, &merged_vals, &errors, rows, nx) {
            Some(r) if r >= k => {
                decided = Some((r, merged_vals));
                r - k
            }
            _ => 0,
        }
    })?;
    let (level, index) = where_;
    let Some((r, merged_vals)) = decided else {
        if super::trace::trace_on() {
            eprintln!(
                "mrdmd trace: level {level} bin {index}: the deflated Gram above {k} directions does not resolve the rank either (error {delta2:.1e} of the Gram's {delta:.1e})"
            );
        }
        return Ok(None);
    };
    let (v, h) = couple(
        &vs,
        &vals[..k],
        w.as_ref().subcols(0, r - k).to_owned(),
        &mu,
        &cp,
        delta,
    );
    if super::trace::trace_on() {
        let gram: Mat<f64> = v.transpose() * &v;
        let mut off = 0.0f64;
        for j in 0..r {
            for i in 0..r {
                let e = gram[(i, j)] - if i == j { 1.0 } else { 0.0 };
                off = off.max(e.abs());
            }
        }
        let uncorrected = h.iter().filter(|&&x| x == delta).count();
        eprintln!(
            "mrdmd trace: level {level} bin {index}: the deflated Gram above {k} directions resolves the rank {r} (error {delta2:.1e} of the Gram's {delta:.1e}; coupling rounding {zeta:.1e}, {uncorrected} directions uncorrected; |VᵀV − I| {off:.1e})"
        );
    }
    let sigma: Vec<f64> = merged_vals[..r]
        .iter()
        .map(|&l| l.max(0.0).sqrt())
        .collect();
    let next = merged_vals.get(r).map_or(0.0, |l| l.max(0.0));
    let model = Deflation {
        k,
        delta,
        delta2,
        zeta,
        h,
    };
    Ok(Some((r, sigma, v, next, model)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tones(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64;
                3.0 + (0.05 * t).cos() + 0.3 * (0.21 * t + 1.0).sin() + 1e-3 * (1.7 * t * t).sin()
            })
            .collect()
    }

    #[test]
    fn deflated_gram_and_coupling_are_the_products_of_the_explicit_data() {
        let (n, d) = (300, 120);
        let y = tones(n);
        let ops = HankelOps::new(&y, d);
        let data = BinData::new(&[], 0, n - d);
        let nx = data.len - 1;
        let x = Mat::from_fn(d + 1, nx, |r, j| y[j + r]);
        let g: Mat<f64> = x.transpose() * &x;
        let (_, vs) = crate::hankel_engine::symeig::top_eigen(g.clone(), nx, |_| 5).unwrap();
        let (a, c) = deflated_gram(&ops, &[], &data, &vs);
        let p = Mat::from_fn(nx, nx, |i, j| {
            let id = if i == j { 1.0 } else { 0.0 };
            id - (0..5).map(|t| vs[(i, t)] * vs[(j, t)]).sum::<f64>()
        });
        let want_a: Mat<f64> = &p * &g * &p;
        let want_c: Mat<f64> = vs.transpose() * &g * &p;
        let scale = g.norm_l2();
        assert!((&a - &want_a).norm_l2() <= 1e-12 * scale);
        assert!((&c - &want_c).norm_l2() <= 1e-12 * scale);
        // the deflation removes the leading directions: A' is small
        assert!(a.norm_l2() < 1e-3 * scale);
    }

    #[test]
    fn coupling_correction_keeps_the_basis_orthonormal_to_first_order() {
        // a diagonal Gram in a rotated basis: the exact eigenvectors are the
        // unit vectors; V_S and W carry a small rotation between them
        let (nx, k, q) = (6, 2, 3);
        let lambda_s = [100.0, 50.0];
        let mu = [1e-2, 5e-3, 1e-3];
        let eps = 1e-6;
        let mut vs = Mat::<f64>::zeros(nx, k);
        let mut w = Mat::<f64>::zeros(nx, q);
        for s in 0..k {
            vs[(s, s)] = 1.0;
        }
        for j in 0..q {
            w[(k + j, j)] = 1.0;
        }
        // rotate pair (0, 2) by eps: V_S[:,0] = e0 + eps e2, W[:,0] = e2 − eps e0
        vs[(k, 0)] = eps;
        w[(0, 0)] = -eps;
        let diag: Vec<f64> = lambda_s.iter().chain(&mu).copied().chain([0.0]).collect();
        let g = Mat::from_fn(nx, nx, |i, j| if i == j { diag[i] } else { 0.0 });
        // C_P = V_Sᵀ G P, P = I − V_S V_Sᵀ
        let p = Mat::from_fn(nx, nx, |i, j| {
            let id = if i == j { 1.0 } else { 0.0 };
            id - (0..k).map(|t| vs[(i, t)] * vs[(j, t)]).sum::<f64>()
        });
        let cp: Mat<f64> = vs.transpose() * &g * &p;
        let (v, h) = couple(&vs, &lambda_s, w, &mu, &cp, 1e-9);
        assert_eq!(h.len(), q);
        // the corrected W[:,0] is e2 to second order in eps
        assert!((v[(0, k)]).abs() < 1e-10, "{}", v[(0, k)]);
        assert!((v[(k, k)] - 1.0).abs() < 1e-10);
        let vtv: Mat<f64> = v.transpose() * &v;
        for i in 0..k + q {
            for j in 0..k + q {
                let id = if i == j { 1.0 } else { 0.0 };
                assert!((vtv[(i, j)] - id).abs() < 1e-10);
            }
        }
    }

    #[test]
    fn split_keeps_the_directions_far_above_the_cut() {
        // a strong head (1, 0.5) over a floor near 1e-12
        let mut vals = vec![1.0, 0.5];
        vals.extend((0..100).map(|i| 1e-12 * (1.0 + i as f64 / 100.0)));
        vals.sort_by(|a, b| b.total_cmp(a));
        let delta = 1e-13;
        let k = split(&vals, delta, 4e-12).unwrap();
        assert_eq!(k, 2);
        // a cut too close to the head: nothing to refine
        assert_eq!(split(&vals, delta, 0.1), None);
        // no head at all
        let flat = vec![1.0; 10];
        assert_eq!(split(&flat, 1e-3, 0.5), None);
    }

    #[test]
    fn rank_with_errors_decides_only_clear_cases() {
        // a well separated spectrum: 3 strong, a flat floor
        let mut vals = vec![9.0, 8.0, 7.0];
        vals.extend(std::iter::repeat_n(1e-4, 20));
        let tight = vec![1e-9; vals.len()];
        let r = rank_with_errors(&Rank::OptimalHardThreshold, &vals, &tight, 40, 23).unwrap();
        assert_eq!(r, 3);
        assert_eq!(
            rank_with_errors(&Rank::Energy(0.9), &vals, &tight, 40, 23),
            None
        );
        assert_eq!(
            rank_with_errors(&Rank::Fixed(2), &vals, &tight, 40, 23),
            Some(2)
        );
        // with one error for every eigenvalue it decides exactly where the
        // Gram's own bracket does, on spectra whose cut falls in a dense floor
        let mut seed = 7u64;
        let mut uniform = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut decided, mut undecided) = (0, 0);
        for _ in 0..200 {
            let n = 60;
            let mut v: Vec<f64> = (0..n)
                .map(|i| {
                    if i < 4 {
                        10.0 + uniform()
                    } else {
                        1e-3 * (8.0 * uniform()).exp()
                    }
                })
                .collect();
            v.sort_by(|a, b| b.total_cmp(a));
            let delta = 1e-2 * 10f64.powf(-4.0 * uniform());
            let e = vec![delta; n];
            let sigma: Vec<f64> = v.iter().map(|l| l.sqrt()).collect();
            let chosen = crate::hankel_engine::fit::retained_rank(
                &Rank::OptimalHardThreshold,
                &sigma,
                100,
                n,
            );
            let gram = crate::hankel_engine::acceptance::rank_is_resolved(
                &Rank::OptimalHardThreshold,
                &v,
                100,
                n,
                delta,
                chosen,
            );
            let mine = rank_with_errors(&Rank::OptimalHardThreshold, &v, &e, 100, n);
            assert_eq!(mine.is_some(), gram, "delta {delta:e}");
            if let Some(r) = mine {
                assert_eq!(r, chosen);
                decided += 1;
            } else {
                undecided += 1;
            }
        }
        assert!(decided > 10 && undecided > 10, "{decided} / {undecided}");
    }

    /// The block bounds of [`Deflation`] against perturbations that obey
    /// them: `|zᴴ Σ⁻¹ E Σ⁻¹ w|` never exceeds [`Deflation::bilinear`], the
    /// worst-case perturbation of each block attains its term, and the
    /// bound is never above the entrywise `Σ_lm |z_l| |w_m| e_lm`.
    #[test]
    fn error_model_bounds_every_perturbation_within_its_blocks() {
        let (k, r) = (3, 6);
        let model = Deflation {
            k,
            delta: 1e-7,
            delta2: 1e-11,
            zeta: 1e-10,
            h: vec![3e-9, 1e-7, 2e-12],
        };
        let sigma = [40.0, 9.0, 2.0, 0.3, 0.1, 0.02];
        let a = [0.5, -0.1, 0.3, 0.7, -0.2, 0.4];
        let b = [0.3, 0.9, -0.2, 0.1, 0.6, -0.2];
        let (aa, ba): (Vec<f64>, Vec<f64>) = (
            a.iter().map(|x: &f64| x.abs()).collect(),
            b.iter().map(|x: &f64| x.abs()).collect(),
        );
        let bound = model.bilinear(&aa, &ba, &sigma);
        // aᵀ Σ⁻¹ E Σ⁻¹ b for an error E of the basis' Gram
        let apply = |e: &dyn Fn(usize, usize) -> f64| -> f64 {
            let mut t = 0.0;
            for l in 0..r {
                for m in 0..r {
                    t += a[l] * e(l, m) * b[m] / (sigma[l] * sigma[m]);
                }
            }
            t.abs()
        };
        let unit = |x: &[f64]| {
            let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
            x.iter().map(|v| v / n).collect::<Vec<f64>>()
        };
        // the worst E_SS of spectral norm δ: δ u vᵀ along Σ_S⁻¹ a_S, Σ_S⁻¹ b_S
        let u = unit(&(0..k).map(|l| a[l] / sigma[l]).collect::<Vec<_>>());
        let v = unit(&(0..k).map(|l| b[l] / sigma[l]).collect::<Vec<_>>());
        let ss = |l: usize, m: usize| {
            if l < k && m < k {
                model.delta * u[l] * v[m]
            } else {
                0.0
            }
        };
        let gram_term = model.terms(&aa, &ba, &sigma)[0];
        assert!((apply(&ss) - gram_term).abs() < 1e-12 * gram_term);
        // random perturbations within every block's bound
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut rand = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..2000 {
            // E_SS: a random k × k matrix scaled to spectral norm ≤ δ (by
            // its Frobenius norm), E_WW entrywise ≤ δ₂, E_SW column w:
            // Σ_S (unit-norm vector times ζ) + a vector of norm h_w
            let raw: Vec<f64> = (0..k * k).map(|_| rand()).collect();
            let fro = raw.iter().map(|x| x * x).sum::<f64>().sqrt();
            let mut e = vec![0.0; r * r];
            for l in 0..k {
                for m in 0..k {
                    e[l * r + m] = model.delta * raw[l * k + m] / fro;
                }
            }
            for l in k..r {
                for m in k..r {
                    e[l * r + m] = model.delta2 * rand();
                }
            }
            for w in k..r {
                let p = unit(&(0..k).map(|_| rand()).collect::<Vec<_>>());
                let q = unit(&(0..k).map(|_| rand()).collect::<Vec<_>>());
                for s in 0..k {
                    let x = sigma[s] * model.zeta * p[s] * rand().abs()
                        + model.h[w - k] * q[s] * rand().abs();
                    e[s * r + w] = x;
                    e[w * r + s] = x;
                }
            }
            let got = apply(&|l, m| e[l * r + m]);
            assert!(got <= bound * (1.0 + 1e-12), "{got:e} > {bound:e}");
        }
        // never above the entrywise sum it replaces
        let entry = |l: usize, m: usize| {
            let (sl, sm) = (sigma[l], sigma[m]);
            match (l < k, m < k) {
                (true, true) => model.delta / (sl * sm),
                (false, false) => model.delta2 / (sl * sm),
                (true, false) => model.zeta / sm + model.h[m - k] / (sl * sm),
                (false, true) => model.zeta / sl + model.h[l - k] / (sl * sm),
            }
        };
        let mut entrywise = 0.0;
        for l in 0..r {
            for m in 0..r {
                entrywise += aa[l] * ba[m] * entry(l, m);
            }
        }
        assert!(bound <= entrywise, "{bound:e} > {entrywise:e}");
    }

    #[test]
    fn merged_spectrum_puts_the_head_above_the_deflated_part() {
        let (v, e) = merged(&[5.0, 4.0, 1.0, 0.5], 2, 0.1, &[0.9, 0.4, 1e-30, 0.0], 1e-3);
        assert_eq!(v, vec![5.0, 4.0, 0.9, 0.4]);
        assert_eq!(e, vec![0.1, 0.1, 1e-3, 1e-3]);
    }
}
