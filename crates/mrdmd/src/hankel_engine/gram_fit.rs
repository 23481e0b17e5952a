//! Steps 1–3 of a bin's DMD from its Gram (module docs, "SVD from the
//! Gram"): `XᵀX = V Σ² Vᵀ` with every eigenvalue for the rank rule
//! ([`symeig`]; in the fast mode the top eigenpairs by block
//! Krylov iteration on `v ↦ XᵀX v`, [`fast_top`]),
//! `Ã = Σ⁻¹ Vᵀ (XᵀȲ) V Σ⁻¹` ([`atilde_by_shift`] for projected modes), its
//! eigen-decomposition (beside it the next levels' first bins,
//! [`speculation`](super::speculation)) and the amplitudes
//! ([`amplitudes`](super::amplitudes)): [`solve_by_gram`].
//!
//! What it may touch: the bin's [`BinData`] and its Gram, read only. Whether
//! the answer is accepted is decided by [`acceptance`](super::acceptance):
//! the rank here, in the eigensolver's callback; the slow modes by the
//! caller ([`fit`](super::fit)). The code was moved here unchanged from
//! `mod.rs` (issue 26).

use std::sync::atomic::Ordering;

use faer::Mat;

use super::acceptance::{gram_eigenvalue_error, rank_is_resolved};
use super::amplitudes::amplitudes;
use super::fit::{basis_column, retained_rank, slow_indices, unit_column, Solved};
use super::gram::{BinData, Correction};
use super::ops::HankelOps;
use super::speculation::Beside;
use super::trace::Trace;
use super::{krylov, symeig, HankelMode, FAST_MAX_RANK, FAST_MIN_COLUMNS};
use crate::dmd::{eigen_unit_real_form, eigen_unit_real_form_on};
use crate::error::Result;
use crate::mrdmd::MrdmdOptions;
use crate::{ModeKind, Rank};

/// Relative eigen-residual `‖Gv − θv‖ ≤ tol·θ` accepted by the fast mode.
const FAST_TOL: f64 = 1e-9;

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

/// Columns of `V Σ⁻¹` per block of the projections `(V Σ⁻¹)ᵀ G (V Σ⁻¹)`
/// of [`solve_by_gram`] (bounds the `N × b` FFT coefficients: 0.5 GB less
/// than all `r` columns at once at paper scale).
const PROJECTION_BLOCK: usize = 512;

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

/// What the rank rule and the split decide on a Gram's eigenvalues
/// ([`solve_by_gram`]): how many eigenvectors to compute, the rule's rank,
/// `λ_{r+1}`, the Gram's error `δ`, whether the rank is resolved, and the
/// leading directions to deflate where it is not.
#[derive(Clone, Copy, Default)]
struct Decision {
    wanted: usize,
    chosen: usize,
    next: f64,
    delta: Option<f64>,
    resolved: bool,
    deflate: Option<usize>,
}

