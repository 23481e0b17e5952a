//! Dynamic mode decomposition (paper section 3.1, Algorithm 1).
//!
//! Given snapshots `y_0 … y_T` (columns), with `Y = [y_0 … y_{T−1}]` and
//! `Ȳ = [y_1 … y_T]`:
//!
//! 1. truncated SVD `Y ≈ U_r Σ_r V_r*` ([`Rank`] chooses `r`);
//! 2. `Ã = U_r* Ȳ V_r Σ_r⁻¹`;
//! 3. `Ã W = W Λ` (eigenvalues `λ_k`, eigenvectors of unit norm);
//! 4. modes `Φ = U_r W` ([`ModeKind::Projected`], PyDMD's default) or
//!    `Φ = Ȳ V_r Σ_r⁻¹ W` ([`ModeKind::Exact`]);
//! 5. amplitudes `b = argmin ‖Φ b − y_0‖₂` (minimum-norm least squares,
//!    numpy's `lstsq(…, rcond=None)`);
//! 6. reconstruction `ŷ_j = Σ_k b_k φ_k λ_k^j`, `j = 0 … T`.
//!
//! # Conventions
//! Snapshot index `j` is the time step, `t_j = j Δt`. Continuous-time
//! eigenvalues are `ω_k = ln λ_k / Δt` (principal branch, rad per unit time);
//! [`Dmd::frequencies`] is `Im ω / 2π` (cycles per unit time) and
//! [`Dmd::growth_rates`] is `Re ω`. Eigenvalues are in the order of the
//! eigen-solver (not sorted), as in PyDMD with `sorted_eigs=False`.
//! A zero eigenvalue gives `ω = −∞` and contributes only at `j = 0`
//! (`0⁰ = 1`), never a NaN. Input data are real; internals are complex;
//! reconstructions of real data are returned as their real part.

use faer::{c64, Mat, MatRef};

use crate::error::{Error, Result};
use crate::rank::Rank;

/// Which DMD modes to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModeKind {
    /// `Φ = U_r W` (PyDMD `exact=False`, the default).
    #[default]
    Projected,
    /// `Φ = Ȳ V_r Σ_r⁻¹ W` (PyDMD `exact=True`).
    Exact,
}

/// Options of a single DMD.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DmdOptions {
    /// SVD rank rule.
    pub rank: Rank,
    /// Projected or exact modes.
    pub modes: ModeKind,
}

/// A fitted DMD of one window of snapshots.
#[derive(Debug, Clone)]
pub struct Dmd {
    singular_values: Vec<f64>,
    rank: usize,
    eigenvalues: Vec<c64>,
    modes: Mat<c64>,
    amplitudes: Vec<c64>,
    n_snapshots: usize,
}

/// Checks that every entry is finite.
pub(crate) fn check_finite(data: MatRef<'_, f64>) -> Result<()> {
    for j in 0..data.ncols() {
        for i in 0..data.nrows() {
            let v = data[(i, j)];
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    index: j * data.nrows() + i,
                    value: v,
                });
            }
        }
    }
    Ok(())
}

/// `λ^j` by the polar form `|λ|^j e^{i j arg λ}`; `0⁰ = 1`.
#[inline]
pub fn eig_pow(lambda: c64, j: usize) -> c64 {
    if j == 0 {
        return c64::new(1.0, 0.0);
    }
    let r = lambda.norm();
    if r == 0.0 {
        return c64::new(0.0, 0.0);
    }
    let mag = r.powf(j as f64);
    let (s, c) = (lambda.arg() * j as f64).sin_cos();
    c64::new(mag * c, mag * s)
}

/// Principal complex logarithm; `ln 0 = −∞ + 0i`.
#[inline]
pub fn eig_ln(lambda: c64) -> c64 {
    c64::new(lambda.norm().ln(), lambda.arg())
}

impl Dmd {
    /// Fits a DMD to the columns of `snapshots` (at least two).
    ///
    /// Returns an error for fewer than two snapshots, an empty matrix or
    /// non-finite data. Singular values that are exactly zero are never
    /// retained (PyDMD would divide by them); a window of zero data therefore
    /// gives a DMD without modes.
    pub fn fit(snapshots: MatRef<'_, f64>, options: &DmdOptions) -> Result<Dmd> {
        options.rank.validate()?;
        let (m, n) = snapshots.shape();
        if m == 0 || n == 0 {
            return Err(Error::Empty);
        }
        if n < 2 {
            return Err(Error::TooFewSnapshots {
                what: "DMD".into(),
                snapshots: n,
                needed: 2,
            });
        }
        check_finite(snapshots)?;
        Self::fit_unchecked(snapshots, options)
    }

