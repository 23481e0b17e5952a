//! PyDMD-compatible DMD and mrDMD of real or complex snapshots (paper
//! sections 3.1 and 3.2), for the Python classes `gearscope.DMD` and
//! `gearscope.MrDMD` that stand in for PyDMD 2025.8.1's.
//!
//! [`Dmd`](crate::Dmd) and [`Mrdmd`](crate::Mrdmd) take real data and keep
//! what the damage pipeline needs. This module keeps everything PyDMD's
//! objects expose (the operator `Ã`, its eigenvectors `W`, all modes and
//! amplitudes) and adds PyDMD's options:
//!
//! 1. optionally total least squares (`tlsq_rank = k`): with `V_k` the first
//!    `k` right singular vectors of `[X; Y]`, `X ← X V_k V_k*`,
//!    `Y ← Y V_k V_k*` (Hemati et al. 2017, arXiv:1502.03854);
//! 2. truncated SVD `X ≈ U_r Σ_r V_r*` of the (real or complex) `X`,
//!    [`Rank`] choosing `r` from its singular values;
//! 3. `Ã = U_r* Y V_r Σ_r⁺`; with `forward_backward`, also the backward
//!    operator `Ã_b = Ũ* X Ṽ Σ̃⁻¹` from the rank-`r` SVD of `Y` and
//!    `Ã ← (Ã Ã_b⁻¹)^{1/2}` (Dawson et al. 2016, arXiv:1507.02264), the
//!    principal square root by the eigen-decomposition. As in PyDMD, `Ã`
//!    and `Ã_b` are each in the basis of their own SVD, so the result depends
//!    on the relative signs (phases) of the two sets of singular vectors;
//!    [`CompatDmd::fit_given`] takes the SVDs from the caller (the Python
//!    layer passes numpy's, i.e. LAPACK's, as PyDMD's are);
//! 4. `Ã W = W Λ` with unit eigenvectors (optionally sorted by `|λ|`, or by
//!    real then imaginary part, as PyDMD's `sorted_eigs`);
//! 5. modes `Φ = U_r W` (projected) or `Φ = Y V_r Σ_r⁻¹ W` (exact);
//! 6. amplitudes: least squares of `Φ b = x_k` against snapshot `k`
//!    ([`Amplitudes::Snapshot`], `k = 0` by default, negative `k` counted from
//!    the end), or the optimal amplitudes of Jovanović, Schmid & Nichols
//!    (2014), `P b = q` with `P = (Φ*Φ) ∘ conj(V Vᴴ)` over the Vandermonde
//!    matrix `V_kj = λ_k^j` ([`Amplitudes::Optimal`]).
//!
//! The mrDMD ([`fit_tree`]) is [`crate::mrdmd`]'s level loop with its own
//! options per bin (PyDMD's list, tuple or function of DMDs).
//!
//! # Conventions
//! Real snapshots take real arithmetic up to the eigen-decomposition (as
//! numpy does for real arrays) and the reconstruction subtracted between
//! levels is its real part (PyDMD's `astype(X.dtype)`); complex snapshots
//! are complex throughout. Singular values at or below the noise floor
//! `σ_0 · max(m, n) · ε` count as zero for the rank rule but are retained as
//! PyDMD retains them (`Σ_r⁺` then has 0 where PyDMD divides by a rounding
//! error, and those modes get eigenvalue 0); an all-zero matrix keeps no
//! mode. The reconstruction of snapshot `j`
//! is `Σ_k φ_k b_k λ_k^{j − k₀}` with `k₀` the snapshot the amplitudes were
//! fitted to (0 for the optimal amplitudes).

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{c64, Mat, MatRef};
use rayon::prelude::*;

use crate::dmd::{eig_ln, eigen_unit, lstsq_min_norm, real_times_complex, ModeKind};
use crate::error::{Error, Result};
use crate::mrdmd::{array_split, effective_max_level};
use crate::rank::Rank;

/// Snapshots as columns, real or complex.
#[derive(Debug, Clone, Copy)]
pub enum Data<'a> {
    /// Real snapshots.
    Real(MatRef<'a, f64>),
    /// Complex snapshots.
    Complex(MatRef<'a, c64>),
}

impl Data<'_> {
    /// `(rows, columns)`.
    pub fn shape(&self) -> (usize, usize) {
        match self {
            Data::Real(x) => x.shape(),
            Data::Complex(x) => x.shape(),
        }
    }

    fn check_finite(&self) -> Result<()> {
        let (m, n) = self.shape();
        for j in 0..n {
            for i in 0..m {
                let (ok, v) = match self {
                    Data::Real(x) => (x[(i, j)].is_finite(), x[(i, j)]),
                    Data::Complex(x) => {
                        let z = x[(i, j)];
                        let ok = z.re.is_finite() && z.im.is_finite();
                        (ok, if z.re.is_finite() { z.im } else { z.re })
                    }
                };
                if !ok {
                    return Err(Error::NonFinite {
                        index: j * m + i,
                        value: v,
                    });
                }
            }
        }
        Ok(())
    }
}

/// How the amplitudes `b` are fitted (PyDMD's `opt`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Amplitudes {
    /// Least squares against snapshot `k` (`opt=False` is `k = 0`, `opt=k`
    /// an integer; negative `k` counts from the last snapshot).
    Snapshot(i64),
    /// The optimal amplitudes over all snapshots (`opt=True`).
    Optimal,
    /// [`Amplitudes::Snapshot(0)`](Amplitudes::Snapshot).
    #[default]
    FirstSnapshot,
}

/// The order of the eigenvalues (PyDMD's `sorted_eigs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EigenOrder {
    /// The eigen-solver's order (`sorted_eigs=False`).
    #[default]
    Solver,
    /// By modulus, ascending (`'abs'`; ties keep the solver's order).
    Modulus,
    /// By real part, then imaginary part (`'real'`).
    RealThenImaginary,
}

/// Options of one PyDMD-compatible DMD.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CompatOptions {
    /// SVD rank rule (`svd_rank`).
    pub rank: Rank,
    /// Projected or exact modes (`exact`).
    pub modes: ModeKind,
    /// Amplitude rule (`opt`).
    pub amplitudes: Amplitudes,
    /// Total-least-squares rank, 0 for none (`tlsq_rank`).
    pub tlsq_rank: usize,
    /// The forward-backward operator (`forward_backward`, `FbDMD`).
    pub forward_backward: bool,
    /// Eigenvalue order (`sorted_eigs`).
    pub order: EigenOrder,
}

/// A fitted PyDMD-compatible DMD: all of PyDMD's `DMD` results.
#[derive(Debug, Clone)]
pub struct CompatDmd {
    /// All singular values of `X` (after TLSQ), non-increasing.
    pub singular_values: Vec<f64>,
    /// The retained rank `r`.
    pub rank: usize,
    /// Whether the data were real (then `operator` has zero imaginary parts
    /// unless the forward-backward root is complex).
    pub real: bool,
    /// `Ã` (`r × r`).
    pub operator: Mat<c64>,
    /// `λ_k`.
    pub eigenvalues: Vec<c64>,
    /// `W` (unit columns).
    pub eigenvectors: Mat<c64>,
    /// `Φ`.
    pub modes: Mat<c64>,
    /// `b`.
    pub amplitudes: Vec<c64>,
    /// Snapshots fitted (`T + 1`).
    pub n_snapshots: usize,
    /// The exponent shift `k₀` of the reconstruction.
    pub shift: usize,
}

