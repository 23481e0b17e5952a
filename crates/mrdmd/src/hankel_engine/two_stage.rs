//! Two-stage tridiagonalisation of a symmetric matrix: dense → band →
//! tridiagonal, with the back-transformation of eigenvectors.
//!
//! The one-stage Householder tridiagonalisation spends half of its `4n³/3`
//! flops in symmetric matrix–vector products that stream the whole trailing
//! matrix once per column: at the paper-scale level-0 Gram (`n = 8200`,
//! 538 MB) it is memory-bound (≈ 9 GFLOP/s on the project machine, ≈ 90 s).
//! Splitting it in two stages (Bischof, Lang and Sun's successive band
//! reduction; the scheme of LAPACK's `dsytrd_2stage`) moves those flops into
//! matrix–matrix products:
//!
//! - **Stage 1** (`Q₁ᵀ A Q₁ = B`, `B` of bandwidth `b`): for each panel of `b`
//!   columns, the Householder QR of the block below the band, `P = Q R` with
//!   `Q = I − V S Vᵀ` (`S = T⁻¹` of faer's block factor), and the two-sided
//!   update of the trailing matrix
//!   `A₂₂ ← Qᵀ A₂₂ Q = A₂₂ − W Vᵀ − V Wᵀ`, `X = A₂₂ V S`,
//!   `W = X − ½ V (Sᵀ Vᵀ X)`: `4n³/3` flops, all in GEMMs on the lower
//!   triangle.
//! - **Stage 2** (`Q₂ᵀ B Q₂ = T`): bulge chasing on the band, one column at a
//!   time, with Householder reflectors of length `≤ b` (the kernels of
//!   Haidar, Ltaief and Dongarra's `sb2st`: reflector from the first column
//!   of the bulge, left application to the rest of the bulge, two-sided
//!   application to the diagonal block, right application to the block
//!   below, which creates the next bulge). `≈ 6 b n²` flops in a
//!   `(2b + 1) × n` band array that stays in cache.
//! - **Eigenvectors**: `A = Q₁ Q₂ T Q₂ᵀ Q₁ᵀ`, so an eigenvector `z` of `T`
//!   becomes `Q₁ (Q₂ z)`: the stage-2 reflectors in reverse order
//!   (`2n²r` flops for `r` vectors, parallel over column blocks), then the
//!   stage-1 panels in reverse order (`2n²r` flops in GEMMs).
//!
//! Both stages are backward stable (products of Householder reflectors): the
//! eigenvalues of `T` are those of `A` to `O(ε‖A‖)`, like the one-stage
//! reduction's.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::qr::no_pivoting::factor::{qr_in_place, qr_in_place_scratch};
use faer::prelude::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};
use rayon::prelude::*;

/// One stage-1 panel: the reflectors of the QR of `A[row0.., col..col+b]`,
/// whose essential parts stay below the band in the reduced matrix.
struct Panel {
    col: usize,
    row0: usize,
    /// `S = T⁻¹` (`nr × nr`, upper triangular), `Q = I − V S Vᵀ`.
    s: Mat<f64>,
}

impl Panel {
    fn nr(&self) -> usize {
        self.s.nrows()
    }
}

/// One stage-2 reflector `H = I − τ v vᵀ` on rows `row..row+len`,
/// `v = [1, tails[at..at+len−1]]`.
struct Reflector {
    row: usize,
    len: usize,
    tau: f64,
    at: usize,
}

/// The result of [`tridiagonalise`]: `T` (diagonal and sub-diagonal) and the
/// factored `Q₁ Q₂` (stage-1 essentials stay in the caller's matrix).
pub(crate) struct TwoStage {
    /// Diagonal of `T`.
    pub diag: Vec<f64>,
    /// Sub-diagonal of `T` (`n − 1` entries).
    pub off: Vec<f64>,
    panels: Vec<Panel>,
    reflectors: Vec<Reflector>,
    tails: Vec<f64>,
}

