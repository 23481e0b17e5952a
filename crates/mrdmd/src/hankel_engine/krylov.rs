//! The fast mode's eigen-solvers: a few top eigenpairs of a Gram operator
//! by block Krylov iteration, and a quantile of the rest of its spectrum by
//! stochastic Lanczos quadrature, using only products `G v` (FFT
//! correlations, `O(n log n)` each); no `L × L` matrix is formed.
//!
//! - **Top eigenpairs.** Krylov basis `[Ω, GΩ, G²Ω, …]` (block size `b`,
//!   full re-orthogonalisation), Rayleigh–Ritz on it; a Ritz pair
//!   `(θ, v)` is accepted when `‖Gv − θv‖ ≤ tol · θ`.
//! - **Median of the rest.** After deflating the accepted vectors `V`,
//!   `P G P` (`P = I − VVᵀ`) has the remaining eigenvalues only, a compact
//!   bulk; Lanczos from random unit `z ⊥ V` gives Gauss nodes `θ_j` and
//!   weights `(e₁ᵀu_j)²` whose average over probes estimates the spectral
//!   distribution (Ubaru, Chen & Saad, SIAM J. Matrix Anal. Appl. 38(4),
//!   2017, doi:10.1137/16M1104974). The quantile is read off the averaged
//!   step function (linear between nodes).

use faer::{Mat, Side};
use rayon::prelude::*;

use crate::error::{Error, Result};

/// A symmetric positive semi-definite operator `v ↦ G v` on blocks.
pub(crate) trait GramOperator: Sync {
    /// Dimension.
    fn dim(&self) -> usize;
    /// `G V` for the columns of `v`.
    fn apply(&self, v: &Mat<f64>) -> Mat<f64>;
}

/// Seeded Gaussian matrix (SplitMix64 + Box–Muller).
pub(crate) fn gaussian(rows: usize, cols: usize, seed: u64) -> Mat<f64> {
    let mut state = seed;
    let mut uni = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    Mat::from_fn(rows, cols, |_, _| {
        let (u, v) = (uni(), uni());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    })
}

/// `z −= B (Bᵀ z)`, twice (classical Gram–Schmidt with re-orthogonalisation).
fn project_out(z: &mut Mat<f64>, basis: &Mat<f64>) {
    if basis.ncols() == 0 {
        return;
    }
    for _ in 0..2 {
        let c: Mat<f64> = basis.transpose() * &*z;
        *z -= basis * &c;
    }
}

/// Orthonormal columns spanning `z` (thin QR), dropping directions whose
/// norm fell below `drop` of the largest.
fn orthonormalise(z: &Mat<f64>) -> Mat<f64> {
    let qr = z.qr();
    let q = qr.compute_thin_Q();
    let r = qr.thin_R();
    let big = (0..r.ncols().min(r.nrows()))
        .map(|k| r[(k, k)].abs())
        .fold(0.0, f64::max);
    let keep: Vec<usize> = (0..r.ncols().min(r.nrows()))
        .filter(|&k| r[(k, k)].abs() > 1e-10 * big)
        .collect();
    Mat::from_fn(q.nrows(), keep.len(), |i, c| q[(i, keep[c])])
}

/// The top eigenpairs found by block Krylov iteration.
pub(crate) struct TopPairs {
    /// Accepted eigenvalues, non-increasing.
    pub values: Vec<f64>,
    /// Their unit eigenvectors.
    pub vectors: Mat<f64>,
}

