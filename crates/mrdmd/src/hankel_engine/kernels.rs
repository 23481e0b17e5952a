//! Small kernels shared by the eigensolvers of the `hankel` engine
//! ([`symeig`](super::symeig), [`mrrr`](super::mrrr),
//! [`two_stage`](super::two_stage), [`krylov`](super::krylov)) and their
//! tests: the dot product, the norm, residual and dense form of a symmetric
//! tridiagonal matrix, and all its eigenvalues by the Pal–Walker–Kahan QL
//! iteration (used by [`symeig`](super::symeig) and as the tests' reference).
//!
//! What it may touch: nothing of the engine. It sits below the eigensolvers
//! and imports none of them, so their dependency graph is a DAG (`symeig` →
//! `mrrr`, `two_stage`, `last_merge`; all of them → `kernels`). The code was
//! moved here unchanged from `symeig.rs` (issue 26).
//!
//! Conventions: a tridiagonal `T` is given by its diagonal `d` and
//! sub-diagonal `e` with `e.len() + 1 == d.len()`.

use faer::Mat;

/// `aᵀb` with eight partial sums (vectorises; a plain `sum()` of f64 does not).
/// Inlined into its callers so that it takes their instruction set.
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let (ac, at) = a.split_at(a.len() / 8 * 8);
    let (bc, bt) = b.split_at(ac.len());
    for (x, y) in ac.chunks_exact(8).zip(bc.chunks_exact(8)) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = acc.iter().sum::<f64>();
    for (x, y) in at.iter().zip(bt) {
        s += x * y;
    }
    s
}

/// `‖T‖_∞ = max_i (|e_{i−1}| + |d_i| + |e_i|)` of the tridiagonal `(d, e)`
/// (`e.len() + 1 == d.len()`).
pub(crate) fn tridiagonal_norm(d: &[f64], e: &[f64]) -> f64 {
    let n = d.len();
    (0..n)
        .map(|i| {
            let below = if i > 0 { e[i - 1].abs() } else { 0.0 };
            let above = if i + 1 < n { e[i].abs() } else { 0.0 };
            below + d[i].abs() + above
        })
        .fold(0.0, f64::max)
}

/// `‖T z − λ z‖₂` for the tridiagonal `(d, e)` (`e.len() + 1 == d.len()`).
pub(crate) fn tridiagonal_residual(d: &[f64], e: &[f64], lambda: f64, z: &[f64]) -> f64 {
    let n = d.len();
    let mut res2 = 0.0;
    for i in 0..n {
        let mut t = (d[i] - lambda) * z[i];
        if i > 0 {
            t += e[i - 1] * z[i - 1];
        }
        if i + 1 < n {
            t += e[i] * z[i + 1];
        }
        res2 += t * t;
    }
    res2.sqrt()
}

/// The tridiagonal `(d, e)` (`e.len() + 1 == d.len()`) as a dense matrix.
pub(crate) fn dense_tridiagonal(d: &[f64], e: &[f64]) -> Mat<f64> {
    let n = d.len();
    Mat::from_fn(n, n, |i, j| {
        if i == j {
            d[i]
        } else if i == j + 1 {
            e[j]
        } else if j == i + 1 {
            e[i]
        } else {
            0.0
        }
    })
}

/// All eigenvalues (unsorted) of the symmetric tridiagonal matrix with
/// diagonal `d` and sub-diagonal `e` (`e.len() == d.len() − 1`) by the
/// Pal–Walker–Kahan root-free QL iteration (the algorithm of LAPACK
/// `dsterf`; Parlett, *The Symmetric Eigenvalue Problem*, §8.15): it works on
/// the squares `e_i²`, so a step needs no square root and one division per
/// row, several times cheaper than the Givens-rotation QR it replaces.
///
/// The matrix is scaled to `max |T_ij| = 1` first (no overflow of `e²`); an
/// off-diagonal is dropped when `|e_m| ≤ ε (|d_m| + |d_{m+1}|)`; each
/// unreduced block is iterated bottom-up or, reversed, top-down so that the
/// iteration starts at its smaller end; Wilkinson shifts from the leading
/// 2 × 2; 2 × 2 blocks are solved directly. Eigenvalues carry an absolute
/// error of a small multiple of `ε‖T‖` (backward stable). `None` after
/// `30 n` iterations without convergence or on a non-finite entry.
pub(crate) fn pwk_eigenvalues(d: &[f64], e: &[f64]) -> Option<Vec<f64>> {
    let n = d.len();
    assert!(e.len() + 1 == n || n == 0);
    if !d.iter().chain(e).all(|v| v.is_finite()) {
        return None;
    }
    let anorm = d.iter().chain(e).fold(0.0f64, |m, v| m.max(v.abs()));
    if anorm == 0.0 {
        return Some(vec![0.0; n]);
    }
    let mut d: Vec<f64> = d.iter().map(|v| v / anorm).collect();
    let mut e2: Vec<f64> = e.iter().map(|v| (v / anorm).powi(2)).collect();
    let mut budget = 30 * n;
    let mut start = 0;
    while start < n {
        // the unreduced block [start, end]
        let mut end = start;
        while end + 1 < n && !negligible(e2[end], d[end], d[end + 1]) {
            end += 1;
        }
        if end + 1 < n {
            e2[end] = 0.0;
        }
        let (db, eb) = (&mut d[start..=end], &mut e2[start..end]);
        // start the iteration at the block's smaller end: reverse the block
        // (a permutation similarity) when its last diagonal is the smaller
        let reversed = db[db.len() - 1].abs() < db[0].abs();
        if reversed {
            db.reverse();
            eb.reverse();
        }
        pwk_ql(db, eb, &mut budget)?;
        start = end + 1;
    }
    Some(d.into_iter().map(|v| v * anorm).collect())
}

