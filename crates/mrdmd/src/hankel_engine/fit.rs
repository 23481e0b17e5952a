//! One bin's fit, steps 1–4 of the module docs' DMD of a bin: which path
//! ([`fit_bin`]: the row side, the Gram, a refit in the Gram's subspace or
//! the explicit data, as the checks of [`acceptance`](super::acceptance)
//! decide), what every path produces ([`Solved`]), and the rules they share:
//! the rank ([`retained_rank`]), the modes' basis column
//! ([`basis_column`]) and the slow modes ([`slow_indices`]).
//!
//! What it may touch: the signal and the corrections, read only; the
//! [`FittedBin`] it returns is applied to the corrections by the level loop
//! ([`passes`](super::passes)). The code was moved here unchanged from
//! `mod.rs` (issue 26).

use faer::{c64, Mat};

use super::acceptance::{
    confirm_deflated_in_own_subspace, confirm_in_gram_subspace, gram_slow_error,
    subspace_refit_pays, SlowCheck,
};
use super::explicit::{solve_explicit, HouseholderQ, InFactor, RowSpace};
use super::gram::{BinData, Correction};
use super::gram_fit::solve_by_gram;
use super::ops::HankelOps;
use super::outputs::FittedBin;
use super::passes::Force;
use super::sides;
use super::speculation::Beside;
use super::trace::{trace_on, Trace};
use super::HankelMode;
use crate::dmd::{eig_ln, eig_pow};
use crate::engine::{BinSummary, Fit};
use crate::error::Result;
use crate::mrdmd::MrdmdOptions;
use crate::{ModeKind, Rank};

/// The unit vector `e_i` of length `n` as an `n × 1` matrix.
pub(super) fn unit_column(n: usize, i: usize) -> Mat<f64> {
    Mat::from_fn(n, 1, |k, _| if k == i { 1.0 } else { 0.0 })
}

/// The rank rule on the singular values, never retaining a zero one.
pub(super) fn retained_rank(rule: &Rank, sigma: &[f64], rows: usize, cols: usize) -> usize {
    let mut r = rule.select(sigma, rows, cols);
    while r > 0 && !(sigma[r - 1] > 0.0) {
        r -= 1;
    }
    r
}

/// What the first three steps of a bin fit produce: the retained right
/// singular vectors `V` (`L−1 × r`) and singular values, the eigenvalues and
/// unit eigenvectors `W` of `Ã`, and the amplitudes.
pub(super) struct Solved {
    pub(super) v: Mat<f64>,
    pub(super) sigma: Vec<f64>,
    pub(super) eigenvalues: Vec<c64>,
    pub(super) w: Mat<c64>,
    pub(super) amps: Vec<c64>,
    /// From the Gram: the estimated absolute error of its eigenvalues.
    pub(super) gram_error: Option<f64>,
    /// From the Gram: its largest eigenvalue not retained, `λ_{r+1}` (`0`
    /// when every one is).
    pub(super) next_eigenvalue: f64,
    /// From a QR of explicit data: the modes in row space.
    pub(super) row_space: Option<RowSpace>,
    /// From the deflated Gram ([`super::refine`]): the error model of its
    /// parts (the Gram's `δ` in `gram_error` then bounds its leading
    /// directions only).
    pub(super) deflation: Option<super::refine::Deflation>,
    /// From a Gram fit whose rank the Gram resolves: the Gram's
    /// eigenvalues (descending), for a refit from the deflated Gram that
    /// takes its leading eigenvectors from this fit's `V`.
    pub(super) gram_spectrum: Option<Vec<f64>>,
}

