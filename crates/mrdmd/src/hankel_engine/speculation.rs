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
use std::sync::OnceLock;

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
    pub(super) fit: &'a (dyn Fn(&AtomicBool) -> SpeculativeFits + Sync),
    /// Its fits, once it has run.
    pub(super) result: OnceLock<SpeculativeFits>,
    pub(super) cancel: AtomicBool,
    pub(super) min_rank: usize,
    /// Whether `cancel` is set on slow modes (off only in a test that
    /// checks the level loop's own check).
    pub(super) cancel_on_slow: bool,
}

impl Speculation<'_> {
    pub(super) fn run(&self) {
        self.result.get_or_init(|| (self.fit)(&self.cancel));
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
    /// the caller discards) once the flag is set.
    Speculative(&'a AtomicBool),
}

impl Beside<'_> {
    pub(super) fn cancelled(&self) -> bool {
        matches!(self, Beside::Speculative(flag) if flag.load(Ordering::Relaxed))
    }
}
