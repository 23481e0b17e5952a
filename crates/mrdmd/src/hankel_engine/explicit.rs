//! The fits with SVD accuracy, from a bin's explicit data `D = H M_b`
//! (module docs, "Accuracy" and "Two shapes"): the Householder QR of the
//! data and the SVD of its factor ([`solve_explicit`]), the row side's QR
//! of `Xᵀ` for a bin with few rows ([`solve_wide`],
//! [`sides`](super::sides)), and the Rayleigh–Ritz refit in a subspace of
//! the Gram's eigenvectors ([`solve_in_subspace`]); steps 2–3 in the
//! factor's coordinates ([`dmd_in_factor`]), the modes kept in row space
//! ([`RowSpace`]).
//!
//! What it may touch: the bin's data, formed here from the signal and the
//! corrections' row-space images (read only) and consumed by the QR;
//! nothing of the Gram. Whether a Gram fit is refitted here is decided by
//! [`acceptance`](super::acceptance). The code was moved here unchanged from
//! `mod.rs` (issue 26).

use faer::{c64, Mat, MatRef};

use super::amplitudes::amplitudes;
use super::fit::{retained_rank, unit_column, Solved};
use super::gram::{BinData, Correction};
use super::ops::HankelOps;
use super::trace::Trace;
use crate::dmd::eigen_unit_real_form;
use crate::error::{Error, Result};
use crate::mrdmd::MrdmdOptions;
use crate::ModeKind;

/// The orthogonal factor `Q` (`m × m`) of a Householder QR, kept as its
/// reflectors (faer's blocked basis and coefficients).
pub(super) struct HouseholderQ {
    basis: Mat<f64>,
    coeff: Mat<f64>,
}

impl HouseholderQ {
    /// `Q [A; 0]` for `A` with at most `min(m, L)` rows (`m × A.ncols()`).
    pub(super) fn apply(&self, a: MatRef<'_, f64>) -> Mat<f64> {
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
pub(super) struct RowSpace {
    pub(super) q: Option<HouseholderQ>,
    pub(super) basis: Mat<f64>,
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
///
/// [`sides`]: super::sides
pub(super) fn solve_explicit(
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
///
/// [`sides`]: super::sides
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
pub(super) type InFactor = (Vec<c64>, Mat<c64>, Vec<c64>, Mat<f64>);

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
pub(super) fn solve_in_subspace(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hankel_engine::test_signals::rnd;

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
}