    pub(crate) fn fit_unchecked(snapshots: MatRef<'_, f64>, options: &DmdOptions) -> Result<Dmd> {
        let (m, n) = snapshots.shape();
        let x = snapshots.subcols(0, n - 1);
        let y = snapshots.subcols(1, n - 1);
        let svd = x.thin_svd().map_err(|_| Error::NoConvergence("the SVD"))?;
        let sigma: Vec<f64> = svd.S().column_vector().iter().copied().collect();
        let mut r = options.rank.select(&sigma, m, n - 1);
        while r > 0 && !(sigma[r - 1] > 0.0) {
            r -= 1;
        }
        if r == 0 {
            return Ok(Dmd {
                singular_values: sigma,
                rank: 0,
                eigenvalues: Vec::new(),
                modes: Mat::zeros(m, 0),
                amplitudes: Vec::new(),
                n_snapshots: n,
            });
        }
        let u = svd.U().subcols(0, r);
        let v = svd.V().subcols(0, r);
        let s = &sigma[..r];

        // Ã = U* Ȳ V Σ⁻¹  (r × r); Ȳ V Σ⁻¹ is kept for exact modes.
        let mut yvs: Mat<f64> = y * v;
        for k in 0..r {
            let inv = 1.0 / s[k];
            for i in 0..m {
                yvs[(i, k)] *= inv;
            }
        }
        let atilde: Mat<f64> = u.transpose() * &yvs;
        let (eigenvalues, w) = eigen_unit(atilde.as_ref())?;

        let basis = match options.modes {
            ModeKind::Projected => u.to_owned(),
            ModeKind::Exact => yvs,
        };
        let modes = real_times_complex(basis.as_ref(), w.as_ref());
        let x0: Vec<f64> = (0..m).map(|i| snapshots[(i, 0)]).collect();
        let amplitudes = lstsq_min_norm(modes.as_ref(), &x0)?;
        Ok(Dmd {
            singular_values: sigma,
            rank: r,
            eigenvalues,
            modes,
            amplitudes,
            n_snapshots: n,
        })
    }

    /// All singular values of `Y` (non-increasing), before truncation.
    pub fn singular_values(&self) -> &[f64] {
        &self.singular_values
    }
    /// The retained rank `r`.
    pub fn rank(&self) -> usize {
        self.rank
    }
    /// Number of snapshots the DMD was fitted to (`T + 1`).
    pub fn n_snapshots(&self) -> usize {
        self.n_snapshots
    }
    /// Discrete-time eigenvalues `λ_k`.
    pub fn eigenvalues(&self) -> &[c64] {
        &self.eigenvalues
    }
    /// DMD modes `Φ` (one column per eigenvalue).
    pub fn modes(&self) -> MatRef<'_, c64> {
        self.modes.as_ref()
    }
    /// Amplitudes `b` (least squares against the first snapshot).
    pub fn amplitudes(&self) -> &[c64] {
        &self.amplitudes
    }
    /// Continuous-time eigenvalues `ω_k = ln λ_k / Δt`.
    pub fn omega(&self, dt: f64) -> Vec<c64> {
        self.eigenvalues.iter().map(|&l| eig_ln(l) / dt).collect()
    }
    /// Oscillation frequencies `Im ω_k / 2π` (cycles per unit time).
    pub fn frequencies(&self, dt: f64) -> Vec<f64> {
        self.omega(dt)
            .iter()
            .map(|w| w.im / (2.0 * std::f64::consts::PI))
            .collect()
    }
    /// Growth rates `Re ω_k` (per unit time).
    pub fn growth_rates(&self, dt: f64) -> Vec<f64> {
        self.omega(dt).iter().map(|w| w.re).collect()
    }

    /// Real part of `Σ_{k ∈ selection} b_k φ_k λ_k^j` for `j = 0 … n_times−1`
    /// (an `m × n_times` matrix).
    pub fn reconstruct_selected(&self, selection: &[usize], n_times: usize) -> Mat<f64> {
        let m = self.modes.nrows();
        let k = selection.len();
        if k == 0 {
            return Mat::zeros(m, n_times);
        }
        let phi_re = Mat::from_fn(m, k, |i, c| self.modes[(i, selection[c])].re);
        let phi_im = Mat::from_fn(m, k, |i, c| self.modes[(i, selection[c])].im);
        let mut d_re = Mat::<f64>::zeros(k, n_times);
        let mut d_im = Mat::<f64>::zeros(k, n_times);
        for (c, &idx) in selection.iter().enumerate() {
            let (l, b) = (self.eigenvalues[idx], self.amplitudes[idx]);
            for j in 0..n_times {
                let z = b * eig_pow(l, j);
                d_re[(c, j)] = z.re;
                d_im[(c, j)] = z.im;
            }
        }
        let mut out: Mat<f64> = &phi_re * &d_re;
        out -= &phi_im * &d_im;
        out
    }

    /// Real part of the full reconstruction over the fitted window.
    pub fn reconstruct(&self) -> Mat<f64> {
        let all: Vec<usize> = (0..self.eigenvalues.len()).collect();
        self.reconstruct_selected(&all, self.n_snapshots)
    }

    /// Real part of `Σ_{k ∈ selection} b_k φ_k λ_k^j` for one time step `j`.
    pub fn reconstruct_column(&self, selection: &[usize], j: usize) -> Vec<f64> {
        let m = self.modes.nrows();
        let mut out = vec![0.0; m];
        for &idx in selection {
            let z = self.amplitudes[idx] * eig_pow(self.eigenvalues[idx], j);
            for (i, o) in out.iter_mut().enumerate() {
                let p = self.modes[(i, idx)];
                *o += p.re * z.re - p.im * z.im;
            }
        }
        out
    }
}

