//! Symmetric eigenproblems of Gram matrices: every eigenvalue, and the
//! eigenvectors of the top `r` only.
//!
//! `G = Q T Qᵀ` by the two-stage tridiagonalisation of [`two_stage`] from
//! [`TWO_STAGE_MIN`] rows up, faer's one-stage Householder reduction below
//! (the `O(n³)` step; README "Engine" for its cost), all eigenvalues of `T` by the implicit QR
//! algorithm (`O(n²)`), then for the top `r`: MRRR ([`mrrr`], `O(n)` per
//! vector) from [`MRRR_MIN`] rows up; where it declines, and below, inverse
//! iteration on `T` (LAPACK `dstein`'s scheme: pivoted LU of `T − λI`,
//! re-orthogonalisation inside clusters `|λ_i − λ_j| ≤ 10⁻³‖T‖`), or, when
//! `r` is a large fraction of `n`, divide and conquer whose last merge forms
//! only the `r` wanted vectors ([`last_merge`]); finally `V = Q Z` for the
//! `r` columns only (`2n²r` flops).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::evd::tridiag;
use faer::linalg::householder;
use faer::linalg::temp_mat_scratch;
use faer::prelude::{Reborrow, ReborrowMut};
use faer::{ColRef, Conj, Mat};

use super::kernels::{dot, pwk_eigenvalues, tridiagonal_norm};
use super::{last_merge, mrrr, two_stage};
use crate::error::{Error, Result};

/// Matrices at least this large are tridiagonalised in two stages
/// ([`two_stage`]); smaller ones by faer's one-stage reduction.
pub(crate) const TWO_STAGE_MIN: usize = 512;

/// Bandwidth of the two-stage reduction's intermediate band matrix: a wider
/// band makes stage 1's GEMMs fatter and stage 2's bulge chasing (`≈ 6bn²`
/// flops, memory-bound) dearer. Measured on the project machine (level-0
/// reduction of the benchmark signals): `n = 2050` 0.77 s with `b = 32`,
/// 0.84 s with 64; `n = 4100` 4.63 s / 4.65 s; `n = 8200` 32.4 s / 29.8 s.
pub(crate) fn two_stage_band(n: usize) -> usize {
    if n < 4096 {
        32
    } else {
        64
    }
}

/// Eigenvalues (non-increasing) of the symmetric matrix in the leading
/// `n × n` block of `owned` (lower triangle read) and the eigenvectors of the
/// `choose(values)` largest. `owned` is consumed: on the two-stage path it is
/// freed once reduced to a band, before the bulge chasing and the
/// tridiagonal eigenvectors.
pub(crate) fn top_eigen(
    mut owned: Mat<f64>,
    n: usize,
    choose: impl FnOnce(&[f64]) -> usize,
) -> Result<(Vec<f64>, Mat<f64>)> {
    assert!(n <= owned.nrows() && n <= owned.ncols());
    let mut a = owned.as_mut().submatrix_mut(0, 0, n, n);
    if n == 0 {
        return Ok((Vec::new(), Mat::zeros(0, 0)));
    }
    if n == 1 {
        let v = vec![a[(0, 0)]];
        let r = choose(&v).min(1);
        return Ok((v, Mat::from_fn(1, r, |_, _| 1.0)));
    }
    let par = faer::get_global_parallelism();
    if n >= TWO_STAGE_MIN {
        let tr = super::trace_on();
        let t0 = std::time::Instant::now();
        let ts = two_stage::tridiagonalise(owned, n, two_stage_band(n), par);
        let mut off = ts.off.clone();
        off.push(0.0);
        let t1 = std::time::Instant::now();
        let mut vals = tridiagonal_eigenvalues(&ts.diag, &off)?;
        vals.sort_by(|x, y| y.total_cmp(x));
        let r = choose(&vals).min(n);
        let t2 = std::time::Instant::now();
        let mut z = top_tridiagonal_vectors(&ts.diag, &off, &vals, r)?;
        let t3 = std::time::Instant::now();
        ts.apply_q(z.as_mut(), par);
        if tr {
            eprintln!("mrdmd trace: two-stage eigen n {n} r {r}: reduce {:.2} s, T eigenvalues {:.2} s, T vectors {:.2} s, back-transformation {:.2} s", (t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64(), (t3 - t2).as_secs_f64(), t3.elapsed().as_secs_f64());
        }
        return Ok((vals, z));
    }
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n, n);
    let mut hh = Mat::<f64>::zeros(bs, n - 1);
    {
        let mut buf = MemBuffer::new(tridiag::tridiag_in_place_scratch::<f64>(
            n,
            par,
            Default::default(),
        ));
        tridiag::tridiag_in_place(
            a.rb_mut(),
            hh.as_mut(),
            par,
            MemStack::new(&mut buf),
            Default::default(),
        );
    }
    let diag: Vec<f64> = (0..n).map(|i| a[(i, i)]).collect();
    let mut off: Vec<f64> = (0..n - 1).map(|i| a[(i + 1, i)]).collect();
    off.push(0.0);
    let mut vals = tridiagonal_eigenvalues(&diag, &off)?;
    vals.sort_by(|x, y| y.total_cmp(x));
    let r = choose(&vals).min(n);
    if r == 0 {
        return Ok((vals, Mat::zeros(n, 0)));
    }
    let mut z = top_tridiagonal_vectors(&diag, &off, &vals, r)?;
    let mut buf = MemBuffer::new(
        householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
            n - 1,
            bs,
            r,
        ),
    );
    householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
        a.rb().submatrix(1, 0, n - 1, n - 1),
        hh.as_ref(),
        Conj::No,
        z.as_mut().subrows_mut(1, n - 1),
        par,
        MemStack::new(&mut buf),
    );
    Ok((vals, z))
}

