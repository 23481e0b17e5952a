//! Eigenvectors of the `r` largest eigenvalues of a symmetric tridiagonal
//! `T` by multiple relatively robust representations (MRRR; Dhillon &
//! Parlett 2004, the scheme of LAPACK `dstemr`/`dlarrv`, own code): `O(n)`
//! work per vector, no re-orthogonalisation, where divide and conquer's
//! last merge costs `n² r` (README "Engine").
//!
//! - **Root representation**: `T − σI = L D Lᵀ` with `σ` below the
//!   spectrum, so that `D > 0`. A positive definite `L D Lᵀ` (a bidiagonal
//!   Cholesky factor) determines every eigenvalue to high *relative*
//!   accuracy (Demmel & Kahan 1990), which is what the Gram matrices' graded
//!   spectra need: at paper scale the wanted eigenvalues span eight decades
//!   (`λ_r ≈ 3·10⁻⁸ λ_1`), where inverse iteration on `T` itself, accurate
//!   only to `ε‖T‖`, loses orthogonality.
//! - **Eigenvalues** of a representation to relative accuracy `4ε` by
//!   bisection on the signs of the pivots of the stationary qd transform
//!   `L D Lᵀ − x I = L₊ D₊ L₊ᵀ` (`dlaneg`), eight shifts per pass.
//! - **Singletons** (`relgap(λ) = min |λ − μ| / |λ| ≥` [`GAP_TOL`] among the
//!   other eigenvalues): the vector from the twisted factorisation
//!   `L D Lᵀ − λ I = N_k Δ_k N_kᵀ` at the twist `k = argmin |γ_k|`
//!   (`dlar1v`), `z_k = 1`, `z_i = −L₊ᵢ z_{i+1}` above, `z_{i+1} = −U₋ᵢ z_i`
//!   below, with Rayleigh-quotient corrections `γ_k / ‖z‖²`. Its error is
//!   `O(nε / relgap)` (Dhillon & Parlett), so vectors of different
//!   singletons are orthogonal to `O(nε / GAP_TOL)`.
//! - **Clusters** (consecutive eigenvalues closer than `GAP_TOL`): a child
//!   representation `L_c D_c L_cᵀ = L D Lᵀ − τ I` with `τ` just outside an
//!   end of the cluster (`dstqds`, the end with the smaller element growth,
//!   `dlarrf`), where the cluster's relative gaps are large; recursively.
//!
//! Nothing here is trusted blindly: every vector's residual `‖Tz − λz‖`
//! and its inner products with its eight nearest neighbours are checked,
//! and any failure (or a cluster that no shift separates, e.g. an exactly
//! multiple eigenvalue) returns `None`, for the caller to take divide and
//! conquer.

use faer::Mat;
use rayon::prelude::*;

/// Relative gap below which neighbouring eigenvalues form a cluster (the
/// `dlarrv` default `10⁻³`).
const GAP_TOL: f64 = 1e-3;

/// Most unwanted eigenvalues taken into the cluster of the last wanted one.
const EXTEND: usize = 16;

/// Deepest nesting of child representations before giving up.
const MAX_DEPTH: usize = 12;

/// Nearest neighbours (on each side) whose inner products are checked.
const CHECK_NEIGHBOURS: usize = 8;

/// Largest accepted `|z_iᵀ z_j|` among checked neighbours.
const ORTH_TOL: f64 = 1e-10;

/// A representation `L D Lᵀ = T − shift·I`.
struct Rep {
    d: Vec<f64>,
    l: Vec<f64>,
    /// `D_i L_i`
    ld: Vec<f64>,
    /// `D_i L_i²`
    lld: Vec<f64>,
    shift: f64,
}

impl Rep {
    fn new(d: Vec<f64>, l: Vec<f64>, shift: f64) -> Rep {
        let ld: Vec<f64> = l.iter().zip(&d).map(|(l, d)| l * d).collect();
        let lld: Vec<f64> = ld.iter().zip(&l).map(|(ld, l)| ld * l).collect();
        Rep {
            d,
            l,
            ld,
            lld,
            shift,
        }
    }

    fn n(&self) -> usize {
        self.d.len()
    }

