//! Whether a bin's Gram fit is accepted (module docs, "Accuracy"): the
//! Gram's estimated eigenvalue error `δ = c ε √L (λ₁ + removed)`
//! ([`gram_eigenvalue_error`]), the rank under it
//! ([`rank_is_resolved`]), the slow-mode boundary and the slow
//! reconstruction's error ([`gram_slow_error`], against
//! [`SLOW_MODE_TOLERANCE`]), and the refit in the Gram's subspace, accepted
//! only when it is confirmed ([`confirm_in_gram_subspace`]).
//!
//! What it may touch: a fit ([`Solved`]) and its bin's data, read only; the
//! refits it runs are [`explicit`](super::explicit)'s. It decides, the
//! caller ([`fit`](super::fit)) acts. The code was moved here unchanged
//! from `mod.rs` (issue 26).

use faer::{c64, Mat};

use super::explicit::{solve_in_own_subspace, solve_in_subspace};
use super::fit::{basis_column, slow_indices, unit_column, Solved};
use super::gram::{BinData, Correction};
use super::ops::HankelOps;
use super::symeig;
use super::trace::trace_on;
use crate::dmd::{eig_ln, eig_pow};
use crate::mrdmd::MrdmdOptions;
use crate::Rank;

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
pub(super) const GRAM_ERROR_FACTOR: f64 = 4.0;

/// Estimated absolute error of the eigenvalues of a bin's Gram whose largest
/// eigenvalue is `lambda1`: `c ε √L (λ₁ + removed)`, with `removed` the
/// size of what cancels in it (the energy the earlier levels' slow modes
/// took out of the bin and [`BinData::cancellation_scale`]: a level-`l`
/// Gram is a difference `G_H − …`, rounded relative to its terms).
pub(super) fn gram_eigenvalue_error(lambda1: f64, removed: f64, nx: usize) -> f64 {
    GRAM_ERROR_FACTOR * f64::EPSILON * (nx as f64).sqrt() * (lambda1.max(0.0) + removed.max(0.0))
}

/// The least and largest rank the optimal hard threshold can choose for
/// singular values known only to lie within `[lo_i, hi_i]`: the threshold
/// `ω(β) median(σ)` lies between those of `lo` and `hi`, so at least the
/// `lo` above the larger one and at most the `hi` above the smaller one are
/// retained (never fewer than 1, as the rule).
pub(super) fn oht_bracket(lo: &[f64], hi: &[f64], rows: usize, cols: usize) -> (usize, usize) {
    let tau_lo = crate::rank::optimal_hard_threshold(lo, rows, cols);
    let tau_hi = crate::rank::optimal_hard_threshold(hi, rows, cols);
    let r_min = lo.iter().filter(|&&s| s > tau_hi).count().max(1);
    let r_max = hi.iter().filter(|&&s| s > tau_lo).count().max(1);
    (r_min, r_max)
}

