//! The next levels' first bins, fitted beside a large `Ã`'s
//! eigen-decomposition (module docs, "Memory"; docs/engine.md, "Fitting the
//! next levels beside the eigen-decomposition"): [`Speculation`], the chain
//! of fits run on the other core, and [`Beside`], what a bin's fit runs
//! beside or under.
//!
//! What it may touch: nothing itself. The chain is a closure of the level
//! loop ([`passes`](super::passes)), started by the Gram fit
//! ([`gram_fit`](super::gram_fit)) beside the eigen-decomposition; the
//! level loop keeps a fit only when no level before it subtracts anything,
//! so a kept fit is the one a later fit would give. Its tests run the level
//! loop with and without the fits beside, so they sit in `passes.rs`. The
//! code was moved here unchanged from `mod.rs` (issue 26).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, OnceLock};

use super::fit::Solved;
use super::outputs::FittedBin;
use crate::error::Result;

/// Speculative fits keyed by `(level, bin)`, in level order.
pub(super) type SpeculativeFits = Vec<((usize, usize), Result<FittedBin>)>;

/// The next levels' first bins, fitted while this bin's `Ã` is decomposed
/// on one core: level `l+1`'s, then, while the fits subtract nothing,
/// `l+2`'s and so on (a chain that stops after the first fit with slow
/// modes). The fits assume the corrections as they are before this level;
/// the level loop keeps a fit only when no bin of any level before it
/// subtracts anything (no slow modes), i.e. when its data are exactly those
/// it assumed, so the result is the one a later fit would give. `cancel`
/// is set as soon as this bin's eigenvalues show slow modes: the chain then
/// stops at its next check and is discarded.
pub(super) struct Speculation<'a> {
    /// The chain of speculative fits (`fit_bin` with
    /// [`Beside::Speculative`]).
    pub(super) fit: &'a (dyn Fn(&Chain) -> SpeculativeFits + Sync),
    /// Its fits, once it has run.
    pub(super) result: OnceLock<SpeculativeFits>,
    /// The chain's flags (`cancel` set by the level beside it).
    pub(super) chain: Chain,
    pub(super) min_rank: usize,
    /// Whether `cancel` is set on slow modes (off only in a test that
    /// checks the level loop's own check).
    pub(super) cancel_on_slow: bool,
}

impl Speculation<'_> {
    pub(super) fn run(&self) {
        self.result.get_or_init(|| (self.fit)(&self.chain));
    }
}

/// What a bin's fit runs beside it or under.
#[derive(Clone, Copy)]
pub(super) enum Beside<'a> {
    /// Nothing.
    Nothing,
    /// The next levels' first bins, during a large `Ã`'s
    /// eigen-decomposition.
    Next(&'a Speculation<'a>),
    /// The fit is itself speculative: it stops early (a meaningless result
    /// the caller discards) once the chain is cancelled or the fit
    /// abandons itself.
    Speculative(&'a Chain),
}

/// The flags of a chain of speculative fits: its cancellation (set when
/// the level it runs beside shows slow modes: every fit is discarded) and
/// the abandonment of its last fit (set by a fit that would need a second
/// `L × L` eigen-decomposition or large explicit data beside the other
/// fit: the chain stops there, the fits before it stand, and the level loop
/// makes the abandoned one on both cores, resuming from its Gram fit where
/// the fit [hands it over](Chain::hand_over)).
pub(super) struct Chain {
    pub(super) cancel: AtomicBool,
    pub(super) abandoned: AtomicBool,
    /// The abandoned fit's bin and Gram fit, for the level loop to resume
    /// from (its data are those the level loop fits when the fits before
    /// it subtract nothing, so it is the Gram fit the level loop would
    /// compute).
    pub(super) resume: Mutex<Option<((usize, usize), Solved)>>,
}

impl Chain {
    pub(super) fn new() -> Chain {
        Chain {
            cancel: AtomicBool::new(false),
            abandoned: AtomicBool::new(false),
            resume: Mutex::new(None),
        }
    }

    /// Abandons the chain's current fit, bin `key`, leaving its Gram fit
    /// `solved` for the level loop.
    pub(super) fn hand_over(&self, key: (usize, usize), solved: Solved) {
        *self.resume.lock().unwrap_or_else(|e| e.into_inner()) = Some((key, solved));
        self.abandoned.store(true, Ordering::Relaxed);
    }
}

impl Beside<'_> {
    pub(super) fn cancelled(&self) -> bool {
        matches!(self, Beside::Speculative(chain)
            if chain.cancel.load(Ordering::Relaxed) || chain.abandoned.load(Ordering::Relaxed))
    }

    /// A speculative fit gives up (the level loop fits the bin itself);
    /// `false` (and nothing set) for any other fit.
    pub(super) fn abandon(&self) -> bool {
        match self {
            Beside::Speculative(chain) => {
                chain.abandoned.store(true, Ordering::Relaxed);
                true
            }
            _ => false,
        }
    }
}