    /// `L D Lᵀ − τ I = L₊ D₊ L₊ᵀ` (differential stationary qd, `dstqds`),
    /// `None` on a zero or non-finite pivot.
    fn shifted(&self, tau: f64) -> Option<Rep> {
        let n = self.n();
        let mut dp = vec![0.0; n];
        let mut lp = vec![0.0; n - 1];
        let mut s = -tau;
        for i in 0..n - 1 {
            dp[i] = self.d[i] + s;
            lp[i] = self.ld[i] / dp[i];
            s = lp[i] * self.l[i] * s - tau;
        }
        dp[n - 1] = self.d[n - 1] + s;
        if dp.iter().chain(&lp).all(|v| v.is_finite()) && dp.iter().all(|&v| v != 0.0) {
            Some(Rep::new(dp, lp, self.shift + tau))
        } else {
            None
        }
    }
}

/// Shifts per bisection pass: independent recurrences whose divisions
/// overlap in the pipeline (each lane's chain is latency-bound).
const LANES: usize = 8;

/// Number of eigenvalues of `L D Lᵀ` below each of [`LANES`] shifts (`dlaneg`:
/// signs of the stationary qd pivots; a zero pivot counts as negative and is
/// replaced by `−pivmin`).
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn negcount(d: &[f64], lld: &[f64], x: [f64; LANES], pivmin: f64) -> [usize; LANES] {
    let n = d.len();
    let mut s = [0.0f64; LANES];
    let mut cnt = [0u64; LANES];
    for l in 0..LANES {
        s[l] = -x[l];
    }
    for i in 0..n - 1 {
        let mut dp = [0.0f64; LANES];
        for l in 0..LANES {
            dp[l] = d[i] + s[l];
            let neg = dp[l] < 0.0 || dp[l].abs() < pivmin;
            cnt[l] += neg as u64;
            if dp[l].abs() < pivmin {
                dp[l] = -pivmin;
            }
            s[l] = lld[i] * s[l] / dp[l] - x[l];
        }
    }
    let mut out = [0usize; LANES];
    for l in 0..LANES {
        let dp = d[n - 1] + s[l];
        out[l] = cnt[l] as usize + (dp < 0.0 || dp.abs() < pivmin) as usize;
    }
    out
}

/// An eigenvalue of a representation: its index (ascending, among all `n`),
/// its value and a bound on its error.
#[derive(Clone, Copy, Debug)]
struct Eig {
    index: usize,
    value: f64,
    err: f64,
}

/// Refines the eigenvalues `guess` (index, approximate value, error bound)
/// of `rep` by bisection to relative accuracy `4ε`, [`LANES`] at a time. `None`
/// when a bracket cannot be found.
fn bisect(rep: &Rep, guess: &[Eig], pivmin: f64) -> Option<Vec<Eig>> {
    let rtol = 4.0 * f64::EPSILON;
    let mut out = Vec::with_capacity(guess.len());
    for chunk in guess.chunks(LANES) {
        let m = chunk.len();
        let mut lo = [0.0f64; LANES];
        let mut hi = [0.0f64; LANES];
        let mut idx = [0usize; LANES];
        let mut w = [0.0f64; LANES];
        for l in 0..LANES {
            let g = chunk[l.min(m - 1)];
            idx[l] = g.index;
            w[l] = g.err.max(f64::EPSILON * g.value.abs()).max(pivmin);
            lo[l] = g.value - w[l];
            hi[l] = g.value + w[l];
        }
        // brackets: count(lo) ≤ index < count(hi)
        let mut tries = 0;
        loop {
            let cl = negcount(&rep.d, &rep.lld, lo, pivmin);
            let ch = negcount(&rep.d, &rep.lld, hi, pivmin);
            let mut ok = true;
            for l in 0..LANES {
                if cl[l] > idx[l] {
                    w[l] *= 4.0;
                    lo[l] -= w[l];
                    ok = false;
                }
                if ch[l] <= idx[l] {
                    w[l] *= 4.0;
                    hi[l] += w[l];
                    ok = false;
                }
            }
            if ok {
                break;
            }
            tries += 1;
            if tries > 60 {
                return None;
            }
        }
        for _ in 0..128 {
            let mut done = true;
            let mut mid = [0.0f64; LANES];
            for l in 0..LANES {
                mid[l] = 0.5 * (lo[l] + hi[l]);
                if hi[l] - lo[l] > rtol * lo[l].abs().max(hi[l].abs()) + pivmin {
                    done = false;
                }
            }
            if done {
                break;
            }
            let c = negcount(&rep.d, &rep.lld, mid, pivmin);
            for l in 0..LANES {
                if c[l] > idx[l] {
                    hi[l] = mid[l];
                } else {
                    lo[l] = mid[l];
                }
            }
        }
        for l in 0..m {
            out.push(Eig {
                index: idx[l],
                value: 0.5 * (lo[l] + hi[l]),
                err: 0.5 * (hi[l] - lo[l]),
            });
        }
    }
    Some(out)
}

