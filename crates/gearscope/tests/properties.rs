//! Property tests of the pipeline (issue 27): scaling the signal by `c`
//! scales the residual `r_0` by `c` and leaves the damage index, the
//! located angle and the events unchanged.
//!
//! The index is a prominence in robust noise units of the residual's
//! envelope `|H(r_0)|` (docs/detection.md): the Hilbert transform is linear
//! and the median, the MAD and every threshold are relative, so the index
//! is scale-invariant in exact arithmetic. Bounds (why: `crates/mrdmd/tests/
//! properties.rs`): `1e-12` for `c` a power of two (every operation scales
//! exactly) and `1e-6` for other `c` (the input's own rounding, amplified
//! by the `hankel` engine's Gram matrix), relative; the mrDMD-level scaling
//! property itself is tested there.

use gearscope::detection::mrdmd_index::{mrdmd_indicator, IndexOptions};
use gearscope::detection::GearContext;
use gearscope::pipeline::{detect, DetectOptions};
use mrdmd::{HankelEngine, Rank};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// A gear-like signal: mesh tone with two harmonics, an impulse response
/// once per revolution of `rev` samples at `at` samples, and noise.
fn gear(n: usize, rev: usize, at: usize, impulse: f64, noise: f64, seed: u64) -> Vec<f64> {
    let mut s = seed | 1;
    let w = 2.0 * std::f64::consts::PI * 16.0 / rev as f64;
    (0..n)
        .map(|i| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let u = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let t = i as f64;
            let k = ((i + rev - at % rev) % rev) as f64;
            (w * t).cos()
                + 0.4 * (2.0 * w * t + 0.3).cos()
                + impulse * (-k / 6.0).exp() * (0.9 * k).sin()
                + noise * u
        })
        .collect()
}

proptest! {
    #![proptest_config(Config {
        cases: 6,
        rng_seed: RngSeed::Fixed(27),
        failure_persistence: None,
        ..Config::default()
    })]

    #[test]
    fn scaling_leaves_the_damage_index_unchanged(
        at in 0usize..400,
        impulse in 0.0f64..1.5,
        noise in 0.01f64..0.2,
        seed in any::<u64>(),
        power in -20i32..20,
        other in prop_oneof![Just(1e-6), Just(3.7), Just(1e6), 1e-3f64..1e3],
    ) {
        let rev = 400;
        let y = gear(1600, rev, at, impulse, noise, seed);
        let options = DetectOptions {
            delay: Some(800),
            max_level: 3,
            rank: Rank::OptimalHardThreshold,
            ..DetectOptions::default()
        };
        let ctx = GearContext {
            angle_deg: None,
            samples_per_rev: Some(rev as f64),
            teeth: Some(16),
            dt: None,
        };
        let engine = HankelEngine::default();
        let base = detect(&y, &options, &engine).unwrap();
        let index = mrdmd_indicator(&base.amplitude, &ctx, &IndexOptions::default());
        for (c, tol) in [(2f64.powi(power), 1e-12), (other, 1e-6)] {
            let ys: Vec<f64> = y.iter().map(|v| v * c).collect();
            let scaled = detect(&ys, &options, &engine).unwrap();
            // r_0 scales by c
            let num: f64 = scaled.residual.iter().zip(&base.residual)
                .map(|(a, b)| (a - c * b).powi(2)).sum::<f64>().sqrt();
            let den: f64 = base.residual.iter().map(|b| (c * b).powi(2)).sum::<f64>().sqrt();
            prop_assert!(num <= tol * den, "c = {:e}: r_0 relative L2 {:e}", c, num / den);
            // the index does not move
            let si = mrdmd_indicator(&scaled.amplitude, &ctx, &IndexOptions::default());
            match (&index, &si) {
                (Ok(a), Ok(b)) => {
                    let (x, z) = (a.indicator.damage_index, b.indicator.damage_index);
                    prop_assert!((x - z).abs() <= tol * x.abs().max(1.0),
                        "c = {:e}: damage index {} vs {}", c, x, z);
                    if tol == 1e-12 {
                        prop_assert_eq!(a.indicator.events.len(), b.indicator.events.len());
                        prop_assert_eq!(a.indicator.location_deg.is_some(), b.indicator.location_deg.is_some());
                    }
                }
                (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
                (a, b) => prop_assert!(false, "c = {:e}: {:?} vs {:?}", c, a.is_ok(), b.is_ok()),
            }
        }
    }
}

/// The index check can fail: the index of a signal with a strong impulse is
/// not that of one without (so "unchanged" above is not vacuous).
#[test]
fn the_index_distinguishes_signals() {
    let options = DetectOptions {
        delay: Some(800),
        max_level: 3,
        ..DetectOptions::default()
    };
    let ctx = GearContext {
        angle_deg: None,
        samples_per_rev: Some(400.0),
        teeth: Some(16),
        dt: None,
    };
    let engine = HankelEngine::default();
    let index = |impulse: f64| {
        let d = detect(&gear(1600, 400, 100, impulse, 0.05, 9), &options, &engine).unwrap();
        mrdmd_indicator(&d.amplitude, &ctx, &IndexOptions::default())
            .unwrap()
            .indicator
            .damage_index
    };
    let (strong, none) = (index(1.5), index(0.0));
    assert!(strong > 2.0 * none, "{strong} vs {none}");
}
