//! Products with the Hankel matrix of one signal, and its Gram blocks, from
//! the signal alone (no materialised Hankel matrix).
//!
//! With `H[r, i] = y[r + i]` (`(d+1) × N`, `N = n − d`):
//!
//! - `(H e)[r] = Σ_i y[r + i] e[i]` and `(Hᵀ u)[i] = Σ_r y[i + r] u[r]` are
//!   both the cross-correlation `c[k] = Σ_i y[k + i] v[i]`, computed by one
//!   real FFT pair of length `n_fft ≥ n` (no wrap-around: `k + i ≤ n − 1`):
//!   `c = IFFT(Y · conj(V))`, `O(n log n)`.
//! - The Gram block `G[i, j] = x_{s+i}ᵀ x_{s+j}` of the columns `s … s+L−1`
//!   obeys `G[i, j] = G[i−1, j−1] + y[s+i+d] y[s+j+d] − y[s+i−1] y[s+j−1]`;
//!   every 64th column is computed afresh by an FFT correlation, which bounds
//!   the accumulated rounding of the recurrence to 64 steps.

use std::sync::Arc;

use faer::Mat;
use rayon::prelude::*;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};

/// Columns between two freshly computed Gram columns.
const GRAM_RESTART: usize = 64;

/// The Hankel operator of one signal.
pub(crate) struct HankelOps {
    y: Vec<f64>,
    /// Delay `d` (rows `d + 1`).
    pub d: usize,
    /// Number of snapshots `N = n − d`.
    pub ncols: usize,
    nfft: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    y_hat: Vec<Complex<f64>>,
    /// The engine's [`HankelOptions::fallback_memory`](super::HankelOptions).
    pub fallback_memory: Option<u64>,
}

/// Smallest `2^a 3^b 5^c ≥ n`.
fn fast_len(n: usize) -> usize {
    let mut best = n.next_power_of_two();
    let mut p5 = 1usize;
    while p5 < best {
        let mut p35 = p5;
        while p35 < best {
            let mut m = p35;
            while m < n {
                m *= 2;
            }
            best = best.min(m);
            p35 *= 3;
        }
        p5 *= 5;
    }
    best
}

impl HankelOps {
    /// Plans the FFTs for `signal` with delay `d` (signal checked by the caller).
    pub fn new(signal: &[f64], d: usize) -> HankelOps {
        let n = signal.len();
        let nfft = fast_len(n);
        let mut planner = RealFftPlanner::<f64>::new();
        let r2c = planner.plan_fft_forward(nfft);
        let c2r = planner.plan_fft_inverse(nfft);
        let mut buf = vec![0.0; nfft];
        buf[..n].copy_from_slice(signal);
        let mut y_hat = r2c.make_output_vec();
        r2c.process(&mut buf, &mut y_hat)
            .expect("buffer lengths come from the plan");
        HankelOps {
            y: signal.to_vec(),
            d,
            ncols: n - d,
            nfft,
            r2c,
            c2r,
            y_hat,
            fallback_memory: None,
        }
    }

    /// The signal.
    pub fn signal(&self) -> &[f64] {
        &self.y
    }

    /// `c[k] = Σ_i y[k + i] v[i]` for `k < out_len`.
    fn correlate(&self, v: &[f64], out_len: usize) -> Vec<f64> {
        let mut buf = vec![0.0; self.nfft];
        buf[..v.len()].copy_from_slice(v);
        let mut spec = self.r2c.make_output_vec();
        self.r2c
            .process(&mut buf, &mut spec)
            .expect("buffer lengths come from the plan");
        for (s, y) in spec.iter_mut().zip(&self.y_hat) {
            *s = y * s.conj();
        }
        spec[0].im = 0.0;
        if self.nfft % 2 == 0 {
            let last = spec.len() - 1;
            spec[last].im = 0.0;
        }
        self.c2r
            .process(&mut spec, &mut buf)
            .expect("buffer lengths come from the plan");
        let scale = 1.0 / self.nfft as f64;
        buf.truncate(out_len);
        for b in &mut buf {
            *b *= scale;
        }
        buf
    }

    /// `H e` for a coefficient vector `e` of length at most `N` (a snapshot
    /// combination, length `d + 1`).
    pub fn h_mul(&self, e: &[f64]) -> Vec<f64> {
        debug_assert!(e.len() <= self.ncols);
        self.correlate(e, self.d + 1)
    }

    /// `Hᵀ u` for `u` of length `d + 1` (length `N`).
    pub fn ht_mul(&self, u: &[f64]) -> Vec<f64> {
        debug_assert!(u.len() == self.d + 1);
        self.correlate(u, self.ncols)
    }