/// The unit eigenvector of `rep` for its eigenvalue `e` by the twisted
/// factorisation at the twist of least `|γ|` (`dlar1v`), with up to three
/// Rayleigh-quotient corrections while they stay inside `e`'s bracket.
fn twisted_vector(rep: &Rep, e: Eig, pivmin: f64) -> Vec<f64> {
    let n = rep.n();
    let mut lam = e.value;
    let mut s = vec![0.0; n];
    let mut lp = vec![0.0; n];
    let mut p = vec![0.0; n];
    let mut um = vec![0.0; n];
    let mut z = vec![0.0; n];
    let fix = |v: f64| if v.abs() < pivmin { -pivmin } else { v };
    for _ in 0..4 {
        // stationary: L D Lᵀ − λ = L₊ D₊ L₊ᵀ, s_i = D₊ᵢ − D_i (down), and
        // progressive: L D Lᵀ − λ = U₋ D₋ U₋ᵀ, p_i = D₋ᵢ − D_{i−1} L²_{i−1}
        // (up), in one loop: two independent division chains overlap
        let mut si = -lam;
        let mut pi = rep.d[n - 1] - lam;
        p[n - 1] = pi;
        for j in 0..n - 1 {
            s[j] = si;
            let dp = fix(rep.d[j] + si);
            lp[j] = rep.ld[j] / dp;
            si = lp[j] * rep.l[j] * si - lam;
            let i = n - 2 - j;
            let dm = fix(rep.lld[i] + pi);
            let t = rep.d[i] / dm;
            um[i] = rep.l[i] * t;
            pi = pi * t - lam;
            p[i] = pi;
        }
        s[n - 1] = si;
        // γ_k = s_k + p_k + λ
        let mut k = 0;
        let mut gmin = f64::INFINITY;
        for i in 0..n {
            let g = s[i] + p[i] + lam;
            if g.abs() < gmin.abs() || (gmin.is_infinite() && g.is_finite()) {
                gmin = g;
                k = i;
            }
        }
        z[k] = 1.0;
        for i in (0..k).rev() {
            z[i] = if z[i + 1] != 0.0 {
                -lp[i] * z[i + 1]
            } else if i + 2 < n && rep.ld[i] != 0.0 {
                -(rep.ld[i + 1] / rep.ld[i]) * z[i + 2]
            } else {
                0.0
            };
        }
        for i in k..n - 1 {
            z[i + 1] = if z[i] != 0.0 {
                -um[i] * z[i]
            } else if i >= 1 && rep.ld[i] != 0.0 {
                -(rep.ld[i - 1] / rep.ld[i]) * z[i - 1]
            } else {
                0.0
            };
        }
        let nrm2: f64 = super::kernels::dot(&z, &z);
        let rqc = gmin / nrm2;
        let next = lam + rqc;
        // a singleton's neighbours are at least GAP_TOL·|λ| away
        let inside = (next - e.value).abs() <= (2.0 * e.err).max(0.1 * GAP_TOL * e.value.abs());
        if rqc.abs() <= 0.5 * f64::EPSILON * lam.abs() || !inside || !rqc.is_finite() {
            break;
        }
        lam = next;
    }
    let nrm = super::kernels::dot(&z, &z).sqrt();
    for v in z.iter_mut() {
        *v /= nrm;
    }
    z
}

