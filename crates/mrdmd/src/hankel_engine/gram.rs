//! A bin's data in snapshot space and its Gram, from the signal and the
//! earlier levels' corrections (module docs, "Data of a level in snapshot
//! space" and "Gram matrices from the signal").
//!
//! The level-`l` data are `W_l = H M_l` with `M_l = I − Σ_c E_c Q_cᵀ`, one
//! [`Correction`] (`E_c`, `Q_c` and the products `HᵀH E_c`, `H E_c`) per
//! earlier bin with slow modes. [`BinData`] restricts them to a bin
//! `[s, s+L)`: its Gram
//! `Gᵦ = M_bᵀ HᵀH M_b = G_H − R Qᵀ − Q Rᵀ + Q (EᵀR) Qᵀ` ([`BinData::gram`]),
//! products `Y_aᵀ Y_b V` by FFT without it ([`BinData::gram_apply`]), the
//! explicit data `H M_b` ([`BinData::explicit`], [`BinData::data_times`])
//! and the sizes of what cancels in the Gram, for its error estimate
//! ([`BinData::removed_energy`], [`BinData::cancellation_scale`]).
//!
//! What it may touch: the signal through [`HankelOps`] and the corrections
//! it is given, read only; only the level loop
//! ([`passes`](super::passes)) changes a correction
//! ([`Correction::sub_rows`]). It knows nothing of fits. The code was moved
//! here unchanged from `mod.rs` (issue 26).

use faer::Mat;

use super::ops::HankelOps;

/// One factor pair of `M_l = I − Σ_c E_c Q_cᵀ`.
pub(super) struct Correction {
    /// First row of `e`.
    pub(super) e_off: usize,
    /// `E_c` on its support (`|C| × k_c`).
    pub(super) e: Mat<f64>,
    /// First row of `q`.
    pub(super) q_off: usize,
    /// `Q_c` on its support (contiguous, grows when later bins update it).
    pub(super) q: Mat<f64>,
    /// `HᵀH E_c` (`N × k_c`).
    pub(super) r: Mat<f64>,
    /// `H E_c` in row space (`(d+1) × k_c`). For a fit with SVD accuracy
    /// not an FFT product of `E_c` but its modes `Q B W_s` plus the earlier
    /// corrections' share (see [`FittedBin::row_recon`]), so that no bin's
    /// data is formed from `H E_c` by FFT, whose rounding is relative to
    /// `‖y‖ ‖E_c‖`: `E_c = V Σ⁻¹ W_s b_s` reaches the smallest retained `σ`
    /// (at noise `10⁻⁶`, `‖y‖ ‖E_c‖ ≈ 1.4·10⁴ ‖H E_c‖`).
    ///
    /// [`FittedBin::row_recon`]: super::outputs::FittedBin::row_recon
    pub(super) he: Mat<f64>,
}

impl Correction {
    fn k(&self) -> usize {
        self.e.ncols()
    }
    fn q_range(&self) -> (usize, usize) {
        (self.q_off, self.q_off + self.q.nrows())
    }
    pub(super) fn overlaps(&self, s: usize, len: usize) -> bool {
        let (a, b) = self.q_range();
        a < s + len && s < b
    }
    /// `Q_c` rows `s..s+len` (zero outside its support).
    pub(super) fn q_rows(&self, s: usize, len: usize) -> Mat<f64> {
        let (a, b) = self.q_range();
        Mat::from_fn(len, self.k(), |i, c| {
            let g = s + i;
            if g >= a && g < b {
                self.q[(g - a, c)]
            } else {
                0.0
            }
        })
    }
    /// `Q_c[s..s+len] -= upd` (extending the support to cover the rows).
    pub(super) fn sub_rows(&mut self, s: usize, upd: &Mat<f64>) {
        let (a, b) = self.q_range();
        let (na, nb) = (a.min(s), b.max(s + upd.nrows()));
        if na != a || nb != b {
            let old = std::mem::replace(&mut self.q, Mat::zeros(0, 0));
            self.q = Mat::from_fn(nb - na, old.ncols(), |i, c| {
                let g = na + i;
                if g >= a && g < b {
                    old[(g - a, c)]
                } else {
                    0.0
                }
            });
            self.q_off = na;
        }
        for c in 0..upd.ncols() {
            for i in 0..upd.nrows() {
                self.q[(s + i - self.q_off, c)] -= upd[(i, c)];
            }
        }
    }
}

