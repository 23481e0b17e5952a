//! Property tests of the numerics (issue 27), with `proptest` on small
//! random signals: a sum of 1–4 random damped or growing tones, an offset and
//! a trend, plus Gaussian noise of 10⁻³ to 10⁻¹ of the signal (a noise floor,
//! as in `engines.rs`, so that the retained singular values sit far above
//! the rounding level and the answers are reproducible).
//!
//! - **Reconstruction plus residual equals the data**: for both engines, the
//!   per-level components `p_i^l` and the residual `r_i` of every requested
//!   snapshot add up to the snapshot `x_i` within `1e-10 (‖x_i‖ + Σ‖p_i^l‖)`
//!   (the residual is `x_i − Σ p_i^l`; the bound is the rounding of that sum).
//! - **Scaling**: the mrDMD is linear in the amplitude in exact arithmetic
//!   (singular values and amplitudes scale by `c`; singular vectors,
//!   eigenvalues, the optimal-hard-threshold and energy rank rules do not
//!   change), so `r_0(c y) = c r_0(y)`. For `c` a power of two every
//!   floating-point operation scales exactly (no underflow or overflow at
//!   these sizes), and the bound is `1e-12`; for other `c` the input itself
//!   is rounded (a relative perturbation of `ε`), which moves `r_0` by about
//!   `ε (σ₁/σ_r)²` through the `hankel` engine's Gram matrix, and the bound
//!   is the engine comparison's `1e-6` (`engines.rs`).
//! - **Dense against hankel** on random signals, shapes and rank rules: the
//!   same bins with the same ranks, and `r_0` within the documented `1e-6`
//!   relative L2 (docs/verification.md), wherever the problem has an answer:
//!   where a `1e-15` relative perturbation of the input moves the dense
//!   engine's own `r_0` by less than `1e-8`. The first case proptest found
//!   outside that (a fixed rank of 3 on two tones, an offset and a trend, 65
//!   snapshots: the dense engine's `r_0` moves by 1.4 under the perturbation)
//!   is kept as [`found_case_without_a_reproducible_answer`].
//!
//! Every property runs a fixed number of cases from a fixed seed (no
//! failure-persistence files), so the suite is reproducible.

use mrdmd::{DenseEngine, HankelEngine, ModeKind, MrdmdOptions, Rank, Request, TimeDelayMrdmd};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

mod common;
use common::Rng;

/// One random tone: amplitude, angular frequency (rad/sample), growth
/// rate per sample, phase.
#[derive(Debug, Clone)]
struct Tone(f64, f64, f64, f64);

#[derive(Debug, Clone)]
struct Case {
    tones: Vec<Tone>,
    offset: f64,
    trend: f64,
    noise: f64,
    seed: u64,
    n: usize,
    delay_fraction: f64,
}

impl Case {
    fn signal(&self) -> Vec<f64> {
        let mut rng = Rng(self.seed);
        let raw: Vec<f64> = (0..self.n)
            .map(|i| {
                let t = i as f64;
                let tones: f64 = self
                    .tones
                    .iter()
                    .map(|Tone(a, w, g, p)| a * (g * t).exp() * (w * t + p).cos())
                    .sum();
                tones + self.offset + self.trend * t / self.n as f64
            })
            .collect();
        let rms = (raw.iter().map(|v| v * v).sum::<f64>() / raw.len() as f64).sqrt();
        raw.iter()
            .map(|v| v + self.noise * rms * rng.normal())
            .collect()
    }
    fn delay(&self) -> usize {
        ((self.n as f64 * self.delay_fraction) as usize).clamp(1, self.n - 3)
    }
}

fn tone() -> impl Strategy<Value = Tone> {
    (0.1f64..2.0, 0.001f64..1.5, -4e-4f64..2e-4, 0.0f64..6.3)
        .prop_map(|(a, w, g, p)| Tone(a, w, g, p))
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop::collection::vec(tone(), 1..5),
        -3.0f64..3.0,
        -2.0f64..2.0,
        prop_oneof![Just(1e-3), Just(1e-2), 1e-3f64..1e-1],
        any::<u64>(),
        200usize..600,
        0.3f64..0.8,
    )
        .prop_map(
            |(tones, offset, trend, noise, seed, n, delay_fraction)| Case {
                tones,
                offset,
                trend,
                noise,
                seed,
                n,
                delay_fraction,
            },
        )
}

fn rank() -> impl Strategy<Value = Rank> {
    prop_oneof![
        Just(Rank::OptimalHardThreshold),
        (0.9f64..0.999).prop_map(Rank::Energy),
        (1usize..12).prop_map(Rank::Fixed),
    ]
}

fn options(rank: Rank, modes: ModeKind, max_level: usize) -> MrdmdOptions {
    MrdmdOptions {
        dmd: mrdmd::DmdOptions { rank, modes },
        max_level,
        max_cycles: 1.0,
    }
}

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(27),
        failure_persistence: None,
        ..Config::default()
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    norm(&d) / norm(b).max(f64::MIN_POSITIVE)
}