/// Relative gap between neighbouring eigenvalues `a < b` of a representation.
fn relgap(a: f64, b: f64) -> f64 {
    (b - a) / a.abs().max(b.abs())
}

/// Maximal runs of `eigs` (ascending) whose neighbours are closer than
/// [`GAP_TOL`].
fn groups(eigs: &[Eig]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=eigs.len() {
        if i == eigs.len() || relgap(eigs[i - 1].value, eigs[i].value) >= GAP_TOL {
            out.push(start..i);
            start = i;
        }
    }
    out
}

/// A child representation for the cluster `c` (ascending) of `rep`: the shift
/// just outside the end with the smaller element growth (`dlarrf`).
fn child(rep: &Rep, c: &[Eig], spdiam: f64) -> Option<Rep> {
    let (first, last) = (c[0], c[c.len() - 1]);
    let width = last.value - first.value;
    let mut best: Option<(f64, Rep)> = None;
    for j in 0..6 {
        let fac = 4f64.powi(j);
        let margin =
            |e: Eig| fac * (2.0 * e.err + 4.0 * f64::EPSILON * e.value.abs()).max(1e-6 * width);
        for tau in [first.value - margin(first), last.value + margin(last)] {
            if let Some(ch) = rep.shifted(tau) {
                let growth = ch.d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                if growth <= 8.0 * spdiam {
                    return Some(ch);
                }
                if best.as_ref().is_none_or(|(g, _)| growth < *g) {
                    best = Some((growth, ch));
                }
            }
        }
    }
    best.map(|(_, ch)| ch)
}

/// Vectors of the eigenvalues `eigs` (ascending, refined in `rep`):
/// singletons directly, clusters through child representations.
fn vectors(
    rep: &Rep,
    eigs: &[Eig],
    depth: usize,
    spdiam: f64,
    pivmin: f64,
) -> Option<Vec<(usize, Vec<f64>)>> {
    let gs = groups(eigs);
    let parts: Vec<Option<Vec<(usize, Vec<f64>)>>> = gs
        .par_iter()
        .map(|g| {
            if g.len() == 1 {
                let e = eigs[g.start];
                return Some(vec![(e.index, twisted_vector(rep, e, pivmin))]);
            }
            if depth >= MAX_DEPTH {
                return None;
            }
            let c = &eigs[g.clone()];
            let ch = child(rep, c, spdiam)?;
            let tau = ch.shift - rep.shift;
            let guess: Vec<Eig> = c
                .iter()
                .map(|e| Eig {
                    index: e.index,
                    value: e.value - tau,
                    err: e.err + 4.0 * f64::EPSILON * (e.value.abs() + tau.abs()),
                })
                .collect();
            let refined = bisect(&ch, &guess, pivmin)?;
            let mut vs = vectors(&ch, &refined, depth + 1, spdiam, pivmin)?;
            if depth == 0 {
                lowdin(&mut vs);
            }
            Some(vs)
        })
        .collect();
    let mut out = Vec::with_capacity(eigs.len());
    for p in parts {
        out.extend(p?);
    }
    Some(out)
}

/// Symmetric re-orthogonalisation of a cluster's vectors to first order,
/// `Z ← Z (I − E/2)` with `E = ZᵀZ − I`, which leaves `I + O(‖E‖²)`.
///
/// MRRR's vectors in a cluster are orthogonal only to `O(ε / relgap)` of
/// the cluster's own gaps (`≈ 10⁻¹¹` for the relative gaps `≈ 10⁻⁵` of the
/// paper-scale Grams), because the child representation is exact for a
/// parent perturbed by `O(ε)` relatively; the correction moves each vector
/// by `O(‖E‖)` inside the cluster's invariant subspace (the vectors'
/// eigenvalues agree to the cluster's width), so residuals stay as they were
/// and orthogonality comes down to the rounding of `E` (`≈ 10⁻¹⁴`).
fn lowdin(vs: &mut [(usize, Vec<f64>)]) {
    let m = vs.len();
    let n = vs[0].1.len();
    let z = Mat::from_fn(n, m, |i, j| vs[j].1[i]);
    let mut e = Mat::<f64>::zeros(m, m);
    faer::linalg::matmul::matmul(
        e.as_mut(),
        faer::Accum::Replace,
        z.transpose(),
        z.as_ref(),
        1.0,
        faer::Par::Seq,
    );
    for j in 0..m {
        e[(j, j)] -= 1.0;
    }
    let mut zc = z.clone();
    faer::linalg::matmul::matmul(
        zc.as_mut(),
        faer::Accum::Add,
        z.as_ref(),
        e.as_ref(),
        -0.5,
        faer::Par::Seq,
    );
    for (j, (_, v)) in vs.iter_mut().enumerate() {
        for (i, x) in v.iter_mut().enumerate() {
            *x = zc[(i, j)];
        }
    }
}