/// Eigenvectors of the tridiagonal `(d, e)` (`e.len() == n`, last entry
/// unused) for its `r` largest eigenvalues (`vals`: all of them,
/// non-increasing): [`mrrr`] from [`MRRR_MIN`] rows up; where it cannot
/// vouch for its vectors, and below, inverse iteration for a few,
/// [`last_merge`] for many (faer's full divide and conquer below
/// [`LAST_MERGE_MIN`] rows).
fn top_tridiagonal_vectors(d: &[f64], e: &[f64], vals: &[f64], r: usize) -> Result<Mat<f64>> {
    let n = d.len();
    if r == 0 {
        return Ok(Mat::zeros(n, 0));
    }
    if n >= MRRR_MIN {
        let t = std::time::Instant::now();
        if let Some(z) = mrrr::top_vectors(d, &e[..n - 1], vals, r) {
            return Ok(z);
        }
        if super::trace_on() {
            eprintln!(
                "mrdmd trace: MRRR n {n} r {r}: declined after {:.2} s",
                t.elapsed().as_secs_f64()
            );
        }
    }
    let lambdas = &vals[..r];
    if uses_inverse_iteration(n, r) {
        Ok(inverse_iteration(d, &e[..n - 1], lambdas, |_, _| {}))
    } else if n >= LAST_MERGE_MIN {
        last_merge::top_vectors(d, &e[..n - 1], r, full_tridiagonal_evd)
    } else {
        tridiagonal_top_vectors(d, e, r)
    }
}

/// From this order up, many tridiagonal eigenvectors come from
/// [`last_merge`] (faer's divide and conquer on the two halves, the last
/// merge for the wanted vectors only); below, from faer's divide and conquer.
const LAST_MERGE_MIN: usize = 256;

/// From this order up the tridiagonal eigenvectors come from [`mrrr`].
pub(crate) const MRRR_MIN: usize = 128;

/// Every eigenpair of the tridiagonal `(d, e)` (`e.len() + 1 == d.len()`) by
/// faer's divide and conquer: eigenvalues (ascending) and unit eigenvectors.
fn full_tridiagonal_evd(d: &[f64], e: &[f64]) -> Result<(Vec<f64>, Mat<f64>)> {
    let n = d.len();
    if n == 1 {
        return Ok((vec![d[0]], Mat::from_fn(1, 1, |_, _| 1.0)));
    }
    let mut off = e.to_vec();
    off.push(0.0);
    let par = faer::get_global_parallelism();
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let mut buf = MemBuffer::new(tridiagonal_evd_scratch(n));
    faer::linalg::evd::tridiagonal_self_adjoint_evd(
        ColRef::from_slice(d).as_diagonal(),
        ColRef::from_slice(&off).as_diagonal(),
        s.as_mut(),
        Some(u.as_mut()),
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|_| Error::NoConvergence("the tridiagonal divide and conquer"))?;
    Ok((s.column_vector().iter().copied().collect(), u))
}

