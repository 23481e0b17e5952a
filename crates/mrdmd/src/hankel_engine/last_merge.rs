//! Eigenvectors of the `r` largest eigenvalues of a symmetric tridiagonal
//! `T` (`n × n`) by divide and conquer whose last merge forms only the
//! wanted vectors (Cuppen 1981; Gu & Eisenstat 1995; the scheme of LAPACK
//! `dlaed2`–`dlaed4`, own code).
//!
//! Split at `m = ⌊n/2⌋`, `β = T[m, m−1]`:
//! `T = diag(T₁, T₂) + |β| v vᵀ`, `v = e_{m−1} + sign(β) e_m`, with `|β|`
//! taken off the two diagonal entries that `v` touches. The halves by faer's
//! divide and conquer, `T_i = Q_i D_i Q_iᵀ`, leave the rank-one problem
//! `D + ρ z zᵀ`, `z = diag(Q₁, Q₂)ᵀ v / √2` (unit), `ρ = 2|β|`:
//!
//! - **deflation**: `ρ|z_i| ≤ tol` makes `(d_i, column i)` an eigenpair; two
//!   poles with `|(d_j − d_i) c s| ≤ tol` after the Givens rotation that
//!   zeroes `z_i` make the rotated column `i` one (`tol = 8ε max(‖D‖, ρ)`,
//!   a backward error of that size);
//! - **roots** of the secular equation `f(λ) = 1/ρ + Σ z_i²/(d_i − λ) = 0`,
//!   one in each `(d_j, d_{j+1})` and the last in `(d_k, d_k + ρ‖z‖²]`, each
//!   as `λ = d_o + τ` from its nearer pole `o` (so `d_i − λ = (d_i − d_o) − τ`
//!   keeps its relative accuracy), by a two-pole rational model matched in
//!   value and slope on each side of the root, safeguarded by bisection;
//! - **Gu–Eisenstat**: `ẑ_i² = ∏_j (λ_j − d_i) / ∏_{j≠i} (d_j − d_i)` (the
//!   `z` for which the computed roots are exact), then
//!   `u_j ∝ (D − λ_j)⁻¹ ẑ`, orthogonal to working precision;
//! - **back to `T`**: `X = diag(Q₁, Q₂) U` for the `r` wanted columns only
//!   (`n² r` flops; the full merge's is `n³`), with the columns that a
//!   rotation mixed across the halves kept as dense columns.
//!
//! At `n = 8200`, `r = 2244` this takes two `(n/2)²` eigenvector arrays where
//! faer's full divide and conquer takes an `n × n` output and two `n × n`
//! work arrays (README "Engine").

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use rayon::prelude::*;

use crate::error::Result;

/// The whole eigen-decomposition of a symmetric tridiagonal (diagonal `d`,
/// sub-diagonal `e`, `e.len() + 1 == d.len()`): eigenvalues in any order and
/// the matching unit eigenvectors as columns.
pub(crate) type FullEvd = fn(&[f64], &[f64]) -> Result<(Vec<f64>, Mat<f64>)>;

/// Where a column of the merged eigenvector basis `diag(Q₁, Q₂)` lives.
#[derive(Clone, Copy)]
enum Column {
    /// Column `c` of `Q₁` (rows `0..m`).
    Top,
    /// Column `c − m` of `Q₂` (rows `m..n`).
    Bottom,
    /// Entry of the dense store (a rotation mixed both halves).
    Dense(usize),
}

/// The merged basis: `diag(Q₁, Q₂)`, with the columns rotated across the
/// halves moved to `dense`.
struct Basis {
    m: usize,
    q1: Mat<f64>,
    q2: Mat<f64>,
    kind: Vec<Column>,
    dense: Vec<Vec<f64>>,
}