/// Eigenvectors (columns, in the order of `vals_desc`) of the tridiagonal
/// `(d, e)` (`e.len() + 1 == d.len()`) for its `r` largest eigenvalues;
/// `vals_desc` holds all `n` eigenvalues, non-increasing, each within a small
/// multiple of `ε‖T‖` (those of the root-free QL). `None` when MRRR cannot
/// vouch for its result (see the module docs).
pub(crate) fn top_vectors(d: &[f64], e: &[f64], vals_desc: &[f64], r: usize) -> Option<Mat<f64>> {
    let n = d.len();
    assert!(n >= 2 && e.len() + 1 == n && vals_desc.len() == n && r <= n);
    if r == 0 {
        return Some(Mat::zeros(n, 0));
    }
    if !d.iter().chain(e).all(|v| v.is_finite()) {
        return None;
    }
    let eps = f64::EPSILON;
    let tnorm = super::kernels::tridiagonal_norm(d, e);
    if tnorm == 0.0 {
        return None;
    }
    let emax2 = e.iter().fold(0.0f64, |m, v| m.max(v * v));
    let pivmin = f64::MIN_POSITIVE * emax2.max(1.0) * 16.0;
    let spdiam = vals_desc[0] - vals_desc[n - 1];
    let abs_err = 16.0 * eps * tnorm * (n as f64).sqrt();

    // root: T − σI = L D Lᵀ positive definite
    let lmin = vals_desc[n - 1];
    let mut sigma = lmin.min(0.0) - abs_err;
    let root = (0..8).find_map(|_| {
        let mut dd = vec![0.0; n];
        let mut l = vec![0.0; n - 1];
        dd[0] = d[0] - sigma;
        for i in 0..n - 1 {
            l[i] = e[i] / dd[i];
            dd[i + 1] = d[i + 1] - sigma - l[i] * e[i];
        }
        if dd.iter().all(|&v| v > 0.0 && v.is_finite()) {
            Some(Rep::new(dd, l, sigma))
        } else {
            sigma -= 16.0 * abs_err.max(lmin.abs());
            None
        }
    })?;
    let sigma = root.shift;

    // the wanted eigenvalues, plus up to `EXTEND` unwanted ones below when
    // the last wanted one may be in a cluster with them (its vector's
    // accuracy needs the cluster's child representation; the noise floor
    // below is one long chain of close eigenvalues, so the run is cut: the
    // last wanted eigenvalue is then far, relatively, from the first left
    // out in the child). Ascending index a = n − 1 − k.
    let relative = |k: usize| vals_desc[k] - sigma;
    let mut lowest = r - 1;
    while lowest + 1 < n.min(r + EXTEND)
        && relative(lowest) - relative(lowest + 1) - 2.0 * abs_err
            < 2.0 * GAP_TOL * relative(lowest)
    {
        lowest += 1;
    }
    let guess: Vec<Eig> = (0..=lowest)
        .rev()
        .map(|k| Eig {
            index: n - 1 - k,
            value: relative(k),
            err: abs_err,
        })
        .collect();
    let t0 = std::time::Instant::now();
    let refined: Vec<Eig> = guess
        .par_chunks(16)
        .map(|c| bisect(&root, c, pivmin))
        .collect::<Option<Vec<Vec<Eig>>>>()?
        .concat();
    let t1 = std::time::Instant::now();
    let mut vecs = vectors(&root, &refined, 0, spdiam, pivmin)?;
    let t2 = std::time::Instant::now();
    vecs.sort_by_key(|(a, _)| std::cmp::Reverse(*a));
    let wanted = &vecs[..r];

    // checks: residual against T, orthogonality among neighbours
    let res_tol = 1e3 * eps * tnorm;
    let lam: Vec<f64> = refined.iter().rev().map(|x| x.value + sigma).collect();
    let ok = wanted.par_iter().enumerate().all(|(k, (_, z))| {
        let res = super::kernels::tridiagonal_residual(d, e, lam[k], z);
        if !(res <= res_tol) {
            return false;
        }
        (k + 1..(k + 1 + CHECK_NEIGHBOURS).min(r))
            .all(|j| super::kernels::dot(z, &wanted[j].1).abs() <= ORTH_TOL)
    });
    if super::trace_on() {
        eprintln!("mrdmd trace: MRRR n {n} r {r} (+{} in the last cluster): eigenvalues {:.2} s, vectors {:.2} s, checks {:.2} s", lowest + 1 - r, (t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64(), t2.elapsed().as_secs_f64());
    }
    if !ok {
        return None;
    }
    Some(Mat::from_fn(n, r, |i, k| wanted[k].1[i]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hankel_engine::kernels::{
        dense_tridiagonal, pwk_eigenvalues, tridiagonal_norm, tridiagonal_residual,
    };

    fn xorshift(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed | 1;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// `T = B Bᵀ` for a lower bidiagonal `B` whose entries fall off
    /// geometrically by `decades` over the matrix: a positive definite
    /// tridiagonal with a graded spectrum, like the Gram matrices'.
    fn graded(n: usize, decades: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut u = xorshift(seed);
        let a: Vec<f64> = (0..n)
            .map(|i| (0.5 + u()) * 10f64.powf(-decades * i as f64 / n as f64))
            .collect();
        let b: Vec<f64> = (0..n - 1)
            .map(|i| (0.5 + u()) * 10f64.powf(-decades * i as f64 / n as f64))
            .collect();
        // (B Bᵀ)_{ii} = a_i² + b_{i−1}², (B Bᵀ)_{i+1,i} = b_i a_i
        let d = (0..n)
            .map(|i| a[i] * a[i] + if i > 0 { b[i - 1] * b[i - 1] } else { 0.0 })
            .collect();
        let e = (0..n - 1).map(|i| b[i] * a[i]).collect();
        (d, e)
    }

    /// `diag(T, T)` (every eigenvalue of `T` twice).
    fn glued(d: &[f64], e: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let dd = [d, d].concat();
        let de = [e, &[0.0], e].concat();
        (dd, de)
    }

    fn sorted_desc(d: &[f64], e: &[f64]) -> Vec<f64> {
        let mut v = pwk_eigenvalues(d, e).unwrap();
        v.sort_by(|x, y| y.total_cmp(x));
        v
    }

    /// Largest `‖Tz − λz‖ / ‖T‖` over the columns and `|ZᵀZ − I|`.
    fn quality(d: &[f64], e: &[f64], vals: &[f64], z: &Mat<f64>) -> (f64, f64) {
        let tnorm = tridiagonal_norm(d, e);
        let mut res = 0.0f64;
        for k in 0..z.ncols() {
            let zk = z.col(k).try_as_col_major().unwrap().as_slice();
            res = res.max(tridiagonal_residual(d, e, vals[k], zk) / tnorm);
        }
        let g = z.transpose() * z;
        let mut orth = 0.0f64;
        for j in 0..g.ncols() {
            for i in 0..g.nrows() {
                let target = if i == j { 1.0 } else { 0.0 };
                orth = orth.max((g[(i, j)] - target).abs());
            }
        }
        (res, orth)
    }

    #[test]
    fn graded_spectra_give_orthonormal_eigenvectors() {
        for &(n, decades, r) in &[(200usize, 4.0, 60usize), (700, 8.0, 250), (1500, 8.0, 1500)] {
            let (d, e) = graded(n, decades, n as u64);
            let vals = sorted_desc(&d, &e);
            let z = top_vectors(&d, &e, &vals, r).expect("MRRR declined a graded spectrum");
            let (res, orth) = quality(&d, &e, &vals, &z);
            assert!(res <= 1e-13, "n {n}: residual {res:e}");
            assert!(orth <= 1e-12, "n {n}: orthogonality {orth:e}");
        }
    }

    #[test]
    fn small_eigenvalues_keep_relative_accuracy() {
        // eigenvalues down to 1e-16 ‖T‖: the vector of the smallest wanted
        // one against faer's dense solver (it is well separated relatively)
        let n = 160;
        let (d, e) = graded(n, 8.0, 7);
        let vals = sorted_desc(&d, &e);
        let z = top_vectors(&d, &e, &vals, n).expect("declined");
        let t = dense_tridiagonal(&d, &e);
        let evd = t.self_adjoint_eigen(faer::Side::Lower).unwrap();
        let u = evd.U();
        // faer ascending; ours descending: the top half, whose absolute gaps
        // are large enough for faer's vectors to be accurate
        for k in 0..n / 2 {
            let c: f64 = (0..n).map(|i| u[(i, n - 1 - k)] * z[(i, k)]).sum();
            assert!((c.abs() - 1.0).abs() <= 1e-10, "k {k}: |cos| {}", c.abs());
        }
        let (_, orth) = quality(&d, &e, &vals, &z);
        assert!(orth <= 1e-12, "orthogonality {orth:e}");
    }

    #[test]
    fn tight_clusters_are_resolved_or_declined() {
        // Wilkinson's W⁺ (pairs agreeing to many digits) and a glued copy of
        // one matrix (exactly double eigenvalues): vectors are either
        // orthonormal eigenvectors or refused
        let m = 40;
        let wd: Vec<f64> = (0..2 * m + 1)
            .map(|i| (m as f64 - i as f64).abs() + 1.0)
            .collect();
        let we = vec![1.0; 2 * m];
        let (gd, ge) = graded(150, 3.0, 3);
        let (dd, de) = glued(&gd, &ge);
        for (d, e) in [(wd, we), (dd, de)] {
            let vals = sorted_desc(&d, &e);
            let r = d.len() / 2;
            if let Some(z) = top_vectors(&d, &e, &vals, r) {
                let (res, orth) = quality(&d, &e, &vals, &z);
                assert!(res <= 1e-12, "residual {res:e}");
                assert!(orth <= 1e-10, "orthogonality {orth:e}");
            }
        }
    }

    #[test]
    fn nearly_split_and_uniform_spectra_are_resolved_or_declined() {
        // off-diagonals down to 1e-200 (blocks that almost decouple), a
        // 1-2-1 matrix (eigenvalues 2 − 2cos(kπ/(n+1)), dense near both
        // ends) and random entries with an indefinite spectrum
        let n = 300;
        let mut u = xorshift(11);
        let (gd, ge) = graded(n, 6.0, 5);
        let tiny: Vec<f64> = ge
            .iter()
            .enumerate()
            .map(|(i, &x)| if i % 37 == 36 { x * 1e-200 } else { x })
            .collect();
        let cases: Vec<(Vec<f64>, Vec<f64>)> = vec![
            (gd.clone(), tiny),
            (vec![2.0; n], vec![-1.0; n - 1]),
            (
                (0..n).map(|_| u() - 0.5).collect(),
                (0..n - 1).map(|_| u() - 0.5).collect(),
            ),
        ];
        let mut resolved = 0;
        for (c, (d, e)) in cases.iter().enumerate() {
            let vals = sorted_desc(d, e);
            for r in [10usize, n / 2, n] {
                if let Some(z) = top_vectors(d, e, &vals, r) {
                    let (res, orth) = quality(d, e, &vals, &z);
                    assert!(res <= 1e-13, "case {c} r {r}: residual {res:e}");
                    assert!(orth <= 1e-10, "case {c} r {r}: orthogonality {orth:e}");
                    resolved += 1;
                }
            }
        }
        // none of these needs the fallback (all nine resolved when written)
        assert_eq!(resolved, 9, "MRRR declined {} of 9", 9 - resolved);
    }

    #[test]
    fn exact_double_eigenvalues_are_declined() {
        let (gd, ge) = graded(150, 3.0, 3);
        let (d, e) = glued(&gd, &ge);
        let vals = sorted_desc(&d, &e);
        assert!(top_vectors(&d, &e, &vals, 20).is_none());
    }
}