/// The data of one bin: `M_b = S_b − E Qᵀ` restricted to the bin.
pub(super) struct BinData {
    /// Global first column and length of the bin.
    s: usize,
    pub(super) len: usize,
    /// Relevant corrections (indices).
    rel: Vec<usize>,
    /// Their `Q` rows on the bin (`len × k`).
    qb: Mat<f64>,
    /// Their `R` rows on the bin (`len × k`).
    rb: Mat<f64>,
    /// `Eᵀ HᵀH E` (`k × k`, symmetrised).
    ete: Mat<f64>,
}

impl BinData {
    pub(super) fn new(corr: &[Correction], s: usize, len: usize) -> BinData {
        let rel: Vec<usize> = (0..corr.len())
            .filter(|&c| corr[c].overlaps(s, len))
            .collect();
        let k: usize = rel.iter().map(|&c| corr[c].k()).sum();
        let mut qb = Mat::<f64>::zeros(len, k);
        let mut rb = Mat::<f64>::zeros(len, k);
        let mut ete = Mat::<f64>::zeros(k, k);
        let mut offs = Vec::with_capacity(rel.len());
        let mut o = 0;
        for &c in &rel {
            offs.push(o);
            let cc = &corr[c];
            let qr = cc.q_rows(s, len);
            for j in 0..cc.k() {
                for i in 0..len {
                    qb[(i, o + j)] = qr[(i, j)];
                    rb[(i, o + j)] = cc.r[(s + i, j)];
                }
            }
            o += cc.k();
        }
        for (a, &ca) in rel.iter().enumerate() {
            for (b, &cb) in rel.iter().enumerate() {
                let (ea, rbm) = (&corr[ca], &corr[cb]);
                for ja in 0..ea.k() {
                    for jb in 0..rbm.k() {
                        let mut acc = 0.0;
                        for t in 0..ea.e.nrows() {
                            acc += ea.e[(t, ja)] * rbm.r[(ea.e_off + t, jb)];
                        }
                        ete[(offs[a] + ja, offs[b] + jb)] = acc;
                    }
                }
            }
        }
        let sym = Mat::from_fn(k, k, |i, j| 0.5 * (ete[(i, j)] + ete[(j, i)]));
        BinData {
            s,
            len,
            rel,
            qb,
            rb,
            ete: sym,
        }
    }

    /// The bin's data `H M_b` (`(d+1) × len`): the plain Hankel columns
    /// minus `(H E) Q_bᵀ` of the overlapping corrections (their row-space
    /// images [`Correction::he`]).
    pub(super) fn explicit(&self, ops: &HankelOps, corr: &[Correction]) -> Mat<f64> {
        let y = ops.signal();
        let s = self.s;
        let mut m = Mat::from_fn(ops.d + 1, self.len, |r, j| y[s + j + r]);
        if self.qb.ncols() > 0 {
            let he = self.row_images(ops, corr);
            faer::linalg::matmul::matmul(
                m.as_mut(),
                faer::Accum::Add,
                &he,
                self.qb.transpose(),
                -1.0,
                faer::get_global_parallelism(),
            );
        }
        m
    }

    /// The overlapping corrections' `H E_c`, side by side (`(d+1) × k`, in
    /// the order of `qb`).
    fn row_images(&self, ops: &HankelOps, corr: &[Correction]) -> Mat<f64> {
        let mut he = Mat::<f64>::zeros(ops.d + 1, self.qb.ncols());
        let mut o = 0;
        for &c in &self.rel {
            let k = corr[c].k();
            he.as_mut().subcols_mut(o, k).copy_from(&corr[c].he);
            o += k;
        }
        he
    }