fn engines() -> [(&'static str, Box<dyn TimeDelayMrdmd>); 2] {
    [
        ("dense", Box::new(DenseEngine)),
        ("hankel", Box::new(HankelEngine::default())),
    ]
}

proptest! {
    #![proptest_config(config(24))]

    #[test]
    fn components_plus_residual_equal_the_snapshot(
        c in case(),
        rank in rank(),
        exact in any::<bool>(),
        max_level in 0usize..5,
    ) {
        let y = c.signal();
        let d = c.delay();
        let cols = c.n - d;
        let modes = if exact { ModeKind::Exact } else { ModeKind::Projected };
        let request = Request {
            snapshots: vec![0, cols / 2, cols - 1],
            all_bins: false,
            components: true,
            modes: false,
        };
        for (name, engine) in engines() {
            let dec = engine.decompose(&y, d, &options(rank, modes, max_level), &request).unwrap();
            prop_assert_eq!(dec.components.len(), 3);
            for (i, parts) in &dec.components {
                let r = dec.residual(*i).unwrap();
                let x = &y[*i..*i + d + 1];
                prop_assert_eq!(parts.len(), dec.max_level + 1);
                let mut sum = r.to_vec();
                let mut scale = norm(x);
                for p in parts {
                    prop_assert_eq!(p.len(), d + 1);
                    scale += norm(p);
                    for (s, v) in sum.iter_mut().zip(p) {
                        *s += v;
                    }
                }
                let diff: Vec<f64> = sum.iter().zip(x).map(|(a, b)| a - b).collect();
                prop_assert!(
                    norm(&diff) <= 1e-10 * scale,
                    "{} snapshot {}: |Σp + r − x| = {:e} of {:e}", name, i, norm(&diff), scale
                );
            }
        }
    }

    #[test]
    fn scaling_the_signal_scales_r0(
        c in case(),
        rank in rank(),
        max_level in 0usize..5,
        power in -30i32..30,
        other in prop_oneof![Just(1e-6), Just(3.7), Just(1e6), 1e-3f64..1e3],
    ) {
        let y = c.signal();
        let d = c.delay();
        let opts = options(rank, ModeKind::Projected, max_level);
        for (name, engine) in engines() {
            let base = engine.decompose(&y, d, &opts, &Request::default()).unwrap();
            let r = base.residual(0).unwrap();
            prop_assume!(norm(r) > 1e-9 * norm(&y[..d + 1]));
            for (scale, tol) in [(2f64.powi(power), 1e-12), (other, 1e-6)] {
                let ys: Vec<f64> = y.iter().map(|v| v * scale).collect();
                let dec = engine.decompose(&ys, d, &opts, &Request::default()).unwrap();
                let expected: Vec<f64> = r.iter().map(|v| v * scale).collect();
                let e = rel_l2(dec.residual(0).unwrap(), &expected);
                prop_assert!(e <= tol, "{} c = {:e}: relative L2 {:e} > {:e}", name, scale, e, tol);
                // the same bins and ranks
                let ranks = |dec: &mrdmd::Decomposition| -> Vec<usize> {
                    dec.levels.iter().flatten().map(|b| b.rank).collect()
                };
                prop_assert_eq!(ranks(&dec), ranks(&base));
            }
        }
    }

    #[test]
    fn dense_and_hankel_agree_within_their_tolerance(
        c in case(),
        rank in rank(),
        exact in any::<bool>(),
        max_level in 0usize..6,
    ) {
        let y = c.signal();
        let d = c.delay();
        let modes = if exact { ModeKind::Exact } else { ModeKind::Projected };
        let opts = options(rank, modes, max_level);
        // compared where the problem has an answer: where a 1e-15 relative
        // perturbation moves the dense engine's own r_0 by less than 1e-8
        // (docs/verification.md, randomised checks)
        prop_assume!(dense_sensitivity(&y, d, &opts) < 1e-8);
        let dense = DenseEngine.decompose(&y, d, &opts, &Request::default()).unwrap();
        let hankel = HankelEngine::default().decompose(&y, d, &opts, &Request::default()).unwrap();
        prop_assert_eq!(dense.max_level, hankel.max_level);
        let shape = |dec: &mrdmd::Decomposition| -> Vec<(usize, usize, usize)> {
            dec.levels.iter().flatten().map(|b| (b.start, b.len, b.rank)).collect()
        };
        prop_assert_eq!(shape(&dense), shape(&hankel));
        let e = rel_l2(hankel.residual(0).unwrap(), dense.residual(0).unwrap());
        prop_assert!(e < 1e-6, "r_0 relative L2 difference {:e}", e);
    }
}

/// The properties can fail: a residual that is not `x − Σ p` (here, the
/// residual of another snapshot) breaks the first, and a wrong scale the
/// second.
#[test]
fn the_checks_detect_a_wrong_answer() {
    let c = Case {
        tones: vec![Tone(1.0, 0.2, 0.0, 0.0), Tone(0.5, 0.05, -1e-4, 1.0)],
        offset: 0.5,
        trend: 0.3,
        noise: 1e-2,
        seed: 1,
        n: 400,
        delay_fraction: 0.5,
    };
    let y = c.signal();
    let d = c.delay();
    let request = Request {
        snapshots: vec![0, 5],
        components: true,
        ..Request::default()
    };
    let opts = options(Rank::OptimalHardThreshold, ModeKind::Projected, 3);
    let dec = DenseEngine.decompose(&y, d, &opts, &request).unwrap();
    let x0 = &y[..d + 1];
    let sum = |r: &[f64]| -> Vec<f64> {
        let mut s = r.to_vec();
        for p in &dec.components[0].1 {
            for (a, b) in s.iter_mut().zip(p) {
                *a += b;
            }
        }
        s
    };
    assert!(rel_l2(&sum(dec.residual(0).unwrap()), x0) < 1e-12);
    assert!(rel_l2(&sum(dec.residual(5).unwrap()), x0) > 1e-6);
    let r = dec.residual(0).unwrap();
    let twice: Vec<f64> = y.iter().map(|v| 2.0 * v).collect();
    let dec2 = DenseEngine
        .decompose(&twice, d, &opts, &Request::default())
        .unwrap();
    let r2 = dec2.residual(0).unwrap();
    assert!(rel_l2(r2, &r.iter().map(|v| 2.0 * v).collect::<Vec<_>>()) <= 1e-12);
    assert!(rel_l2(r2, r) > 0.5);
}

/// The dense engine's own `r_0` moves by this much (relative L2) when the
/// input is perturbed by `1e-15` of itself: where it is large the problem
/// has no reproducible answer and two engines cannot agree better.
fn dense_sensitivity(y: &[f64], d: usize, opts: &MrdmdOptions) -> f64 {
    let a = DenseEngine
        .decompose(y, d, opts, &Request::default())
        .unwrap();
    let mut rng = Rng(99);
    let yp: Vec<f64> = y.iter().map(|v| v * (1.0 + 1e-15 * rng.normal())).collect();
    let b = DenseEngine
        .decompose(&yp, d, opts, &Request::default())
        .unwrap();
    rel_l2(b.residual(0).unwrap(), a.residual(0).unwrap())
}

/// The first case the dense-against-hankel property found (proptest's
/// shrunk input, before the sensitivity filter): two tones on an offset and
/// a trend, 65 snapshots, fixed rank 3, `max_level` 5.
#[test]
fn found_case_without_a_reproducible_answer() {
    let c = Case {
        tones: vec![
            Tone(0.1, 0.9699847492660777, 0.0, 0.0),
            Tone(1.7877604924031327, 0.6170543858363257, 0.0, 0.0),
        ],
        offset: -2.5361840154340025,
        trend: -1.5061428458493722,
        noise: 0.01,
        seed: 0,
        n: 240,
        delay_fraction: 0.7326907939831256,
    };
    let y = c.signal();
    let d = c.delay();
    let opts = options(Rank::Fixed(3), ModeKind::Projected, 5);
    let dense = DenseEngine
        .decompose(&y, d, &opts, &Request::default())
        .unwrap();
    let hankel = HankelEngine::default()
        .decompose(&y, d, &opts, &Request::default())
        .unwrap();
    // the engines agree on every bin, rank and slow-mode count, but r_0
    // differs by O(1): the dense engine's own r_0 moves by O(1) under a
    // 1e-15 perturbation, so there is no answer to agree on
    let bins = |dec: &mrdmd::Decomposition| -> Vec<(usize, usize, usize, usize)> {
        dec.levels
            .iter()
            .flatten()
            .map(|b| (b.level, b.start, b.rank, b.slow.len()))
            .collect()
    };
    assert_eq!(bins(&dense), bins(&hankel));
    let e = rel_l2(hankel.residual(0).unwrap(), dense.residual(0).unwrap());
    let s = dense_sensitivity(&y, d, &opts);
    assert!(
        e > 0.1 && s > 0.1,
        "difference {e:e}, dense sensitivity {s:e}"
    );
}

/// A `max_level` of 2⁶³ or more was compared with PyDMD's cap as a negative
/// `i64` and went unclamped; the memory estimate then collected 2⁶⁴ level
/// widths (a capacity-overflow panic), found by the calibration-JSON fuzz
/// target through a calibration file's `max_level`.
#[test]
fn a_huge_max_level_is_clamped() {
    let cap = mrdmd::mrdmd::level_cap(100) as usize;
    for requested in [usize::MAX, 1 << 63, (1 << 63) + 5, cap + 1] {
        assert_eq!(
            mrdmd::mrdmd::effective_max_level(100, requested).unwrap(),
            (cap, Some(requested))
        );
    }
    assert_eq!(
        mrdmd::mrdmd::effective_max_level(100, cap).unwrap(),
        (cap, None)
    );
    let est = mrdmd::estimate_peak_memory(
        300,
        200,
        usize::MAX,
        &Rank::OptimalHardThreshold,
        ModeKind::Projected,
        mrdmd::EngineKind::Dense,
    );
    assert!(est.is_ok(), "{est:?}");
}