/// Refuses the option combination whose PyDMD result rests on LAPACK's
/// choice of singular-vector signs (TLSQ, projected modes and optimal
/// amplitudes together).
fn check_supported(options: &CompatOptions) -> Result<()> {
    if options.tlsq_rank > 0
        && options.amplitudes == Amplitudes::Optimal
        && options.modes == ModeKind::Projected
    {
        return Err(Error::InvalidParameter(
            "opt=True with tlsq_rank > 0 and projected modes is not implemented (use exact=True)"
                .into(),
        ));
    }
    Ok(())
}

/// `λ^e` for a signed exponent by the polar form; `0⁰ = 1`.
pub fn eig_pow_signed(lambda: c64, e: i64) -> c64 {
    if e == 0 {
        return c64::new(1.0, 0.0);
    }
    let r = lambda.norm();
    let mag = r.powf(e as f64);
    if mag == 0.0 {
        return c64::new(0.0, 0.0);
    }
    let (s, c) = (lambda.arg() * e as f64).sin_cos();
    c64::new(mag * c, mag * s)
}

fn to_complex(x: MatRef<'_, f64>) -> Mat<c64> {
    Mat::from_fn(x.nrows(), x.ncols(), |i, j| c64::new(x[(i, j)], 0.0))
}

/// Eigen-decomposition of a complex matrix with unit eigenvectors whose
/// largest entry is real and positive (LAPACK `zgeev`'s normalisation).
fn eigen_complex(a: MatRef<'_, c64>) -> Result<(Vec<c64>, Mat<c64>)> {
    let r = a.nrows();
    let evd = a
        .eigen()
        .map_err(|_| Error::NoConvergence("the eigen-decomposition"))?;
    let vals: Vec<c64> = evd.S().column_vector().iter().copied().collect();
    let u = evd.U();
    let mut w = Mat::<c64>::from_fn(r, r, |i, j| u[(i, j)]);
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
        if norm > 0.0 && norm.is_finite() {
            let phase = big.conj() / big.norm();
            for i in 0..r {
                w[(i, k)] = w[(i, k)] * phase / norm;
            }
        }
    }
    Ok((vals, w))
}

/// TLSQ projection of `X` and `Y` onto the first `k` right singular vectors
/// of `[X; Y]`.
fn tlsq(x: MatRef<'_, c64>, y: MatRef<'_, c64>, k: usize) -> Result<(Mat<c64>, Mat<c64>)> {
    let (m, n) = x.shape();
    let stacked = Mat::<c64>::from_fn(
        2 * m,
        n,
        |i, j| {
            if i < m {
                x[(i, j)]
            } else {
                y[(i - m, j)]
            }
        },
    );
    let svd = stacked
        .thin_svd()
        .map_err(|_| Error::NoConvergence("the TLSQ SVD"))?;
    let v = svd.V();
    let k = k.min(v.ncols());
    let vk = v.subcols(0, k);
    let vv: Mat<c64> = vk * vk.adjoint();
    Ok((x * &vv, y * &vv))
}

/// The SVD factors and `Ã` of one direction: `(σ (all), r, U_r, V_r, Y V_r Σ_r⁺, Ã)`.
struct Side {
    sigma: Vec<f64>,
    rank: usize,
    u: Mat<c64>,
    yvs: Mat<c64>,
    v: Mat<c64>,
    atilde: Mat<c64>,
    /// How many of the `r` retained singular values are above the noise
    /// floor ([`noise_floor`]); the others are PyDMD's rounding-level modes.
    numerical_rank: usize,
}

/// Thin SVD factors `X = U Σ V*` of one snapshot matrix, given by the
/// caller instead of computed here: `sigma` non-increasing, `u` and `v` with
/// one column per singular value. The Python layer passes numpy's (LAPACK's)
/// factors for the forward-backward DMD, whose result PyDMD lets depend on
/// the signs LAPACK gives the singular vectors of `X` and `Y`.
#[derive(Debug, Clone)]
pub enum SvdFactors {
    /// Factors of a real matrix.
    Real {
        /// `σ`.
        sigma: Vec<f64>,
        /// `U`.
        u: Mat<f64>,
        /// `V` (not `V*`).
        v: Mat<f64>,
    },
    /// Factors of a complex matrix.
    Complex {
        /// `σ`.
        sigma: Vec<f64>,
        /// `U`.
        u: Mat<c64>,
        /// `V` (not `V*`).
        v: Mat<c64>,
    },
}

impl SvdFactors {
    fn check(&self, rows: usize, cols: usize, what: &str) -> Result<()> {
        let (k, us, vs) = match self {
            SvdFactors::Real { sigma, u, v } => (sigma.len(), u.shape(), v.shape()),
            SvdFactors::Complex { sigma, u, v } => (sigma.len(), u.shape(), v.shape()),
        };
        if k != rows.min(cols) || us != (rows, k) || vs != (cols, k) {
            return Err(Error::InvalidParameter(format!(
                "the given SVD of {what} has shapes U {us:?}, σ {k}, V {vs:?}; a {rows} x {cols} matrix needs U ({rows}, {0}), σ {0}, V ({cols}, {0})",
                rows.min(cols)
            )));
        }
        Ok(())
    }
}

/// The SVDs of `X` and of `Y` for the forward-backward DMD.
#[derive(Debug, Clone)]
pub struct GivenSvds {
    /// The SVD of `X = [x_0 … x_{T−1}]` (after TLSQ).
    pub forward: SvdFactors,
    /// The SVD of `Y = [x_1 … x_T]` (after TLSQ).
    pub backward: SvdFactors,
}

/// The noise floor `σ_0 · max(m, n) · ε` of the singular values of an
/// `m × n` matrix (numpy's `matrix_rank` tolerance): singular values at or
/// below it are rounding, where LAPACK returns values near `1e-16 σ_0` and
/// faer often exact zeros.
fn noise_floor(sigma: &[f64], rows: usize, cols: usize) -> f64 {
    sigma.first().copied().unwrap_or(0.0) * rows.max(cols) as f64 * f64::EPSILON
}

/// The retained rank `r` and how many of those singular values are above
/// the noise floor. The rule sees the singular values with the rounding-level
/// ones set to zero (which changes only the optimal hard threshold, through
/// its median); `r` then counts the rounding-level directions as PyDMD does
/// (`svd_rank=-1`, a fixed rank, an energy fraction); only an all-zero
/// matrix keeps no mode.
fn retained_rank(sigma: &[f64], rows: usize, cols: usize, rank: &Rank) -> (usize, usize) {
    if !(sigma.first().copied().unwrap_or(0.0) > 0.0) {
        return (0, 0);
    }
    let floor = noise_floor(sigma, rows, cols);
    let clean: Vec<f64> = sigma
        .iter()
        .map(|&s| if s > floor { s } else { 0.0 })
        .collect();
    let r = rank.select(&clean, rows, cols);
    let numerical = clean[..r].iter().filter(|&&s| s > 0.0).count();
    (r, numerical)
}

/// `Σ_r⁺`: `1/σ_k` above the noise floor, 0 for the rounding-level values
/// (whose modes then have eigenvalue 0 instead of PyDMD's quotient of two
/// rounding errors).
fn inverse_sigma(sigma: &[f64], numerical_rank: usize, r: usize) -> Vec<f64> {
    (0..r)
        .map(|k| {
            if k < numerical_rank {
                1.0 / sigma[k]
            } else {
                0.0
            }
        })
        .collect()
}