/// Reduces the symmetric matrix in `a` (lower triangle read; `a` is
/// overwritten with the stage-1 reflectors and must be passed again to
/// [`TwoStage::apply_q`]) to tridiagonal form with bandwidth `b ≥ 1`.
pub(crate) fn tridiagonalise(mut a: MatMut<'_, f64>, b: usize, par: Par) -> TwoStage {
    let n = a.nrows();
    assert!(a.ncols() == n && b >= 1);
    let t0 = std::time::Instant::now();
    let panels = stage1(a.rb_mut(), b, par);
    if super::trace_on() {
        eprintln!(
            "mrdmd trace: n {n}: stage 1 (dense to band {b}) {:.2} s",
            t0.elapsed().as_secs_f64()
        );
    }
    // band (lower, width b) into a (2b+1) × n skewed array: A(i, c) at
    // c·2b + i, i.e. column c's slot holds rows c..=c+2b (room for the bulge)
    let ld = 2 * b + 1;
    let mut ab = vec![0.0f64; n * ld];
    for c in 0..n {
        for i in c..(c + b + 1).min(n) {
            ab[c * (ld - 1) + i] = a[(i, c)];
        }
    }
    let t0 = std::time::Instant::now();
    let (reflectors, tails) = stage2(&mut ab, n, b);
    if super::trace_on() {
        eprintln!(
            "mrdmd trace: n {n}: stage 2 (band to tridiagonal) {:.2} s",
            t0.elapsed().as_secs_f64()
        );
    }
    let diag = (0..n).map(|i| ab[i * (ld - 1) + i]).collect();
    let off = (0..n.saturating_sub(1))
        .map(|i| ab[i * (ld - 1) + i + 1])
        .collect();
    TwoStage {
        diag,
        off,
        panels,
        reflectors,
        tails,
    }
}

/// `S = T⁻¹` for faer's block Householder factor `T` (upper triangular);
/// an infinite diagonal entry (faer's marker of an identity reflector) gives
/// a zero row and column, the limit of the inverse.
fn inverse_factor(t: MatRef<'_, f64>) -> Mat<f64> {
    let k = t.nrows();
    let mut s = Mat::<f64>::zeros(k, k);
    for j in 0..k {
        if !t[(j, j)].is_finite() || t[(j, j)] == 0.0 {
            continue;
        }
        s[(j, j)] = 1.0 / t[(j, j)];
        for i in (0..j).rev() {
            if !t[(i, i)].is_finite() || t[(i, i)] == 0.0 {
                continue;
            }
            let mut acc = 0.0;
            for l in i + 1..=j {
                let til = t[(i, l)];
                if til.is_finite() {
                    acc += til * s[(l, j)];
                }
            }
            s[(i, j)] = -acc / t[(i, i)];
        }
    }
    s
}

/// The explicit `V` (`m × nr`, unit lower trapezoidal) of a panel whose
/// essentials are stored below the diagonal of `p`.
fn explicit_v(p: MatRef<'_, f64>, nr: usize) -> Mat<f64> {
    Mat::from_fn(p.nrows(), nr, |i, j| match i.cmp(&j) {
        std::cmp::Ordering::Less => 0.0,
        std::cmp::Ordering::Equal => 1.0,
        std::cmp::Ordering::Greater => p[(i, j)],
    })
}

/// Stage 1: dense to band (bandwidth `b`), lower triangle only.
fn stage1(mut a: MatMut<'_, f64>, b: usize, par: Par) -> Vec<Panel> {
    let n = a.nrows();
    let mut panels = Vec::new();
    let mut k = 0usize;
    while k + b + 1 < n {
        let row0 = k + b;
        let m = n - row0;
        let nr = b.min(m);
        let mut hh = Mat::<f64>::zeros(nr, nr);
        {
            let mut buf = MemBuffer::new(qr_in_place_scratch::<f64>(
                m,
                b,
                nr,
                par,
                Default::default(),
            ));
            qr_in_place(
                a.rb_mut().submatrix_mut(row0, k, m, b),
                hh.as_mut(),
                par,
                MemStack::new(&mut buf),
                Default::default(),
            );
        }
        let s = inverse_factor(hh.as_ref());
        let v = explicit_v(a.rb().submatrix(row0, k, m, b), nr);
        let mut a22 = a.rb_mut().submatrix_mut(row0, row0, m, m);
        // Y = A₂₂ V from the lower triangle: tril(A₂₂) V + stril(A₂₂)ᵀ V
        let mut y = Mat::<f64>::zeros(m, nr);
        triangular::matmul(
            y.as_mut(),
            BlockStructure::Rectangular,
            Accum::Replace,
            a22.rb(),
            BlockStructure::TriangularLower,
            v.as_ref(),
            BlockStructure::Rectangular,
            1.0,
            par,
        );
        triangular::matmul(
            y.as_mut(),
            BlockStructure::Rectangular,
            Accum::Add,
            a22.rb().transpose(),
            BlockStructure::StrictTriangularUpper,
            v.as_ref(),
            BlockStructure::Rectangular,
            1.0,
            par,
        );
        let x: Mat<f64> = &y * &s;
        let vtx: Mat<f64> = v.transpose() * &x;
        let mm: Mat<f64> = s.transpose() * &vtx;
        let mut w = x;
        matmul(w.as_mut(), Accum::Add, v.as_ref(), mm.as_ref(), -0.5, par);
        triangular::matmul(
            a22.rb_mut(),
            BlockStructure::TriangularLower,
            Accum::Add,
            v.as_ref(),
            BlockStructure::Rectangular,
            w.transpose(),
            BlockStructure::Rectangular,
            -1.0,
            par,
        );
        triangular::matmul(
            a22.rb_mut(),
            BlockStructure::TriangularLower,
            Accum::Add,
            w.as_ref(),
            BlockStructure::Rectangular,
            v.transpose(),
            BlockStructure::Rectangular,
            -1.0,
            par,
        );
        panels.push(Panel { col: k, row0, s });
        k += b;
    }
    panels
}