/// At least `want` top eigenpairs of `op` (fewer when the Krylov space
/// exhausts the dimension), each with relative residual `≤ tol`.
pub(crate) fn top_eigenpairs(
    op: &dyn GramOperator,
    want: usize,
    tol: f64,
    seed: u64,
) -> Result<TopPairs> {
    let n = op.dim();
    let want = want.min(n);
    let b = (want + want / 2 + 8).min(n);
    let max_dim = (12 * b).max(want + 200).min(n);
    let mut q = orthonormalise(&gaussian(n, b, seed));
    let mut aq = op.apply(&q);
    loop {
        // Rayleigh–Ritz on span(q)
        let t: Mat<f64> = q.transpose() * &aq;
        let t = Mat::from_fn(t.nrows(), t.ncols(), |i, j| 0.5 * (t[(i, j)] + t[(j, i)]));
        let evd = t
            .self_adjoint_eigen(Side::Lower)
            .map_err(|_| Error::NoConvergence("the Rayleigh-Ritz eigen-decomposition"))?;
        let m = t.nrows();
        let s = evd.S().column_vector();
        let u = evd.U();
        let order: Vec<usize> = (0..m).rev().collect();
        let k = want.min(m);
        let uk = Mat::from_fn(m, k, |i, c| u[(i, order[c])]);
        let theta: Vec<f64> = (0..k).map(|c| s[order[c]]).collect();
        let v: Mat<f64> = &q * &uk;
        let av: Mat<f64> = &aq * &uk;
        let converged = (0..k).all(|c| {
            let res = (0..n)
                .map(|i| (av[(i, c)] - theta[c] * v[(i, c)]).powi(2))
                .sum::<f64>()
                .sqrt();
            res <= tol * theta[c].abs().max(f64::MIN_POSITIVE) || theta[c] <= 0.0
        });
        if converged || q.ncols() + b > max_dim || q.ncols() >= n {
            return Ok(TopPairs {
                values: theta,
                vectors: v,
            });
        }
        // next block: G × (last block), orthogonalised against the basis
        let last = Mat::from_fn(n, b.min(q.ncols()), |i, c| {
            aq[(i, q.ncols() - b.min(q.ncols()) + c)]
        });
        let mut z = last;
        project_out(&mut z, &q);
        let z = orthonormalise(&z);
        if z.ncols() == 0 {
            return Ok(TopPairs {
                values: theta,
                vectors: v,
            });
        }
        let mut z = z;
        project_out(&mut z, &q);
        let z = orthonormalise(&z);
        let az = op.apply(&z);
        let nq = q.ncols();
        q = Mat::from_fn(n, nq + z.ncols(), |i, c| {
            if c < nq {
                q[(i, c)]
            } else {
                z[(i, c - nq)]
            }
        });
        aq = Mat::from_fn(n, nq + z.ncols(), |i, c| {
            if c < nq {
                aq[(i, c)]
            } else {
                az[(i, c - nq)]
            }
        });
    }
}

/// The value `t` with `above` eigenvalues of `P G P` above it, counted among
/// the `n − V.ncols()` eigenvalues orthogonal to `V` (stochastic Lanczos
/// quadrature with `probes` probes of `steps` steps).
pub(crate) fn deflated_quantile(
    op: &dyn GramOperator,
    v: &Mat<f64>,
    above: f64,
    probes: usize,
    steps: usize,
    seed: u64,
) -> Result<f64> {
    let all = spectral_nodes(op, v, probes, steps, seed)?;
    Ok(quantile_of(&all, above))
}

/// The stochastic Lanczos quadrature nodes of the spectrum of `op` deflated
/// by the orthonormal columns of `v`: `(value, expected number of
/// eigenvalues)` pairs, largest value first (the weights sum to
/// `dim − v.ncols()`).
pub(crate) fn spectral_nodes(
    op: &dyn GramOperator,
    v: &Mat<f64>,
    probes: usize,
    steps: usize,
    seed: u64,
) -> Result<Vec<(f64, f64)>> {
    let n = op.dim();
    let rest = (n - v.ncols()) as f64;
    let steps = steps.min(n - v.ncols()).max(1);
    let nodes: Vec<Vec<(f64, f64)>> = (0..probes)
        .into_par_iter()
        .map(|p| lanczos_nodes(op, v, steps, seed.wrapping_add(1 + p as u64)))
        .collect::<Result<_>>()?;
    let mut all: Vec<(f64, f64)> = nodes
        .into_iter()
        .flatten()
        .map(|(t, w)| (t, w * rest / probes as f64))
        .collect();
    all.sort_by(|a, b| b.0.total_cmp(&a.0));
    Ok(all)
}