/// Inverse iteration for few vectors, divide and conquer for many. (At
/// `n = 8200` inverse iteration took 3.9 s for 536 vectors, the last merge
/// 9.8 s for 2244 of which 5.5 s are its halves whatever `r`.)
fn uses_inverse_iteration(n: usize, r: usize) -> bool {
    r <= 32.max(n / 8)
}

/// All eigenvalues of the symmetric tridiagonal matrix (diagonal `d`,
/// sub-diagonal `e`, `e.len() == d.len()`, last entry unused), by
/// [`pwk_eigenvalues`].
fn tridiagonal_eigenvalues(d: &[f64], e: &[f64]) -> Result<Vec<f64>> {
    pwk_eigenvalues(d, &e[..d.len().saturating_sub(1)])
        .ok_or(Error::NoConvergence("the tridiagonal eigenvalue iteration"))
}

/// Eigenvectors of the `r` largest eigenvalues of the tridiagonal matrix by
/// faer's divide and conquer (all vectors, then the top `r` kept).
fn tridiagonal_top_vectors(d: &[f64], e: &[f64], r: usize) -> Result<Mat<f64>> {
    let n = d.len();
    let (s, u) = full_tridiagonal_evd(d, &e[..n - 1])?;
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&i, &j| s[j].total_cmp(&s[i]));
    Ok(Mat::from_fn(n, r, |i, k| u[(i, idx[k])]))
}

/// Workspace of faer's `tridiagonal_self_adjoint_evd` with eigenvectors for
/// a real `n × n` tridiagonal: its two real work columns and its divide and
/// conquer's (`4n` indices, `6n` reals, two `n × n` arrays), as faer 0.24
/// sizes them. `self_adjoint_evd_scratch` would also reserve the dense
/// tridiagonalisation's workspace and an `n × n` copy that this call never
/// touches: 1.6 GB instead of 1.1 GB at `n = 8200`. (Too small a workspace
/// makes faer panic, never compute wrongly; the tests run divide and
/// conquer at several sizes.)
fn tridiagonal_evd_scratch(n: usize) -> StackReq {
    StackReq::all_of(&[
        temp_mat_scratch::<f64>(n, 1).array(2),
        temp_mat_scratch::<f64>(n, 0),
        StackReq::new::<usize>(n).array(4),
        temp_mat_scratch::<f64>(n, 1).array(6),
        temp_mat_scratch::<f64>(n, n).array(2),
    ])
}

