//! The peak-memory estimate of `mrdmd::memory` (issue 22; DESIGN.md §6) for
//! one configuration, at the rank rule's bounds and, when given, at the
//! ranks a run actually kept (to check the formula against a measured peak;
//! `docs/engine.md`, Memory).
//!
//! ```text
//! cargo run --release -p mrdmd --example memory_estimate -- \
//!     N DELAY MAX_LEVEL RANK(0|F|K|-1) MODES(projected|exact) ENGINE(dense|hankel) [r_0,r_1,...]
//! ```

use mrdmd::memory::{estimate_peak_memory, estimate_peak_memory_at_ranks, EngineKind};
use mrdmd::{HankelMode, ModeKind, Rank};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 6 {
        eprintln!("usage: memory_estimate N DELAY MAX_LEVEL RANK MODES ENGINE [r_0,r_1,...]");
        std::process::exit(2);
    }
    let num = |s: &str| -> usize {
        s.parse().unwrap_or_else(|_| {
            eprintln!("not a number: {s}");
            std::process::exit(2)
        })
    };
    let (n, d, l) = (num(&a[0]), num(&a[1]), num(&a[2]));
    let rank = Rank::parse(&a[3]).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let modes = if a[4] == "exact" {
        ModeKind::Exact
    } else {
        ModeKind::Projected
    };
    let engine = match a[5].as_str() {
        "dense" => EngineKind::Dense,
        "hankel-fast" => EngineKind::Hankel(HankelMode::Fast),
        _ => EngineKind::Hankel(HankelMode::Exact),
    };
    match estimate_peak_memory(n, d, l, &rank, modes, engine) {
        Ok(e) => println!(
            "bound: {:.1} MB, with refits {:.1} MB {e:?}",
            e.bytes / 1e6,
            e.with_refits / 1e6
        ),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1)
        }
    }
    if let Some(list) = a.get(6) {
        let ranks: Vec<usize> = list.split(',').map(num).collect();
        let at = |level: usize, _p: usize| ranks.get(level).copied().unwrap_or(0);
        match estimate_peak_memory_at_ranks(n, d, l, modes, engine, &at) {
            Ok(e) => println!(
                "at the given ranks: {:.1} MB, with refits {:.1} MB {e:?}",
                e.bytes / 1e6,
                e.with_refits / 1e6
            ),
            Err(e) => eprintln!("{e}"),
        }
    }
}
