//! The decomposition (module docs, "Data of a level in snapshot space" and
//! "Accuracy"): a pass fits each needed bin level by level and applies the
//! level's subtractions to the corrections,
//! `M_{l+1} = M_l − M_l[:, C] F T`, then forms the requested residuals
//! `r_i = H(e_i − g_i)` and components; further passes refit the bins whose
//! summed slow-mode errors are too large against a final residual
//! ([`refits_needed`]), resuming from the previous pass's fits.
//!
//! What it may touch: it owns the corrections (the only place that changes
//! them) and the fitted levels. The code was moved here unchanged from
//! `mod.rs` (issue 26).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

use faer::Mat;
use rayon::prelude::*;

use super::acceptance::{l2_norm, subspace_refit_pays, SLOW_MODE_TOLERANCE};
use super::fit::{fit_bin, Solved};
use super::gram::{BinData, Correction};
use super::ops::HankelOps;
use super::outputs::FittedBin;
use super::speculation::{Beside, Chain, Speculation, SpeculativeFits};
use super::trace::trace_on;
use super::HankelEngine;
use crate::engine::{check_cancel, validate, Decomposition, Request, TimeDelayMrdmd};
use crate::error::{Error, Result};
use crate::memory::SPECULATE_RANK;
use crate::mrdmd::{array_split, effective_max_level, needed_bins, MrdmdOptions};

/// How far a later pass pushes a bin with slow modes past its Gram fit
/// ([`refits_needed`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Force {
    /// The Gram fit where its estimate resolves the slow modes.
    No,
    /// At least the refit in the Gram's subspace ([`solve_in_subspace`]).
    ///
    /// [`solve_in_subspace`]: super::explicit::solve_in_subspace
    Refine,
    /// The explicit data ([`solve_explicit`]).
    ///
    /// [`solve_explicit`]: super::explicit::solve_explicit
    Explicit,
}

/// One pass of [`HankelEngine`]'s decomposition: the fitted levels and the
/// requested residuals and components.
type Pass = (
    Vec<Vec<FittedBin>>,
    Vec<(usize, Vec<f64>)>,
    Vec<(usize, Vec<Vec<f64>>)>,
);

/// The Gram fits to push one step further (to the refit in their subspace
/// where that pays, else to the explicit data) so that, for every requested
/// residual `r_i`, the summed estimated slow-reconstruction errors of the
/// fits containing snapshot `i` stay within
/// [`SLOW_MODE_TOLERANCE`]` · ‖r_i‖`: where the sum exceeds it, bins are
/// taken in order of error per cost of the step (`∝ (2r+1)²` or `∝ L²`,
/// the QR it needs) until what is left is at most half the tolerance (a
/// refit changes the later levels' fits). Only accepted Gram fits carry a
/// slow error, and a forced bin is never one, so the bins named are never
/// forced already. Empty when every residual is resolved.
fn refits_needed(
    levels: &[Vec<FittedBin>],
    residuals: &[(usize, Vec<f64>)],
) -> Vec<((usize, usize), Force)> {
    let next = |b: &FittedBin| {
        let (len, r) = (b.summary.len, b.summary.rank);
        if subspace_refit_pays(len, r) {
            (Force::Refine, ((2 * r + 1) as f64).powi(2))
        } else {
            (Force::Explicit, (len as f64).powi(2))
        }
    };
    let mut out: Vec<((usize, usize), Force)> = Vec::new();
    for (i, resid) in residuals {
        let norm = l2_norm(resid);
        let mut gram: Vec<&FittedBin> = levels
            .iter()
            .flatten()
            .filter(|b| b.contains(*i) && b.slow_error > 0.0)
            .collect();
        let mut left: f64 = gram.iter().map(|b| b.slow_error).sum();
        if !(left > SLOW_MODE_TOLERANCE * norm) {
            continue;
        }
        let per_cost = |b: &FittedBin| b.slow_error / next(b).1;
        gram.sort_by(|a, b| per_cost(b).total_cmp(&per_cost(a)));
        for b in gram {
            if !(left > 0.5 * SLOW_MODE_TOLERANCE * norm) {
                break;
            }
            left -= b.slow_error;
            let key = (b.summary.level, b.summary.index);
            if !out.iter().any(|(k, _)| *k == key) {
                out.push((key, next(b).0));
            }
        }
    }
    out
}

