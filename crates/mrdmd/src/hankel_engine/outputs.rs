//! What a fitted bin gives the level loop and the outputs (module docs,
//! "Data of a level in snapshot space" and "Outputs"): its slow modes and
//! summary, the factors `(F, T)` of what it subtracts
//! (`M_{l+1} = M_l − M_l[:, C] F T`), and its slow reconstruction
//! `W_l[:, C] F T` at any of its columns
//! ([`FittedBin::slow_reconstruction_at`], the per-level components), from
//! row space where the fit has SVD accuracy ([`FittedBin::row_recon`]).
//!
//! What it may touch: the fitted bin, read only, and the signal through
//! [`HankelOps`] (one FFT product per reconstructed column). The code was
//! moved here unchanged from `mod.rs` (issue 26).

use faer::{c64, Mat};

use super::fit::Solved;
use super::ops::HankelOps;
use crate::dmd::eig_pow;
use crate::engine::BinSummary;

/// A fitted bin in snapshot space.
pub(super) struct FittedBin {
    pub(super) summary: BinSummary,
    /// `M_l[:, C] F` (`N × 2q`): the slow reconstruction at bin column `j` is
    /// `H · recon · [Re λ^j; Im λ^j]`.
    pub(super) recon: Mat<f64>,
    pub(super) slow_eigs: Vec<c64>,
    /// What the bin subtracts: `(F, T, first column of C)`.
    pub(super) update: Option<(Mat<f64>, Mat<f64>, usize)>,
    /// Estimated absolute error of the slow reconstruction (Gram fits).
    pub(super) slow_error: f64,
    /// For a fit with SVD accuracy, the slow reconstruction's factor in row
    /// space, `Q B [Re(W_s b_s), −Im(W_s b_s)]` (`(d+1) × 2q`): bin column
    /// `j` of the slow reconstruction is `row_recon · [Re λ^j; Im λ^j]`,
    /// accurate to `ε` of the bin's data where `H recon` is accurate to
    /// `ε ‖y‖ ‖recon‖`.
    pub(super) row_recon: Option<Mat<f64>>,
    /// An accepted Gram fit with slow modes (`slow_error > 0`, the only
    /// fits `passes::refits_needed` can name): its [`Solved`], kept until the next
    /// pass, which resumes from it instead of solving the bin's Gram again
    /// when the bin's data are unchanged (see [`HankelEngine`]'s passes).
    ///
    /// [`HankelEngine`]: super::HankelEngine
    pub(super) gram_fit: Option<Solved>,
}

impl FittedBin {
    pub(super) fn contains(&self, i: usize) -> bool {
        i >= self.summary.start && i < self.summary.start + self.summary.len
    }
    /// `[Re λ^j; Im λ^j]` of the slow modes for global column `i`.
    fn dynamics(&self, i: usize) -> Vec<f64> {
        let j = i - self.summary.start;
        let p: Vec<c64> = self.slow_eigs.iter().map(|&l| eig_pow(l, j)).collect();
        p.iter()
            .map(|z| z.re)
            .chain(p.iter().map(|z| z.im))
            .collect()
    }
    /// `recon · [Re λ^j; Im λ^j]` for global column `i` (in the bin).
    fn coefficients(&self, i: usize) -> Vec<f64> {
        mat_vec(&self.recon, &self.dynamics(i))
    }
    /// The slow reconstruction at global column `i` (in the bin): from
    /// [`FittedBin::row_recon`] where the fit has it, else `H ·`
    /// [`FittedBin::coefficients`].
    pub(super) fn slow_reconstruction_at(&self, ops: &HankelOps, i: usize) -> Vec<f64> {
        match &self.row_recon {
            Some(a) => mat_vec(a, &self.dynamics(i)),
            None => ops.h_mul(&self.coefficients(i)),
        }
    }
}

/// `A x` for a dense `A` and a slice `x`.
fn mat_vec(a: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.nrows()];
    for (c, &xc) in x.iter().enumerate() {
        for (row, o) in out.iter_mut().enumerate() {
            *o += a[(row, c)] * xc;
        }
    }
    out
}