impl Basis {
    fn column(&self, c: usize) -> Vec<f64> {
        let n = self.kind.len();
        match self.kind[c] {
            Column::Top => (0..n)
                .map(|i| if i < self.m { self.q1[(i, c)] } else { 0.0 })
                .collect(),
            Column::Bottom => (0..n)
                .map(|i| {
                    if i >= self.m {
                        self.q2[(i - self.m, c - self.m)]
                    } else {
                        0.0
                    }
                })
                .collect(),
            Column::Dense(x) => self.dense[x].clone(),
        }
    }

    /// `(col_p, col_q) ← (c col_p + s col_q, c col_q − s col_p)` (LAPACK
    /// `drot`).
    fn rotate(&mut self, p: usize, q: usize, c: f64, s: f64) {
        let rot = |x: &mut [f64], y: &mut [f64]| {
            for (a, b) in x.iter_mut().zip(y.iter_mut()) {
                let (u, v) = (*a, *b);
                *a = c * u + s * v;
                *b = c * v - s * u;
            }
        };
        // columns p, q of a half, rotated in place
        let within = |a: &mut Mat<f64>, p: usize, q: usize| {
            let (mut x, mut y) = (col_vec(a, p), col_vec(a, q));
            rot(&mut x, &mut y);
            set_col(a, p, &x);
            set_col(a, q, &y);
        };
        match (self.kind[p], self.kind[q]) {
            (Column::Top, Column::Top) => within(&mut self.q1, p, q),
            (Column::Bottom, Column::Bottom) => within(&mut self.q2, p - self.m, q - self.m),
            _ => {
                let (mut x, mut y) = (self.column(p), self.column(q));
                rot(&mut x, &mut y);
                self.store_dense(p, x);
                self.store_dense(q, y);
            }
        }
    }

    fn store_dense(&mut self, c: usize, v: Vec<f64>) {
        match self.kind[c] {
            Column::Dense(x) => self.dense[x] = v,
            _ => {
                self.kind[c] = Column::Dense(self.dense.len());
                self.dense.push(v);
            }
        }
    }
}

fn col_vec(a: &Mat<f64>, c: usize) -> Vec<f64> {
    (0..a.nrows()).map(|i| a[(i, c)]).collect()
}

fn set_col(a: &mut Mat<f64>, c: usize, v: &[f64]) {
    for (i, x) in v.iter().enumerate() {
        a[(i, c)] = *x;
    }
}

/// Unit eigenvectors (columns, eigenvalues non-increasing) of the `r`
/// largest eigenvalues of the tridiagonal `(d, e)` (`e.len() + 1 == n`,
/// `n ≥ 2`), the halves solved by `full` (module doc).
pub(crate) fn top_vectors(d: &[f64], e: &[f64], r: usize, full: FullEvd) -> Result<Mat<f64>> {
    Ok(merge(d, e, r, full)?.0)
}