/// Matrices at least this large get faer's parallel eigensolver; smaller
/// ones run on one thread, which is faster there (project machine, random
/// matrices: `n = 186` 24 ms on one thread vs 39 ms on two, `n = 600`
/// 0.39 vs 0.43 s, `n = 1200` 2.34 vs 1.98 s).
const EIGEN_PARALLEL_MIN: usize = 1000;

/// faer's eigen-decomposition parameters with more shifts per QR sweep for
/// orders 2000–2999 (96 shifts, a 144-wide deflation window, where faer and
/// LAPACK's `iparmq` take 64 and 96). Measured on the `Ã` of the simulator's
/// paper-scale signals (two threads): `r = 2244` 11.0 → 10.4 s, `r = 2997`
/// 25.5 → 23.7 s; 160 or more shifts were slower again. Other orders keep
/// the `iparmq` table, repeated here because the matrix sizes the QR
/// algorithm asks about include its own deflation windows.
fn schur_tuning() -> faer::linalg::evd::EvdParams {
    extern "C" fn shifts(n: usize, _active: usize) -> usize {
        match n {
            0..30 => 2,
            30..60 => 4,
            60..150 => 12,
            150..590 => 32,
            2000..3000 => 96,
            590..3000 => 64,
            3000..6000 => 128,
            _ => 256,
        }
    }
    extern "C" fn window(n: usize, _active: usize) -> usize {
        match n {
            0..30 => 2,
            30..60 => 4,
            60..150 => 10,
            150..590 => (n as f64 / (n as f64).log2()) as usize,
            2000..3000 => 144,
            590..3000 => 96,
            3000..6000 => 192,
            _ => 384,
        }
    }
    let mut p = <faer::linalg::evd::EvdParams as faer::Auto<f64>>::auto();
    p.schur.recommended_shift_count = shifts;
    p.schur.recommended_deflation_window = window;
    p
}

/// Eigen-decomposition of a real square matrix with unit-norm eigenvectors
/// whose largest-magnitude entry is real and positive (LAPACK `geev`'s
/// normalisation, as numpy returns them up to sign). faer's real
/// decomposition, whose complex pairs `λ, λ̄` come as adjacent columns
/// `x, y` of real vectors (`x ± iy`, LAPACK `geev`'s layout).
pub(crate) fn eigen_unit(a: MatRef<'_, f64>) -> Result<(Vec<c64>, Mat<c64>)> {
    eigen_unit_real_form(a).map(|(vals, w, _)| (vals, w))
}