/// How [`HankelEngine::decompose_in_passes`] runs: always the defaults, but
/// for tests that check the result does not depend on them.
#[derive(Debug, Clone, Copy)]
pub(super) struct PassSettings<'c> {
    /// Whether a later pass resumes from the previous pass's fits at its
    /// first forced level.
    reuse: bool,
    /// Smallest rank whose `Ã` eigen-decomposition has the next level's
    /// first bin fitted beside it ([`SPECULATE_RANK`]; `usize::MAX`:
    /// never).
    speculate_min_rank: usize,
    /// Whether a speculation is cancelled as soon as its level's
    /// eigenvalues show slow modes (otherwise only the level loop's check
    /// discards its fits).
    cancel_on_slow: bool,
    /// The caller's cancel flag ([`TimeDelayMrdmd::decompose_cancellable`]),
    /// checked before every level and every bin.
    cancel: Option<&'c AtomicBool>,
}

impl Default for PassSettings<'_> {
    fn default() -> Self {
        PassSettings {
            reuse: true,
            speculate_min_rank: SPECULATE_RANK,
            cancel_on_slow: true,
            cancel: None,
        }
    }
}

impl<'c> PassSettings<'c> {
    /// The defaults with the caller's cancel flag.
    pub(super) fn cancellable(cancel: &'c AtomicBool) -> Self {
        PassSettings {
            cancel: Some(cancel),
            ..PassSettings::default()
        }
    }
}

/// What [`HankelEngine::decompose_in_passes`] did besides its result.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct PassStats {
    /// Speculative fits of a next level's first bin that were kept.
    speculative_kept: usize,
    /// Those discarded (a level before subtracted slow modes).
    speculative_discarded: usize,
    /// Chains cancelled because their level's eigenvalues showed slow modes
    /// (their fits, if any had started, count as discarded).
    speculations_cancelled: usize,
    /// Bins the level loop fitted from the Gram fit a chain handed over.
    speculative_resumed: usize,
}