/// [`top_vectors`] and how many columns deflated and how many a rotation
/// made dense.
fn merge(d: &[f64], e: &[f64], r: usize, full: FullEvd) -> Result<(Mat<f64>, usize, usize)> {
    let n = d.len();
    assert!(n >= 2 && e.len() + 1 == n && r <= n);
    let m = n / 2;
    let beta = e[m - 1];
    let sign = if beta < 0.0 { -1.0 } else { 1.0 };
    let mut d1 = d[..m].to_vec();
    let mut d2 = d[m..].to_vec();
    d1[m - 1] -= beta.abs();
    d2[0] -= beta.abs();
    let t0 = std::time::Instant::now();
    let (h1, h2) = rayon::join(|| full(&d1, &e[..m - 1]), || full(&d2, &e[m..]));
    let t1 = std::time::Instant::now();
    let ((s1, q1), (s2, q2)) = (h1?, h2?);
    let rho = 2.0 * beta.abs();
    let mut pole: Vec<f64> = s1.iter().chain(&s2).copied().collect();
    let mut z: Vec<f64> = (0..n)
        .map(|c| {
            if c < m {
                q1[(m - 1, c)]
            } else {
                sign * q2[(0, c - m)]
            }
        })
        .map(|x| x * std::f64::consts::FRAC_1_SQRT_2)
        .collect();
    let mut basis = Basis {
        m,
        q1,
        q2,
        kind: (0..n)
            .map(|c| if c < m { Column::Top } else { Column::Bottom })
            .collect(),
        dense: Vec::new(),
    };

    // deflation, in ascending pole order (dlaed2)
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| pole[a].total_cmp(&pole[b]));
    let dmax = pole.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let tol = 8.0 * f64::EPSILON * dmax.max(rho);
    let mut live: Vec<usize> = Vec::new(); // non-deflated columns, ascending poles
    let mut deflated: Vec<usize> = Vec::new();
    let mut pending: Option<usize> = None;
    for &nj in &order {
        if rho * z[nj].abs() <= tol {
            deflated.push(nj);
            continue;
        }
        let Some(pj) = pending else {
            pending = Some(nj);
            continue;
        };
        let tau = z[pj].hypot(z[nj]);
        let t = pole[nj] - pole[pj];
        let (c, s) = (z[nj] / tau, -z[pj] / tau);
        if (t * c * s).abs() <= tol {
            // rotate z_pj into z_nj: column pj becomes an eigenvector
            z[nj] = tau;
            z[pj] = 0.0;
            basis.rotate(pj, nj, c, s);
            let (dp, dn) = (pole[pj], pole[nj]);
            pole[pj] = dp * c * c + dn * s * s;
            pole[nj] = dp * s * s + dn * c * c;
            deflated.push(pj);
        } else {
            live.push(pj);
        }
        pending = Some(nj);
    }
    if let Some(pj) = pending {
        live.push(pj);
    }

    // the secular equation of the live part
    let k = live.len();
    let dl: Vec<f64> = live.iter().map(|&c| pole[c]).collect();
    let w2: Vec<f64> = live.iter().map(|&c| z[c] * z[c]).collect();
    let roots: Vec<(usize, f64)> = (0..k)
        .into_par_iter()
        .map(|j| secular_root(&dl, &w2, rho, j))
        .collect();
    // d_i − λ_j from λ_j's origin
    let delta = |i: usize, j: usize| {
        let (o, tau) = roots[j];
        (dl[i] - dl[o]) - tau
    };
    // Gu–Eisenstat ẑ (dlaed3)
    let zhat: Vec<f64> = (0..k)
        .into_par_iter()
        .map(|i| {
            let mut p = delta(i, i);
            for j in 0..k {
                if j != i {
                    p *= delta(i, j) / (dl[i] - dl[j]);
                }
            }
            (-p).max(0.0).sqrt().copysign(z[live[i]])
        })
        .collect();

    // the r largest eigenvalues: live roots and deflated poles
    enum Pick {
        Root(usize),
        Pole(usize),
    }
    let mut cand: Vec<(f64, Pick)> = (0..k)
        .map(|j| (dl[roots[j].0] + roots[j].1, Pick::Root(j)))
        .chain(deflated.iter().map(|&c| (pole[c], Pick::Pole(c))))
        .collect();
    cand.sort_by(|a, b| b.0.total_cmp(&a.0));
    cand.truncate(r);

    // coefficients of the output vectors in the basis columns they use
    // (live and chosen deflated), then X = basis · U
    let mut used = vec![false; n];
    for &c in &live {
        used[c] = true;
    }
    for (_, p) in &cand {
        if let Pick::Pole(c) = p {
            used[*c] = true;
        }
    }
    let mut slot = vec![usize::MAX; n];
    let (mut top, mut bottom) = (Vec::new(), Vec::new());
    for c in (0..n).filter(|&c| used[c]) {
        match basis.kind[c] {
            Column::Top => {
                slot[c] = top.len();
                top.push(c);
            }
            Column::Bottom => {
                slot[c] = bottom.len();
                bottom.push(c - m);
            }
            Column::Dense(y) => slot[c] = y,
        }
    }
    let nd = basis.dense.len();
    let mut u1 = Mat::<f64>::zeros(top.len(), r);
    let mut u2 = Mat::<f64>::zeros(bottom.len(), r);
    let mut ud = Mat::<f64>::zeros(nd, r);
    let mut put = |c: usize, t: usize, x: f64| match basis.kind[c] {
        Column::Top => u1[(slot[c], t)] = x,
        Column::Bottom => u2[(slot[c], t)] = x,
        Column::Dense(_) => ud[(slot[c], t)] = x,
    };
    let coefs: Vec<Option<Vec<f64>>> = cand
        .par_iter()
        .map(|(_, p)| match p {
            Pick::Root(j) => {
                let mut u: Vec<f64> = (0..k).map(|i| zhat[i] / delta(i, *j)).collect();
                let norm = u.iter().map(|x| x * x).sum::<f64>().sqrt();
                u.iter_mut().for_each(|x| *x /= norm);
                Some(u)
            }
            Pick::Pole(_) => None,
        })
        .collect();
    for (t, ((_, p), coef)) in cand.iter().zip(&coefs).enumerate() {
        match (p, coef) {
            (Pick::Root(_), Some(u)) => {
                for (i, &c) in live.iter().enumerate() {
                    put(c, t, u[i]);
                }
            }
            (Pick::Pole(c), _) => put(*c, t, 1.0),
            _ => unreachable!("a root always has coefficients"),
        }
    }
    drop(coefs);
    let t2 = std::time::Instant::now();
    let par = faer::get_global_parallelism();
    let mut x = Mat::<f64>::zeros(n, r);
    let Basis { q1, q2, dense, .. } = basis;
    // the used columns of a half, gathered, times their coefficients
    let half = |q: &Mat<f64>, cols: &[usize], u: &Mat<f64>, out: faer::MatMut<'_, f64>| {
        let gathered = Mat::<f64>::from_fn(q.nrows(), cols.len(), |i, a| q[(i, cols[a])]);
        matmul(out, Accum::Replace, gathered.as_ref(), u.as_ref(), 1.0, par);
    };
    half(&q1, &top, &u1, x.as_mut().subrows_mut(0, m));
    drop(q1);
    half(&q2, &bottom, &u2, x.as_mut().subrows_mut(m, n - m));
    drop(q2);
    if nd > 0 {
        let dm = Mat::<f64>::from_fn(n, nd, |i, y| dense[y][i]);
        matmul(
            x.as_mut(),
            Accum::Add,
            dm.as_ref(),
            ud.as_ref(),
            1.0,
            Par::Seq,
        );
    }
    if super::trace_on() {
        eprintln!(
            "mrdmd trace: last merge n {n} r {r}: halves {:.2} s, deflation and secular {:.2} s, diag(Q1, Q2) U {:.2} s ({} live, {} deflated, {nd} dense)",
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            t2.elapsed().as_secs_f64(),
            k,
            deflated.len()
        );
    }
    Ok((x, deflated.len(), nd))
}