/// Recomputes the eigenvector columns of `u` (faer's real layout: a pair
/// `x ± iy` as adjacent columns `x`, `y`) that hold a non-finite entry, or
/// whose squared norm would underflow or overflow.
///
/// faer computes eigenvectors by back-substitution in the Schur form
/// without LAPACK's safeguards (`dtrevc`'s smallest pivot and rescaling).
/// For a defective eigenvalue, the growth `∏ 1/|t_jj − λ|` overflows. That
/// happens with a nilpotent shift, such as the DMD operator of an impulse:
/// faer's vectors of a 50 × 50 shift matrix hold 1350 non-finite entries
/// of 2500. Inverse iteration overflows there too (`μ⁻ⁿ` for a Jordan
/// block of order `n`). So such a column gets the right singular vector of
/// `A − λ I` for its smallest singular value: one SVD per distinct
/// eigenvalue, at most [`MAX_DEFECTIVE_EIGENVALUES`] of them. All vectors of
/// a defective eigenvalue then point along its one eigenvector, as
/// LAPACK's nearly do. Usable columns are left as they are, bit for
/// bit.
fn repair_overflowed_vectors(
    a: MatRef<'_, f64>,
    eigenvalue: impl Fn(usize) -> c64,
    mut u: faer::MatMut<'_, f64>,
) -> Result<()> {
    let r = a.nrows();
    // a usable column: its largest entry between 1e-150 and 1e150, so that
    // the squared norm neither underflows nor overflows (faer's vectors are
    // otherwise of unit norm; on a 50 × 50 shift, besides the non-finite
    // columns, it leaves finite ones growing to 3.6e167)
    let usable = |u: &faer::MatMut<'_, f64>, k: usize| {
        (0..r).all(|i| u[(i, k)].is_finite()) && {
            let big = (0..r).map(|i| u[(i, k)].abs()).fold(0.0f64, f64::max);
            big > 1e-150 && big < 1e150
        }
    };
    // (first column, whether it starts a pair), as eigen_unit reads them
    let mut bad = Vec::new();
    let mut k = 0;
    while k < r {
        let pair = eigenvalue(k).im != 0.0 && k + 1 < r;
        let width = if pair { 2 } else { 1 };
        if (k..k + width).any(|c| !usable(&u, c)) {
            bad.push((k, pair));
        }
        k += width;
    }
    if bad.is_empty() {
        return Ok(());
    }
    let mut vectors: Vec<(c64, Vec<c64>)> = Vec::new();
    for (k, pair) in bad {
        let lambda = eigenvalue(k);
        let at = match vectors.iter().position(|(l, _)| *l == lambda) {
            Some(at) => at,
            None => {
                if vectors.len() == MAX_DEFECTIVE_EIGENVALUES {
                    return Err(Error::NoConvergence(
                        "the eigenvectors of a DMD operator with many defective eigenvalues",
                    ));
                }
                let shifted = Mat::<c64>::from_fn(r, r, |i, j| {
                    let x = c64::new(a[(i, j)], 0.0);
                    if i == j {
                        x - lambda
                    } else {
                        x
                    }
                });
                let svd = shifted
                    .svd()
                    .map_err(|_| Error::NoConvergence("the SVD for a defective eigenvalue"))?;
                let v = svd.V();
                vectors.push((lambda, (0..r).map(|i| v[(i, r - 1)]).collect()));
                vectors.len() - 1
            }
        };
        let x = &vectors[at].1;
        for i in 0..r {
            u[(i, k)] = x[i].re;
            if pair {
                u[(i, k + 1)] = x[i].im;
            }
        }
    }
    Ok(())
}

/// Most distinct eigenvalues whose vectors [`repair_overflowed_vectors`]
/// recomputes (one `r × r` complex SVD each).
const MAX_DEFECTIVE_EIGENVALUES: usize = 8;

/// The real layout behind [`eigen_unit`]'s vectors: faer's real eigenvector
/// matrix `u` and, per column `k`, `w_k = scale_k u_k` for a real
/// eigenvalue, `w_k = scale_k (u_k + i u_{k+1})`,
/// `w_{k+1} = scale_{k+1} (u_k − i u_{k+1})` (`scale_{k+1} = conj scale_k`)
/// for a pair starting at `k`; so `W = u M` with `M` block diagonal.
pub(crate) struct RealForm {
    /// faer's real eigenvectors (`x, y` of a pair `x ± iy` adjacent).
    pub u: Mat<f64>,
    /// Whether column `k` starts a complex pair.
    pub pair_start: Vec<bool>,
    /// The normalisation factors `scale_k`.
    pub scale: Vec<c64>,
}