/// The value with `above` expected eigenvalues above it, from
/// [`spectral_nodes`] (linear inside a node's mass).
pub(crate) fn quantile_of(all: &[(f64, f64)], above: f64) -> f64 {
    let mut cum = 0.0;
    let mut prev_value = all.first().map(|a| a.0).unwrap_or(0.0);
    for &(t, w) in all {
        if cum + w >= above {
            let frac = ((above - cum) / w).clamp(0.0, 1.0);
            return prev_value + (t - prev_value) * frac;
        }
        cum += w;
        prev_value = t;
    }
    all.last().map(|a| a.0).unwrap_or(0.0)
}

/// Expected number of eigenvalues above `t`, from [`spectral_nodes`].
pub(crate) fn count_above(all: &[(f64, f64)], t: f64) -> f64 {
    all.iter().filter(|a| a.0 > t).map(|a| a.1).sum()
}

fn lanczos_nodes(
    op: &dyn GramOperator,
    v: &Mat<f64>,
    steps: usize,
    seed: u64,
) -> Result<Vec<(f64, f64)>> {
    let n = op.dim();
    let mut z = gaussian(n, 1, seed);
    project_out(&mut z, v);
    let nz = z.norm_l2();
    if !(nz > 0.0) {
        return Ok(Vec::new());
    }
    z *= faer::Scale(1.0 / nz);
    let mut basis = Mat::<f64>::zeros(n, steps);
    let mut alpha = Vec::with_capacity(steps);
    let mut beta: Vec<f64> = Vec::with_capacity(steps);
    let mut qv = z;
    let mut m = 0;
    for j in 0..steps {
        for i in 0..n {
            basis[(i, j)] = qv[(i, 0)];
        }
        m = j + 1;
        let mut w = op.apply(&qv);
        project_out(&mut w, v);
        let a: f64 = (0..n).map(|i| w[(i, 0)] * qv[(i, 0)]).sum();
        alpha.push(a);
        // full re-orthogonalisation against the Lanczos basis
        let bj = basis.as_ref().subcols(0, j + 1).to_owned();
        project_out(&mut w, &bj);
        project_out(&mut w, v);
        let b = w.norm_l2();
        if j + 1 == steps || !(b > 1e-12 * a.abs().max(f64::MIN_POSITIVE)) {
            break;
        }
        beta.push(b);
        qv = w * faer::Scale(1.0 / b);
    }
    let t = super::kernels::dense_tridiagonal(&alpha, &beta);
    let evd = t
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| Error::NoConvergence("the Lanczos tridiagonal eigen-decomposition"))?;
    let s = evd.S().column_vector();
    let u = evd.U();
    Ok((0..m).map(|k| (s[k], u[(0, k)].powi(2))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Dense(Mat<f64>);
    impl GramOperator for Dense {
        fn dim(&self) -> usize {
            self.0.nrows()
        }
        fn apply(&self, v: &Mat<f64>) -> Mat<f64> {
            &self.0 * v
        }
    }

    #[test]
    fn top_pairs_and_quantile_of_a_spiked_spectrum() {
        // 6 spikes over a uniform bulk on [1, 2] (known eigenvalues)
        let n = 400;
        let mut lam: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 / (n - 1) as f64).collect();
        for (k, s) in [1e6, 3e5, 1e5, 2e4, 500.0, 40.0].iter().enumerate() {
            lam[n - 1 - k] = *s;
        }
        let q = orthonormalise(&gaussian(n, n, 5));
        let g = Mat::from_fn(n, n, |i, j| {
            (0..n).map(|k| q[(i, k)] * lam[k] * q[(j, k)]).sum()
        });
        let op = Dense(g);
        let top = top_eigenpairs(&op, 6, 1e-10, 9).unwrap();
        for (got, want) in top.values.iter().zip([1e6, 3e5, 1e5, 2e4, 500.0, 40.0]) {
            assert!((got - want).abs() < 1e-8 * want, "{got} vs {want}");
        }
        // median of the bulk (1.5): 197 of the 394 remaining eigenvalues above it
        let t = deflated_quantile(&op, &top.vectors, 197.0, 8, 60, 3).unwrap();
        // SLQ with 8 probes: a few per cent of the bulk width
        assert!((t - 1.5).abs() < 0.05, "median estimate {t}");
    }
}