fn svd_complex(x: MatRef<'_, c64>) -> Result<(Vec<f64>, Mat<c64>, Mat<c64>)> {
    let svd = x.thin_svd().map_err(|_| Error::NoConvergence("the SVD"))?;
    let sigma: Vec<f64> = svd.S().column_vector().iter().map(|z| z.re).collect();
    Ok((sigma, svd.U().to_owned(), svd.V().to_owned()))
}

fn svd_real(x: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>, Mat<f64>)> {
    let svd = x.thin_svd().map_err(|_| Error::NoConvergence("the SVD"))?;
    let sigma: Vec<f64> = svd.S().column_vector().iter().copied().collect();
    Ok((sigma, svd.U().to_owned(), svd.V().to_owned()))
}

/// `Ã = U_r* Y V_r Σ_r⁺` from the complex factors of `X`.
fn side_complex(
    (sigma, u, v): (Vec<f64>, MatRef<'_, c64>, MatRef<'_, c64>),
    y: MatRef<'_, c64>,
    rank: &Rank,
) -> Side {
    let (m, n) = (u.nrows(), v.nrows());
    let (r, numerical_rank) = retained_rank(&sigma, m, n, rank);
    let u = u.subcols(0, r).to_owned();
    let v = v.subcols(0, r).to_owned();
    let mut yvs: Mat<c64> = y * &v;
    for (k, inv) in inverse_sigma(&sigma, numerical_rank, r)
        .into_iter()
        .enumerate()
    {
        for i in 0..m {
            yvs[(i, k)] *= inv;
        }
    }
    let atilde: Mat<c64> = u.adjoint() * &yvs;
    Side {
        sigma,
        rank: r,
        u,
        yvs,
        v,
        atilde,
        numerical_rank,
    }
}

/// The real-arithmetic side from the real factors of `X`: the same
/// operations as [`crate::Dmd`]'s fit (which drops the rounding-level
/// directions instead).
fn side_real(
    (sigma, u, v): (Vec<f64>, MatRef<'_, f64>, MatRef<'_, f64>),
    y: MatRef<'_, f64>,
    rank: &Rank,
) -> (Side, Mat<f64>) {
    let (m, n) = (u.nrows(), v.nrows());
    let (r, numerical_rank) = retained_rank(&sigma, m, n, rank);
    let u = u.subcols(0, r);
    let v = v.subcols(0, r);
    let mut yvs: Mat<f64> = y * v;
    for (k, inv) in inverse_sigma(&sigma, numerical_rank, r)
        .into_iter()
        .enumerate()
    {
        for i in 0..m {
            yvs[(i, k)] *= inv;
        }
    }
    let atilde: Mat<f64> = u.transpose() * &yvs;
    (
        Side {
            sigma,
            rank: r,
            u: to_complex(u),
            yvs: to_complex(yvs.as_ref()),
            v: to_complex(v),
            atilde: to_complex(atilde.as_ref()),
            numerical_rank,
        },
        atilde,
    )
}

/// The principal square root `Q Λ^{1/2} Q⁻¹` of a diagonalisable matrix.
///
/// A real matrix's real eigenvalues are exactly real (scipy's `sqrtm` works
/// from the real Schur form), so a negative one has the root `+i√|λ|`; the
/// complex eigensolver leaves rounding of either sign in its imaginary part,
/// which would put it on the other side of the branch cut (`−i√|λ|`). An
/// eigenvalue of a real matrix that is real up to rounding and has no
/// conjugate partner is therefore taken as exactly real.
fn sqrtm(a: MatRef<'_, c64>) -> Result<Mat<c64>> {
    let r = a.nrows();
    let real_input = (0..r).all(|j| (0..r).all(|i| a[(i, j)].im == 0.0));
    let (vals, q) = eigen_complex(a)?;
    let qinv = q.partial_piv_lu().inverse();
    let mut ql = q.clone();
    let tol = f64::EPSILON.sqrt();
    for (k, l) in vals.iter().enumerate() {
        let mut l = *l;
        if real_input && l.re < 0.0 && l.im.abs() <= tol * l.norm() {
            let partner = vals
                .iter()
                .enumerate()
                .any(|(j, m)| j != k && (*m - l.conj()).norm() <= tol * l.norm());
            if !partner {
                l = c64::new(l.re, 0.0);
            }
        }
        let s = l.sqrt();
        for i in 0..r {
            ql[(i, k)] *= s;
        }
    }
    Ok(&ql * &qinv)
}

/// `(Ã_f Ã_b⁻¹)^{1/2}` (Dawson et al. 2016, eq. 3.4) from the forward side
/// and the backward side at the same rank, each in the basis of its own SVD
/// as PyDMD computes them. Refuses a backward operator that is not
/// invertible (rounding-level singular values of `Y` among the `r`).
fn forward_backward_root(side: &Side, back: &Side) -> Result<Mat<c64>> {
    let r = side.rank;
    if back.rank != r || back.numerical_rank < r {
        return Err(Error::InvalidParameter(format!(
            "the forward-backward DMD needs an invertible backward operator, but Y has numerical rank {} below the rank {r}; lower svd_rank",
            back.numerical_rank
        )));
    }
    let inv = back.atilde.partial_piv_lu().inverse();
    let prod: Mat<c64> = &side.atilde * &inv;
    sqrtm(prod.as_ref())
}

impl CompatDmd {
    /// Fits PyDMD's `DMD(...)` to the columns of `data` (at least two).
    pub fn fit(data: Data<'_>, options: &CompatOptions) -> Result<CompatDmd> {
        Self::fit_given(data, options, None)
    }

    /// [`CompatDmd::fit`] with the SVDs of `X` and `Y` given (`svds`), as
    /// the forward-backward DMD needs them to reproduce PyDMD: PyDMD
    /// multiplies `Ã_f`, in the basis of `X`'s singular vectors, by `Ã_b⁻¹`,
    /// in the basis of `Y`'s, so its eigenvalues depend on the relative signs
    /// (phases) LAPACK gives the two sets. With `svds = None` faer's SVDs are
    /// used. The factors must be those of `X` and `Y` after TLSQ, real for
    /// real data.
    pub fn fit_given(
        data: Data<'_>,
        options: &CompatOptions,
        svds: Option<&GivenSvds>,
    ) -> Result<CompatDmd> {
        options.rank.validate()?;
        let (m, n) = data.shape();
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
        data.check_finite()?;
        check_supported(options)?;
        if let Amplitudes::Snapshot(k) = options.amplitudes {
            if k >= n as i64 || k < -(n as i64) {
                return Err(Error::InvalidParameter(format!(
                    "opt={k} is not a snapshot index for {n} snapshots"
                )));
            }
        }
        if let Some(g) = svds {
            for (f, what) in [(&g.forward, "X"), (&g.backward, "Y")] {
                f.check(m, n - 1, what)?;
                let real_factors = matches!(f, SvdFactors::Real { .. });
                if real_factors != matches!(data, Data::Real(_)) {
                    return Err(Error::InvalidParameter(format!(
                        "the given SVD of {what} must be {} like the snapshots",
                        if real_factors { "complex" } else { "real" }
                    )));
                }
            }
        }
        Self::fit_unchecked(data, options, svds)
    }