    /// `H M_b[:, c0 .. c0 + A.nrows()] A` (`(d+1) × A.ncols()`): the plain
    /// Hankel columns' share by FFT products, the corrections' from their
    /// row-space images, `Σ_c (H E_c) (Q_c[cols]ᵀ A)`.
    pub(super) fn data_times(
        &self,
        ops: &HankelOps,
        corr: &[Correction],
        c0: usize,
        a: &Mat<f64>,
    ) -> Mat<f64> {
        let g0 = self.s + c0;
        let mut emb = Mat::<f64>::zeros(ops.ncols, a.ncols());
        emb.as_mut()
            .submatrix_mut(g0, 0, a.nrows(), a.ncols())
            .copy_from(a);
        let mut out = ops.h_mul_mat(&emb);
        for &c in &self.rel {
            let cc = &corr[c];
            let coef: Mat<f64> = cc.q_rows(g0, a.nrows()).transpose() * a;
            out -= &cc.he * &coef;
        }
        out
    }

    /// The size of the terms that cancel in the bin's Gram
    /// `G_H − R Qᵀ − Q Rᵀ + Q (EᵀR) Qᵀ`: `2‖R_b‖‖Q_b‖ + ‖Q_b‖²‖EᵀR‖`, plus
    /// the FFT products' rounding in `R` and `EᵀR`
    /// (`log₂ n · ‖y‖² ‖E‖ (2‖Q_b‖ + ‖E‖‖Q_b‖²)`, Frobenius norms; zero
    /// without corrections). The Gram's rounding is relative to this, not
    /// to its own eigenvalues: a bin whose slow modes were removed keeps
    /// little energy, and `E` (`V Σ⁻¹ W b` of earlier bins) can be large.
    pub(super) fn cancellation_scale(&self, ops: &HankelOps, corr: &[Correction]) -> f64 {
        if self.qb.ncols() == 0 {
            return 0.0;
        }
        let fro = |m: &Mat<f64>| m.norm_l2();
        let (q, rr, ete) = (fro(&self.qb), fro(&self.rb), fro(&self.ete));
        let e: f64 = self
            .rel
            .iter()
            .map(|&c| corr[c].e.norm_l2().powi(2))
            .sum::<f64>()
            .sqrt();
        let y = ops.signal();
        let energy: f64 = y.iter().map(|v| v * v).sum();
        let fft = (y.len() as f64).log2().max(1.0);
        2.0 * rr * q + q * q * ete + fft * energy * e * (2.0 * q + e * q * q)
    }

    /// The size of the bin's data in its FFT products, `‖y‖ (1 + ‖E‖ ‖Q_b‖)`
    /// (Frobenius norms of the overlapping corrections): the products'
    /// rounding is relative to it ([`super::refine`]).
    pub(super) fn fft_scale(&self, ops: &HankelOps, corr: &[Correction]) -> f64 {
        let y = ops.signal();
        let ynorm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        let qn = self.qb.norm_l2();
        let en: f64 = self
            .rel
            .iter()
            .map(|&c| corr[c].e.norm_l2().powi(2))
            .sum::<f64>()
            .sqrt();
        ynorm * (1.0 + en * qn)
    }

    /// The bin's Gram `M_bᵀ HᵀH M_b` (`len × len`).
    pub(super) fn gram(&self, ops: &HankelOps) -> Mat<f64> {
        let mut g = ops.gram_block(self.s, self.len);
        if self.qb.ncols() > 0 {
            // Z = R − ½ Q (EᵀR);  G −= Z Qᵀ + Q Zᵀ
            let z: Mat<f64> = &self.rb - (&self.qb * &self.ete) * 0.5;
            let par = faer::get_global_parallelism();
            faer::linalg::matmul::matmul(
                g.as_mut(),
                faer::Accum::Add,
                &z,
                self.qb.transpose(),
                -1.0,
                par,
            );
            faer::linalg::matmul::matmul(
                g.as_mut(),
                faer::Accum::Add,
                &self.qb,
                z.transpose(),
                -1.0,
                par,
            );
        }
        g
    }

