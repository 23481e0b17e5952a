//! The amplitudes `b = lstsq(Φ, x₀)` of a bin's modes (module docs,
//! "Amplitudes"): numpy's minimum-norm least squares through the `r × r`
//! Gram of the mode basis ([`amplitudes`]), by an LU solve instead of the
//! SVD where a Cholesky certificate proves that numpy's cut-off would drop
//! no singular value ([`well_conditioned_solve`], [`cholesky_certifies`];
//! in real arithmetic for projected modes, [`real_form_solve`]).
//!
//! What it may touch: its arguments only (`r × r` matrices); it knows
//! nothing of bins or Grams. The code was moved here unchanged from
//! `mod.rs` (issue 26).

use faer::linalg::matmul::triangular::BlockStructure;
use faer::{c64, Mat, Side};

use super::trace::trace_on;
use crate::dmd::RealForm;
use crate::error::{Error, Result};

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
pub(super) fn amplitudes(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dmd::eigen_unit_real_form;
    use crate::hankel_engine::test_signals::rnd;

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
}