/// The deflation test of [`pwk_eigenvalues`] on a squared off-diagonal
/// `e2` between diagonals `a` and `b`: `|e| ≤ ε (|a| + |b|)`.
fn negligible(e2: f64, a: f64, b: f64) -> bool {
    let t = f64::EPSILON * (a.abs() + b.abs());
    e2 <= t * t
}

/// The QL sweeps of [`pwk_eigenvalues`] on one block (`e2` the squared
/// sub-diagonal): deflates from the top, leaves the eigenvalues in `d`.
fn pwk_ql(d: &mut [f64], e2: &mut [f64], budget: &mut usize) -> Option<()> {
    let k = d.len();
    let mut l = 0;
    while l < k {
        // the first negligible off-diagonal at or below l
        let mut m = l;
        while m + 1 < k {
            if negligible(e2[m], d[m], d[m + 1]) {
                e2[m] = 0.0;
                break;
            }
            m += 1;
        }
        if m == l {
            // d[l] has converged
            l += 1;
            continue;
        }
        if m == l + 1 {
            let (r1, r2) = sym2x2_eigenvalues(d[l], e2[l].sqrt(), d[l + 1]);
            d[l] = r1;
            d[l + 1] = r2;
            e2[l] = 0.0;
            l += 2;
            continue;
        }
        if *budget == 0 {
            return None;
        }
        *budget -= 1;
        // Wilkinson shift from the leading 2 × 2 of the block [l, m]
        let p0 = d[l];
        let rte = e2[l].sqrt();
        let g = (d[l + 1] - p0) / (2.0 * rte);
        let r = g.hypot(1.0);
        let sigma = p0 - rte / (g + r.copysign(g));
        // one root-free QL sweep from row m up to row l
        let mut c = 1.0f64;
        let mut s = 0.0f64;
        let mut gamma = d[m] - sigma;
        let mut p = gamma * gamma;
        // one reciprocal of r per row on the critical path (c = p/r and
        // s = bb/r share it, and γ²/c = γ²·(r/p) with 1/p formed off the
        // path): ≈ 25 % faster than two dependent divisions at n = 2050
        for i in (l..m).rev() {
            let bb = e2[i];
            let r = p + bb;
            let inv_p = 1.0 / p;
            let inv_r = 1.0 / r;
            if i + 1 != m {
                e2[i + 1] = s * r;
            }
            let old_c = c;
            c = p * inv_r;
            s = bb * inv_r;
            let old_gamma = gamma;
            let alpha = d[i];
            gamma = c * (alpha - sigma) - s * old_gamma;
            d[i + 1] = old_gamma + (alpha - gamma);
            p = if c != 0.0 {
                gamma * gamma * (r * inv_p)
            } else {
                old_c * bb
            };
        }
        e2[l] = s * p;
        d[l] = sigma + gamma;
        if !d[l].is_finite() {
            return None;
        }
    }
    Some(())
}

/// Eigenvalues of `[[a, b], [b, c]]`, larger in absolute value first,
/// without cancellation in the smaller (LAPACK `dlae2`'s formulas).
fn sym2x2_eigenvalues(a: f64, b: f64, c: f64) -> (f64, f64) {
    let sm = a + c;
    let rt = (a - c).hypot(2.0 * b);
    let (acmx, acmn) = if a.abs() > c.abs() { (a, c) } else { (c, a) };
    if sm == 0.0 {
        return (0.5 * rt, -0.5 * rt);
    }
    let rt1 = if sm > 0.0 {
        0.5 * (sm + rt)
    } else {
        0.5 * (sm - rt)
    };
    // det = ac − b², divided by the larger root
    let rt2 = (acmx / rt1) * acmn - (b / rt1) * b;
    (rt1, rt2)
}