    /// `Y_aᵀ Y_b V` with `Y_c = H M_b[:, c .. c + nx]` (`c ∈ {0, 1}`: the
    /// bin's `X` or `Ȳ`), by FFT products (no Gram matrix).
    pub(super) fn gram_apply(
        &self,
        ops: &HankelOps,
        corr: &[Correction],
        a: usize,
        b: usize,
        v: &Mat<f64>,
    ) -> Mat<f64> {
        let nx = self.len - 1;
        let coef = self.embed(corr, ops.ncols, b, v);
        let w = ops.gram_mul(&coef);
        self.embed_t(corr, a, nx, &w)
    }

    /// `M_b[:, c0 .. c0 + rows]ᵀ W` for `W` with `N` rows.
    fn embed_t(&self, corr: &[Correction], c0: usize, rows: usize, w: &Mat<f64>) -> Mat<f64> {
        let g0 = self.s + c0;
        let mut out = Mat::from_fn(rows, w.ncols(), |i, j| w[(g0 + i, j)]);
        for &c in &self.rel {
            let cc = &corr[c];
            let ew: Mat<f64> = cc.e.transpose() * w.as_ref().subrows(cc.e_off, cc.e.nrows());
            let qc = cc.q_rows(g0, rows);
            out -= &qc * &ew;
        }
        out
    }

    /// `trace(XᵀX)` of the bin (`O(L k²)`): the diagonal of `G_H` by the
    /// lagged recurrence, minus the corrections' diagonal.
    pub(super) fn trace_x(&self, ops: &HankelOps) -> f64 {
        let y = ops.signal();
        let d = ops.d;
        let nx = self.len - 1;
        let mut diag = y[self.s..=self.s + d].iter().map(|v| v * v).sum::<f64>();
        let mut total = 0.0;
        for i in 0..nx {
            if i > 0 {
                diag +=
                    y[self.s + i + d] * y[self.s + i + d] - y[self.s + i - 1] * y[self.s + i - 1];
            }
            total += diag;
        }
        total - self.removed_energy()
    }

    /// The energy the corrections removed from the bin's `X`:
    /// `trace(X_Hᵀ X_H) − trace(XᵀX)`, the trace of `R Qᵀ + Q Rᵀ − Q (EᵀR) Qᵀ`
    /// on the bin's `X` columns (zero without corrections).
    pub(super) fn removed_energy(&self) -> f64 {
        let k = self.qb.ncols();
        if k == 0 {
            return 0.0;
        }
        let qe: Mat<f64> = &self.qb * &self.ete;
        (0..self.len - 1)
            .map(|i| {
                (0..k)
                    .map(|c| 2.0 * self.rb[(i, c)] * self.qb[(i, c)] - qe[(i, c)] * self.qb[(i, c)])
                    .sum::<f64>()
            })
            .sum()
    }

    /// `M_b[:, cols] A` as an `N`-row coefficient matrix, for `A` indexed by
    /// bin-local columns `c0 .. c0 + A.nrows()`.
    pub(super) fn embed(
        &self,
        corr: &[Correction],
        ncols: usize,
        c0: usize,
        a: &Mat<f64>,
    ) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(ncols, a.ncols());
        let g0 = self.s + c0;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                out[(g0 + i, j)] = a[(i, j)];
            }
        }
        for &c in &self.rel {
            let cc = &corr[c];
            let qc = cc.q_rows(g0, a.nrows());
            let coef: Mat<f64> = qc.transpose() * a;
            let contrib: Mat<f64> = &cc.e * &coef;
            for j in 0..a.ncols() {
                for t in 0..cc.e.nrows() {
                    out[(cc.e_off + t, j)] -= contrib[(t, j)];
                }
            }
        }
        out
    }
}