    /// `Hᵀ H E` for the columns of `e` (`N × k`), in parallel over columns.
    pub fn gram_mul(&self, e: &Mat<f64>) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(self.ncols, e.ncols());
        out.as_mut()
            .par_col_iter_mut()
            .enumerate()
            .for_each(|(c, col)| {
                let v: Vec<f64> = e.col(c).iter().copied().collect();
                for (o, x) in col.iter_mut().zip(self.ht_mul(&self.h_mul(&v))) {
                    *o = x;
                }
            });
        out
    }

    /// `H E` for the columns of `e` (`N × k`): a `(d+1) × k` matrix.
    pub fn h_mul_mat(&self, e: &Mat<f64>) -> Mat<f64> {
        // each column written in place: no second `(d+1) × k` copy
        let mut out = Mat::<f64>::zeros(self.d + 1, e.ncols());
        out.as_mut()
            .par_col_iter_mut()
            .enumerate()
            .for_each(|(c, col)| {
                let v: Vec<f64> = e.col(c).iter().copied().collect();
                for (o, x) in col.iter_mut().zip(self.h_mul(&v)) {
                    *o = x;
                }
            });
        out
    }

    /// The Gram block `G[i, j] = x_{s+i}ᵀ x_{s+j}`, `i, j < len`, of the
    /// plain Hankel matrix (both triangles).
    pub fn gram_block(&self, s: usize, len: usize) -> Mat<f64> {
        let y = &self.y;
        let d = self.d;
        let mut g = Mat::<f64>::zeros(len, len);
        // first column G[:, 0] (= first row by symmetry)
        let first = self.ht_mul(&y[s..s + d + 1]);
        let g0: Vec<f64> = first[s..s + len].to_vec();
        g.as_mut()
            .par_col_chunks_mut(GRAM_RESTART)
            .enumerate()
            .for_each(|(c, mut chunk)| {
                let j0 = c * GRAM_RESTART;
                let fresh = self.ht_mul(&y[s + j0..s + j0 + d + 1]);
                let mut prev: Vec<f64> = fresh[s..s + len].to_vec();
                for (q, v) in prev.iter().enumerate() {
                    chunk[(q, 0)] = *v;
                }
                let mut cur = vec![0.0; len];
                for jj in 1..chunk.ncols() {
                    let j = j0 + jj;
                    let (aj, bj) = (y[s + j + d], y[s + j - 1]);
                    cur[0] = g0[j];
                    for i in 1..len {
                        cur[i] = prev[i - 1] + y[s + i + d] * aj - y[s + i - 1] * bj;
                    }
                    for (q, v) in cur.iter().enumerate() {
                        chunk[(q, jj)] = *v;
                    }
                    std::mem::swap(&mut prev, &mut cur);
                }
            });
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hankel::hankel;

    fn signal(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                (0.05 * i as f64).sin()
                    + 0.3 * (0.71 * i as f64).cos()
                    + 0.01 * ((i * 7919) % 13) as f64
            })
            .collect()
    }

    #[test]
    fn fast_len_is_smooth_and_large_enough() {
        for n in [1, 7, 97, 1000, 40201] {
            let m = fast_len(n);
            assert!(m >= n);
            let mut k = m;
            for p in [2, 3, 5] {
                while k % p == 0 {
                    k /= p;
                }
            }
            assert_eq!(k, 1, "{m}");
        }
        assert_eq!(fast_len(40201), 40500);
    }

    #[test]
    fn products_match_the_dense_hankel_matrix() {
        let y = signal(301);
        let d = 200;
        let h = hankel(&y, d).unwrap();
        let ops = HankelOps::new(&y, d);
        let e: Vec<f64> = (0..ops.ncols)
            .map(|i| ((i * 13) % 7) as f64 - 3.0)
            .collect();
        let he = ops.h_mul(&e);
        let u: Vec<f64> = (0..=d).map(|r| ((r * 5) % 11) as f64 - 5.0).collect();
        let htu = ops.ht_mul(&u);
        // tolerance: FFT rounding, eps · log n · |y| |v| · sqrt(n)
        for r in 0..=d {
            let want: f64 = (0..ops.ncols).map(|i| h[(r, i)] * e[i]).sum();
            assert!((he[r] - want).abs() < 1e-10, "{} {}", he[r], want);
        }
        for i in 0..ops.ncols {
            let want: f64 = (0..=d).map(|r| h[(r, i)] * u[r]).sum();
            assert!((htu[i] - want).abs() < 1e-10);
        }
        let g = ops.gram_block(17, 70);
        let hs = h.subcols(17, 70);
        let want: Mat<f64> = hs.transpose() * hs;
        let err = (&g - &want).norm_max() / want.norm_max();
        assert!(err < 1e-13, "gram error {err}");
    }
}