/// Whether the rank rule gives the same rank for every spectrum within
/// `±delta` of the Gram's eigenvalues `vals` (non-increasing), and the
/// retained `chosen` ones stay above `delta` (no retained singular value
/// could be zero). A fixed rank is decided without the spectrum; the full
/// rank needs every eigenvalue resolved.
pub(super) fn rank_is_resolved(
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
            let (r_min, r_max) = oht_bracket(&lo, &hi, rows, cols);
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
/// are redone from their bins' explicit data. The bound is `10⁻⁶`.
/// Calibration (720 random low-noise cases, noise `10⁻²`–`10⁻⁶`, six rank
/// rules, against the dense engine): where the summed estimate stayed below
/// `10⁻⁹` (100 cases) the actual difference was at most `8.4·10⁻¹⁰`; below
/// `10⁻⁸` (160 cases) at most `1.5·10⁻⁹`; the largest actual/estimate ratio
/// seen anywhere was 19. So `10⁻⁹` leaves a factor `10³` to the bound. At
/// `10⁻¹¹` a signal on a DC offset refitted its level-0 bin for nothing
/// (paper scale: minutes and gigabytes; the Gram fit was `2·10⁻¹²` from
/// the dense engine on the medium one).
pub(super) const SLOW_MODE_TOLERANCE: f64 = 1e-9;

/// Multiple of `Ã`'s estimated relative error kept between every
/// eigenvalue's `|ln λ|` and the slow-mode boundary.
const SLOW_EDGE_FACTOR: f64 = 10.0;

/// What [`gram_slow_error`] finds of a Gram fit's slow modes.
pub(super) enum SlowCheck {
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
///
/// [`HankelEngine`]: super::HankelEngine
pub(super) fn gram_slow_error(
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
    let weight = |k: usize| match &solved.deflation {
        None => {
            let s: f64 = (0..r)
                .map(|l| solved.w[(l, k)].norm() / solved.sigma[l])
                .sum();
            delta * s * s
        }
        Some(model) => {
            let a: Vec<f64> = (0..r).map(|l| solved.w[(l, k)].norm()).collect();
            model.bilinear(&a, &a, &solved.sigma)
        }
    };
    let edge = 2.0 * std::f64::consts::PI * options.max_cycles / data.len as f64;
    let near: Vec<usize> = (0..solved.eigenvalues.len())
        .filter(|&k| {
            (eig_ln(solved.eigenvalues[k]).norm() - edge).abs() <= SLOW_EDGE_FACTOR * weight(k)
        })
        .collect();
    if !near.is_empty() {
        if trace_on() {
            // what `MRDMD_TRACE=1` shows of a bin that leaves this path here
            // (docs/engine.md, "Why a recording is slow")
            for &k in near.iter().take(4) {
                eprintln!(
                    "mrdmd trace: eigenvalue {k} of {r} at the slow-mode boundary: |ln λ| {:.6e} against the boundary {edge:.6e}, first-order error {:.2e} (x{SLOW_EDGE_FACTOR} kept), |λ| {:.9}, |b| {:.2e}",
                    eig_ln(solved.eigenvalues[k]).norm(),
                    weight(k),
                    solved.eigenvalues[k].norm(),
                    solved.amps[k].norm(),
                );
                if let Some(model) = &solved.deflation {
                    let a: Vec<f64> = (0..r).map(|l| solved.w[(l, k)].norm()).collect();
                    let t = model.terms(&a, &a, &solved.sigma);
                    eprintln!(
                        "mrdmd trace:   its error's terms: Gram block {:.2e}, deflated block {:.2e}, across {:.2e} ({} Gram directions)",
                        t[0], t[1], t[2], model.k
                    );
                }
            }
            if near.len() > 4 {
                eprintln!(
                    "mrdmd trace: {} more eigenvalues at the slow-mode boundary",
                    near.len() - 4
                );
            }
        }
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
        if let Some(model) = &solved.deflation {
            let za: Vec<f64> = (0..r).map(|l| z[(l, col)].norm()).collect();
            let wa: Vec<f64> = (0..r).map(|l| solved.w[(l, k)].norm()).collect();
            let ca: Vec<f64> = (0..r).map(|l| c[l].norm()).collect();
            let bk = solved.amps[k].norm().max(f64::MIN_POSITIVE);
            let amplitude = model.diagonal_and_mixed(&za, &ca, &solved.sigma);
            let e = model.bilinear(&za, &wa, &solved.sigma).max(amplitude / bk);
            if trace_on() && e > SLOW_MODE_TOLERANCE {
                // which block of the error model sets this slow mode's error
                let t = model.terms(&za, &wa, &solved.sigma);
                let across = model.terms(&za, &ca, &solved.sigma)[2];
                let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
                eprintln!(
                    "mrdmd trace:   slow mode {k} (|λ| {:.9}, |b| {:.2e}): eigenvalue error's terms: Gram block {:.2e}, deflated block {:.2e}, across {:.2e}; amplitude's: diagonal {:.2e}, across {:.2e} (relative to |b|); |z_S| {:.2e}, |z_W| {:.2e}",
                    solved.eigenvalues[k].norm(),
                    bk,
                    t[0],
                    t[1],
                    t[2],
                    (amplitude - across) / bk,
                    across / bk,
                    norm(&za[..model.k]),
                    norm(&za[model.k..]),
                );
            }
            rel = rel.max(if e.is_finite() { e } else { f64::INFINITY });
            continue;
        }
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
        if trace_on() && !force {
            eprintln!(
                "mrdmd trace: {} slow modes of {r}: relative first-order error {rel:.2e} above the tolerance {SLOW_MODE_TOLERANCE:.0e}{}",
                slow.len(),
                if solved.deflation.is_some() { " (deflated fit)" } else { "" }
            );
        }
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
        if trace_on() {
            eprintln!(
                "mrdmd trace: {} slow modes of {r}: their error {:.2e} (relative {rel:.2e} of |x0| {nx0:.3e}) above {SLOW_MODE_TOLERANCE:.0e} of the residual {nres:.3e}{}",
                slow.len(),
                rel * nx0,
                if solved.deflation.is_some() { " (deflated fit)" } else { "" }
            );
        }
        SlowCheck::TooLarge
    }
}

/// Whether [`solve_in_subspace`] is worth trying before
/// [`solve_explicit`] for a bin of `len` columns and rank `r`: its QR has
/// `2r + 1` columns against `L` (and it needs no `L × L` SVD).
///
/// [`solve_explicit`]: super::explicit::solve_explicit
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
/// `passes::refits_needed`: the explicit path would have the same rounding).
///
/// [`solve_explicit`]: super::explicit::solve_explicit
pub(super) fn confirm_in_gram_subspace(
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
        let refit = solve_in_subspace(ops, corr, data, options, (&gram.v, &gram.sigma), r).ok()?;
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
    // the Householder QR (no scales): the directions beyond the cut can
    // have singular values below the Gram's error, which leaves the
    // Cholesky QR's scales unknown (with them taken from the Gram, an
    // offset of 10⁴ in the oracle tests' unusual signals gave `r_0`
    // 2.4e-6 from PyDMD's instead of 6.2e-7)
    let wide = solve_in_subspace(ops, corr, data, options, (&ve, &[]), r).ok()?;
    let half = ve.subcols(0, (r + k) / 2).to_owned();
    let narrow = solve_in_subspace(ops, corr, data, options, (&half, &[]), r).ok()?;
    let what = format!("the refit's in {} eigenvectors", half.ncols());
    slow_fits_agree(ops, corr, data, options, &narrow, &wide, &what).then_some(wide)
}

/// The refit of a deflated fit ([`super::refine`]) whose estimated
/// slow-mode error is too large, in the fit's own subspace
/// ([`solve_in_own_subspace`]), where the subspace is resolved; `None`
/// otherwise (then the caller takes the explicit data). The refit removes
/// what the error model bounds — the mixing of the basis' directions (the
/// Gram block, the deflated block, the coupling across the split) — but
/// not an error of the subspace itself. So it is accepted where the angle
/// by which the top-`r` right singular subspace of the data can leave
/// `span [V_S, W]` — `δ₂/(σ_r² − μ_{r+1})` for the deflated directions
/// (`δ₂` the deflated Gram's error, `μ_{r+1}` its first eigenvalue not
/// retained) plus `δ/(σ_k² − μ_{r+1})` for the Gram's `k` leading
/// directions — is at most [`CUT_ANGLE_LIMIT`], and the refit has the
/// deflated fit's slow-mode count (which the deflated fit resolved).
/// Unlike [`confirm_in_gram_subspace`] it does not ask the refit to agree
/// with the fit it replaces: on the randomised near-boundary cases where
/// this path runs, the deflated fit's slow reconstructions were up to
/// `5·10⁻⁴` of the residual from the explicit fit's — its estimate was
/// right — and the refit's within `4·10⁻¹¹` (docs/engine.md).
pub(super) fn confirm_deflated_in_own_subspace(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    fit: &Solved,
) -> Option<Solved> {
    let model = fit.deflation.as_ref()?;
    let r = fit.sigma.len();
    if model.k == 0 || model.k > r {
        return None;
    }
    let next = fit.next_eigenvalue.max(0.0);
    let gap = |s: f64| s * s - next;
    let (gap_r, gap_k) = (gap(fit.sigma[r - 1]), gap(fit.sigma[model.k - 1]));
    let angle = if gap_r > 0.0 && gap_k > 0.0 {
        model.delta2 / gap_r + model.delta / gap_k
    } else {
        f64::INFINITY
    };
    if trace_on() {
        eprintln!(
            "mrdmd trace: refit in the deflated fit's own subspace ({} columns, rank {r}): angle at the rank cut {angle:.1e} (limit {CUT_ANGLE_LIMIT:.0e})",
            data.len
        );
    }
    if !(angle <= CUT_ANGLE_LIMIT) {
        return None;
    }
    let refit = solve_in_own_subspace(ops, corr, data, options, fit).ok()??;
    // the deflated fit resolved the slow-mode boundary (`gram_slow_error`
    // found no eigenvalue within its error of it), so its slow-mode count
    // stands; its slow modes' values are what the refit corrects
    let (n_fit, n_refit) = (
        slow_indices(&fit.eigenvalues, options.max_cycles, data.len).len(),
        slow_indices(&refit.eigenvalues, options.max_cycles, data.len).len(),
    );
    if n_fit != n_refit {
        if trace_on() {
            eprintln!(
                "mrdmd trace: refit: {n_refit} slow modes against the deflated fit's {n_fit}"
            );
        }
        return None;
    }
    if trace_on() {
        // how far the deflated fit was off (shown, not a condition)
        slow_fits_agree(ops, corr, data, options, fit, &refit, "the deflated fit's");
    }
    Some(refit)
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
            "mrdmd trace: refit ({} columns, rank {}): slow reconstructions differ from {what} by {measured:.1e} (tolerance {bound:.1e})",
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

pub(super) fn l2_norm(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn l2_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hankel_engine::fit::retained_rank;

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
}