/// Steps 1–3 from the bin's Gram, or `Ok(None)` when the Gram's eigenvalues
/// do not resolve the rank ([`rank_is_resolved`]): then the caller takes
/// [`solve_explicit`]. The slow modes are checked by the caller
/// ([`gram_slow_error`]).
///
/// [`gram_slow_error`]: super::acceptance::gram_slow_error
/// [`solve_explicit`]: super::explicit::solve_explicit
pub(super) fn solve_by_gram(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    (level, index): (usize, usize),
    (mode, beside): (HankelMode, Beside<'_>),
    trace: &Trace,
    force_deflate: Option<&Solved>,
) -> Result<Option<Solved>> {
    // a Gram fit refitted from the deflated Gram: its Gram's spectrum and
    // top eigenvectors, of which the deflation takes the leading ones
    let reuse = force_deflate.and_then(|p| Some((p.gram_spectrum.as_ref()?, &p.v)));
    let force_deflate = force_deflate.is_some();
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
    let mut deflation: Option<super::refine::Deflation> = None;
    // a plain Gram fit's spectrum, for a refit from the deflated Gram
    let mut spectrum: Option<Vec<f64>> = None;
    let (r, sigma, v) = match fast {
        Some(t) => t,
        None => {
            let removed = data.removed_energy() + data.cancellation_scale(ops, corr);
            // the rank rule and the split on the Gram's eigenvalues
            let decide = |vals: &[f64]| -> Decision {
                if beside.cancelled() {
                    return Decision::default();
                }
                let vals = &vals[..n_sigma];
                let sigma: Vec<f64> = vals.iter().map(|&l| l.max(0.0).sqrt()).collect();
                let chosen = retained_rank(&rank_rule, &sigma, rows, nx);
                let next = vals.get(chosen).map_or(0.0, |l| l.max(0.0));
                let delta = gram_eigenvalue_error(vals[0], removed, nx);
                // `force_deflate`: a Gram fit whose slow modes the Gram does
                // not resolve, refitted from the deflated Gram (`fit_bin`)
                let resolved =
                    !force_deflate && rank_is_resolved(&rank_rule, vals, rows, nx, delta, chosen);
                let mut deflate = None;
                if !resolved {
                    if n_sigma == nx {
                        let t_max =
                            super::refine::max_squared_threshold(&rank_rule, vals, delta, rows, nx);
                        deflate = super::refine::split(vals, delta, t_max);
                    }
                    // a fit beside another that needs the deflated Gram (a
                    // second L × L eigen-decomposition, on one core beside
                    // the other fit) is abandoned to the level loop, which
                    // makes it on both cores; the chain's fits before it
                    // stand
                    if deflate.is_some() && beside.abandon() {
                        deflate = None;
                    }
                }
                Decision {
                    wanted: if resolved {
                        chosen
                    } else {
                        deflate.unwrap_or(0)
                    },
                    chosen,
                    next,
                    delta: Some(delta),
                    resolved,
                    deflate,
                }
            };
            // the previous fit's spectrum and vectors where they hold the
            // leading directions to deflate (the same Gram: the same
            // eigenvalues, so the same split), else the Gram again
            let reused = reuse.and_then(|(spectrum, pv)| {
                let d = decide(spectrum);
                (!d.resolved && d.deflate.is_some() && d.wanted <= pv.ncols())
                    .then(|| (d, spectrum.clone(), pv.subcols(0, d.wanted).to_owned()))
            });
            let (decision, vals, v) = match reused {
                Some(t) => {
                    trace.mark("the Gram fit's spectrum and leading eigenvectors");
                    t
                }
                None => {
                    let g = data.gram(ops);
                    trace.mark("Gram");
                    let mut made = Decision::default();
                    let (vals, v) = symeig::top_eigen(g, nx, |vals| {
                        made = decide(vals);
                        made.wanted
                    })?;
                    (made, vals, v)
                }
            };
            let Decision {
                chosen,
                next,
                delta,
                resolved,
                deflate,
                ..
            } = decision;
            next_eigenvalue = next;
            resolution = delta;
            if resolved {
                spectrum = Some(vals.clone());
            }
            if !resolved {
                let (Some(_), Some(delta)) = (deflate, resolution) else {
                    return Ok(None);
                };
                trace.mark("Gram, its leading eigenvectors");
                match super::refine::refine_rank(
                    ops,
                    corr,
                    data,
                    &rank_rule,
                    &vals[..n_sigma],
                    delta,
                    v,
                    (rows, (level, index)),
                )? {
                    None => return Ok(None),
                    Some((r, sigma, v, next, model)) => {
                        next_eigenvalue = next;
                        deflation = Some(model);
                        trace.mark("deflated Gram, its eigen-decomposition");
                        (r, sigma, v)
                    }
                }
            } else {
                let sigma: Vec<f64> = vals[..chosen].iter().map(|&l| l.max(0.0).sqrt()).collect();
                (chosen, sigma, v)
            }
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
    // the deflated Gram's directions are not eigenvectors of the Gram: its
    // products go through the FFTs (`refine`), never through `G`
    let use_operator = (mode == HankelMode::Fast && nx > FAST_MIN_COLUMNS) || deflation.is_some();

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
    // `(V Σ⁻¹)ᵀ G_ab (V Σ⁻¹)` a block of columns at a time: the FFT
    // products' coefficients, results and embedding are `N × b` each, not
    // `N × r` (at paper scale 0.6 GB less at the peak of a deflated fit)
    let projected = |a: usize, b: usize| -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(r, r);
        for j0 in (0..r).step_by(PROJECTION_BLOCK) {
            let cols = PROJECTION_BLOCK.min(r - j0);
            let block = vs.as_ref().subcols(j0, cols).to_owned();
            let g_block = apply(a, b, &block);
            out.as_mut()
                .subcols_mut(j0, cols)
                .copy_from(vs.transpose() * &g_block);
        }
        out
    };
    let atilde: Mat<f64> = if use_operator || exact_modes {
        projected(0, 1)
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
    let sb = exact_modes.then(|| projected(1, 1));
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
                            next.chain.cancel.store(true, Ordering::Relaxed);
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
        deflation,
        gram_spectrum: spectrum,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hankel_engine::test_signals::rnd;

    /// `Ã` by the shift identity equals `Σ⁻¹ Vᵀ XᵀȲ V Σ⁻¹` formed from the
    /// snapshots, for well and badly conditioned spectra (sinusoids plus
    /// noise of 10⁻¹ … 10⁻⁵), every retained rank up to 40.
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
}