impl HankelEngine {
    /// [`TimeDelayMrdmd::decompose`] under the given settings.
    pub(super) fn decompose_in_passes(
        &self,
        signal: &[f64],
        delay: usize,
        options: &MrdmdOptions,
        request: &Request,
        settings: PassSettings<'_>,
    ) -> Result<(Decomposition, PassStats)> {
        let (_, n_snapshots) = validate(signal, delay, request)?;
        options.validate()?;
        let (max_level, clamped_from) = effective_max_level(n_snapshots, options.max_level)?;
        let all: Vec<Vec<(usize, usize)>> = (0..=max_level)
            .map(|l| array_split(n_snapshots, l))
            .collect();
        for (l, bins) in all.iter().enumerate() {
            if let Some((j, &(_, len))) = bins.iter().enumerate().find(|(_, b)| b.1 < 2) {
                return Err(Error::TooFewSnapshots {
                    what: format!("level {l}, bin {j}"),
                    snapshots: len,
                    needed: 2,
                });
            }
        }
        let needed = needed_bins(
            &all,
            (!request.all_bins).then_some(request.snapshots.as_slice()),
        );
        let mut ops = HankelOps::new(signal, delay);
        ops.fallback_memory = self.options.fallback_memory;
        // One pass fits every needed bin (the Gram where it resolves the
        // bin, `forced` bins from their explicit data). When the Gram fits'
        // estimated slow-reconstruction errors are too large against a final
        // residual, another pass refits the bins `refits_needed` names.
        // `prior`: the previous pass's levels (`was_forced` its forced bins),
        // reused below the first forced level (their data and decisions are
        // unchanged). At the first forced level the data are unchanged too:
        // a bin forced as before is reused, a newly forced one resumes from
        // its Gram fit of the previous pass (`reuse`; off only in a test
        // that checks the result is the same). In the first pass, a level
        // with one bin to fit fits the next levels' first bins beside a large
        // `Ã`'s eigen-decomposition ([`Speculation`]), each kept when the
        // levels before it subtract nothing.
        let force_of = |list: &[((usize, usize), Force)], key: (usize, usize)| {
            list.iter()
                .find(|(k, _)| *k == key)
                .map_or(Force::No, |f| f.1)
        };
        let stats = std::cell::Cell::new(PassStats::default());
        let count = |f: &dyn Fn(&mut PassStats)| {
            let mut s = stats.get();
            f(&mut s);
            stats.set(s);
        };
        let pass = |forced: &[((usize, usize), Force)],
                    was_forced: &[((usize, usize), Force)],
                    prior: Vec<Vec<FittedBin>>|
         -> Result<Pass> {
            let first_forced = forced.iter().map(|b| b.0 .0).min().unwrap_or(max_level + 1);
            let mut corr: Vec<Correction> = Vec::new();
            let mut levels: Vec<Vec<FittedBin>> = Vec::with_capacity(max_level + 1);
            let mut prior = prior.into_iter();
            // speculative fits of this and the next levels' first bins, from
            // a level before
            let mut carried: SpeculativeFits = Vec::new();
            // and the Gram fit of the bin where such a chain stopped, for
            // that bin's fit to resume from
            let mut carried_resume: Option<((usize, usize), Solved)> = None;
            for l in 0..=max_level {
                check_cancel(settings.cancel)?;
                let before = prior.next();
                let todo: Vec<(usize, usize, usize, usize)> = all[l]
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| needed[l][*j])
                    .map(|(j, &(s, len))| (l, j, s, len))
                    .collect();
                let fitted: Vec<FittedBin> = match before {
                    Some(bins) if l < first_forced => bins,
                    before => {
                        let mut before: Vec<Option<FittedBin>> = match before {
                            Some(bins) if l == first_forced && settings.reuse => {
                                bins.into_iter().map(Some).collect()
                            }
                            _ => Vec::new(),
                        };
                        before.resize_with(todo.len(), || None);
                        // this level's first bin, fitted beside a level
                        // before's
                        let first = todo.first().map(|b| (b.0, b.1));
                        let mine: Option<Result<FittedBin>> = carried
                            .first()
                            .is_some_and(|(k, _)| Some(*k) == first)
                            .then(|| carried.remove(0).1);
                        // or the Gram fit it was abandoned with
                        let resume: Option<Solved> = carried_resume
                            .take_if(|(k, _)| mine.is_none() && Some(*k) == first)
                            .map(|(_, solved)| solved);
                        if resume.is_some() {
                            count(&|s| s.speculative_resumed += 1);
                            if trace_on() {
                                let (l1, j) = first.expect("a resumed bin is this level's first");
                                eprintln!("mrdmd trace: level {l1} bin {j}: resumes from its Gram fit beside an earlier level's");
                            }
                        }
                        // the next levels' first bins, fitted beside this
                        // level's only one (first pass)
                        let chain: Vec<(usize, usize, usize, usize)> = if forced.is_empty()
                            && todo.len() == 1
                            && mine.is_none()
                            && settings.speculate_min_rank < usize::MAX
                        {
                            (l + 1..=max_level)
                                .filter_map(|k| {
                                    all[k]
                                        .iter()
                                        .enumerate()
                                        .find(|(j, _)| needed[k][*j])
                                        .map(|(j, &(s, len))| (k, j, s, len))
                                })
                                .collect()
                        } else {
                            Vec::new()
                        };
                        let speculative_fit = |flags: &Chain| {
                            let mut out: SpeculativeFits = Vec::new();
                            for &b in &chain {
                                if flags.cancel.load(Ordering::Relaxed)
                                    || check_cancel(settings.cancel).is_err()
                                {
                                    break;
                                }
                                let fit = fit_bin(
                                    &ops,
                                    &corr,
                                    options,
                                    b,
                                    request.modes,
                                    (self.options.mode, Force::No),
                                    None,
                                    Beside::Speculative(flags),
                                );
                                // an abandoned fit is the level loop's to
                                // make; the ones before it stand
                                if flags.abandoned.load(Ordering::Relaxed) {
                                    break;
                                }
                                // the chain's next fit assumes this one
                                // subtracts nothing
                                let stop = !matches!(&fit, Ok(f) if f.update.is_none());
                                out.push(((b.0, b.1), fit));
                                if stop {
                                    break;
                                }
                            }
                            out
                        };
                        let speculation = (!chain.is_empty()).then(|| Speculation {
                            fit: &speculative_fit,
                            result: OnceLock::new(),
                            chain: Chain::new(),
                            min_rank: settings.speculate_min_rank,
                            cancel_on_slow: settings.cancel_on_slow,
                        });
                        let beside = speculation.as_ref().map_or(Beside::Nothing, Beside::Next);
                        if mine.is_some() {
                            count(&|s| s.speculative_kept += 1);
                        }
                        let mut done: Vec<Option<Result<FittedBin>>> = vec![mine];
                        done.resize_with(todo.len(), || None);
                        let mut resumed: Vec<Option<Solved>> = vec![resume];
                        resumed.resize_with(todo.len(), || None);
                        // Large bins parallelise inside (faer, FFT columns);
                        // many small bins parallelise across bins.
                        let fitted = todo
                            .par_iter()
                            .zip(before.into_par_iter())
                            .zip(done.into_par_iter())
                            .zip(resumed.into_par_iter())
                            .with_max_len(1)
                            .map(|(((&b, old), done), resumed)| {
                                if let Some(done) = done {
                                    return done;
                                }
                                check_cancel(settings.cancel)?;
                                let key = (b.0, b.1);
                                let force = force_of(forced, key);
                                match old {
                                    Some(old) if force == force_of(was_forced, key) => Ok(old),
                                    old => fit_bin(
                                        &ops,
                                        &corr,
                                        options,
                                        b,
                                        request.modes,
                                        (self.options.mode, force),
                                        old.and_then(|o| o.gram_fit).or(resumed),
                                        beside,
                                    ),
                                }
                            })
                            .collect::<Result<Vec<_>>>();
                        if let Some(sp) = speculation {
                            let cancelled = sp.chain.cancel.load(Ordering::Relaxed);
                            match sp.result.into_inner() {
                                Some(fits) if cancelled => count(&|s| {
                                    s.speculations_cancelled += 1;
                                    s.speculative_discarded += fits.len();
                                }),
                                Some(fits) => {
                                    carried = fits;
                                    carried_resume = sp
                                        .chain
                                        .resume
                                        .into_inner()
                                        .unwrap_or_else(|e| e.into_inner());
                                }
                                None => {}
                            }
                        }
                        fitted?
                    }
                };
                // apply the level's subtractions: update old Q's, add new pairs
                let mut new_corr = Vec::new();
                for fb in &fitted {
                    let Some((f, t, c0)) = &fb.update else {
                        continue;
                    };
                    // a level of thousands of small bins spends seconds here
                    check_cancel(settings.cancel)?;
                    let (s, len) = (fb.summary.start, fb.summary.len);
                    // H E_new = H M_b[:, cols] F + Σ_c (H E_c)(Q_c[cols]ᵀ F):
                    // with `row_recon` for the first term, the data after the
                    // subtraction is the data before it minus `row_recon T`
                    // (only a fit with `row_recon` needs the share)
                    let mut share = fb
                        .row_recon
                        .as_ref()
                        .map(|_| Mat::<f64>::zeros(ops.d + 1, f.ncols()));
                    for cc in corr.iter_mut() {
                        if !cc.overlaps(s, len) {
                            continue;
                        }
                        let qc = cc.q_rows(*c0, f.nrows());
                        let coef: Mat<f64> = f.transpose() * &qc;
                        if let Some(share) = share.as_mut() {
                            *share += &cc.he * coef.transpose();
                        }
                        let upd: Mat<f64> = t.transpose() * &coef;
                        cc.sub_rows(s, &upd);
                    }
                    let mut e_emb = Mat::<f64>::zeros(ops.ncols, f.ncols());
                    e_emb
                        .as_mut()
                        .submatrix_mut(*c0, 0, f.nrows(), f.ncols())
                        .copy_from(f);
                    let he = match (&fb.row_recon, &share) {
                        (Some(a), Some(share)) => a + share,
                        _ => ops.h_mul_mat(&e_emb),
                    };
                    new_corr.push(Correction {
                        e_off: *c0,
                        e: f.clone(),
                        q_off: s,
                        q: t.transpose().to_owned(),
                        r: ops.gram_mul(&e_emb),
                        he,
                    });
                }
                // the speculative fits assumed the corrections unchanged
                if !new_corr.is_empty() {
                    let dropped =
                        carried.drain(..).count() + carried_resume.take().map_or(0, |_| 1);
                    count(&|s| s.speculative_discarded += dropped);
                }
                if trace_on() {
                    if let Some(((l1, j), _)) = carried.first() {
                        eprintln!("mrdmd trace: level {l1} bin {j}: the fit beside an earlier level's is kept (level {l} subtracts nothing)");
                    }
                }
                corr.extend(new_corr);
                levels.push(fitted);
            }

            let mut residuals = Vec::new();
            let mut components = Vec::new();
            // r_i is the data a further level would fit at snapshot i: each
            // fit subtracts from its bin's data exactly what it reconstructs
            for &i in &request.snapshots {
                let mut per_level = Vec::new();
                for (l, bins) in levels.iter().enumerate() {
                    let bin = bins.iter().find(|b| b.contains(i)).ok_or_else(|| {
                        Error::InvalidParameter(format!("snapshot {i} was not fitted at level {l}"))
                    })?;
                    if request.components {
                        per_level.push(if bin.slow_eigs.is_empty() {
                            vec![0.0; delay + 1]
                        } else {
                            bin.slow_reconstruction_at(&ops, i)
                        });
                    }
                }
                let resid = BinData::new(&corr, i, 1).explicit(&ops, &corr);
                residuals.push((i, resid.col_as_slice(0).to_vec()));
                if request.components {
                    components.push((i, per_level));
                }
            }
            Ok((levels, residuals, components))
        };
        let mut forced: Vec<((usize, usize), Force)> = Vec::new();
        let (mut levels, mut residuals, mut components) = pass(&forced, &[], Vec::new())?;
        loop {
            let more = refits_needed(&levels, &residuals);
            if more.is_empty() {
                break;
            }
            if trace_on() {
                let list: Vec<String> = more
                    .iter()
                    .map(|((l, j), f)| format!("level {l} bin {j} ({f:?})"))
                    .collect();
                eprintln!(
                    "mrdmd trace: the slow modes' errors do not resolve the residual; refitting {}",
                    list.join(", ")
                );
            }
            let was_forced = forced.clone();
            forced.extend(more);
            (levels, residuals, components) = pass(&forced, &was_forced, levels)?;
        }
        let levels = levels
            .into_iter()
            .map(|bins| bins.into_iter().map(|b| b.summary).collect())
            .collect();
        Ok((
            Decomposition {
                engine: self.name(),
                delay,
                n_snapshots,
                max_level,
                clamped_from,
                levels,
                residuals,
                components,
            },
            stats.get(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Fit;
    use crate::hankel_engine::test_signals::{rnd, tones_on_offset};
    use crate::hankel_engine::HankelMode;
    use crate::{ModeKind, Rank};

    /// A later pass that resumes from the previous pass's fits at its first
    /// forced level (the forced bins from their Gram fits, the others as
    /// they were) gives, bit for bit, what fitting that level again gives:
    /// on signals whose second pass refines level 0 or takes a deeper bin
    /// to its explicit data, for `r_0` and for every bin with components.
    #[test]
    fn later_passes_resume_from_the_previous_fits_without_changing_the_result() {
        let opts = MrdmdOptions {
            dmd: crate::DmdOptions {
                rank: Rank::OptimalHardThreshold,
                modes: ModeKind::Projected,
            },
            max_level: 6,
            max_cycles: 1.0,
        };
        let every_bin = Request {
            snapshots: vec![0, 500, 799],
            all_bins: true,
            components: true,
            modes: false,
        };
        let mut refined_level0 = 0;
        for (n, d, offset, request) in [
            (2000, 1200, 5.0, Request::default()),
            (2000, 1200, 50.0, Request::default()),
            (3000, 2000, 5.0, Request::default()),
            (2000, 1200, 10.0, every_bin),
        ] {
            let y = tones_on_offset(n, offset);
            let what = format!("n {n} d {d} offset {offset} all bins {}", request.all_bins);
            let engine = HankelEngine::default();
            let resumed = engine
                .decompose_in_passes(&y, d, &opts, &request, PassSettings::default())
                .unwrap()
                .0;
            let again = engine
                .decompose_in_passes(
                    &y,
                    d,
                    &opts,
                    &request,
                    PassSettings {
                        reuse: false,
                        ..PassSettings::default()
                    },
                )
                .unwrap()
                .0;
            assert_eq!(resumed.levels.len(), again.levels.len(), "{what}");
            let mut forced = 0;
            for (a, b) in resumed
                .levels
                .iter()
                .flatten()
                .zip(again.levels.iter().flatten())
            {
                assert_eq!(
                    (a.level, a.index, a.rank, a.fit),
                    (b.level, b.index, b.rank, b.fit),
                    "{what}"
                );
                assert_eq!(
                    a.eigenvalues, b.eigenvalues,
                    "{what}: level {} bin {}",
                    a.level, a.index
                );
                assert_eq!(a.slow, b.slow, "{what}");
                assert_eq!(a.slow_amplitudes, b.slow_amplitudes, "{what}");
                forced += usize::from(matches!(
                    a.fit,
                    Fit::Refined | Fit::DeflatedRefined | Fit::ExplicitData
                ));
                refined_level0 += usize::from(a.level == 0 && a.fit == Fit::Refined);
            }
            assert!(forced > 0, "{what}: no later pass");
            assert_eq!(resumed.residuals, again.residuals, "{what}");
            assert_eq!(resumed.components, again.components, "{what}");
        }
        assert!(
            refined_level0 >= 2,
            "level 0 was refined in {refined_level0} cases"
        );
    }

    /// Runs `y` with the next levels' first bins fitted beside every `Ã`
    /// (rank threshold 1), once with speculations cancelled on slow modes
    /// and once left to the level loop's check alone, and without them;
    /// asserts the three results are the same bit for bit and returns what
    /// the two speculating runs did.
    fn same_with_and_without_fits_beside(
        engine: HankelEngine,
        (y, d): (&[f64], usize),
        opts: &MrdmdOptions,
        request: &Request,
        what: &str,
    ) -> (PassStats, PassStats) {
        let run = |speculate_min_rank: usize, cancel_on_slow: bool| {
            let settings = PassSettings {
                speculate_min_rank,
                cancel_on_slow,
                ..PassSettings::default()
            };
            engine
                .decompose_in_passes(y, d, opts, request, settings)
                .unwrap()
        };
        let (after, none) = run(usize::MAX, true);
        assert_eq!(
            none.speculative_kept + none.speculative_discarded + none.speculations_cancelled,
            0
        );
        let mut stats = Vec::new();
        for cancel_on_slow in [true, false] {
            let (beside, s) = run(1, cancel_on_slow);
            let what = format!("{what} (cancel on slow modes: {cancel_on_slow})");
            assert_eq!(beside.levels.len(), after.levels.len(), "{what}");
            for (a, b) in beside
                .levels
                .iter()
                .flatten()
                .zip(after.levels.iter().flatten())
            {
                let at = format!("{what}: level {} bin {}", a.level, a.index);
                assert_eq!(
                    (a.level, a.index, a.rank, a.fit),
                    (b.level, b.index, b.rank, b.fit),
                    "{at}"
                );
                assert_eq!(a.eigenvalues, b.eigenvalues, "{at}");
                assert_eq!(a.slow, b.slow, "{at}");
                assert_eq!(a.slow_amplitudes, b.slow_amplitudes, "{at}");
                assert_eq!(a.slow_modes, b.slow_modes, "{at}");
            }
            assert_eq!(beside.residuals, after.residuals, "{what}");
            assert_eq!(beside.components, after.components, "{what}");
            stats.push(s);
        }
        (stats[0], stats[1])
    }

    /// Fitting the next levels' first bins beside a bin's `Ã`
    /// eigen-decomposition ([`Speculation`], here from rank 1 on) gives, bit
    /// for bit, what fitting them afterwards gives: kept where the levels
    /// before subtract nothing (two tones and noise), cancelled or discarded
    /// where one has slow modes (the same on an offset), for `r_0` and for
    /// every bin with components, projected and exact modes. Fails when the
    /// level loop keeps a fit although a level before it subtracted slow
    /// modes.
    #[test]
    fn fits_beside_the_eigen_decomposition_change_nothing() {
        let every_bin = Request {
            snapshots: vec![0, 500, 799],
            all_bins: true,
            components: true,
            modes: true,
        };
        let (mut kept, mut discarded) = (0, 0);
        for (offset, modes, request) in [
            (0.0, ModeKind::Projected, Request::default()),
            (0.0, ModeKind::Exact, every_bin.clone()),
            (5.0, ModeKind::Projected, Request::default()),
            (5.0, ModeKind::Exact, every_bin),
        ] {
            let opts = MrdmdOptions {
                dmd: crate::DmdOptions {
                    rank: Rank::OptimalHardThreshold,
                    modes,
                },
                max_level: 6,
                max_cycles: 1.0,
            };
            let y = tones_on_offset(2000, offset);
            let what = format!("offset {offset} {modes:?} all bins {}", request.all_bins);
            let (stats, checked) = same_with_and_without_fits_beside(
                HankelEngine::default(),
                (&y, 1200),
                &opts,
                &request,
                &what,
            );
            kept += stats.speculative_kept;
            discarded += checked.speculative_discarded;
            if offset == 0.0 {
                assert!(stats.speculative_kept > 0, "{what}: {stats:?}");
            } else {
                // level 0 has the offset's slow mode
                assert!(stats.speculations_cancelled > 0, "{what}: {stats:?}");
                assert!(checked.speculative_discarded > 0, "{what}: {checked:?}");
            }
        }
        assert!(
            kept >= 2 && discarded >= 2,
            "kept {kept}, discarded {discarded}"
        );
    }

    /// The same on random signals: three damped or growing tones, noise of
    /// 10⁻² … 10⁻⁵, a random offset or trend, every rank rule, projected
    /// and exact modes, the exact and the fast engine (level 0 above
    /// `FAST_MIN_COLUMNS`), `max_cycles` 1 and 2.
    #[test]
    fn fits_beside_on_random_signals_change_nothing() {
        let mut next = rnd(2024);
        let (mut kept, mut discarded) = (0, 0);
        let rules = [
            Rank::OptimalHardThreshold,
            Rank::Fixed(12),
            Rank::Energy(0.999),
            Rank::Full,
        ];
        for case in 0..12 {
            let (n, d) = if case % 4 == 3 {
                (3000, 1000)
            } else {
                (1500, 900)
            };
            let noise = 10f64.powi(-2 - (case % 4) as i32);
            let (offset, trend) = match case % 3 {
                0 => (0.0, 0.0),
                1 => (10.0 * next(), 0.0),
                _ => (0.0, 4.0 * next()),
            };
            let tones: Vec<(f64, f64, f64)> = (0..3)
                .map(|_| (0.02 + 0.3 * (next() + 0.5), 1e-4 * next(), next() + 0.5))
                .collect();
            let y: Vec<f64> = (0..n)
                .map(|i| {
                    let t = i as f64;
                    let s: f64 = tones
                        .iter()
                        .map(|&(w, g, a)| a * (g * t).exp() * (w * t).cos())
                        .sum();
                    s + offset + trend * t / n as f64 + noise * next()
                })
                .collect();
            let opts = MrdmdOptions {
                dmd: crate::DmdOptions {
                    rank: rules[(case + 1 + case / 4) % rules.len()],
                    modes: if case % 2 == 0 {
                        ModeKind::Projected
                    } else {
                        ModeKind::Exact
                    },
                },
                max_level: 5,
                max_cycles: 1.0 + (case % 5 == 4) as u8 as f64,
            };
            let engine = HankelEngine::new(if case % 4 == 3 {
                HankelMode::Fast
            } else {
                HankelMode::Exact
            });
            let what = format!(
                "case {case}: n {n} noise {noise:e} offset {offset:.2} trend {trend:.2} {opts:?}"
            );
            let (stats, checked) = same_with_and_without_fits_beside(
                engine,
                (&y, d),
                &opts,
                &Request::default(),
                &what,
            );
            kept += stats.speculative_kept;
            discarded += checked.speculative_discarded;
        }
        assert!(
            kept >= 6 && discarded >= 2,
            "kept {kept}, discarded {discarded}"
        );
    }

    /// A fit of the chain beside level 0's `Ã` whose Gram fit has an
    /// eigenvalue of `Ã` at the slow-mode boundary hands that Gram fit over
    /// (`Chain::hand_over`): the level loop refits the bin from the deflated
    /// Gram on both cores, resuming from it instead of solving its Gram
    /// again, and the result is bit for bit the one without fits beside. The
    /// signals: a strong tone (amplitude 10³, which sets the Gram's error),
    /// a weak one, noise 10⁻¹ (so the Gram resolves the rank) and a tone a
    /// relative `η` = ±10⁻⁴ … ±10⁻⁶ from level 1's slow-mode boundary (fast
    /// at level 0, whose boundary is half as far), projected and exact
    /// modes. Fails when no case hands over (the test would check nothing)
    /// or when a resumed fit differs.
    #[test]
    fn a_chain_fit_at_the_slow_mode_boundary_is_resumed_by_the_level_loop() {
        let (n, d) = (3000, 2000);
        let edge1 = 2.0 * std::f64::consts::PI / ((n - d) as f64 / 2.0);
        let mut resumed = 0;
        for (eta, seed) in [
            (1e-4, 3),
            (-1e-4, 13),
            (1e-5, 5),
            (-1e-5, 7),
            (1e-6, 9),
            (-1e-6, 11),
        ] {
            for modes in [ModeKind::Projected, ModeKind::Exact] {
                let mut next = rnd(seed);
                let y: Vec<f64> = (0..n)
                    .map(|i| {
                        let t = i as f64;
                        1e3 * (0.0221 * t).cos()
                            + 0.4 * (0.0569 * t + 1.0).sin()
                            + 0.3 * (edge1 * (1.0 + eta) * t + 0.7).cos()
                            + 1e-1 * next()
                    })
                    .collect();
                let opts = MrdmdOptions {
                    dmd: crate::DmdOptions {
                        rank: Rank::OptimalHardThreshold,
                        modes,
                    },
                    max_level: 3,
                    max_cycles: 1.0,
                };
                let what = format!("eta {eta:e} seed {seed} {modes:?}");
                let (stats, _) = same_with_and_without_fits_beside(
                    HankelEngine::default(),
                    (&y, d),
                    &opts,
                    &Request::default(),
                    &what,
                );
                eprintln!("{what}: {stats:?}");
                resumed += stats.speculative_resumed;
            }
        }
        assert!(resumed > 0, "no chain fit was handed over");
    }
}