    fn fit_unchecked(
        data: Data<'_>,
        options: &CompatOptions,
        svds: Option<&GivenSvds>,
    ) -> Result<CompatDmd> {
        let n = data.shape().1;
        let fb = options.forward_backward;
        // (X, Y) after TLSQ, real data in real arithmetic (TLSQ of real data
        // is real); the forward side from the given or faer's SVD of X
        enum Pair<'a> {
            RealView(MatRef<'a, f64>, MatRef<'a, f64>),
            Real(Mat<f64>, Mat<f64>),
            Complex(Mat<c64>, Mat<c64>),
        }
        let pair = match data {
            Data::Real(s) if options.tlsq_rank == 0 => {
                Pair::RealView(s.subcols(0, n - 1), s.subcols(1, n - 1))
            }
            _ => {
                let all = match data {
                    Data::Real(s) => to_complex(s),
                    Data::Complex(s) => s.to_owned(),
                };
                let (mut x, mut y) = (
                    all.as_ref().subcols(0, n - 1).to_owned(),
                    all.as_ref().subcols(1, n - 1).to_owned(),
                );
                if options.tlsq_rank > 0 {
                    (x, y) = tlsq(x.as_ref(), y.as_ref(), options.tlsq_rank)?;
                }
                if matches!(data, Data::Real(_)) {
                    let (m, k) = x.shape();
                    Pair::Real(
                        Mat::from_fn(m, k, |i, j| x[(i, j)].re),
                        Mat::from_fn(m, k, |i, j| y[(i, j)].re),
                    )
                } else {
                    Pair::Complex(x, y)
                }
            }
        };
        let real_of = |f: &SvdFactors| -> Option<(Vec<f64>, Mat<f64>, Mat<f64>)> {
            match f {
                SvdFactors::Real { sigma, u, v } => Some((sigma.clone(), u.clone(), v.clone())),
                SvdFactors::Complex { .. } => None,
            }
        };
        let complex_of = |f: &SvdFactors| -> (Vec<f64>, Mat<c64>, Mat<c64>) {
            match f {
                SvdFactors::Complex { sigma, u, v } => (sigma.clone(), u.clone(), v.clone()),
                SvdFactors::Real { sigma, u, v } => (
                    sigma.clone(),
                    to_complex(u.as_ref()),
                    to_complex(v.as_ref()),
                ),
            }
        };
        match pair {
            Pair::RealView(x, y) => Self::fit_real(
                data,
                options,
                x,
                y,
                svds.and_then(|g| real_of(&g.forward).zip(real_of(&g.backward))),
            ),
            Pair::Real(x, y) => Self::fit_real(
                data,
                options,
                x.as_ref(),
                y.as_ref(),
                svds.and_then(|g| real_of(&g.forward).zip(real_of(&g.backward))),
            ),
            Pair::Complex(x, y) => {
                let (f, b) = match svds {
                    Some(g) => (complex_of(&g.forward), Some(complex_of(&g.backward))),
                    None => (svd_complex(x.as_ref())?, None),
                };
                let mut side =
                    side_complex((f.0, f.1.as_ref(), f.2.as_ref()), y.as_ref(), &options.rank);
                if fb && side.rank > 0 {
                    let b = match b {
                        Some(b) => b,
                        None => svd_complex(y.as_ref())?,
                    };
                    let back = side_complex(
                        (b.0, b.1.as_ref(), b.2.as_ref()),
                        x.as_ref(),
                        &Rank::Fixed(side.rank),
                    );
                    side.atilde = forward_backward_root(&side, &back)?;
                }
                Self::finish(data, options, side, None)
            }
        }
    }

    fn fit_real(
        data: Data<'_>,
        options: &CompatOptions,
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        given: Option<(
            (Vec<f64>, Mat<f64>, Mat<f64>),
            (Vec<f64>, Mat<f64>, Mat<f64>),
        )>,
    ) -> Result<CompatDmd> {
        let (f, b) = match given {
            Some((f, b)) => (f, Some(b)),
            None => (svd_real(x)?, None),
        };
        let (mut side, at) = side_real((f.0, f.1.as_ref(), f.2.as_ref()), y, &options.rank);
        let mut real_atilde = Some(at);
        if options.forward_backward && side.rank > 0 {
            let b = match b {
                Some(b) => b,
                None => svd_real(y)?,
            };
            let (back, _) = side_real(
                (b.0, b.1.as_ref(), b.2.as_ref()),
                x,
                &Rank::Fixed(side.rank),
            );
            let root = forward_backward_root(&side, &back)?;
            let r = side.rank;
            let big = root.norm_max();
            let imag = (0..r)
                .flat_map(|i| (0..r).map(move |j| (i, j)))
                .map(|(i, j)| root[(i, j)].im.abs())
                .fold(0.0f64, f64::max);
            // scipy's sqrtm returns the real root of a real matrix when it
            // exists; the eigen route leaves rounding in its imaginary part
            real_atilde = if imag <= 1e-12 * big.max(f64::MIN_POSITIVE) {
                Some(Mat::from_fn(r, r, |i, j| root[(i, j)].re))
            } else {
                None
            };
            side.atilde = match &real_atilde {
                Some(a) => to_complex(a.as_ref()),
                None => root,
            };
        }
        Self::finish(data, options, side, real_atilde)
    }

    fn finish(
        data: Data<'_>,
        options: &CompatOptions,
        side: Side,
        real_atilde: Option<Mat<f64>>,
    ) -> Result<CompatDmd> {
        let (m, n) = data.shape();
        let real = matches!(data, Data::Real(_));
        let r = side.rank;
        if r == 0 {
            return Ok(CompatDmd {
                singular_values: side.sigma,
                rank: 0,
                real,
                operator: Mat::zeros(0, 0),
                eigenvalues: Vec::new(),
                eigenvectors: Mat::zeros(0, 0),
                modes: Mat::zeros(m, 0),
                amplitudes: Vec::new(),
                n_snapshots: n,
                shift: 0,
            });
        }
        let (mut vals, mut w) = match &real_atilde {
            Some(a) => eigen_unit(a.as_ref())?,
            None => eigen_complex(side.atilde.as_ref())?,
        };
        if options.order != EigenOrder::Solver {
            let mut idx: Vec<usize> = (0..r).collect();
            match options.order {
                EigenOrder::Modulus => {
                    idx.sort_by(|&a, &b| vals[a].norm().total_cmp(&vals[b].norm()))
                }
                _ => idx.sort_by(|&a, &b| {
                    vals[a]
                        .re
                        .total_cmp(&vals[b].re)
                        .then(vals[a].im.total_cmp(&vals[b].im))
                }),
            }
            vals = idx.iter().map(|&k| vals[k]).collect();
            w = Mat::from_fn(r, r, |i, j| w[(i, idx[j])]);
        }
        let modes: Mat<c64> = match (options.modes, data, options.tlsq_rank) {
            (ModeKind::Projected, Data::Real(_), _) => {
                let u = Mat::<f64>::from_fn(m, r, |i, j| side.u[(i, j)].re);
                real_times_complex(u.as_ref(), w.as_ref())
            }
            (ModeKind::Exact, Data::Real(_), _) => {
                let b = Mat::<f64>::from_fn(m, r, |i, j| side.yvs[(i, j)].re);
                real_times_complex(b.as_ref(), w.as_ref())
            }
            (ModeKind::Projected, _, _) => &side.u * &w,
            (ModeKind::Exact, _, _) => &side.yvs * &w,
        };
        let column = |k: usize| -> Vec<c64> {
            match data {
                Data::Real(s) => (0..m).map(|i| c64::new(s[(i, k)], 0.0)).collect(),
                Data::Complex(s) => (0..m).map(|i| s[(i, k)]).collect(),
            }
        };
        let (amplitudes, shift) = match options.amplitudes {
            Amplitudes::Optimal => (
                optimal_amplitudes(
                    data,
                    options,
                    &modes,
                    &vals,
                    &w,
                    side.v.as_ref(),
                    &side.sigma[..r],
                    side.numerical_rank < r,
                )?,
                0,
            ),
            a => {
                let k = match a {
                    Amplitudes::Snapshot(k) if k < 0 => (n as i64 + k) as usize,
                    Amplitudes::Snapshot(k) => k as usize,
                    _ => 0,
                };
                (lstsq_complex(modes.as_ref(), &column(k))?, k)
            }
        };
        Ok(CompatDmd {
            singular_values: side.sigma,
            rank: r,
            real,
            operator: side.atilde,
            eigenvalues: vals,
            eigenvectors: w,
            modes,
            amplitudes,
            n_snapshots: n,
            shift,
        })
    }

    /// `Σ_{k ∈ selection} φ_k b_k λ_k^{j − shift}` for `j = 0 … n_times − 1`.
    pub fn reconstruct_selected(&self, selection: &[usize], n_times: usize) -> Mat<c64> {
        let m = self.modes.nrows();
        let phi = Mat::<c64>::from_fn(m, selection.len(), |i, c| self.modes[(i, selection[c])]);
        let dynamics = Mat::<c64>::from_fn(selection.len(), n_times, |c, j| {
            let k = selection[c];
            self.amplitudes[k] * eig_pow_signed(self.eigenvalues[k], j as i64 - self.shift as i64)
        });
        &phi * &dynamics
    }

    /// The real part of [`CompatDmd::reconstruct_selected`], computed as
    /// [`crate::Dmd::reconstruct_selected`] does (two real products), so
    /// that a real mrDMD subtracts bit for bit what [`crate::Mrdmd`] does.
    pub fn reconstruct_selected_real(&self, selection: &[usize], n_times: usize) -> Mat<f64> {
        let m = self.modes.nrows();
        let k = selection.len();
        let phi_re = Mat::from_fn(m, k, |i, c| self.modes[(i, selection[c])].re);
        let phi_im = Mat::from_fn(m, k, |i, c| self.modes[(i, selection[c])].im);
        let mut d_re = Mat::<f64>::zeros(k, n_times);
        let mut d_im = Mat::<f64>::zeros(k, n_times);
        for (c, &idx) in selection.iter().enumerate() {
            let (l, b) = (self.eigenvalues[idx], self.amplitudes[idx]);
            for j in 0..n_times {
                let z = b * eig_pow_signed(l, j as i64 - self.shift as i64);
                d_re[(c, j)] = z.re;
                d_im[(c, j)] = z.im;
            }
        }
        let mut out: Mat<f64> = &phi_re * &d_re;
        out -= &phi_im * &d_im;
        out
    }
}