/// Root `j` of `1/ρ + Σ_i w2_i/(d_i − λ)` (`d` strictly increasing,
/// `w2 > 0`, `ρ > 0`) as `(o, τ)`, `λ = d_o + τ` with `o` the nearer pole:
/// in `(d_j, d_{j+1})`, or `(d_{k−1}, d_{k−1} + ρ Σ w2]` for the last.
fn secular_root(d: &[f64], w2: &[f64], rho: f64, j: usize) -> (usize, f64) {
    let k = d.len();
    let inv_rho = 1.0 / rho;
    if j + 1 == k {
        let hi = rho * w2.iter().sum::<f64>();
        return (j, solve_secular(d, w2, inv_rho, j, j, 0.0, hi));
    }
    let half = 0.5 * (d[j + 1] - d[j]);
    // f at the midpoint decides the nearer pole
    let fm = inv_rho
        + d.iter()
            .zip(w2)
            .map(|(&di, &wi)| wi / ((di - d[j]) - half))
            .sum::<f64>();
    if fm >= 0.0 {
        (j, solve_secular(d, w2, inv_rho, j, j, 0.0, half))
    } else {
        (j + 1, solve_secular(d, w2, inv_rho, j, j + 1, -half, 0.0))
    }
}

/// `τ` in `(lo, hi)` with `f(d_o + τ) = 0` for the root in `(d_j, d_{j+1})`
/// (`f(lo) < 0 < f(hi)`, either end possibly a pole): the two-pole rational
/// model `1/ρ + a₁ + b₁/(δ_j − x) + a₂ + b₂/(δ_{j+1} − x)` matching `ψ`
/// (poles `≤ j`) and `φ` (poles `> j`) in value and slope at the current
/// `τ` gives the next iterate; bisection when it leaves the bracket. Stops
/// at `|f| ≤ 8ε (1/ρ + Σ|terms|)` (the evaluation error of `f`, as `dlaed4`)
/// or a bracket of a few ulps.
fn solve_secular(
    d: &[f64],
    w2: &[f64],
    inv_rho: f64,
    j: usize,
    o: usize,
    mut lo: f64,
    mut hi: f64,
) -> f64 {
    let k = d.len();
    let last = j + 1 == k;
    let dlt = |i: usize| d[i] - d[o];
    let mut tau = 0.5 * (lo + hi);
    for _ in 0..200 {
        // ψ over the poles ≤ j, φ over those above, with their slopes
        let side = |range: std::ops::Range<usize>| {
            let (mut sum, mut slope) = (0.0, 0.0);
            for (&di, &wi) in d[range.clone()].iter().zip(&w2[range]) {
                let inv = 1.0 / ((di - d[o]) - tau);
                let t = wi * inv;
                sum += t;
                slope += t * inv;
            }
            (sum, slope)
        };
        let (psi, dpsi) = side(0..j + 1);
        let (phi, dphi) = side(j + 1..k);
        let f = inv_rho + psi + phi;
        let err = inv_rho + phi - psi;
        if f == 0.0 || f.abs() <= 8.0 * f64::EPSILON * err {
            return tau;
        }
        if f < 0.0 {
            lo = tau;
        } else {
            hi = tau;
        }
        if hi - lo <= 4.0 * f64::EPSILON * lo.abs().max(hi.abs()) {
            return tau;
        }
        let (alpha, ea) = (dlt(j), dlt(j) - tau);
        let b1 = dpsi * ea * ea;
        let a1 = psi - b1 / ea;
        let next = if last {
            // one pole: 1/ρ + a₁ + b₁/(δ_j − x) = 0
            let a = inv_rho + a1;
            (a > 0.0).then(|| alpha + b1 / a)
        } else {
            let (beta, eb) = (dlt(j + 1), dlt(j + 1) - tau);
            let b2 = dphi * eb * eb;
            let a2 = phi - b2 / eb;
            let a = inv_rho + a1 + a2;
            // a (α − x)(β − x) + b₁ (β − x) + b₂ (α − x) = 0
            let qb = -(a * (alpha + beta) + b1 + b2);
            let qc = a * alpha * beta + b1 * beta + b2 * alpha;
            let disc = qb * qb - 4.0 * a * qc;
            (disc >= 0.0).then(|| {
                let q = -0.5 * (qb + disc.sqrt().copysign(qb));
                let x1 = if a != 0.0 { q / a } else { f64::NAN };
                let x2 = if q != 0.0 { qc / q } else { f64::NAN };
                if x2 > lo && x2 < hi {
                    x2
                } else {
                    x1
                }
            })
        };
        tau = match next {
            Some(x) if x > lo && x < hi && x != tau => x,
            _ => 0.5 * (lo + hi),
        };
    }
    tau
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Side;

    fn faer_full(d: &[f64], e: &[f64]) -> Result<(Vec<f64>, Mat<f64>)> {
        let t = super::super::kernels::dense_tridiagonal(d, e);
        let evd = t.self_adjoint_eigen(Side::Lower).unwrap();
        Ok((
            evd.S().column_vector().iter().copied().collect(),
            evd.U().to_owned(),
        ))
    }

    fn rnd(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// Residual, orthogonality and eigenvalues against faer's full
    /// decomposition of the same tridiagonal.
    /// Returns the deflated and dense column counts.
    fn check(what: &str, d: &[f64], e: &[f64], r: usize) -> (usize, usize) {
        let n = d.len();
        let (x, deflated, dense) = merge(d, e, r, faer_full).unwrap();
        let (mut want, _) = faer_full(d, e).unwrap();
        want.sort_by(|a, b| b.total_cmp(a));
        let norm = d
            .iter()
            .chain(e)
            .fold(0.0f64, |a, v| a.max(v.abs()))
            .max(f64::MIN_POSITIVE);
        let tol = 50.0 * f64::EPSILON * n as f64;
        for t in 0..r {
            let col: Vec<f64> = (0..n).map(|i| x[(i, t)]).collect();
            let tx: Vec<f64> = (0..n)
                .map(|i| {
                    let mut s = d[i] * col[i];
                    if i > 0 {
                        s += e[i - 1] * col[i - 1];
                    }
                    if i + 1 < n {
                        s += e[i] * col[i + 1];
                    }
                    s
                })
                .collect();
            let lam: f64 = tx.iter().zip(&col).map(|(a, b)| a * b).sum();
            assert!(
                (lam - want[t]).abs() <= tol * norm,
                "{what}: eigenvalue {t}: {lam:e} vs {:e}",
                want[t]
            );
            let res = tx
                .iter()
                .zip(&col)
                .map(|(a, b)| (a - lam * b).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(res <= tol * norm, "{what}: residual {t}: {res:e}");
        }
        let xtx = x.transpose() * &x;
        for i in 0..r {
            for j in 0..r {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!(
                    (xtx[(i, j)] - want).abs() <= tol,
                    "{what}: orthogonality ({i}, {j}) {:e}",
                    xtx[(i, j)] - want
                );
            }
        }
        (deflated, dense)
    }

    #[test]
    fn matches_the_full_decomposition() {
        let mut g = rnd(11);
        let n = 300;
        let d: Vec<f64> = (0..n).map(|_| g()).collect();
        let e: Vec<f64> = (0..n - 1).map(|_| g()).collect();
        for r in [1, 7, 100, n] {
            check("random", &d, &e, r);
        }
        // negative coupling at the split
        let mut e2 = e.clone();
        e2[n / 2 - 1] = -0.4;
        check("negative beta", &d, &e2, 60);
        // an exact split: everything deflates
        e2[n / 2 - 1] = 0.0;
        assert_eq!(check("split", &d, &e2, 60).0, n);
        // graded (a Gram-like spectrum over 12 decades), both directions
        let dg: Vec<f64> = (0..n)
            .map(|i| 10f64.powf(-12.0 * i as f64 / n as f64))
            .collect();
        let eg: Vec<f64> = (0..n - 1)
            .map(|i| 0.3 * (dg[i] * dg[i + 1]).sqrt())
            .collect();
        check("graded", &dg, &eg, 80);
        let dr: Vec<f64> = dg.iter().rev().copied().collect();
        let er: Vec<f64> = eg.iter().rev().copied().collect();
        check("graded reversed", &dr, &er, 80);
    }

    #[test]
    fn handles_clustered_and_deflating_spectra() {
        // Wilkinson W⁺₂₁ glued copies: pairs equal to many digits, heavy
        // rotation deflation across the halves
        let w: Vec<f64> = (0..21).map(|i| (10i32 - i as i32).abs() as f64).collect();
        let mut d = Vec::new();
        let mut e = Vec::new();
        for c in 0..12 {
            if c > 0 {
                e.push(1e-7);
            }
            d.extend_from_slice(&w);
            e.extend(std::iter::repeat_n(1.0, 20));
        }
        let (deflated, dense) = check("glued Wilkinson", &d, &e, 90);
        assert!(
            deflated > 50 && dense > 10,
            "{deflated} deflated, {dense} dense"
        );
        // constant diagonal, tiny couplings: nearly everything deflates
        let n = 200;
        let mut g = rnd(3);
        let d = vec![2.0; n];
        let e: Vec<f64> = (0..n - 1).map(|_| 1e-14 * g()).collect();
        assert!(check("constant", &d, &e, 50).0 > n / 2);
        // one-two-one: the halves are mirror images with equal spectra, so
        // every pair of poles is rotated across the split
        let d = vec![2.0; n];
        let e = vec![-1.0; n - 1];
        let (deflated, dense) = check("1-2-1", &d, &e, n);
        assert!(
            deflated >= n / 2 - 5 && dense >= n - 10,
            "{deflated} deflated, {dense} dense"
        );
        // the identity and tiny sizes
        check("identity", &[1.0; 10], &[0.0; 9], 10);
        check("two", &[1.0, 3.0], &[0.5], 2);
        check("three", &[1.0, 3.0, -2.0], &[0.5, 1e-30], 3);
    }

    #[test]
    fn random_structures_at_many_sizes() {
        // 24 seeded tridiagonals: sizes 2–600, diagonals random / graded /
        // clustered on a few values / constant, couplings random / tiny /
        // a mix with exact zeros, signs both ways; r from 1 to n
        let mut g = rnd(77);
        for case in 0..24usize {
            let n = [2usize, 3, 5, 17, 64, 257, 400, 600][case % 8];
            let d: Vec<f64> = (0..n)
                .map(|i| match case % 4 {
                    0 => g(),
                    1 => 10f64.powf(-10.0 * i as f64 / n as f64) * (1.0 + 0.1 * g()),
                    2 => [1.0, 1.0 + 1e-12, -3.0][i % 3],
                    _ => 5.0,
                })
                .collect();
            let e: Vec<f64> = (0..n - 1)
                .map(|i| match (case / 4) % 3 {
                    0 => g(),
                    1 => 1e-9 * g(),
                    _ => {
                        if i % 5 == 0 {
                            0.0
                        } else {
                            g() * 1e3
                        }
                    }
                })
                .collect();
            let r = 1 + (case * 37) % n;
            check(&format!("case {case} (n {n}, r {r})"), &d, &e, r);
        }
    }

    #[test]
    fn secular_roots_interlace_the_poles() {
        let mut g = rnd(5);
        let k = 50;
        let mut d: Vec<f64> = (0..k).map(|_| g()).collect();
        d.sort_by(f64::total_cmp);
        // two poles 1e-13 apart and a tiny weight: roots hug their poles
        d[20] = d[19] + 1e-13;
        let mut w2: Vec<f64> = (0..k).map(|_| g().powi(2) + 1e-3).collect();
        w2[30] = 1e-28;
        let s: f64 = w2.iter().sum();
        for j in 0..k {
            let (o, tau) = secular_root(&d, &w2, 0.7, j);
            let lam = d[o] + tau;
            assert!(lam >= d[j], "root {j} below its pole");
            if j + 1 < k {
                assert!(lam <= d[j + 1], "root {j} above the next pole");
            } else {
                assert!(lam <= d[j] + 0.7 * s);
            }
            // f changes sign across the root: f(λ(1 ∓ 4ε)) brackets zero
            let f = |t: f64| {
                1.0 / 0.7
                    + d.iter()
                        .zip(&w2)
                        .map(|(&di, &wi)| wi / ((di - d[o]) - t))
                        .sum::<f64>()
            };
            // converged: f changes sign within a few ulps of τ, or |f(τ)|
            // is within its evaluation error (the stopping rule)
            let h = 16.0 * f64::EPSILON * tau.abs();
            let size = 1.0 / 0.7
                + d.iter()
                    .zip(&w2)
                    .map(|(&di, &wi)| (wi / ((di - d[o]) - tau)).abs())
                    .sum::<f64>();
            assert!(
                f(tau - h) <= 0.0 && f(tau + h) >= 0.0 || f(tau).abs() <= 8.0 * f64::EPSILON * size,
                "root {j}: f {:e} {:e}",
                f(tau - h),
                f(tau + h)
            );
        }
    }
}