/// [`eigen_unit`] with its [`RealForm`].
pub(crate) fn eigen_unit_real_form(a: MatRef<'_, f64>) -> Result<(Vec<c64>, Mat<c64>, RealForm)> {
    let par = if a.nrows() >= EIGEN_PARALLEL_MIN {
        faer::get_global_parallelism()
    } else {
        faer::Par::Seq
    };
    eigen_unit_real_form_on(a, par)
}

/// [`eigen_unit_real_form`] with the given parallelism (`Par::Seq` where
/// the other core has work of its own: faer's real Schur form gains
/// nothing from a second thread at `n = 1579` and `2997` on the project's
/// Intel machine, 2.6 s and 16.4 s on one thread against 3.0 s and 16.6 s
/// on two).
pub(crate) fn eigen_unit_real_form_on(
    a: MatRef<'_, f64>,
    par: faer::Par,
) -> Result<(Vec<c64>, Mat<c64>, RealForm)> {
    use faer::diag::Diag;
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd::{self, ComputeEigenvectors};
    let r = a.nrows();
    let mut u = Mat::<f64>::zeros(r, r);
    let (mut s_re, mut s_im) = (Diag::<f64>::zeros(r), Diag::<f64>::zeros(r));
    let params: faer::Spec<evd::EvdParams, f64> = schur_tuning().into();
    let mut buf = MemBuffer::new(evd::evd_scratch::<f64>(
        r,
        ComputeEigenvectors::No,
        ComputeEigenvectors::Yes,
        par,
        params,
    ));
    evd::evd_real(
        a,
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        Some(u.as_mut()),
        par,
        MemStack::new(&mut buf),
        params,
    )
    .map_err(|_| Error::NoConvergence("the eigen-decomposition"))?;
    drop(buf);
    let (s_re, s_im) = (s_re.column_vector(), s_im.column_vector());
    repair_overflowed_vectors(a, |k| c64::new(s_re[k], s_im[k]), u.as_mut())?;
    let mut vals = Vec::with_capacity(r);
    let mut w = Mat::<c64>::zeros(r, r);
    let mut pair_start = vec![false; r];
    let mut k = 0;
    while k < r {
        if s_im[k] == 0.0 || k + 1 == r {
            vals.push(c64::new(s_re[k], s_im[k]));
            for i in 0..r {
                w[(i, k)] = c64::new(u[(i, k)], 0.0);
            }
            k += 1;
        } else {
            vals.push(c64::new(s_re[k], s_im[k]));
            vals.push(c64::new(s_re[k], -s_im[k]));
            pair_start[k] = true;
            for i in 0..r {
                w[(i, k)] = c64::new(u[(i, k)], u[(i, k + 1)]);
                w[(i, k + 1)] = c64::new(u[(i, k)], -u[(i, k + 1)]);
            }
            k += 2;
        }
    }
    let mut scale = vec![c64::new(1.0, 0.0); r];
    for k in 0..r {
        let mut norm2 = 0.0;
        let mut big = c64::new(0.0, 0.0);
        for i in 0..r {
            let z = w[(i, k)];
            norm2 += z.norm_sqr();
            if z.norm() > big.norm() {
                big = z;
            }
        }
        let norm = norm2.sqrt();
        if norm > 0.0 && big.norm() > 0.0 {
            let phase = big.conj() / big.norm();
            scale[k] = phase / norm;
            for i in 0..r {
                w[(i, k)] = w[(i, k)] * phase / norm;
            }
        }
    }
    Ok((
        vals,
        w,
        RealForm {
            u,
            pair_start,
            scale,
        },
    ))
}

/// `A W` for real `A` and complex `W`, as two real products.
pub(crate) fn real_times_complex(a: MatRef<'_, f64>, w: MatRef<'_, c64>) -> Mat<c64> {
    let (r, c) = w.shape();
    let w_re = Mat::from_fn(r, c, |i, j| w[(i, j)].re);
    let w_im = Mat::from_fn(r, c, |i, j| w[(i, j)].im);
    let p_re: Mat<f64> = a * &w_re;
    let p_im: Mat<f64> = a * &w_im;
    Mat::from_fn(a.nrows(), c, |i, j| c64::new(p_re[(i, j)], p_im[(i, j)]))
}