impl Solved {
    /// A fit from explicit data (no Gram error) factored `Q R`: `dmd` is
    /// `(eigenvalues, W, amplitudes, B)` from `explicit::dmd_in_factor`.
    pub(super) fn with_svd_accuracy(
        v: Mat<f64>,
        sigma: Vec<f64>,
        (eigenvalues, w, amps, basis): InFactor,
        q: Option<HouseholderQ>,
    ) -> Solved {
        Solved {
            v,
            sigma,
            eigenvalues,
            w,
            amps,
            gram_error: None,
            next_eigenvalue: 0.0,
            row_space: Some(RowSpace { q, basis }),
            deflation: None,
            gram_spectrum: None,
        }
    }

    /// A fit that retains no mode (rank 0).
    pub(super) fn without_modes(v: Mat<f64>, sigma: Vec<f64>, gram_error: Option<f64>) -> Solved {
        Solved {
            v,
            sigma,
            eigenvalues: Vec::new(),
            w: Mat::zeros(0, 0),
            amps: Vec::new(),
            gram_error,
            next_eigenvalue: 0.0,
            row_space: None,
            deflation: None,
            gram_spectrum: None,
        }
    }
}

/// Whether a fit has slow modes (`|ln λ| < 2π max_cycles / L`).
///
/// A deflated fit ([`super::refine`]) that has them is always refitted in
/// its own subspace, whatever its error model says (docs/engine.md,
/// "Refit of a deflated fit in its own subspace"): on a randomised check
/// (`tests/oracle/checks/offsets_and_trends.py`, seed 0: two tones on an
/// offset of 1, noise 4·10⁻⁵, rank 20, 733 columns) a deflated fit whose
/// model put its slow reconstructions within `2.3·10⁻⁸` of the truth was
/// `6.3·10⁻⁵` off, and `r_0` `2.8·10⁻⁶` from PyDMD's; its refit was within
/// `2.5·10⁻¹⁴`. The refit costs `3 (d+1) r²` flops and an `r × r`
/// eigen-decomposition, against the deflated Gram's `L × L` one.
pub(super) fn has_slow_modes(fit: &Solved, options: &MrdmdOptions, len: usize) -> bool {
    !slow_indices(&fit.eigenvalues, options.max_cycles, len).is_empty()
}

/// The first column of the bin's modes' basis `B` in the bin's data: `X`
/// (projected modes) or `Ȳ` (exact modes).
pub(super) fn basis_column(modes: ModeKind) -> usize {
    match modes {
        ModeKind::Projected => 0,
        ModeKind::Exact => 1,
    }
}

/// The slow modes: `|ln λ| < 2π max_cycles / L` (PyDMD's `mrDMD` rule).
pub(super) fn slow_indices(eigenvalues: &[c64], max_cycles: f64, len: usize) -> Vec<usize> {
    let rho = max_cycles / len as f64;
    eigenvalues
        .iter()
        .enumerate()
        .filter(|(_, &l)| eig_ln(l).norm() < rho * 2.0 * std::f64::consts::PI)
        .map(|(k, _)| k)
        .collect()
}

/// The largest explicit fit (its data, reflectors, `R` and SVD:
/// [`crate::memory::explicit_refit_bytes`]) a speculative fit makes beside
/// another; a larger one is abandoned to the level loop. At paper scale
/// (`d + 1` = 32001 rows) levels 0–2 (8201–2051 columns, 1.2–7.4 GB) are
/// above it, level 3 (1026 columns, 0.56 GB) below: the chain beside level
/// 0 reaches level 3 only after levels 1 and 2, whose memory is freed by
/// then, so the peak stays level 0's.
const SPECULATIVE_EXPLICIT_BYTES: f64 = 1.0e9;