/// `x ↦ β e₀` by `H = I − τ v vᵀ`, `v₀ = 1` (LAPACK `dlarfg`): returns `τ`
/// (0 when `x` is already a multiple of `e₀`), `x[0] = β`, `x[1..]` = tail
/// of `v`.
fn householder(x: &mut [f64]) -> f64 {
    let alpha = x[0];
    let xnorm = x[1..].iter().map(|v| v * v).sum::<f64>().sqrt();
    if xnorm == 0.0 {
        return 0.0;
    }
    let beta = -alpha.signum() * alpha.hypot(xnorm);
    let beta = if alpha == 0.0 { -beta.abs() } else { beta };
    let tau = (beta - alpha) / beta;
    let scale = 1.0 / (alpha - beta);
    for v in x[1..].iter_mut() {
        *v *= scale;
    }
    x[0] = beta;
    tau
}

/// Stage 2: band (width `b`, skewed storage of [`tridiagonalise`]) to
/// tridiagonal by bulge chasing. Returns the reflectors in the order they
/// were applied.
fn stage2(ab: &mut [f64], n: usize, b: usize) -> (Vec<Reflector>, Vec<f64>) {
    let st = 2 * b; // column stride of the skewed array
    let ix = |i: usize, c: usize| c * st + i;
    let mut reflectors = Vec::new();
    let mut tails = Vec::new();
    if b < 2 || n < 3 {
        return (reflectors, tails);
    }
    let mut v = vec![0.0f64; b];
    let mut p = vec![0.0f64; b];
    let mut q = vec![0.0f64; b];
    for j in 0..n - 2 {
        let mut cc = j;
        let mut r0 = j + 1;
        loop {
            let r1 = (r0 + b - 1).min(n - 1);
            let len = r1 - r0 + 1;
            if len >= 2 {
                // reflector from A(r0..=r1, cc)
                let col = &mut ab[ix(r0, cc)..=ix(r1, cc)];
                let tau = householder(col);
                if tau != 0.0 {
                    v[0] = 1.0;
                    v[1..len].copy_from_slice(&col[1..len]);
                    for e in col[1..].iter_mut() {
                        *e = 0.0;
                    }
                    let v = &v[..len];
                    // left: A(r0..=r1, cc+1..r0) ← H · (…)
                    for c in cc + 1..r0 {
                        let colc = &mut ab[ix(r0, c)..ix(r0, c) + len];
                        let dot: f64 = colc.iter().zip(v).map(|(a, b)| a * b).sum();
                        let f = tau * dot;
                        for (a, vi) in colc.iter_mut().zip(v) {
                            *a -= f * vi;
                        }
                    }
                    // two-sided on the diagonal block C = A(r0..=r1, r0..=r1)
                    let p = &mut p[..len];
                    p.iter_mut().for_each(|x| *x = 0.0);
                    for u in 0..len {
                        let colu = &ab[ix(r0 + u, r0 + u)..ix(r0 + u, r0 + u) + (len - u)];
                        // colu[t - u] = C(t, u), t ≥ u
                        let mut acc = colu[0] * v[u];
                        for t in u + 1..len {
                            let cu = colu[t - u];
                            p[t] += cu * v[u];
                            acc += cu * v[t];
                        }
                        p[u] += acc;
                    }
                    let mut pv = 0.0;
                    for t in 0..len {
                        p[t] *= tau;
                        pv += p[t] * v[t];
                    }
                    let alpha = -0.5 * tau * pv;
                    for t in 0..len {
                        p[t] += alpha * v[t];
                    }
                    for u in 0..len {
                        let (vu, wu) = (v[u], p[u]);
                        let colu = &mut ab[ix(r0 + u, r0 + u)..ix(r0 + u, r0 + u) + (len - u)];
                        for t in u..len {
                            colu[t - u] -= v[t] * wu + p[t] * vu;
                        }
                    }
                    // right: E = A(s0..=s1, r0..=r1) ← E · H
                    if r1 + 1 < n {
                        let s0 = r1 + 1;
                        let s1 = (r1 + b).min(n - 1);
                        let h = s1 - s0 + 1;
                        let q = &mut q[..h];
                        q.iter_mut().for_each(|x| *x = 0.0);
                        for u in 0..len {
                            let colu = &ab[ix(s0, r0 + u)..ix(s0, r0 + u) + h];
                            let vu = v[u];
                            for (qi, e) in q.iter_mut().zip(colu) {
                                *qi += e * vu;
                            }
                        }
                        for u in 0..len {
                            let f = tau * v[u];
                            let colu = &mut ab[ix(s0, r0 + u)..ix(s0, r0 + u) + h];
                            for (e, qi) in colu.iter_mut().zip(q.iter()) {
                                *e -= qi * f;
                            }
                        }
                    }
                    reflectors.push(Reflector {
                        row: r0,
                        len,
                        tau,
                        at: tails.len(),
                    });
                    tails.extend_from_slice(&v[1..]);
                }
            }
            if r1 + 1 >= n {
                break;
            }
            cc = r0;
            r0 = r1 + 1;
        }
    }
    (reflectors, tails)
}