/// Minimum-norm least squares with a complex right-hand side (numpy's
/// `lstsq(…, rcond=None)`), through [`lstsq_min_norm`] on each part.
fn lstsq_complex(a: MatRef<'_, c64>, x: &[c64]) -> Result<Vec<c64>> {
    let re: Vec<f64> = x.iter().map(|z| z.re).collect();
    let mut b = lstsq_min_norm(a, &re)?;
    if x.iter().any(|z| z.im != 0.0) {
        let im: Vec<f64> = x.iter().map(|z| z.im).collect();
        let bi = lstsq_min_norm(a, &im)?;
        for (p, q) in b.iter_mut().zip(bi) {
            *p += c64::new(0.0, 1.0) * q;
        }
    }
    Ok(b)
}

/// Jovanović et al.'s optimal amplitudes as PyDMD computes them:
/// `P = (Φ*Φ) ∘ conj(V Vᴴ)` and, for exact modes, `q = conj diag(V X* Φ)`
/// over all snapshots; for projected modes `q = conj diag(V₋ V_r Σ_r W)`
/// with the fit's SVD factors and `V₋` the Vandermonde matrix without its
/// last column. (PyDMD recomputes that SVD, of the data before TLSQ; its
/// factors' signs then need not match `W`'s, so the combination of TLSQ,
/// projected modes and optimal amplitudes is refused.)
fn optimal_amplitudes(
    data: Data<'_>,
    options: &CompatOptions,
    modes: &Mat<c64>,
    vals: &[c64],
    w: &Mat<c64>,
    side_v: MatRef<'_, c64>,
    side_sigma: &[f64],
    rank_deficient: bool,
) -> Result<Vec<c64>> {
    let n = data.shape().1;
    let r = vals.len();
    let vander = Mat::<c64>::from_fn(r, n, |k, j| eig_pow_signed(vals[k], j as i64));
    let gram: Mat<c64> = modes.adjoint() * modes;
    let vv: Mat<c64> = &vander * vander.adjoint();
    let p = Mat::<c64>::from_fn(r, r, |i, j| gram[(i, j)] * vv[(i, j)].conj());
    let all = match data {
        Data::Real(s) => to_complex(s),
        Data::Complex(s) => s.to_owned(),
    };
    let q: Vec<c64> = match options.modes {
        ModeKind::Exact => {
            // (X* Φ)[j, k], then q_k = conj Σ_j V_kj (X* Φ)_jk
            let xp: Mat<c64> = all.adjoint() * modes;
            (0..r)
                .map(|k| {
                    (0..n)
                        .map(|j| vander[(k, j)] * xp[(j, k)])
                        .sum::<c64>()
                        .conj()
                })
                .collect()
        }
        ModeKind::Projected => {
            // V_r diag(σ_r) W (n−1 × r), with the fit's own SVD factors
            let mut vs = side_v.to_owned();
            for (k, sk) in side_sigma.iter().enumerate() {
                for j in 0..n - 1 {
                    vs[(j, k)] *= *sk;
                }
            }
            let vsw: Mat<c64> = &vs * w;
            (0..r)
                .map(|k| {
                    (0..n - 1)
                        .map(|j| vander[(k, j)] * vsw[(j, k)])
                        .sum::<c64>()
                        .conj()
                })
                .collect()
        }
    };
    if rank_deficient {
        // the modes beyond the numerical rank share the eigenvalue 0, so
        // their Vandermonde rows coincide and P is singular: the
        // minimum-norm solution (numpy's solve, PyDMD's, would need P regular)
        return lstsq_complex(p.as_ref(), &q);
    }
    let rhs = Mat::<c64>::from_fn(r, 1, |k, _| q[k]);
    let b = p.partial_piv_lu().solve(&rhs);
    Ok((0..r).map(|k| b[(k, 0)]).collect())
}

/// One bin of a PyDMD-compatible mrDMD.
#[derive(Debug, Clone)]
pub struct CompatBin {
    /// Level `l`.
    pub level: usize,
    /// Bin (leaf) index within the level.
    pub leaf: usize,
    /// First column.
    pub start: usize,
    /// Number of columns.
    pub len: usize,
    /// The DMD of the bin's level-residual data, all modes.
    pub dmd: CompatDmd,
    /// Indices of the slow modes `|ln λ| < 2π · max_cycles / len`.
    pub slow: Vec<usize>,
}