/// Fits the DMD of one bin: from its Gram ([`solve_by_gram`]), below the
/// Gram's leading directions from the deflated Gram where the Gram does not
/// resolve the rank or the slow-mode boundary ([`super::refine`]), or from
/// its explicit data where neither resolves the answer
/// ([`solve_explicit`]).
pub(super) fn fit_bin(
    ops: &HankelOps,
    corr: &[Correction],
    options: &MrdmdOptions,
    (level, index, s, len): (usize, usize, usize, usize),
    want_modes: bool,
    (mode, force): (HankelMode, Force),
    prior_gram: Option<Solved>,
    beside: Beside<'_>,
) -> Result<FittedBin> {
    let trace = Trace::start(level, index, len);
    let data = BinData::new(corr, s, len);
    let rows = ops.d + 1;
    let nx = len - 1;
    let explicit = |why: &str| {
        let need = crate::memory::explicit_refit_bytes(rows, len);
        // a speculative fit does not take large explicit data beside
        // another fit (on top of that fit's own peak): the level loop
        // makes it
        if need > SPECULATIVE_EXPLICIT_BYTES && beside.abandon() {
            if trace_on() {
                eprintln!("mrdmd trace: level {level} bin {index}: {why}; the fit beside another is abandoned ({:.0} MB of explicit data)", need / 1e6);
            }
            return Ok(Solved::without_modes(
                Mat::zeros(nx, 0),
                Vec::new(),
                Some(0.0),
            ));
        }
        if trace_on() {
            eprintln!("mrdmd trace: level {level} bin {index}: {why}; explicit data, QR and SVD");
        }
        if let Some(allowed) = ops.fallback_memory {
            if need > allowed as f64 {
                return Err(crate::Error::MemoryBudget {
                    what: format!("level {level}, bin {index}"),
                    rows,
                    cols: len,
                    need: need as u64,
                    allowed,
                });
            }
        }
        solve_explicit(ops, corr, &data, options, &trace)
    };
    let mut slow_error = 0.0;
    // a bin with few rows against its columns: the row side, with SVD
    // accuracy, is cheaper than any Gram fit (`sides`)
    let side = sides::choose_side(rows, len, options.dmd.modes);
    let (solved, fit) = if side == sides::Side::Rows && prior_gram.is_none() {
        if trace_on() {
            eprintln!(
                "mrdmd trace: level {level} bin {index}: row side ({rows} rows, {len} columns); explicit data and its SVD"
            );
        }
        (
            solve_explicit(ops, corr, &data, options, &trace)?,
            Fit::Rows,
        )
    } else {
        // the previous pass's Gram fit of this bin, when its data are unchanged
        // (the same solution, so the same decisions from it)
        let gram = match prior_gram {
            Some(solved) => {
                trace.mark("Gram fit of the previous pass");
                Some(solved)
            }
            None => solve_by_gram(
                ops,
                corr,
                &data,
                options,
                (level, index),
                (mode, beside),
                &trace,
                None,
            )?,
        };
        // a cancelled speculative fit ends here (as a bin without modes, which
        // the caller discards)
        let gram = if beside.cancelled() {
            Some(Solved::without_modes(
                Mat::zeros(nx, 0),
                Vec::new(),
                Some(0.0),
            ))
        } else {
            gram
        };
        match gram {
            None => (
                explicit("the Gram's eigenvalues do not resolve the rank")?,
                Fit::ExplicitData,
            ),
            Some(solved) => {
                match solved.gram_error {
                    None => (solved, Fit::Krylov),
                    Some(delta) => {
                        let check = (delta, force > Force::No);
                        let slow_check = gram_slow_error(ops, corr, &data, options, &solved, check);
                        // a deflated fit goes to its own subspace where its slow
                        // modes' estimated error is too large, and wherever it
                        // has slow modes (its error model can miss their error:
                        // `has_slow_modes`); the arms below then see only Gram
                        // fits, deflated fits without slow modes or a forced
                        // explicit fit
                        let own_subspace = solved.deflation.is_some()
                            && match slow_check {
                                SlowCheck::Resolved(_) => has_slow_modes(&solved, options, len),
                                SlowCheck::TooLarge => force != Force::Explicit,
                                SlowCheck::Boundary => false,
                            };
                        match slow_check {
                            _ if own_subspace => {
                                let refit = confirm_deflated_in_own_subspace(
                                    ops, corr, &data, options, &solved,
                                );
                                trace.mark("refit in the deflated fit's own subspace");
                                match refit {
                                    Some(refit) => (refit, Fit::DeflatedRefined),
                                    None => (
                                        explicit("the refit in the deflated fit's own subspace does not confirm the slow modes")?,
                                        Fit::ExplicitData,
                                    ),
                                }
                            }
                            SlowCheck::Resolved(e) => {
                                slow_error = e;
                                let fit = if solved.deflation.is_some() {
                                    Fit::Deflated
                                } else {
                                    Fit::Gram
                                };
                                (solved, fit)
                            }
                            SlowCheck::Boundary => {
                                // first the deflated Gram, whose error below the
                                // Gram's leading directions is far smaller
                                let why = "an eigenvalue of Ã is within the Gram's error of the slow-mode boundary";
                                let mut refit_tried = false;
                                let refit = if solved.deflation.is_none() && force == Force::No {
                                    if let Beside::Speculative(chain) = beside {
                                        // the refit runs on both cores in the
                                        // level loop, which resumes from this
                                        // Gram fit; the chain's fits before it
                                        // stand
                                        chain.hand_over((level, index), solved);
                                        None
                                    } else {
                                        if trace_on() {
                                            eprintln!("mrdmd trace: level {level} bin {index}: {why}; refit from the deflated Gram");
                                        }
                                        refit_tried = true;
                                        let deflated = solve_by_gram(
                                            ops,
                                            corr,
                                            &data,
                                            options,
                                            (level, index),
                                            // the next levels' first bins
                                            // beside its `Ã` where they did
                                            // not run beside the Gram fit's
                                            // (a fit resumed from a chain's
                                            // Gram fit)
                                            (mode, beside),
                                            &trace,
                                            Some(&solved),
                                        )?;
                                        // the Gram fit is replaced either way
                                        // (its `V` and `W`: 0.3 GB at paper scale)
                                        drop(solved);
                                        deflated.filter(|s| s.deflation.is_some()).and_then(|s| {
                                            let delta = s.gram_error?;
                                            match gram_slow_error(
                                                ops,
                                                corr,
                                                &data,
                                                options,
                                                &s,
                                                (delta, false),
                                            ) {
                                                SlowCheck::Resolved(e)
                                                    if !has_slow_modes(&s, options, len) =>
                                                {
                                                    Some((s, e, Fit::Deflated))
                                                }
                                                SlowCheck::Resolved(_) | SlowCheck::TooLarge => {
                                                    let refit = confirm_deflated_in_own_subspace(
                                                        ops, corr, &data, options, &s,
                                                    );
                                                    trace.mark(
                                                        "refit in the deflated fit's own subspace",
                                                    );
                                                    refit.map(|f| (f, 0.0, Fit::DeflatedRefined))
                                                }
                                                SlowCheck::Boundary => None,
                                            }
                                        })
                                    }
                                } else {
                                    None
                                };
                                match refit {
                                _ if beside.cancelled() => (
                                    Solved::without_modes(Mat::zeros(nx, 0), Vec::new(), Some(0.0)),
                                    Fit::Gram,
                                ),
                                Some((s, e, fit)) => {
                                    slow_error = e;
                                    (s, fit)
                                }
                                None if refit_tried => (
                                    explicit("the deflated refit does not resolve the slow modes either")?,
                                    Fit::ExplicitData,
                                ),
                                None => (explicit(why)?, Fit::ExplicitData),
                            }
                            }
                            SlowCheck::TooLarge
                                if force == Force::Explicit
                                    || !subspace_refit_pays(len, solved.sigma.len()) =>
                            {
                                (
                                    explicit("the Gram does not resolve the slow modes")?,
                                    Fit::ExplicitData,
                                )
                            }
                            SlowCheck::TooLarge => {
                                let refined =
                                    confirm_in_gram_subspace(ops, corr, &data, options, &solved);
                                trace.mark("refit in the Gram's subspace");
                                match refined {
                            Some(refit) => (refit, Fit::Refined),
                            None => (
                                explicit("the refit in the Gram's subspace does not confirm the slow modes")?,
                                Fit::ExplicitData,
                            ),
                        }
                            }
                        }
                    }
                }
            }
        }
    };
    let Solved {
        v,
        sigma,
        eigenvalues,
        w,
        amps,
        row_space,
        ..
    } = &solved;
    let r = sigma.len();
    if r == 0 {
        return Ok(FittedBin {
            summary: BinSummary {
                level,
                index,
                start: s,
                len,
                rank: 0,
                eigenvalues: Vec::new(),
                slow: Vec::new(),
                slow_amplitudes: Vec::new(),
                slow_modes: want_modes.then(|| Mat::zeros(rows, 0)),
                fit,
                sigma_ratio: 1.0,
            },
            recon: Mat::zeros(ops.ncols, 0),
            slow_eigs: Vec::new(),
            update: None,
            slow_error: 0.0,
            row_recon: None,
            gram_fit: None,
        });
    }
    let c0 = basis_column(options.dmd.modes);
    let vs = Mat::from_fn(nx, r, |i, k| v[(i, k)] / sigma[k]);

    // 4. slow modes
    let slow = slow_indices(&eigenvalues, options.max_cycles, len);
    let q = slow.len();
    let slow_eigs: Vec<c64> = slow.iter().map(|&k| eigenvalues[k]).collect();
    // F = V Σ⁻¹ [Re(W_s b_s), −Im(W_s b_s)],  T = [Re λ^j; Im λ^j]
    let wd = Mat::<c64>::from_fn(r, q, |t, c| w[(t, slow[c])] * amps[slow[c]]);
    let wd_split = Mat::from_fn(r, 2 * q, |t, c| {
        if c < q {
            wd[(t, c)].re
        } else {
            -wd[(t, c - q)].im
        }
    });
    let f: Mat<f64> = &vs * &wd_split;
    let recon = data.embed(corr, ops.ncols, c0, &f);
    // the modes in row space, for fits with SVD accuracy
    let in_row_space = |a: &Mat<f64>| -> Option<Mat<f64>> { Some(row_space.as_ref()?.times(a)) };
    let row_recon = if q == 0 {
        None
    } else {
        in_row_space(&wd_split)
    };
    let update = (q > 0).then(|| {
        let t = Mat::from_fn(2 * q, len, |c, j| {
            let p = eig_pow(slow_eigs[c % q], j);
            if c < q {
                p.re
            } else {
                p.im
            }
        });
        (f, t, s + c0)
    });
    let slow_modes = want_modes.then(|| {
        let ws = Mat::from_fn(r, 2 * q, |t, c| {
            if c < q {
                w[(t, slow[c])].re
            } else {
                w[(t, slow[c - q])].im
            }
        });
        let h = match in_row_space(&ws) {
            Some(exact) => exact,
            None => data.data_times(ops, corr, c0, &(&vs * &ws)),
        };
        Mat::from_fn(rows, q, |i, c| c64::new(h[(i, c)], h[(i, q + c)]))
    });
    trace.mark("slow modes and reconstruction");
    trace.finish(r);
    Ok(FittedBin {
        summary: BinSummary {
            level,
            index,
            start: s,
            len,
            rank: r,
            eigenvalues: eigenvalues.clone(),
            slow_amplitudes: slow.iter().map(|&k| amps[k]).collect(),
            slow,
            slow_modes,
            fit,
            sigma_ratio: crate::engine::sigma_ratio(sigma),
        },
        recon,
        slow_eigs,
        update,
        slow_error,
        row_recon,
        gram_fit: (matches!(fit, Fit::Gram | Fit::Deflated) && slow_error > 0.0).then_some(solved),
    })
}
