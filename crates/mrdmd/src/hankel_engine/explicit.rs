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

impl RowSpace {
    /// The modes' basis times `a` (`r × c`), in row space (`(d+1) × c`).
    pub(super) fn times(&self, a: &Mat<f64>) -> Mat<f64> {
        let b: Mat<f64> = &self.basis * a;
        match &self.q {
            Some(q) => q.apply(b.as_ref()),
            None => b,
        }
    }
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
    let (sb, basis) = match modes {
        ModeKind::Projected => (None, u),
        ModeKind::Exact => (Some(yv.transpose() * &yv), yv.as_ref()),
    };
    let bx: Vec<f64> = (0..r).map(|k| basis.col(k).transpose() * x0).collect();
    let (eigenvalues, w, amps) = dmd_of(atilde, sb.as_ref(), &bx, rows)?;
    let basis = basis.to_owned();
    Ok((eigenvalues, w, amps, basis))
}

/// Step 3 from `Ã`, `Bᵀx₀` and (exact modes) `BᵀB`: the eigenvalues, the
/// unit eigenvectors `W` and the amplitudes.
fn dmd_of(
    atilde: Mat<f64>,
    sb: Option<&Mat<f64>>,
    bx: &[f64],
    rows: usize,
) -> Result<(Vec<c64>, Mat<c64>, Vec<c64>)> {
    let (eigenvalues, w, rf) = eigen_unit_real_form(atilde.as_ref())?;
    let amps = amplitudes(sb, bx, (&w, Some(&rf)), rows)?;
    Ok((eigenvalues, w, amps))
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
///
/// The same triplets come cheaper by the Cholesky QR of `X V Σ⁻¹`
/// ([`solve_in_own_subspace`]'s algorithm: `3 (d+1) k²` flops, no
/// `(d+1) × (2k+1)` matrix and reflectors) where that is well
/// conditioned: given the scales `scale` (`‖X v_j‖`, `k` of them) it is
/// tried first, and the Householder QR of `Z` above is taken where the
/// Cholesky factor is refused (`‖U₀ᵀU₀ − I‖_F > 0.5`, or not positive
/// definite) or no scales are given (`scale` empty). The caller gives
/// them for the Gram fit's own `r` directions, whose singular values the
/// refit's cut-angle condition (`δ/(σ_r² − λ_{r+1}) ≤ 10⁻²`, so
/// `σ_r² ≥ 100 δ`) fixes to better than 1 %, and not for a wider
/// subspace, whose directions beyond the cut can lie below the Gram's
/// error. Either way the result is the Rayleigh–Ritz refit in
/// `span V`; the Cholesky one keeps no row-space factor (its modes' images
/// are FFT products, as a Gram fit's are).
pub(super) fn solve_in_subspace(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    (basis, scale): (&Mat<f64>, &[f64]),
    r: usize,
) -> Result<Solved> {
    let rows = ops.d + 1;
    let nx = data.len - 1;
    let k = basis.ncols();
    debug_assert!(r <= k);
    if scale.len() == k {
        if let Some(fit) = solve_in_own_subspace_by(
            ops,
            corr,
            data,
            options,
            (basis, scale, r),
            (OWN_SUBSPACE_BLOCK, OWN_SUBSPACE_STORED_BYTES),
        )? {
            return Ok(fit);
        }
        if super::trace::trace_on() {
            eprintln!("mrdmd trace: refit in the Gram's subspace: the Cholesky QR is refused; Householder QR of [X V, Ȳ V, x₀]");
        }
    }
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

/// Columns of the FFT products taken at once by [`solve_in_own_subspace`]
/// (as `gram_fit`'s projections: the products' coefficients and results of
/// a block, not of all `r` columns).
const OWN_SUBSPACE_BLOCK: usize = 512;

/// Largest `U₀` (`8 (d+1) r` bytes) that [`solve_in_own_subspace`] keeps
/// whole; a larger one is recomputed block by block (at paper scale, rank
/// 3000: 0.77 GB not held, for about 15 s more of FFT products on two
/// cores).
const OWN_SUBSPACE_STORED_BYTES: f64 = 256e6;

/// Largest `‖U₀ᵀU₀ − I‖_F` (`U₀ = X V Σ⁻¹`) at which
/// [`solve_in_own_subspace`] factors `U₀` by its Cholesky factor: the
/// loss of orthogonality of Cholesky QR grows as `ε κ(U₀)²`, and below
/// this `κ(U₀)² ≤ 1.5/0.5 = 3`.
const OWN_BASIS_DEPARTURE_LIMIT: f64 = 0.5;

/// The Rayleigh–Ritz refit of a fit in its own subspace `span V` (the
/// deflated Gram's fits: `V = [V_S, W]`, module `refine`), with SVD
/// accuracy inside it and no Householder QR. `V Σ⁻¹` is nearly a set of
/// right singular vectors scaled to unit images, so `U₀ = X V Σ⁻¹`
/// (FFT products, `(d+1) × r`) has nearly orthonormal columns: its Gram
/// `M = U₀ᵀU₀ = L Lᵀ` (Cholesky) is well conditioned, `Q = U₀ L⁻ᵀ` is an
/// orthonormal basis of `span X V` to rounding (Cholesky QR, whose loss of
/// orthogonality is `O(ε κ(U₀)²)`), and `X V = Q K` with
/// `K = Lᵀ Σ` (`r × r`, upper triangular). With the SVD `K = P S Gᵀ` the
/// singular triplets of `X` restricted to the subspace are
/// `X (V G) = (Q P) S`: `V' = V G`, `Σ' = S`, `U' = U₀ L⁻ᵀ P`. Then
/// `Ã = U'ᵀ Ȳ V' S⁻¹ = Pᵀ L⁻¹ (U₀ᵀ Ȳ V) G S⁻¹` and `U'ᵀx₀ = Pᵀ L⁻¹ U₀ᵀ x₀`
/// (projected modes), or `B = Ȳ V' S⁻¹` with `BᵀB` and `Bᵀx₀` from
/// `(ȲV)ᵀ(ȲV)` and `(ȲV)ᵀx₀` (exact modes). Flops: `3 (d+1) r²` for `M`
/// and `U₀ᵀȲV`, and the `r × r` SVD, against [`solve_in_subspace`]'s
/// `8 (d+1) r²` QR and [`solve_explicit`]'s `2 (d+1) L²` QR and `L × L`
/// SVD; memory: `U₀` (`8 (d+1) r` bytes) where it is at most
/// [`OWN_SUBSPACE_STORED_BYTES`], else two of its 512-column blocks,
/// recomputed for every block of `ȲV` (`ȲV` whole with exact modes),
/// against the explicit data's `8 (d+1) L` and their reflectors. The modes' images in row space are FFT products, as a Gram
/// or deflated fit's are (`row_space` is `None`): `U₀`'s columns carry
/// the same rounding, `ζ/σ_l` each, so keeping it would not make them more
/// accurate.
///
/// `None` when `U₀` is too far from orthonormal
/// ([`OWN_BASIS_DEPARTURE_LIMIT`]) or `M` is not positive definite: then
/// the fit's basis is not what this refit assumes, and the caller takes
/// the explicit data. Whether the refit is accepted is the caller's
/// ([`acceptance`](super::acceptance)).
pub(super) fn solve_in_own_subspace(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    fit: &Solved,
) -> Result<Option<Solved>> {
    let r = fit.sigma.len();
    solve_in_own_subspace_by(
        ops,
        corr,
        data,
        options,
        (&fit.v, &fit.sigma, r),
        (OWN_SUBSPACE_BLOCK, OWN_SUBSPACE_STORED_BYTES),
    )
}

/// [`solve_in_own_subspace`] for a basis `v` (`nx × k`, orthonormal
/// columns) with the scales `sigma` (`k` estimates of `‖X v_j‖`, so that
/// `U₀ = X v Σ⁻¹` has nearly unit columns) keeping the top `keep ≤ k`
/// triplets of `X` restricted to `span v`; the block size and the largest
/// `U₀` it keeps whole as parameters (the tests take both ways).
fn solve_in_own_subspace_by(
    ops: &HankelOps,
    corr: &[Correction],
    data: &BinData,
    options: &MrdmdOptions,
    (basis, sigma, keep): (&Mat<f64>, &[f64], usize),
    (block, stored_bytes): (usize, f64),
) -> Result<Option<Solved>> {
    let rows = ops.d + 1;
    let nx = data.len - 1;
    let r = sigma.len();
    if r == 0
        || keep == 0
        || keep > r
        || basis.nrows() != nx
        || basis.ncols() != r
        || sigma.iter().any(|&x| !(x > 0.0 && x.is_finite()))
    {
        return Ok(None);
    }
    // U₀ = X V Σ⁻¹ and ȲV by blocks of columns: M = U₀ᵀU₀, U₀ᵀx₀ and
    // N = U₀ᵀȲV block by block. Where all of U₀ is larger than
    // `stored_bytes`, its blocks are recomputed for every
    // block of ȲV instead of kept (`nb²` FFT products instead of `nb`,
    // two blocks alive instead of `U₀`)
    let blocks: Vec<(usize, usize)> = (0..r)
        .step_by(block)
        .map(|j0| (j0, block.min(r - j0)))
        .collect();
    let u_block = |(j0, cols): (usize, usize)| -> Mat<f64> {
        let vs = Mat::from_fn(nx, cols, |i, k| basis[(i, j0 + k)] / sigma[j0 + k]);
        data.data_times(ops, corr, 0, &vs)
    };
    let stored: Option<Vec<Mat<f64>>> = (8.0 * rows as f64 * r as f64 <= stored_bytes)
        .then(|| blocks.iter().map(|&b| u_block(b)).collect());
    let x0_owned = data.data_times(ops, corr, 0, &unit_column(nx, 0));
    let x0 = x0_owned.col(0);
    let keep_yv = options.dmd.modes == ModeKind::Exact;
    let mut yv_all = if keep_yv {
        Mat::<f64>::zeros(rows, r)
    } else {
        Mat::<f64>::zeros(0, 0)
    };
    let mut m = Mat::<f64>::zeros(r, r);
    let mut n = Mat::<f64>::zeros(r, r);
    let mut c = Mat::<f64>::zeros(r, 1);
    for (bi, &(i0, ci)) in blocks.iter().enumerate() {
        let ui = match &stored {
            Some(all) => all[bi].clone(),
            None => u_block((i0, ci)),
        };
        let vb = basis.as_ref().subcols(i0, ci).to_owned();
        let yi = data.data_times(ops, corr, 1, &vb);
        c.as_mut()
            .subrows_mut(i0, ci)
            .copy_from(ui.transpose() * x0.as_mat());
        for (bj, &(j0, cj)) in blocks.iter().enumerate() {
            let computed;
            let uj = if bj == bi {
                &ui
            } else if let Some(all) = &stored {
                &all[bj]
            } else {
                computed = u_block((j0, cj));
                &computed
            };
            n.as_mut()
                .submatrix_mut(j0, i0, cj, ci)
                .copy_from(uj.transpose() * &yi);
            if bj <= bi {
                let mji: Mat<f64> = uj.transpose() * &ui;
                m.as_mut()
                    .submatrix_mut(i0, j0, ci, cj)
                    .copy_from(mji.transpose());
                m.as_mut().submatrix_mut(j0, i0, cj, ci).copy_from(&mji);
            }
        }
        if keep_yv {
            yv_all.as_mut().subcols_mut(i0, ci).copy_from(&yi);
        }
    }
    drop(stored);
    let departure = (&m - Mat::<f64>::identity(r, r)).norm_l2();
    if !(departure <= OWN_BASIS_DEPARTURE_LIMIT) {
        if super::trace::trace_on() {
            eprintln!(
                "mrdmd trace: refit in the fit's own subspace: |U0'U0 - I| {departure:.1e} above {OWN_BASIS_DEPARTURE_LIMIT}"
            );
        }
        return Ok(None);
    }
    let Ok(llt) = m.llt(faer::Side::Lower) else {
        return Ok(None);
    };
    let l = llt.L().to_owned();
    // K = Lᵀ Σ
    let k = Mat::from_fn(r, r, |i, j| if i <= j { l[(j, i)] * sigma[j] } else { 0.0 });
    let svd = k.thin_svd().map_err(|_| Error::NoConvergence("the SVD"))?;
    let s: Vec<f64> = svd.S().column_vector().iter().take(keep).copied().collect();
    if s.len() < keep || s.iter().any(|&x| !(x > 0.0)) {
        return Ok(None);
    }
    // the top `keep` triplets (faer's singular values are non-increasing)
    let p = svd.U().subcols(0, keep).to_owned();
    let g = svd.V().subcols(0, keep).to_owned();
    let v: Mat<f64> = basis * &g;
    // L⁻¹ A for a matrix A (r × c)
    let l_solve = |a: Mat<f64>| -> Mat<f64> {
        let mut a = a;
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            l.as_ref(),
            a.as_mut(),
            faer::get_global_parallelism(),
        );
        a
    };
    // U'ᵀx₀ = Pᵀ L⁻¹ U₀ᵀ x₀
    let bx_projected: Vec<f64> = (p.transpose() * l_solve(c))
        .col(0)
        .iter()
        .copied()
        .collect();
    // Ã = Pᵀ L⁻¹ N G S⁻¹
    let mut atilde: Mat<f64> = p.transpose() * l_solve(n) * &g;
    for (c, &sc) in s.iter().enumerate() {
        for i in 0..keep {
            atilde[(i, c)] /= sc;
        }
    }
    let (sb, bx) = match options.dmd.modes {
        ModeKind::Projected => (None, bx_projected),
        ModeKind::Exact => {
            // B = Ȳ V G S⁻¹ = (ȲV) T
            let t = Mat::from_fn(r, keep, |i, c| g[(i, c)] / s[c]);
            let gy: Mat<f64> = yv_all.transpose() * &yv_all;
            let sb: Mat<f64> = t.transpose() * &gy * &t;
            let c: Mat<f64> = yv_all.transpose() * x0.as_mat();
            let bx: Mat<f64> = t.transpose() * &c;
            (Some(sb), bx.col(0).iter().copied().collect::<Vec<f64>>())
        }
    };
    // only Ã, Bᵀx₀ (BᵀB) and V' are needed for the eigen-decomposition,
    // the peak of the refit (`84 r²` bytes, docs/engine.md "Memory")
    drop((m, llt, l, k, svd, p, g, yv_all, x0_owned));
    let (eigenvalues, w, amps) = dmd_of(atilde, sb.as_ref(), &bx, rows)?;
    Ok(Some(Solved {
        v,
        sigma: s,
        eigenvalues,
        w,
        amps,
        gram_error: None,
        next_eigenvalue: 0.0,
        row_space: None,
        deflation: None,
        gram_spectrum: None,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hankel_engine::test_signals::{rnd, tones_on_offset};
    use crate::Rank;

    /// The reconstruction `X V Σ⁻¹ Re(W Λ^j b)` of bin column `j` from
    /// every mode of a fit (`(d+1)` values).
    fn reconstruction(ops: &HankelOps, data: &BinData, fit: &Solved, j: usize) -> Vec<f64> {
        let r = fit.sigma.len();
        let coef: Vec<c64> = (0..r)
            .map(|t| {
                (0..r)
                    .map(|k| {
                        fit.w[(t, k)] * crate::dmd::eig_pow(fit.eigenvalues[k], j) * fit.amps[k]
                    })
                    .sum()
            })
            .collect();
        let a = Mat::from_fn(data.len - 1, 1, |i, _| {
            (0..r)
                .map(|t| fit.v[(i, t)] / fit.sigma[t] * coef[t].re)
                .sum()
        });
        data.data_times(ops, &[], 0, &a)
            .col(0)
            .iter()
            .copied()
            .collect()
    }

    /// `got` has `want`'s singular values (to `10⁻¹²` relative), its
    /// eigenvalues (to `10⁻¹⁰`) and its reconstructions of bin columns 0
    /// and `L − 2` (to `10⁻¹⁰` of the first).
    fn assert_same_fit(ops: &HankelOps, data: &BinData, want: &Solved, got: &Solved, what: &str) {
        for (a, b) in got.sigma.iter().zip(&want.sigma) {
            assert!((a - b).abs() <= 1e-12 * b, "{what}: σ {a} vs {b}");
        }
        for l in &want.eigenvalues {
            let near = got
                .eigenvalues
                .iter()
                .map(|m| (m - l).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(near < 1e-10, "{what}: eigenvalue {l} missed by {near:e}");
        }
        let x0 = reconstruction(ops, data, want, 0);
        let scale = x0.iter().map(|v| v * v).sum::<f64>().sqrt();
        for j in [0, data.len - 2] {
            let (e, f) = (
                reconstruction(ops, data, want, j),
                reconstruction(ops, data, got, j),
            );
            let diff = e
                .iter()
                .zip(&f)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(diff < 1e-10 * scale, "{what}: column {j}: {diff:e}");
        }
    }

    /// The refit in a fit's own subspace ([`solve_in_own_subspace`]) of a
    /// basis that spans the data's top-`r` right singular subspace but is
    /// mixed inside it (a rotation of `10⁻³`) with singular values off by
    /// up to `10⁻⁴` relative — what a deflated fit's error model bounds —
    /// gives the explicit fit's singular values (to `10⁻¹²` relative),
    /// eigenvalues and reconstructions (to `10⁻¹⁰` of the data: rounding
    /// of `O(ε κ)` with `κ = σ₁/σ_r ≤ 10³` here), for both mode kinds; a
    /// basis far from orthonormal images is refused.
    /// Three tones on an offset with noise `10⁻³` (420 samples, delay 150),
    /// the explicit fit of its level-0 bin at a fixed rank, and a rotation
    /// close to `I` (the orthonormal factor of `I + 10⁻³ A`) of that rank:
    /// a basis mixed inside the data's top right singular subspace.
    fn signal_fit_and_rotation(
        noise_seed: u64,
        rank: usize,
        modes: ModeKind,
        rotation_seed: u64,
    ) -> (
        HankelOps,
        BinData,
        MrdmdOptions,
        Solved,
        Mat<f64>,
        impl FnMut() -> f64,
    ) {
        let (n, d) = (420, 150);
        let mut noise = rnd(noise_seed);
        let y: Vec<f64> = tones_on_offset(n, 0.4)
            .iter()
            .enumerate()
            .map(|(i, v)| v + 0.3 * (0.71 * i as f64).sin() + 1e-3 * noise())
            .collect();
        let ops = HankelOps::new(&y, d);
        let len = n - d;
        let data = BinData::new(&[], 0, len);
        let mut options = MrdmdOptions::default();
        options.dmd.rank = Rank::Fixed(rank);
        options.dmd.modes = modes;
        let trace = Trace::start(0, 0, len);
        let exact = solve_explicit(&ops, &[], &data, &options, &trace).unwrap();
        assert_eq!(exact.sigma.len(), rank);
        let mut g = rnd(rotation_seed);
        let a = Mat::from_fn(rank, rank, |i, j| if i == j { 1.0 } else { 1e-3 * g() });
        let rot = a.qr().compute_Q().to_owned();
        let rot = Mat::from_fn(rank, rank, |i, j| rot[(i, j)] * rot[(j, j)].signum());
        (ops, data, options, exact, rot, g)
    }

    #[test]
    fn refit_in_own_subspace_matches_the_explicit_fit() {
        for modes in [ModeKind::Projected, ModeKind::Exact] {
            let (ops, data, options, exact, rot, mut g) = signal_fit_and_rotation(21, 9, modes, 5);
            let mixed = Solved {
                v: &exact.v * &rot,
                sigma: exact.sigma.iter().map(|s| s * (1.0 + 1e-4 * g())).collect(),
                eigenvalues: Vec::new(),
                w: Mat::zeros(0, 0),
                amps: Vec::new(),
                gram_error: Some(0.0),
                next_eigenvalue: 0.0,
                row_space: None,
                deflation: None,
                gram_spectrum: None,
            };
            let refit = solve_in_own_subspace(&ops, &[], &data, &options, &mixed)
                .unwrap()
                .expect("a nearly orthonormal basis is refitted");
            assert_same_fit(&ops, &data, &exact, &refit, &format!("{modes:?}"));
            // the modes' images are FFT products (no row-space factor)
            assert!(refit.row_space.is_none());
            // U₀ recomputed by blocks of 4 columns gives the same refit
            let by_blocks = solve_in_own_subspace_by(
                &ops,
                &[],
                &data,
                &options,
                (&mixed.v, &mixed.sigma, mixed.sigma.len()),
                (4, 0.0),
            )
            .unwrap()
            .unwrap();
            for (a, b) in by_blocks.sigma.iter().zip(&refit.sigma) {
                assert!((a - b).abs() <= 1e-13 * b, "{modes:?}: blocks σ {a} vs {b}");
            }
            for (a, b) in by_blocks.amps.iter().zip(&refit.amps) {
                assert!(
                    (a - b).norm() <= 1e-9 * b.norm().max(1e-3),
                    "{modes:?}: blocks b {a} vs {b}"
                );
            }
            // a basis whose images are far from orthonormal is refused
            let mut bad = mixed;
            bad.sigma[0] *= 3.0;
            assert!(solve_in_own_subspace(&ops, &[], &data, &options, &bad)
                .unwrap()
                .is_none());
        }
    }

    /// The refit in a subspace ([`solve_in_subspace`]) by the Cholesky QR of
    /// `X V Σ⁻¹` (scales given) gives the Householder QR's triplets,
    /// eigenvalues and reconstructions (scales not given), for a basis of
    /// `r` directions and for a wider one of `k > r` (the top `r` triplets
    /// kept), both mode kinds; and it keeps no row-space factor.
    #[test]
    fn refit_in_a_subspace_by_cholesky_matches_the_householder_qr() {
        let k = 14;
        for modes in [ModeKind::Projected, ModeKind::Exact] {
            // a basis of the top k directions mixed inside its span, with
            // scales off by up to 10⁻⁴ relative
            let (ops, data, options, exact, rot, mut g) = signal_fit_and_rotation(23, k, modes, 7);
            let basis: Mat<f64> = &exact.v * &rot;
            let scale: Vec<f64> = exact.sigma.iter().map(|s| s * (1.0 + 1e-4 * g())).collect();
            for (cols, r) in [(9, 9), (k, 9)] {
                let b = basis.subcols(0, cols).to_owned();
                let by_cholesky =
                    solve_in_subspace(&ops, &[], &data, &options, (&b, &scale[..cols]), r).unwrap();
                let by_householder =
                    solve_in_subspace(&ops, &[], &data, &options, (&b, &[]), r).unwrap();
                assert!(by_cholesky.row_space.is_none());
                assert!(by_householder.row_space.is_some());
                assert_eq!(by_cholesky.sigma.len(), r);
                let what = format!("{modes:?} {cols}");
                assert_same_fit(&ops, &data, &by_householder, &by_cholesky, &what);
            }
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
}