/// A fitted PyDMD-compatible mrDMD: the bins of every level in PyDMD's
/// tree order (level by level, leaves left to right).
#[derive(Debug, Clone)]
pub struct CompatTree {
    /// All bins, `2^{L+1} − 1` of them.
    pub bins: Vec<CompatBin>,
    /// The effective deepest level `L`.
    pub max_level: usize,
    /// The requested level when it was lowered to PyDMD's cap.
    pub clamped_from: Option<usize>,
}

/// PyDMD's `MrDMD(dmd, max_level, max_cycles).fit(X)` with the options of
/// bin `(level, leaf)` given by `options(level, leaf)` (called for the
/// effective levels only, after the cap `trunc(log2(n/4)) + 1`).
pub fn fit_tree(
    data: Data<'_>,
    max_level: usize,
    max_cycles: f64,
    options: &(dyn Fn(usize, usize) -> CompatOptions + Sync),
) -> Result<CompatTree> {
    if !(max_cycles > 0.0 && max_cycles.is_finite()) {
        return Err(Error::InvalidParameter(format!(
            "max_cycles must be a positive number, got {max_cycles}"
        )));
    }
    let (m, n) = data.shape();
    if m == 0 || n == 0 {
        return Err(Error::Empty);
    }
    data.check_finite()?;
    let (max_level, clamped_from) = effective_max_level(n, max_level)?;
    for l in 0..=max_level {
        for (j, &(_, len)) in array_split(n, l).iter().enumerate() {
            if len < 2 {
                return Err(Error::TooFewSnapshots {
                    what: format!("level {l}, bin {j}"),
                    snapshots: len,
                    needed: 2,
                });
            }
            options(l, j).rank.validate()?;
        }
    }
    enum Work {
        Real(Mat<f64>),
        Complex(Mat<c64>),
    }
    let mut work = match data {
        Data::Real(x) => Work::Real(x.to_owned()),
        Data::Complex(x) => Work::Complex(x.to_owned()),
    };
    let mut bins = Vec::with_capacity((2usize << max_level) - 1);
    for l in 0..=max_level {
        let split = array_split(n, l);
        let fitted: Vec<Result<CompatBin>> = {
            let view = match &work {
                Work::Real(x) => Data::Real(x.as_ref()),
                Work::Complex(x) => Data::Complex(x.as_ref()),
            };
            split
                .par_iter()
                .enumerate()
                .map(|(j, &(start, len))| {
                    let sub = match view {
                        Data::Real(x) => Data::Real(x.subcols(start, len)),
                        Data::Complex(x) => Data::Complex(x.subcols(start, len)),
                    };
                    let opts = options(l, j);
                    check_supported(&opts)?;
                    if let Amplitudes::Snapshot(k) = opts.amplitudes {
                        if k >= len as i64 || k < -(len as i64) {
                            return Err(Error::InvalidParameter(format!(
                                "opt={k} is not a snapshot index for the {len} snapshots of level {l}, bin {j}"
                            )));
                        }
                    }
                    let dmd = CompatDmd::fit_unchecked(sub, &opts, None)?;
                    let rho = max_cycles / len as f64;
                    let slow = dmd
                        .eigenvalues
                        .iter()
                        .enumerate()
                        .filter(|(_, &v)| eig_ln(v).norm() < rho * 2.0 * std::f64::consts::PI)
                        .map(|(k, _)| k)
                        .collect();
                    Ok(CompatBin {
                        level: l,
                        leaf: j,
                        start,
                        len,
                        dmd,
                        slow,
                    })
                })
                .collect()
        };
        for bin in fitted {
            let bin = bin?;
            if !bin.slow.is_empty() {
                match &mut work {
                    Work::Real(x) => {
                        let rec = bin.dmd.reconstruct_selected_real(&bin.slow, bin.len);
                        let mut block = x.as_mut().subcols_mut(bin.start, bin.len);
                        block -= &rec;
                    }
                    Work::Complex(x) => {
                        let rec = bin.dmd.reconstruct_selected(&bin.slow, bin.len);
                        let mut block = x.as_mut().subcols_mut(bin.start, bin.len);
                        block -= &rec;
                    }
                }
            }
            bins.push(bin);
        }
    }
    Ok(CompatTree {
        bins,
        max_level,
        clamped_from,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dmd::{eig_pow, Dmd, DmdOptions};
    use crate::mrdmd::{Mrdmd, MrdmdOptions};

    /// Complex travelling waves `Σ_k a_k(x) λ_k^j` with known `λ_k` (not in
    /// conjugate pairs, so the data are genuinely complex).
    fn complex_waves(m: usize, n: usize, lambdas: &[c64]) -> Mat<c64> {
        Mat::from_fn(m, n, |i, j| {
            lambdas
                .iter()
                .enumerate()
                .map(|(k, &l)| {
                    let shape = c64::new(
                        ((i + 1) as f64 * (0.3 + k as f64)).sin(),
                        ((i * (k + 2)) as f64 * 0.17).cos(),
                    );
                    shape * eig_pow(l, j)
                })
                .sum()
        })
    }

    fn sorted(mut v: Vec<c64>) -> Vec<c64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    #[test]
    fn complex_data_recover_their_eigenvalues_and_reconstruct() {
        let lambdas = [
            c64::from_polar(1.0, 0.4),
            c64::from_polar(0.98, -1.1),
            c64::from_polar(0.995, 2.0),
        ];
        let data = complex_waves(30, 40, &lambdas);
        for modes in [ModeKind::Projected, ModeKind::Exact] {
            for amplitudes in [
                Amplitudes::FirstSnapshot,
                Amplitudes::Snapshot(-1),
                Amplitudes::Optimal,
            ] {
                let fit = CompatDmd::fit(
                    Data::Complex(data.as_ref()),
                    &CompatOptions {
                        // noise-free: the OHT would keep rounding-level values
                        rank: Rank::Fixed(3),
                        modes,
                        amplitudes,
                        ..Default::default()
                    },
                )
                .unwrap();
                assert_eq!(fit.rank, 3);
                for (g, w) in sorted(fit.eigenvalues.clone())
                    .iter()
                    .zip(sorted(lambdas.to_vec()))
                {
                    assert!((g - w).norm() < 1e-10, "{g} vs {w}");
                }
                // A W = W Λ with unit columns
                let aw: Mat<c64> = &fit.operator * &fit.eigenvectors;
                for k in 0..3 {
                    let norm: f64 = (0..3).map(|i| fit.eigenvectors[(i, k)].norm_sqr()).sum();
                    assert!((norm - 1.0).abs() < 1e-12);
                    for i in 0..3 {
                        assert!(
                            (aw[(i, k)] - fit.eigenvectors[(i, k)] * fit.eigenvalues[k]).norm()
                                < 1e-12
                        );
                    }
                }
                let all: Vec<usize> = (0..3).collect();
                let rec = fit.reconstruct_selected(&all, 40);
                let err = (&rec - &data).norm_l2() / data.norm_l2();
                if (modes, amplitudes) == (ModeKind::Projected, Amplitudes::Optimal) {
                    // PyDMD's projected optimal amplitudes weigh P over all n
                    // snapshots but q over the first n − 1, so even exact
                    // data are not reproduced: PyDMD 2025.8.1 gives
                    // 0.020542646925978 on these data
                    assert!((err - 0.020542646925978).abs() < 1e-9, "{err}");
                } else {
                    assert!(err < 1e-9, "{modes:?} {amplitudes:?}: {err}");
                }
            }
        }
    }

    /// The operator of complex data is `U* Y V Σ⁻¹` against a direct
    /// product of the SVD factors, and the OHT rank rule sees the complex
    /// singular values.
    #[test]
    fn complex_operator_is_the_projected_shift() {
        let lambdas = [c64::from_polar(1.0, 0.3), c64::from_polar(0.97, 1.3)];
        let mut state = 7u64;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let clean = complex_waves(50, 60, &lambdas);
        let data = Mat::<c64>::from_fn(50, 60, |i, j| {
            clean[(i, j)] + c64::new(noise(), noise()) * 1e-6
        });
        let fit = CompatDmd::fit(Data::Complex(data.as_ref()), &CompatOptions::default()).unwrap();
        assert_eq!(fit.rank, 2);
        let x = data.subcols(0, 59);
        let y = data.subcols(1, 59);
        let svd = x.thin_svd().unwrap();
        let u = svd.U().subcols(0, 2);
        let v = svd.V().subcols(0, 2);
        let s = svd.S().column_vector();
        let mut a: Mat<c64> = u.adjoint() * y * v;
        for k in 0..2 {
            for i in 0..2 {
                a[(i, k)] = a[(i, k)] / s[k];
            }
        }
        // singular vectors are unique up to phase: compare invariants
        let tr = |m: &Mat<c64>| m[(0, 0)] + m[(1, 1)];
        let det = |m: &Mat<c64>| m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        assert!((tr(&a) - tr(&fit.operator)).norm() < 1e-12);
        assert!((det(&a) - det(&fit.operator)).norm() < 1e-12);
    }

    /// Real data through the compat path give the real [`Dmd`]'s numbers
    /// bit for bit (same operations), and the same mrDMD as [`Mrdmd`].
    #[test]
    fn real_data_match_the_real_dmd_and_mrdmd() {
        let data = Mat::<f64>::from_fn(20, 90, |i, j| {
            let t = j as f64;
            ((0.05 + 0.01 * i as f64) * t).sin()
                + 0.4 * (0.7 * t + i as f64).cos()
                + 0.001 * ((i * 7 + j * 13) % 11) as f64
        });
        for modes in [ModeKind::Projected, ModeKind::Exact] {
            let real = Dmd::fit(
                data.as_ref(),
                &DmdOptions {
                    rank: Rank::Fixed(6),
                    modes,
                },
            )
            .unwrap();
            let compat = CompatDmd::fit(
                Data::Real(data.as_ref()),
                &CompatOptions {
                    rank: Rank::Fixed(6),
                    modes,
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(real.eigenvalues(), &compat.eigenvalues[..]);
            assert_eq!(real.amplitudes(), &compat.amplitudes[..]);
            let rm = real.modes();
            assert!((0..rm.nrows())
                .all(|i| (0..rm.ncols()).all(|j| rm[(i, j)] == compat.modes[(i, j)])));
        }
        let opts = MrdmdOptions {
            max_level: 3,
            ..Default::default()
        };
        let mr = Mrdmd::fit(data.as_ref(), &opts).unwrap();
        let tree = fit_tree(Data::Real(data.as_ref()), 3, 1.0, &|_, _| {
            CompatOptions::default()
        })
        .unwrap();
        let mut k = 0;
        for level in mr.levels() {
            for bin in level {
                let c = &tree.bins[k];
                assert_eq!(
                    (c.level, c.leaf, c.start, c.len),
                    (bin.level, bin.index, bin.start, bin.len)
                );
                assert_eq!(c.slow, bin.slow);
                assert_eq!(bin.dmd.eigenvalues(), &c.dmd.eigenvalues[..]);
                k += 1;
            }
        }
        assert_eq!(k, tree.bins.len());
    }

    /// A complex mrDMD: the slow modes of all levels plus the last level's
    /// residual are the data, per-bin options are honoured, and the cap is
    /// reported.
    #[test]
    fn complex_tree_reconstructs_and_takes_per_bin_options() {
        let lambdas = [
            c64::from_polar(1.0, 0.002),
            c64::from_polar(1.0, 0.05),
            c64::from_polar(0.999, 0.6),
        ];
        let data = complex_waves(16, 256, &lambdas);
        let tree = fit_tree(Data::Complex(data.as_ref()), 20, 1.0, &|l, _| {
            CompatOptions {
                rank: Rank::Fixed(4 - l.min(3)),
                ..Default::default()
            }
        })
        .unwrap();
        assert_eq!(tree.max_level, 7);
        assert_eq!(tree.clamped_from, Some(20));
        assert_eq!(tree.bins.len(), 255);
        for b in &tree.bins {
            assert_eq!(b.dmd.rank, 4 - b.level.min(3), "{} {}", b.level, b.leaf);
        }
        // level 0 removes the very slow wave: |ln λ| = 0.002 < 2π/256
        assert_eq!(tree.bins[0].slow.len(), 1);
        let mut rec = Mat::<c64>::zeros(16, 256);
        for b in &tree.bins {
            let part = b.dmd.reconstruct_selected(&b.slow, b.len);
            let mut block = rec.as_mut().subcols_mut(b.start, b.len);
            block += &part;
        }
        // with the remaining fast wave the slow reconstruction is partial;
        // its first level alone reproduces the slow wave
        let slow_wave = complex_waves(16, 256, &lambdas[..1]);
        let lvl0 = tree.bins[0]
            .dmd
            .reconstruct_selected(&tree.bins[0].slow, 256);
        let err = (&lvl0 - &slow_wave).norm_l2() / slow_wave.norm_l2();
        assert!(err < 0.05, "{err}");
        assert!(rec.norm_l2().is_finite());
    }

    #[test]
    fn tlsq_and_forward_backward_on_noise_free_data_keep_the_eigenvalues() {
        let lambdas = [c64::from_polar(1.0, 0.4), c64::from_polar(1.0, -0.9)];
        let data = complex_waves(12, 30, &lambdas);
        for (tlsq_rank, fb) in [(2usize, false), (0, true), (3, true)] {
            let fit = CompatDmd::fit(
                Data::Complex(data.as_ref()),
                &CompatOptions {
                    rank: Rank::Fixed(2),
                    tlsq_rank,
                    forward_backward: fb,
                    ..Default::default()
                },
            )
            .unwrap();
            for (g, w) in sorted(fit.eigenvalues.clone())
                .iter()
                .zip(sorted(lambdas.to_vec()))
            {
                // PyDMD's backward operator lives in the basis of Y's SVD,
                // the forward one in X's: on noise-free data the two bases
                // agree (up to signs that cancel here), to 1e-9
                assert!(
                    (g - w).norm() < 1e-8,
                    "tlsq {tlsq_rank} fb {fb}: {g} vs {w}"
                );
            }
        }
        // real data: the forward-backward root of a real matrix stays real
        let real = Mat::<f64>::from_fn(6, 40, |i, j| ((0.3 + 0.1 * i as f64) * j as f64).cos());
        let fit = CompatDmd::fit(
            Data::Real(real.as_ref()),
            &CompatOptions {
                rank: Rank::Fixed(4),
                forward_backward: true,
                ..Default::default()
            },
        )
        .unwrap();
        assert!((0..4).all(|i| (0..4).all(|j| fit.operator[(i, j)].im == 0.0)));
    }

    /// Exactly rank-2 data: the rank rules count the rounding-level
    /// singular values as PyDMD does, those modes get eigenvalue 0, the
    /// signal keeps its eigenvalues and the data are reproduced.
    #[test]
    fn rank_deficient_data_keep_the_rounding_modes_with_eigenvalue_zero() {
        let (l1, l2) = (0.97f64, -0.8f64);
        let data = Mat::<f64>::from_fn(12, 10, |i, j| {
            (i as f64 + 1.0).sin() * l1.powi(j as i32) + (0.3 * i as f64).cos() * l2.powi(j as i32)
        });
        for (rank, want) in [
            (Rank::Full, 9),
            (Rank::Fixed(7), 7),
            (Rank::Fixed(40), 9),
            (Rank::OptimalHardThreshold, 2),
            (Rank::Energy(0.9999999), 2),
        ] {
            for modes in [ModeKind::Projected, ModeKind::Exact] {
                let fit = CompatDmd::fit(
                    Data::Real(data.as_ref()),
                    &CompatOptions {
                        rank,
                        modes,
                        ..Default::default()
                    },
                )
                .unwrap();
                assert_eq!(fit.rank, want, "{rank:?}");
                assert_eq!(fit.eigenvalues.len(), want);
                let mut signal: Vec<f64> = fit
                    .eigenvalues
                    .iter()
                    .filter(|l| l.norm() > 1e-8)
                    .map(|l| {
                        assert!(l.im.abs() < 1e-12);
                        l.re
                    })
                    .collect();
                signal.sort_by(f64::total_cmp);
                assert_eq!(signal.len(), 2, "{rank:?} {:?}", fit.eigenvalues);
                assert!((signal[0] - l2).abs() < 1e-10 && (signal[1] - l1).abs() < 1e-10);
                assert!(fit
                    .eigenvalues
                    .iter()
                    .all(|l| l.norm() > 1e-8 || l.norm() < 1e-14));
                let all: Vec<usize> = (0..want).collect();
                let rec = fit.reconstruct_selected_real(&all, 10);
                let err = (&rec - &data).norm_l2() / data.norm_l2();
                assert!(err < 1e-10, "{rank:?} {modes:?}: {err}");
            }
        }
        // the forward-backward operator cannot invert rounding-level values
        let e = CompatDmd::fit(
            Data::Real(data.as_ref()),
            &CompatOptions {
                rank: Rank::Full,
                forward_backward: true,
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("invertible backward operator"),
            "{e}"
        );
        // all-zero data keep no mode
        let zero = Mat::<f64>::zeros(4, 6);
        let fit = CompatDmd::fit(Data::Real(zero.as_ref()), &CompatOptions::default()).unwrap();
        assert_eq!(fit.rank, 0);
    }

    /// Given SVDs: faer's own give `fit`'s result bit for bit; flipping the
    /// sign of one backward singular pair changes the forward-backward
    /// eigenvalues (PyDMD's result depends on those signs, which is why the
    /// Python layer passes LAPACK's); wrong shapes are refused.
    #[test]
    fn given_svds_drive_the_forward_backward_operator() {
        let mut state = 3u64;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let data = Mat::<f64>::from_fn(15, 60, |i, j| {
            let t = j as f64;
            (0.2 * t + i as f64).sin() + 0.5 * (0.9 * t + 0.3 * i as f64).cos() + 0.3 * noise()
        });
        let opts = CompatOptions {
            rank: Rank::Fixed(6),
            forward_backward: true,
            ..Default::default()
        };
        let factors = |m: MatRef<'_, f64>| {
            let (sigma, u, v) = svd_real(m).unwrap();
            SvdFactors::Real { sigma, u, v }
        };
        let (x, y) = (data.subcols(0, 59), data.subcols(1, 59));
        let given = GivenSvds {
            forward: factors(x),
            backward: factors(y),
        };
        let own = CompatDmd::fit(Data::Real(data.as_ref()), &opts).unwrap();
        let via = CompatDmd::fit_given(Data::Real(data.as_ref()), &opts, Some(&given)).unwrap();
        assert_eq!(own.eigenvalues, via.eigenvalues);
        let mut flipped = given.clone();
        if let SvdFactors::Real { u, v, .. } = &mut flipped.backward {
            for i in 0..u.nrows() {
                u[(i, 1)] = -u[(i, 1)];
            }
            for i in 0..v.nrows() {
                v[(i, 1)] = -v[(i, 1)];
            }
        }
        let other = CompatDmd::fit_given(Data::Real(data.as_ref()), &opts, Some(&flipped));
        let moved = match other {
            Ok(f) => sorted(f.eigenvalues)
                .iter()
                .zip(sorted(own.eigenvalues.clone()))
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max),
            Err(_) => f64::INFINITY,
        };
        assert!(moved > 1e-6, "{moved}");
        let short = GivenSvds {
            forward: factors(data.subcols(0, 58)),
            backward: factors(y),
        };
        let e = CompatDmd::fit_given(Data::Real(data.as_ref()), &opts, Some(&short)).unwrap_err();
        assert!(e.to_string().contains("given SVD of X"), "{e}");
    }

    #[test]
    fn sorted_eigenvalues_carry_their_modes() {
        let lambdas = [
            c64::from_polar(0.9, 0.4),
            c64::from_polar(1.0, -1.1),
            c64::from_polar(0.95, 2.0),
        ];
        let data = complex_waves(10, 25, &lambdas);
        let base = CompatOptions {
            rank: Rank::Fixed(3),
            ..Default::default()
        };
        let plain = CompatDmd::fit(Data::Complex(data.as_ref()), &base).unwrap();
        for order in [EigenOrder::Modulus, EigenOrder::RealThenImaginary] {
            let s = CompatDmd::fit(
                Data::Complex(data.as_ref()),
                &CompatOptions { order, ..base },
            )
            .unwrap();
            for w in s.eigenvalues.windows(2) {
                match order {
                    EigenOrder::Modulus => assert!(w[0].norm() <= w[1].norm()),
                    _ => assert!(w[0].re <= w[1].re),
                }
            }
            for (k, l) in s.eigenvalues.iter().enumerate() {
                let p = plain.eigenvalues.iter().position(|x| x == l).unwrap();
                // the least squares see the columns in another order: rounding
                assert!(
                    (s.amplitudes[k] - plain.amplitudes[p]).norm()
                        < 1e-12 * plain.amplitudes[p].norm().max(1.0)
                );
                assert!((s.modes[(3, k)] - plain.modes[(3, p)]).norm() < 1e-13);
            }
        }
    }

    #[test]
    fn bad_snapshot_index_is_an_error() {
        let data = Mat::<f64>::from_fn(3, 5, |i, j| (i + j) as f64);
        let e = CompatDmd::fit(
            Data::Real(data.as_ref()),
            &CompatOptions {
                amplitudes: Amplitudes::Snapshot(5),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("opt=5"), "{e}");
        let mut z = Mat::<c64>::zeros(2, 3);
        z[(1, 1)] = c64::new(0.0, f64::NAN);
        assert!(CompatDmd::fit(Data::Complex(z.as_ref()), &CompatOptions::default()).is_err());
    }
}