/// Minimum-norm least squares `argmin ‖A b − x‖` by the SVD with numpy's
/// default cut-off `rcond = ε·max(m, n)` relative to the largest singular value.
pub(crate) fn lstsq_min_norm(a: MatRef<'_, c64>, x: &[f64]) -> Result<Vec<c64>> {
    let (m, n) = a.shape();
    if n == 0 {
        return Ok(Vec::new());
    }
    let svd = a
        .thin_svd()
        .map_err(|_| Error::NoConvergence("the least-squares SVD"))?;
    let s: Vec<f64> = svd.S().column_vector().iter().map(|z| z.re).collect();
    let cutoff = f64::EPSILON * (m.max(n) as f64) * s.first().copied().unwrap_or(0.0);
    let u = svd.U();
    let v = svd.V();
    let k = s.len();
    // c = Σ⁺ U* x
    let mut c = vec![c64::new(0.0, 0.0); k];
    for q in 0..k {
        if s[q] > cutoff {
            let mut acc = c64::new(0.0, 0.0);
            for i in 0..m {
                acc += u[(i, q)].conj() * x[i];
            }
            c[q] = acc / s[q];
        }
    }
    let mut b = vec![c64::new(0.0, 0.0); n];
    for (j, bj) in b.iter_mut().enumerate() {
        let mut acc = c64::new(0.0, 0.0);
        for q in 0..k {
            acc += v[(j, q)] * c[q];
        }
        *bj = acc;
    }
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A nilpotent shift (the DMD operator of an impulse) and a shift with a
    /// complex defective pair: faer's back-substitution overflows there, and
    /// the repaired vectors must be finite unit eigenvectors; usable columns
    /// are left bit for bit.
    #[test]
    fn defective_eigenvalues_give_finite_unit_vectors() {
        for n in [50usize, 120] {
            let shift = Mat::<f64>::from_fn(n, n, |i, j| if i == j + 1 { 1.0 } else { 0.0 });
            // faer's own vectors overflow here (the reason for the repair)
            let raw = shift.eigen().unwrap();
            let raw_u = raw.U();
            assert!((0..n).any(|i| (0..n).any(|j| !raw_u[(i, j)].re.is_finite())));
            let (vals, w) = eigen_unit(shift.as_ref()).unwrap();
            assert!(vals.iter().all(|v| v.norm() == 0.0));
            for k in 0..n {
                let norm: f64 = (0..n).map(|i| w[(i, k)].norm_sqr()).sum::<f64>().sqrt();
                assert!((norm - 1.0).abs() < 1e-12, "column {k}: norm {norm}");
                // ‖A w‖ small: the eigenvector of 0 is e_n
                let aw: f64 = (0..n)
                    .map(|i| if i > 0 { w[(i - 1, k)].norm_sqr() } else { 0.0 })
                    .sum::<f64>()
                    .sqrt();
                assert!(aw < 1e-6, "column {k}: ‖A w‖ = {aw}");
            }
            // a block rotation beside a shift: eigenvalues ±i, each defective
            let m = 2 * n;
            let rot = Mat::<f64>::from_fn(m, m, |i, j| {
                let (bi, bj) = (i / 2, j / 2);
                let (ri, rj) = (i % 2, j % 2);
                let r = if ri == rj {
                    0.0
                } else if ri == 0 {
                    -1.0
                } else {
                    1.0
                };
                if bi == bj {
                    r
                } else if bi == bj + 1 && ri == rj {
                    1.0
                } else {
                    0.0
                }
            });
            let (vals, w) = eigen_unit(rot.as_ref()).unwrap();
            // (its computed eigenvalues scatter around ±i by ε^(1/n): a
            // defective eigenvalue's condition; the residual is what holds)
            for (k, l) in vals.iter().enumerate() {
                let col: Vec<c64> = (0..m).map(|i| w[(i, k)]).collect();
                assert!(col.iter().all(|z| z.re.is_finite() && z.im.is_finite()));
                let res: f64 = (0..m)
                    .map(|i| {
                        let aw: c64 = (0..m).map(|j| col[j] * rot[(i, j)]).sum();
                        (aw - col[i] * l).norm_sqr()
                    })
                    .sum::<f64>()
                    .sqrt();
                assert!(res < 1e-6, "pair column {k}: residual {res}");
            }
        }
        // usable columns are left bit for bit; only the broken ones change
        let a = Mat::<f64>::from_fn(6, 6, |i, j| if i == j + 1 { 1.0 } else { 0.0 });
        let mut u = Mat::<f64>::from_fn(6, 6, |i, j| if i == j { 1.0 } else { 0.5 });
        u[(3, 2)] = f64::NAN;
        u[(1, 4)] = 1e200;
        let before = u.clone();
        repair_overflowed_vectors(a.as_ref(), |_| c64::new(0.0, 0.0), u.as_mut()).unwrap();
        for j in 0..6 {
            let same = (0..6).all(|i| u[(i, j)].to_bits() == before[(i, j)].to_bits());
            assert_eq!(same, j != 2 && j != 4, "column {j}");
        }
        // the repaired columns: e_6, the eigenvector of the shift
        for j in [2, 4] {
            assert!((u[(5, j)].abs() - 1.0).abs() < 1e-12, "column {j}");
        }
    }

    /// `eigen_unit` on one thread (small) and on the global parallelism
    /// (at `EIGEN_PARALLEL_MIN`): `A w = λ w` for every pair, complex pairs
    /// conjugate, unit vectors whose largest entry is real and positive, and
    /// the eigenvalues of faer's complex-output decomposition.
    #[test]
    fn eigen_unit_pairs_and_normalisation() {
        for &n in &[1usize, 2, 7, 60, EIGEN_PARALLEL_MIN, 2100] {
            let mut state = 0x2545_F491_4F6C_DD1Du64 ^ n as u64;
            let a = Mat::<f64>::from_fn(n, n, |_, _| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            });
            let (vals, w) = eigen_unit(a.as_ref()).unwrap();
            let aw = real_times_complex(a.as_ref(), w.as_ref());
            let scale = a.norm_l2().max(1.0);
            let mut complex = 0;
            for k in 0..n {
                let mut res = 0.0f64;
                let (mut norm2, mut big) = (0.0, c64::new(0.0, 0.0));
                for i in 0..n {
                    res = res.max((aw[(i, k)] - vals[k] * w[(i, k)]).norm());
                    norm2 += w[(i, k)].norm_sqr();
                    if w[(i, k)].norm() > big.norm() {
                        big = w[(i, k)];
                    }
                }
                assert!(res <= 1e-10 * scale, "n {n} k {k}: residual {res:e}");
                assert!((norm2 - 1.0).abs() <= 1e-12, "n {n} k {k}: norm² {norm2}");
                assert!(
                    big.im.abs() <= 1e-12 && big.re > 0.0,
                    "n {n} k {k}: {big:?}"
                );
                if vals[k].im != 0.0 {
                    complex += 1;
                    let other = if vals[k].im > 0.0 { k + 1 } else { k - 1 };
                    assert!(vals[other] == vals[k].conj(), "n {n} k {k}: pair");
                }
            }
            if n >= 7 {
                assert!(complex > 0, "n {n}: a random matrix has complex pairs");
            }
            let mut ours: Vec<c64> = vals.clone();
            let evd = a.eigen().unwrap();
            let mut faers: Vec<c64> = evd.S().column_vector().iter().copied().collect();
            let key = |z: &c64| (z.re, z.im);
            ours.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
            faers.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
            for (x, y) in ours.iter().zip(&faers) {
                assert!((x - y).norm() <= 1e-9 * scale, "n {n}: {x:?} vs {y:?}");
            }
        }
    }

    /// Snapshots of a sum of damped sinusoids observed through random-ish
    /// fixed spatial patterns: x_j = Σ_k Re(a_k v_k λ_k^j).
    fn damped_sinusoids(m: usize, n: usize, lambdas: &[c64]) -> Mat<f64> {
        Mat::from_fn(m, n, |i, j| {
            let mut v = 0.0;
            for (k, &l) in lambdas.iter().enumerate() {
                let p = eig_pow(l, j);
                let w = ((i + 1) as f64 * (k as f64 + 0.7)).sin() + 0.3 * (k as f64);
                let w2 = ((i + 2) as f64 * (k as f64 + 1.3)).cos();
                v += w * p.re + w2 * p.im;
            }
            v
        })
    }

    fn sorted(mut v: Vec<c64>) -> Vec<c64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    #[test]
    fn recovers_eigenvalues_of_damped_sinusoids() {
        let base = [
            c64::from_polar(0.99, 0.3),
            c64::from_polar(0.97, 0.8),
            c64::from_polar(1.0, 1.7),
        ];
        let mut lambdas = Vec::new();
        for l in base {
            lambdas.push(l);
            lambdas.push(l.conj());
        }
        let data = damped_sinusoids(40, 60, &base);
        for modes in [ModeKind::Projected, ModeKind::Exact] {
            let dmd = Dmd::fit(
                data.as_ref(),
                &DmdOptions {
                    rank: Rank::Fixed(6),
                    modes,
                },
            )
            .unwrap();
            let got = sorted(dmd.eigenvalues().to_vec());
            let want = sorted(lambdas.clone());
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).norm() < 1e-10, "{g} vs {w}");
            }
            // exact data: the reconstruction is the data
            let rec = dmd.reconstruct();
            let err = (&rec - &data).norm_l2() / data.norm_l2();
            assert!(err < 1e-10, "reconstruction error {err}");
        }
    }

    #[test]
    fn optimal_hard_threshold_finds_signal_rank() {
        let base = [c64::from_polar(0.995, 0.2), c64::from_polar(0.99, 0.9)];
        let clean = damped_sinusoids(80, 120, &base);
        // seeded uniform noise (xorshift64*), 1e-6 against O(1) signal
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut noise = || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let noisy = Mat::from_fn(80, 120, |i, j| clean[(i, j)] + 1e-6 * noise());
        let dmd = Dmd::fit(noisy.as_ref(), &DmdOptions::default()).unwrap();
        assert_eq!(dmd.rank(), 4);
    }

    #[test]
    fn zero_eigenvalue_gives_no_nan() {
        assert_eq!(eig_pow(c64::new(0.0, 0.0), 0), c64::new(1.0, 0.0));
        assert_eq!(eig_pow(c64::new(0.0, 0.0), 3), c64::new(0.0, 0.0));
        let w = eig_ln(c64::new(0.0, 0.0));
        assert!(w.re == f64::NEG_INFINITY && w.im == 0.0);
        // a pulse that vanishes: rank-1 data with eigenvalue 0
        let data = Mat::from_fn(3, 4, |i, j| if j == 0 { (i + 1) as f64 } else { 0.0 });
        let dmd = Dmd::fit(data.as_ref(), &DmdOptions::default()).unwrap();
        let rec = dmd.reconstruct();
        assert!(rec
            .col_iter()
            .flat_map(|c| c.iter().copied().collect::<Vec<_>>())
            .all(f64::is_finite));
    }

    #[test]
    fn zero_data_gives_no_modes() {
        let data = Mat::<f64>::zeros(5, 6);
        let dmd = Dmd::fit(data.as_ref(), &DmdOptions::default()).unwrap();
        assert_eq!(dmd.rank(), 0);
        assert_eq!(dmd.reconstruct().norm_l2(), 0.0);
    }

    #[test]
    fn bad_input_is_an_error() {
        let one = Mat::<f64>::zeros(4, 1);
        let e = Dmd::fit(one.as_ref(), &DmdOptions::default()).unwrap_err();
        assert!(e.to_string().contains("too few"), "{e}");
        let mut nan = Mat::<f64>::zeros(2, 3);
        nan[(1, 2)] = f64::NAN;
        let e = Dmd::fit(nan.as_ref(), &DmdOptions::default()).unwrap_err();
        assert_eq!(e.to_string(), "sample 5 is not a finite number (NaN)");
    }

    #[test]
    fn omega_frequency_and_growth() {
        let data = damped_sinusoids(10, 30, &[c64::from_polar(0.9, 0.5)]);
        let dmd = Dmd::fit(
            data.as_ref(),
            &DmdOptions {
                rank: Rank::Fixed(2),
                modes: ModeKind::Projected,
            },
        )
        .unwrap();
        let dt = 0.1;
        for (f, g) in dmd.frequencies(dt).iter().zip(dmd.growth_rates(dt)) {
            assert!((f.abs() - 0.5 / (2.0 * std::f64::consts::PI * dt)).abs() < 1e-9);
            assert!((g - 0.9f64.ln() / dt).abs() < 1e-9);
        }
    }
}