/// Columns per block in the stage-2 back-transformation (a block of `b`
/// rows of it stays in L1).
const APPLY_BLOCK: usize = 64;

impl TwoStage {
    /// `z ← Q₁ Q₂ z` (`z`: eigenvectors of `T` as columns → those of `A`);
    /// `a` is the matrix [`tridiagonalise`] overwrote.
    pub(crate) fn apply_q(&self, a: MatRef<'_, f64>, mut z: MatMut<'_, f64>, par: Par) {
        let n = z.nrows();
        let r = z.ncols();
        if r == 0 || n == 0 {
            return;
        }
        let t0 = std::time::Instant::now();
        // stage 2, reverse order, parallel over blocks of columns (row-major
        // copy of each block so that a reflector touches one contiguous piece)
        let blocks: Vec<(usize, usize)> = (0..r)
            .step_by(APPLY_BLOCK)
            .map(|c0| (c0, (c0 + APPLY_BLOCK).min(r)))
            .collect();
        let zr = z.rb();
        let done: Vec<(usize, usize, Vec<f64>)> = blocks
            .par_iter()
            .map(|&(c0, c1)| {
                let w = c1 - c0;
                let mut zt = vec![0.0f64; n * w];
                for c in 0..w {
                    for i in 0..n {
                        zt[i * w + c] = zr[(i, c0 + c)];
                    }
                }
                let mut acc = vec![0.0f64; w];
                for h in self.reflectors.iter().rev() {
                    let tail = &self.tails[h.at..h.at + h.len - 1];
                    let base = h.row * w;
                    acc.copy_from_slice(&zt[base..base + w]);
                    for (t, &vt) in tail.iter().enumerate() {
                        let row = &zt[base + (t + 1) * w..base + (t + 2) * w];
                        for (a, z) in acc.iter_mut().zip(row) {
                            *a += vt * z;
                        }
                    }
                    for a in acc.iter_mut() {
                        *a *= h.tau;
                    }
                    for (z, a) in zt[base..base + w].iter_mut().zip(&acc) {
                        *z -= a;
                    }
                    for (t, &vt) in tail.iter().enumerate() {
                        let row = &mut zt[base + (t + 1) * w..base + (t + 2) * w];
                        for (z, a) in row.iter_mut().zip(&acc) {
                            *z -= vt * a;
                        }
                    }
                }
                (c0, w, zt)
            })
            .collect();
        for (c0, w, zt) in done {
            for c in 0..w {
                for i in 0..n {
                    z[(i, c0 + c)] = zt[i * w + c];
                }
            }
        }
        if super::trace_on() {
            eprintln!(
                "mrdmd trace: n {n}: stage-2 reflectors on {r} vectors {:.2} s",
                t0.elapsed().as_secs_f64()
            );
        }
        // stage 1, reverse panel order: z[row0..] ← (I − V S Vᵀ) z[row0..]
        for panel in self.panels.iter().rev() {
            let m = n - panel.row0;
            let nr = panel.nr();
            let v = explicit_v(a.submatrix(panel.row0, panel.col, m, nr), nr);
            let mut zs = z.rb_mut().subrows_mut(panel.row0, m);
            let vtz: Mat<f64> = v.transpose() * zs.rb();
            let svtz: Mat<f64> = &panel.s * &vtz;
            matmul(
                zs.rb_mut(),
                Accum::Add,
                v.as_ref(),
                svtz.as_ref(),
                -1.0,
                par,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Side;

    fn sym(n: usize, seed: u64) -> Mat<f64> {
        let mut state = seed | 1;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let b = Mat::from_fn(n, n, |_, _| rnd());
        &b + b.transpose()
    }

    /// The explicit `Q₁Q₂` (apply to the identity) and `T`.
    fn explicit(a: &Mat<f64>, b: usize) -> (Mat<f64>, Mat<f64>) {
        let n = a.nrows();
        let mut w = a.clone();
        let ts = tridiagonalise(w.as_mut(), b, Par::Seq);
        let mut q = Mat::<f64>::identity(n, n);
        ts.apply_q(w.as_ref(), q.as_mut(), Par::Seq);
        let t = Mat::from_fn(n, n, |i, j| {
            if i == j {
                ts.diag[i]
            } else if i == j + 1 {
                ts.off[j]
            } else if j == i + 1 {
                ts.off[i]
            } else {
                0.0
            }
        });
        (q, t)
    }

    fn max_abs(m: &Mat<f64>) -> f64 {
        let mut x = 0.0f64;
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                x = x.max(m[(i, j)].abs());
            }
        }
        x
    }

    #[test]
    fn factorisation_is_orthogonal_and_exact() {
        // sizes around the panel and band edges, bandwidths 1 .. > n
        for &(n, b) in &[
            (1, 4),
            (2, 4),
            (3, 1),
            (3, 2),
            (5, 2),
            (9, 4),
            (10, 4),
            (11, 4),
            (40, 3),
            (64, 8),
            (97, 16),
            (130, 32),
            (20, 40),
        ] {
            let a = sym(n, 11 + 7 * n as u64 + b as u64);
            let (q, t) = explicit(&a, b);
            let eye = Mat::<f64>::identity(n, n);
            let orth = max_abs(&(q.transpose() * &q - &eye));
            let recon = max_abs(&(&q * &t * q.transpose() - &a)) / max_abs(&a).max(1e-300);
            let tol = 1e-13 * (n as f64).max(1.0) * 10.0;
            assert!(orth < tol, "n {n} b {b}: QᵀQ − I = {orth:e}");
            assert!(recon < tol, "n {n} b {b}: QTQᵀ − A = {recon:e}");
        }
    }

    #[test]
    fn eigenvalues_match_faer() {
        for &(n, b) in &[(150, 16), (301, 32), (257, 64)] {
            let a = sym(n, 3 + n as u64);
            let want = a.self_adjoint_eigenvalues(Side::Lower).unwrap();
            let mut w = a.clone();
            let ts = tridiagonalise(w.as_mut(), b, Par::rayon(2));
            let t = Mat::from_fn(n, n, |i, j| {
                if i == j {
                    ts.diag[i]
                } else if i == j + 1 {
                    ts.off[j]
                } else if j == i + 1 {
                    ts.off[i]
                } else {
                    0.0
                }
            });
            let got = t.self_adjoint_eigenvalues(Side::Lower).unwrap();
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() < 1e-13 * scale * n as f64,
                    "n {n}: {g} vs {w}"
                );
            }
        }
    }

    #[test]
    fn zero_and_already_banded_matrices() {
        // exact zeros below the band: identity reflectors everywhere
        let n = 50;
        let z = Mat::<f64>::zeros(n, n);
        let (q, t) = explicit(&z, 8);
        assert!(max_abs(&t) == 0.0);
        assert!(max_abs(&(q.transpose() * &q - Mat::<f64>::identity(n, n))) < 1e-14);
        let tri = Mat::from_fn(n, n, |i, j| {
            if i.abs_diff(j) <= 1 {
                1.0 + i as f64
            } else {
                0.0
            }
        });
        let tri = &tri + tri.transpose();
        let (q, t) = explicit(&tri, 8);
        assert!(max_abs(&(&q * &t * q.transpose() - &tri)) < 1e-12);
    }
}