/// Inverse iteration on the tridiagonal `(d, e)` (`e.len() == n − 1`) for the
/// eigenvalues `lambdas` (non-increasing): unit eigenvectors as columns.
/// `on_vector(k, z_k)` is called as each vector is finished.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub(crate) fn inverse_iteration(
    d: &[f64],
    e: &[f64],
    lambdas: &[f64],
    mut on_vector: impl FnMut(usize, &[f64]),
) -> Mat<f64> {
    let n = d.len();
    let r = lambdas.len();
    let tnorm = tridiagonal_norm(d, e);
    let eps = f64::EPSILON;
    let ortol = 1e-3 * tnorm;
    let pertol = 10.0 * eps * tnorm;
    let tiny = (eps * tnorm).max(f64::MIN_POSITIVE);
    let mut z = Mat::<f64>::zeros(n, r);
    let mut cluster_start = 0;
    let mut prev_shift = f64::INFINITY;
    let mut x = vec![0.0; n];
    for k in 0..r {
        if k > 0 && lambdas[k - 1] - lambdas[k] > ortol {
            cluster_start = k;
        }
        let mut shift = lambdas[k];
        if k > 0 && prev_shift - shift < pertol {
            shift = prev_shift - pertol;
        }
        prev_shift = shift;
        let lu = TridiagLu::new(d, e, shift, tiny);
        // deterministic start (LAPACK uses a random one)
        let mut state = 0x9E37_79B9_7F4A_7C15u64 ^ (k as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
        for xi in x.iter_mut() {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            *xi = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
                - 0.5;
        }
        // three solves, each followed by one modified Gram–Schmidt pass
        // against the cluster's earlier vectors (LAPACK `dstein`: iterate
        // to its norm criterion, then two extra iterations)
        for _ in 0..INVERSE_ITERATIONS {
            normalise(&mut x);
            lu.solve(&mut x);
            for j in cluster_start..k {
                let col = z
                    .col(j)
                    .try_as_col_major()
                    .expect("contiguous column")
                    .as_slice();
                let c = dot(col, &x);
                for (xi, cj) in x.iter_mut().zip(col) {
                    *xi -= c * cj;
                }
            }
        }
        normalise(&mut x);
        for (i, v) in x.iter().enumerate() {
            z[(i, k)] = *v;
        }
        on_vector(k, &x);
    }
    z
}

/// Solves per inverse-iteration vector.
const INVERSE_ITERATIONS: usize = 3;

#[inline(always)]
fn normalise(x: &mut [f64]) {
    let nrm = dot(x, x).sqrt();
    if nrm > 0.0 && nrm.is_finite() {
        for v in x.iter_mut() {
            *v /= nrm;
        }
    }
}

/// LU with partial pivoting of `T − σI` (LAPACK `dgttrf`), tiny pivots
/// replaced by `±tiny` (as `dlagtf` does for inverse iteration).
struct TridiagLu {
    dl: Vec<f64>,
    d: Vec<f64>,
    du: Vec<f64>,
    du2: Vec<f64>,
    swap: Vec<bool>,
}

impl TridiagLu {
    fn new(diag: &[f64], off: &[f64], shift: f64, tiny: f64) -> TridiagLu {
        let n = diag.len();
        let mut d: Vec<f64> = diag.iter().map(|v| v - shift).collect();
        let mut dl = off.to_vec();
        let mut du = off.to_vec();
        let mut du2 = vec![0.0; n.saturating_sub(2)];
        let mut swap = vec![false; n.saturating_sub(1)];
        let fix = |v: &mut f64| {
            if v.abs() < tiny {
                *v = if *v < 0.0 { -tiny } else { tiny };
            }
        };
        for i in 0..n.saturating_sub(1) {
            if d[i].abs() >= dl[i].abs() {
                fix(&mut d[i]);
                let f = dl[i] / d[i];
                dl[i] = f;
                d[i + 1] -= f * du[i];
            } else {
                let f = d[i] / dl[i];
                d[i] = dl[i];
                dl[i] = f;
                let t = du[i];
                du[i] = d[i + 1];
                d[i + 1] = t - f * d[i + 1];
                if i + 2 < n {
                    du2[i] = du[i + 1];
                    du[i + 1] *= -f;
                }
                swap[i] = true;
            }
        }
        fix(&mut d[n - 1]);
        TridiagLu {
            dl,
            d,
            du,
            du2,
            swap,
        }
    }

    /// Solves `(T − σI) x = b` in place (LAPACK `dgttrs`).
    fn solve(&self, b: &mut [f64]) {
        let n = b.len();
        for i in 0..n.saturating_sub(1) {
            if !self.swap[i] {
                b[i + 1] -= self.dl[i] * b[i];
            } else {
                let t = b[i];
                b[i] = b[i + 1];
                b[i + 1] = t - self.dl[i] * b[i];
            }
        }
        b[n - 1] /= self.d[n - 1];
        if n > 1 {
            b[n - 2] = (b[n - 2] - self.du[n - 2] * b[n - 1]) / self.d[n - 2];
        }
        for i in (0..n.saturating_sub(2)).rev() {
            b[i] = (b[i] - self.du[i] * b[i + 1] - self.du2[i] * b[i + 2]) / self.d[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::kernels::tridiagonal_residual;
    use super::*;
    use faer::Side;

    /// Seeded xorshift uniform deviates in `[−½, ½)`.
    fn xorshift(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    fn spd(n: usize, seed: u64) -> Mat<f64> {
        let mut rnd = xorshift(seed);
        // a few large directions over a noise bulk, like a signal Gram
        let b = Mat::from_fn(n + 20, n, |i, j| {
            rnd()
                + if i < 3 {
                    30.0 * ((i + 1) as f64 * j as f64 * 0.1).sin()
                } else {
                    0.0
                }
        });
        b.transpose() * &b
    }

    /// faer's Givens QR (the solver `pwk_eigenvalues` replaced), ascending.
    fn faer_tridiagonal_eigenvalues(d: &[f64], e: &[f64]) -> Vec<f64> {
        let n = d.len();
        let mut e = e.to_vec();
        e.push(0.0);
        let mut s = faer::diag::Diag::<f64>::zeros(n);
        let mut buf = MemBuffer::new(temp_mat_scratch::<f64>(n, 1).array(4));
        faer::linalg::evd::tridiagonal_self_adjoint_evd(
            ColRef::from_slice(d).as_diagonal(),
            ColRef::from_slice(&e).as_diagonal(),
            s.as_mut(),
            None,
            faer::Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .unwrap();
        let mut v: Vec<f64> = s.column_vector().iter().copied().collect();
        v.sort_by(f64::total_cmp);
        v
    }

    /// The root-free QL gives every eigenvalue to `O(nε‖T‖)` on random,
    /// graded, split, clustered (Wilkinson), constant, 1 × 1, 2 × 2 and
    /// extreme-magnitude tridiagonals; the trace is preserved.
    #[test]
    fn pwk_eigenvalues_match_faer() {
        let mut rnd = xorshift(0x2545_F491_4F6C_DD1D);
        let mut cases: Vec<(&str, Vec<f64>, Vec<f64>)> = Vec::new();
        for n in [1usize, 2, 3, 7, 64, 301, 1000] {
            let d: Vec<f64> = (0..n).map(|_| rnd()).collect();
            let e: Vec<f64> = (1..n).map(|_| rnd()).collect();
            cases.push(("random", d, e));
        }
        // graded: a Gram's spectrum spans many decades
        let n = 400;
        cases.push((
            "graded",
            (0..n)
                .map(|i| 10f64.powf(-12.0 * i as f64 / n as f64))
                .collect(),
            (1..n)
                .map(|i| 0.3 * 10f64.powf(-12.0 * i as f64 / n as f64))
                .collect(),
        ));
        cases.push((
            "graded upwards",
            (0..n)
                .map(|i| 10f64.powf(-12.0 * (n - i) as f64 / n as f64))
                .collect(),
            (1..n)
                .map(|i| 0.3 * 10f64.powf(-12.0 * (n - i) as f64 / n as f64))
                .collect(),
        ));
        // zero off-diagonals split the matrix; a zero diagonal in a block
        let mut e: Vec<f64> = (1..200).map(|_| rnd()).collect();
        for i in (0..199).step_by(17) {
            e[i] = 0.0;
        }
        let mut d: Vec<f64> = (0..200).map(|_| rnd()).collect();
        d[5] = 0.0;
        cases.push(("split", d, e));
        // Wilkinson W+_101: pairs of eigenvalues agreeing to many digits
        let m = 50;
        cases.push((
            "wilkinson",
            (0..=2 * m).map(|i| (i as f64 - m as f64).abs()).collect(),
            vec![1.0; 2 * m],
        ));
        cases.push(("constant", vec![2.5; 120], vec![1.0; 119]));
        cases.push(("zero", vec![0.0; 10], vec![0.0; 9]));
        for scale in [1e-200, 1e200] {
            let d: Vec<f64> = (0..90).map(|_| scale * rnd()).collect();
            let e: Vec<f64> = (1..90).map(|_| scale * rnd()).collect();
            cases.push(("extreme", d, e));
        }
        for (what, d, e) in cases {
            let n = d.len();
            let mut got = pwk_eigenvalues(&d, &e).expect("converges");
            got.sort_by(f64::total_cmp);
            let want = faer_tridiagonal_eigenvalues(&d, &e);
            let norm = d.iter().chain(&e).fold(0.0f64, |m, v| m.max(v.abs()));
            let tol = 20.0 * f64::EPSILON * n as f64 * norm;
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() <= tol, "{what} n {n}: {g:e} vs {w:e}");
            }
            let trace: f64 = d.iter().sum();
            let sum: f64 = got.iter().sum();
            assert!((trace - sum).abs() <= tol * n as f64, "{what}: trace");
        }
        assert!(pwk_eigenvalues(&[1.0, f64::NAN], &[0.5]).is_none());
        assert_eq!(pwk_eigenvalues(&[], &[]), Some(vec![]));
    }

    /// Where MRRR declines (a glued copy: every eigenvalue exactly double),
    /// inverse iteration (few vectors) and the last merge (many) give
    /// orthonormal eigenvectors.
    #[test]
    fn declined_mrrr_falls_back() {
        let mut g = xorshift(77);
        let half: Vec<f64> = (0..150)
            .map(|i| 2.0 + g() + 10f64.powf(-(i as f64) / 30.0))
            .collect();
        let off: Vec<f64> = (0..149).map(|_| 0.1 + 0.5 * g()).collect();
        let mut d = half.clone();
        d.extend_from_slice(&half);
        let mut e = off.clone();
        e.push(0.0);
        e.extend_from_slice(&off);
        let n = d.len();
        let mut vals = pwk_eigenvalues(&d, &e).unwrap();
        vals.sort_by(|x, y| y.total_cmp(x));
        e.push(0.0);
        for r in [20usize, 100] {
            assert!(n >= MRRR_MIN);
            assert!(mrrr::top_vectors(&d, &e[..n - 1], &vals, r).is_none());
            let z = top_tridiagonal_vectors(&d, &e, &vals, r).unwrap();
            let ztz = z.transpose() * &z;
            for k in 0..r {
                for j in 0..r {
                    let want = if j == k { 1.0 } else { 0.0 };
                    assert!((ztz[(j, k)] - want).abs() < 1e-12, "r {r}: ({j}, {k})");
                }
                let zk = z.col(k).try_as_col_major().unwrap().as_slice();
                let res = tridiagonal_residual(&d, &e[..n - 1], vals[k], zk);
                assert!(res < 1e-12, "r {r}: residual {k} {res:e}");
            }
        }
    }

    #[test]
    fn matches_faer_full_eigen() {
        // the last two take the two-stage path (n ≥ TWO_STAGE_MIN), with inverse
        // iteration and with divide and conquer for the vectors
        for (n, r) in [
            (60, 5),
            (200, 40),
            (150, 150),
            (600, 30),
            (700, 200),
            (1100, 135),
            (1300, 700),
        ] {
            let g = spd(n, 7 + n as u64);
            let full = g.self_adjoint_eigen(Side::Lower).unwrap();
            let (vals, v) = top_eigen(g.clone(), n, |_| r).unwrap();
            let s = full.S().column_vector();
            let scale = s[n - 1];
            for k in 0..n {
                // eigenvalue accuracy of backward-stable solvers: eps·‖G‖·n
                assert!((vals[k] - s[n - 1 - k]).abs() < 1e-12 * scale * n as f64);
            }
            assert_eq!(v.ncols(), r);
            // residual ‖G v − λ v‖ ≤ n·eps·‖G‖ and orthonormality
            let gv = &g * &v;
            for k in 0..r {
                let res = (0..n)
                    .map(|i| (gv[(i, k)] - vals[k] * v[(i, k)]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(res < 1e-12 * scale * n as f64, "n {n} k {k} residual {res}");
            }
            let vtv = v.transpose() * &v;
            for i in 0..r {
                for j in 0..r {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((vtv[(i, j)] - want).abs() < 1e-10, "orthogonality {i} {j}");
                }
            }
        }
    }

    /// The Gram of a noisy multi-tone Hankel matrix (a graded spectrum whose
    /// lower eigenvalues all fall in one inverse-iteration cluster): the top
    /// vectors by inverse iteration (r ≤ n/8) and by the last merge (r > n/8)
    /// stay orthonormal and accurate.
    #[test]
    fn graded_gram_vectors_are_orthonormal() {
        let (n, d) = (1500usize, 6000usize);
        let mut g = xorshift(12345);
        let y: Vec<f64> = (0..n + d)
            .map(|i| {
                let t = i as f64;
                (t * 0.0075).sin()
                    + 0.3 * (t * 0.0226).sin()
                    + 0.05 * (t * 0.13).cos() * (t * 0.0011).sin()
                    + 0.02 * g()
            })
            .collect();
        let x = Mat::<f64>::from_fn(d, n, |r, c| y[r + c]);
        let gram: Mat<f64> = x.transpose() * &x;
        for r in [20usize, 187, 400] {
            let (vals, v) = top_eigen(gram.clone(), n, |_| r).unwrap();
            let vtv = v.transpose() * &v;
            let gv = &gram * &v;
            for k in 0..r {
                for j in 0..r {
                    let want = if j == k { 1.0 } else { 0.0 };
                    // MRRR: O(nε / relgap), here up to 1.4e-12 (divide and
                    // conquer and inverse iteration gave below 1e-13)
                    let dev = (vtv[(j, k)] - want).abs();
                    assert!(dev < 1e-11, "r {r}: ({j}, {k}) {dev:e}");
                }
                let res = (0..n)
                    .map(|i| (gv[(i, k)] - vals[k] * v[(i, k)]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(res < 1e-13 * vals[0], "r {r}: residual {k} {res:e}");
            }
        }
    }
}
