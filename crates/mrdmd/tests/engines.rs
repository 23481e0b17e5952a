//! The Hankel engine against the dense reference engine (issue #5).
//!
//! Every comparison runs both engines on the same seeded input and demands:
//! the same effective `max_level`, the same fitted bins, per bin the same
//! rank and the same number of slow modes, slow eigenvalues within 1e-6, and
//! `r_i` (and `p_i^l`, slow modes `b φ`) within a relative L2 difference of
//! 1e-6 (the bound). The expected difference is the Gram matrix's
//! rounding `ε (σ_1/σ_r)²` (module docs of `hankel_engine`); the signals all
//! have a noise floor, so their retained singular values sit far above
//! `√ε σ_1`.

use mrdmd::hankel_engine::sides::{choose_side, Side};
use mrdmd::{
    c64, DenseEngine, Fit, HankelEngine, ModeKind, MrdmdOptions, Rank, Request, TimeDelayMrdmd,
};

mod common;
use common::Rng;

fn damped_sinusoids(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    (0..n)
        .map(|i| {
            let t = i as f64;
            (-t / 4000.0).exp() * (0.031 * t).cos()
                + 0.6 * (-t / 9000.0).exp() * (0.0047 * t + 0.4).sin()
                + 0.3 * (0.2 * t).cos()
                + 0.05 * rng.normal()
        })
        .collect()
}

fn chirp(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    (0..n)
        .map(|i| {
            let t = i as f64;
            (0.01 * t + 2.0e-5 * t * t).sin() + 0.2 + 0.1 * rng.normal()
        })
        .collect()
}

/// Mesh tone of period 837.76 samples with 3 harmonics, an impulse response
/// once per 13404 samples (first at sample 700), noise.
fn gear_like(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    let w = 2.0 * std::f64::consts::PI / 837.76;
    (0..n)
        .map(|i| {
            let t = i as f64;
            let mut v = 0.0;
            for (h, a) in [(1.0, 1.0), (2.0, 0.5), (3.0, 0.25)] {
                v += a * (h * w * t + 0.3 * h).cos();
            }
            let k = (i + 13404 - 700) % 13404;
            let tau = k as f64;
            v += 2.0 * (-tau / 40.0).exp() * (0.9 * tau).sin();
            v + 0.05 * rng.normal()
        })
        .collect()
}

fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den.max(f64::MIN_POSITIVE)).sqrt()
}

fn sorted(mut v: Vec<c64>) -> Vec<c64> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

fn options(rank: Rank, modes: ModeKind, max_level: usize) -> MrdmdOptions {
    MrdmdOptions {
        dmd: mrdmd::DmdOptions { rank, modes },
        max_level,
        max_cycles: 1.0,
    }
}

/// Runs both engines and compares everything the request asks for.
fn compare(signal: &[f64], delay: usize, opts: &MrdmdOptions, request: &Request, what: &str) {
    let dense = DenseEngine.decompose(signal, delay, opts, request).unwrap();
    let fast = HankelEngine::default()
        .decompose(signal, delay, opts, request)
        .unwrap();
    assert_eq!(dense.max_level, fast.max_level, "{what}");
    assert_eq!(dense.clamped_from, fast.clamped_from, "{what}");
    assert_eq!(dense.n_snapshots, fast.n_snapshots, "{what}");
    assert_eq!(dense.levels.len(), fast.levels.len(), "{what}");
    for (l, (db, fb)) in dense.levels.iter().zip(&fast.levels).enumerate() {
        assert_eq!(db.len(), fb.len(), "{what}: level {l} bin count");
        for (d, f) in db.iter().zip(fb) {
            let w = format!("{what}: level {l} bin {}", d.index);
            assert_eq!((d.start, d.len), (f.start, f.len), "{w}");
            assert_eq!(d.rank, f.rank, "{w}: rank");
            assert_eq!(d.slow.len(), f.slow.len(), "{w}: slow-mode count");
            // level 0's Gram gives σ_r with a relative error ≈ ε (σ₁/σ_r)²;
            // deeper Grams are differences, whose error is relative to the
            // whole window's energy, not the bin's σ₁
            assert!(f.sigma_ratio > 0.0 && f.sigma_ratio <= 1.0, "{w}");
            let tol = 1e-9 + 10.0 * f64::EPSILON / (d.sigma_ratio * d.sigma_ratio);
            assert!(
                l > 0 || ((d.sigma_ratio - f.sigma_ratio) / d.sigma_ratio).abs() <= tol,
                "{w}: σ_r/σ₁ {} vs {}",
                d.sigma_ratio,
                f.sigma_ratio
            );
            let (de, fe) = (sorted(d.slow_eigenvalues()), sorted(f.slow_eigenvalues()));
            for (a, b) in de.iter().zip(&fe) {
                assert!((a - b).norm() < 1e-6, "{w}: slow eigenvalue {a} vs {b}");
            }
            if let (Some(dm), Some(fm)) = (&d.slow_modes, &f.slow_modes) {
                // modes up to a phase: compare b_k φ_k of matching eigenvalues
                let fe = f.slow_eigenvalues();
                for (kd, &ld) in d.slow_eigenvalues().iter().enumerate() {
                    let kf = (0..fe.len())
                        .min_by(|&a, &b| (fe[a] - ld).norm().total_cmp(&(fe[b] - ld).norm()))
                        .unwrap();
                    let (ad, af) = (d.slow_amplitudes[kd], f.slow_amplitudes[kf]);
                    let mut num = 0.0;
                    let mut den = 0.0;
                    for i in 0..dm.nrows() {
                        let x = dm[(i, kd)] * ad;
                        let y = fm[(i, kf)] * af;
                        num += (x - y).norm_sqr();
                        den += x.norm_sqr();
                    }
                    let e = (num / den.max(f64::MIN_POSITIVE)).sqrt();
                    assert!(e < 1e-6, "{w}: slow mode {kd} (b φ) differs by {e:.2e}");
                }
            }
        }
    }
    let mut worst = 0.0f64;
    for &i in &request.snapshots {
        let (a, b) = (fast.residual(i).unwrap(), dense.residual(i).unwrap());
        let e = rel_l2(a, b);
        worst = worst.max(e);
        assert!(e < 1e-6, "{what}: r_{i} relative L2 difference {e:.3e}");
    }
    if request.components {
        assert_eq!(fast.components.len(), dense.components.len());
        for ((i, fc), (_, dc)) in fast.components.iter().zip(&dense.components) {
            assert_eq!(fc.len(), dc.len());
            let x_norm = signal[*i..*i + delay + 1]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt();
            for (l, (a, b)) in fc.iter().zip(dc).enumerate() {
                // relative to the component, or to 1e-3 of the snapshot when
                // the component is (nearly) zero
                let nb = b.iter().map(|v| v * v).sum::<f64>().sqrt();
                let e = a
                    .iter()
                    .zip(b)
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>()
                    .sqrt()
                    / nb.max(1e-3 * x_norm);
                assert!(e < 1e-6, "{what}: p_{i}^{l} relative difference {e:.3e}");
            }
        }
    }
    eprintln!("{what}: ok (worst r_i difference {worst:.2e})");
}

const RANKS: [Rank; 4] = [
    Rank::OptimalHardThreshold,
    Rank::Energy(0.99),
    Rank::Fixed(8),
    Rank::Full,
];

#[test]
fn r0_matches_dense_for_every_rank_rule_and_mode() {
    let signals: [(&str, Vec<f64>); 3] = [
        ("damped", damped_sinusoids(900, 1)),
        ("chirp", chirp(900, 2)),
        ("gear", gear_like(900, 3)),
    ];
    for (name, y) in &signals {
        for rank in RANKS {
            for modes in [ModeKind::Projected, ModeKind::Exact] {
                for max_level in [0, 3, 6] {
                    let opts = options(rank, modes, max_level);
                    let what = format!("{name} n=900 d=600 {rank:?} {modes:?} L={max_level}");
                    compare(y, 600, &opts, &Request::default(), &what);
                }
            }
        }
    }
}

/// Low-noise signals (noise 1e-4 and 1e-6 of a unit signal): the Gram's
/// rounding `ε (σ_1/σ_r)²` exceeds the 1e-6 bound here, so the bins whose
/// rank or slow modes the Gram cannot resolve must be refitted from their
/// explicit data. Compared wherever the comparison means something: where a
/// 1e-15 relative perturbation of the input moves the dense engine's own
/// `r_0` by less than 1e-7 (30 of the 36 cases; the others, e.g. a fixed
/// rank 40 at noise 1e-6 with 34 noise-level modes, move it by up to 1e-6).
/// Before the explicit path 15 of the 30 failed (slow eigenvalues off by up
/// to 1.6e-4, `r_0` by up to 5.7e-4).
#[test]
fn low_noise_signals_match_dense() {
    let ranks = [
        Rank::OptimalHardThreshold,
        Rank::Energy(0.99),
        Rank::Energy(0.999999),
        Rank::Fixed(8),
        Rank::Fixed(40),
        Rank::Full,
    ];
    let mut compared = 0;
    for kind in 0..3u64 {
        for noise in [1e-4, 1e-6] {
            let mut rng = Rng(7 + kind);
            let y: Vec<f64> = (0..900)
                .map(|i| {
                    let t = i as f64;
                    let base = match kind {
                        0 => (0.031 * t).cos() + 0.5 * (0.11 * t + 0.3).sin(),
                        1 => (0.031 * t).cos() * (-t / 3000.0).exp() + 0.2 + 0.001 * t,
                        _ => (0.01 * t + 2.0e-5 * t * t).sin(),
                    };
                    base + noise * rng.normal()
                })
                .collect();
            // three 1e-15 relative perturbations of the input
            let nudged: Vec<Vec<f64>> = (0..3)
                .map(|s| {
                    y.iter()
                        .enumerate()
                        .map(|(i, v)| {
                            let k = ((i * 7919 + s * 31) % 13) as f64 - 6.0;
                            v * (1.0 + 1e-15 * k / 6.0)
                        })
                        .collect()
                })
                .collect();
            for rank in ranks {
                let opts = options(rank, ModeKind::Projected, 4);
                let what = format!("low noise {noise:e} kind {kind} {rank:?} L=4");
                let a = DenseEngine
                    .decompose(&y, 600, &opts, &Request::default())
                    .unwrap();
                let sensitivity = nudged
                    .iter()
                    .map(|yn| {
                        let b = DenseEngine
                            .decompose(yn, 600, &opts, &Request::default())
                            .unwrap();
                        rel_l2(b.residual(0).unwrap(), a.residual(0).unwrap())
                    })
                    .fold(0.0, f64::max);
                if sensitivity > 1e-7 {
                    eprintln!("{what}: not compared (dense self-sensitivity {sensitivity:.1e})");
                    continue;
                }
                compare(&y, 600, &opts, &Request::default(), &what);
                compared += 1;
            }
        }
    }
    // 30 on the project machine (the count depends on rounding only near
    // the 1e-7 cut)
    assert!(compared >= 28, "only {compared} well-conditioned cases");
}

/// Signals on a DC offset, a trend or a slow drift (a real accelerometer's
/// bias, a warming sensor) put a large slow mode into level 0. The hankel
/// engine must still match the dense engine, and without refitting the
/// level-0 bin from its explicit data (`2 (d+1) L²` flops and an `L × L`
/// SVD: ten minutes at paper scale): from the level-0 Gram for moderate
/// offsets (which it did not do before the selective refits and the
/// calibrated `10⁻⁹` tolerance), at most refined in the Gram's subspace for
/// a large offset and a trend (explicit before that refit existed).
#[test]
fn offset_and_drift_signals_match_dense() {
    let n = 3000;
    let base = gear_like(n, 21);
    let opts = options(Rank::OptimalHardThreshold, ModeKind::Projected, 6);
    let gram_only: &[Fit] = &[Fit::Gram];
    let refined: &[Fit] = &[Fit::Gram, Fit::Refined];
    for (name, offset, trend, allowed) in [
        ("offset 0.5", 0.5, 0.0, gram_only),
        ("offset 5", 5.0, 0.0, gram_only),
        ("offset 50", 50.0, 0.0, refined),
        ("offset 2, trend 3", 2.0, 3.0, refined),
    ] {
        let y: Vec<f64> = base
            .iter()
            .enumerate()
            .map(|(i, v)| v + offset + trend * i as f64 / n as f64)
            .collect();
        let what = format!("gear n={n} d=2000 {name}");
        compare(&y, 2000, &opts, &Request::default(), &what);
        let h = HankelEngine::default()
            .decompose(&y, 2000, &opts, &Request::default())
            .unwrap();
        let level0 = &h.levels[0][0];
        assert!(!level0.slow.is_empty(), "{what}: no level-0 slow mode");
        assert!(
            allowed.contains(&level0.fit),
            "{what}: level 0 fitted as {:?}",
            level0.fit
        );
    }
}

#[test]
fn r0_matches_dense_at_the_small_benchmark_size() {
    // 3000 samples, d = 2000 (the benchmark's small size)
    for (name, y) in [
        ("gear", gear_like(3000, 11)),
        ("damped", damped_sinusoids(3000, 12)),
    ] {
        for rank in [Rank::OptimalHardThreshold, Rank::Energy(0.999)] {
            let opts = options(rank, ModeKind::Projected, 6);
            let what = format!("{name} n=3000 d=2000 {rank:?} L=6");
            compare(&y, 2000, &opts, &Request::default(), &what);
        }
    }
    let y = chirp(3000, 13);
    let opts = options(Rank::OptimalHardThreshold, ModeKind::Exact, 4);
    compare(
        &y,
        2000,
        &opts,
        &Request::default(),
        "chirp n=3000 d=2000 OHT exact L=4",
    );
}

#[test]
fn all_bins_components_and_modes_match_dense() {
    let request = Request {
        snapshots: vec![0, 17, 150, 299],
        all_bins: true,
        components: true,
        modes: true,
    };
    for (name, y) in [
        ("gear", gear_like(700, 21)),
        ("chirp", chirp(700, 22)),
        ("damped", damped_sinusoids(700, 23)),
    ] {
        for rank in RANKS {
            for modes in [ModeKind::Projected, ModeKind::Exact] {
                let opts = options(rank, modes, 4);
                let what = format!("{name} n=700 d=400 all bins {rank:?} {modes:?}");
                compare(&y, 400, &opts, &request, &what);
            }
        }
    }
}

#[test]
fn pruned_requests_match_dense() {
    // requested snapshots away from 0: the pruned bin sets must agree too
    let y = gear_like(1200, 31);
    let request = Request {
        snapshots: vec![333, 599],
        all_bins: false,
        components: true,
        modes: false,
    };
    for rank in [Rank::OptimalHardThreshold, Rank::Fixed(12)] {
        let opts = options(rank, ModeKind::Projected, 5);
        compare(&y, 600, &opts, &request, &format!("gear pruned {rank:?}"));
    }
}

#[test]
fn small_delay_clamped_level_and_errors_match_dense() {
    // delay smaller than the bin: rows < columns (min(rows, cols) = d+1)
    let y = damped_sinusoids(400, 41);
    let opts = options(Rank::OptimalHardThreshold, ModeKind::Projected, 9);
    compare(
        &y,
        20,
        &opts,
        &Request::default(),
        "small delay, clamped level",
    );
    let bad = [
        (vec![1.0; 10], 9usize),
        (vec![1.0, f64::NAN, 2.0, 3.0], 1),
        (Vec::new(), 0),
    ];
    for (sig, d) in bad {
        let a = DenseEngine
            .decompose(&sig, d, &MrdmdOptions::default(), &Request::default())
            .unwrap_err();
        let b = HankelEngine::default()
            .decompose(&sig, d, &MrdmdOptions::default(), &Request::default())
            .unwrap_err();
        assert_eq!(a.to_string(), b.to_string());
    }
    // a zero signal: no modes anywhere, r_0 = 0, no NaN
    let z = vec![0.0; 300];
    let out = HankelEngine::default()
        .decompose(&z, 200, &MrdmdOptions::default(), &Request::default())
        .unwrap();
    assert!(out.levels.iter().flatten().all(|b| b.rank == 0));
    assert!(out.residual(0).unwrap().iter().all(|v| *v == 0.0));
}

/// The fast mode against the exact mode on bins wide enough for its Krylov
/// path (level 0 has 2000 `X` columns > `FAST_MIN_COLUMNS`): a fixed rank
/// and the energy rule are exact rules there (only the Krylov tolerance
/// 1e-9 enters), the optimal hard threshold uses an estimated median.
#[test]
fn fast_mode_against_exact_mode() {
    use mrdmd::HankelMode;
    let exact = HankelEngine::new(HankelMode::Exact);
    let fast = HankelEngine::new(HankelMode::Fast);
    for (name, y) in [
        ("gear", gear_like(3000, 51)),
        ("damped", damped_sinusoids(3000, 52)),
        ("chirp", chirp(3000, 53)),
    ] {
        for rank in [
            Rank::Fixed(12),
            Rank::Energy(0.9),
            Rank::OptimalHardThreshold,
        ] {
            let opts = options(rank, ModeKind::Projected, 4);
            let a = exact
                .decompose(&y, 1000, &opts, &Request::default())
                .unwrap();
            let b = fast
                .decompose(&y, 1000, &opts, &Request::default())
                .unwrap();
            let ranks_a: Vec<usize> = a.levels.iter().map(|l| l[0].rank).collect();
            let ranks_b: Vec<usize> = b.levels.iter().map(|l| l[0].rank).collect();
            let slow_a: Vec<usize> = a.levels.iter().map(|l| l[0].slow.len()).collect();
            let slow_b: Vec<usize> = b.levels.iter().map(|l| l[0].slow.len()).collect();
            let e = rel_l2(b.residual(0).unwrap(), a.residual(0).unwrap());
            eprintln!(
                "fast vs exact {name} {rank:?}: ranks {ranks_a:?} vs {ranks_b:?}, slow {slow_a:?} vs {slow_b:?}, r_0 difference {e:.2e}"
            );
            assert_eq!(slow_a, slow_b, "{name} {rank:?}");
            match rank {
                Rank::OptimalHardThreshold => {
                    // an estimated median: the level-0 rank may move by up to
                    // 10 % (noise modes just above the threshold); r_0 stays close
                    let diff = (ranks_a[0] as f64 - ranks_b[0] as f64).abs();
                    assert!(
                        diff <= 0.1 * ranks_a[0] as f64,
                        "{name}: rank {ranks_a:?} vs {ranks_b:?}"
                    );
                    assert_eq!(ranks_a[1..], ranks_b[1..]);
                    assert!(e < 1e-2, "{name}: r_0 difference {e:.2e}");
                }
                _ => {
                    assert_eq!(ranks_a, ranks_b, "{name} {rank:?}");
                    assert!(e < 1e-6, "{name} {rank:?}: r_0 difference {e:.2e}");
                }
            }
        }
    }
}

/// Two tones on an offset and a trend with noise (`offsets_and_trends.py`'s
/// signals).
fn tones_on_offset(
    n: usize,
    (f1, f2): (f64, f64),
    (offset, trend): (f64, f64),
    noise: f64,
    seed: u64,
) -> Vec<f64> {
    let mut rng = Rng(seed);
    (0..n)
        .map(|i| {
            let t = i as f64;
            offset
                + trend * t / n as f64
                + (f1 * t).cos()
                + 0.4 * (f2 * t + 1.0).sin()
                + noise * rng.normal()
        })
        .collect()
}

/// Where the Gram's error may turn its subspace too far at the rank cut
/// (angle `δ/(σ_r² − λ_{r+1})` of 2·10⁻² to 5·10⁻² at level 0, above
/// `CUT_ANGLE_LIMIT`; a large offset or trend sets `δ`), the level-0 bin is
/// refitted in the span of more of the Gram's eigenvectors, not from its
/// explicit data (as it was until 2026-12-17), and still matches the
/// dense engine, with projected and with exact modes (`r_i` within
/// 1.1·10⁻⁸ on these signals).
#[test]
fn refits_in_a_wider_subspace_match_dense() {
    for (n, d, f, offset_trend, noise, seed, rank) in [
        (
            1954,
            1150,
            (0.0221, 0.0569),
            (50.0, 3.0),
            2.9e-3,
            1,
            Rank::OptimalHardThreshold,
        ),
        (
            1954,
            1150,
            (0.0221, 0.0569),
            (50.0, 3.0),
            2.9e-3,
            1,
            Rank::Fixed(20),
        ),
        (
            1430,
            476,
            (0.0499, 0.0450),
            (1.0, 0.0),
            2.3e-4,
            5,
            Rank::Fixed(20),
        ),
        (
            1923,
            1037,
            (0.0113, 0.1831),
            (5.0, 20.0),
            1.8e-3,
            2,
            Rank::Fixed(20),
        ),
        (
            1079,
            617,
            (0.1848, 0.1918),
            (5.0, 20.0),
            2.2e-3,
            4,
            Rank::Fixed(20),
        ),
    ] {
        let y = tones_on_offset(n, f, offset_trend, noise, seed);
        for modes in [ModeKind::Projected, ModeKind::Exact] {
            let opts = options(rank, modes, 4);
            let what = format!(
                "two tones n={n} d={d} offset and trend {offset_trend:?} noise {noise:.1e} seed {seed} {rank:?} {modes:?}"
            );
            compare(&y, d, &opts, &Request::default(), &what);
            let h = HankelEngine::default()
                .decompose(&y, d, &opts, &Request::default())
                .unwrap();
            assert_eq!(h.levels[0][0].fit, Fit::Refined, "{what}");
        }
    }
}

#[test]
fn rounding_limited_fits_are_flagged_by_both_engines() {
    // a noise-free tone has Hankel rank 2: a fixed rank 6 keeps four
    // singular values at the rounding level; with noise 1e-2 nothing is
    // near it
    let tone: Vec<f64> = (0..600).map(|t| (0.05 * t as f64).cos()).collect();
    let mut rng = Rng(5);
    let noisy: Vec<f64> = gear_like(600, 2)
        .iter()
        .map(|y| y + 1e-2 * rng.normal())
        .collect();
    let request = Request::default();
    for (name, signal, rank, flagged) in [
        ("tone, fixed rank 6", &tone, Rank::Fixed(6), true),
        ("tone, fixed rank 2", &tone, Rank::Fixed(2), false),
        (
            "noisy gear, optimal threshold",
            &noisy,
            Rank::OptimalHardThreshold,
            false,
        ),
    ] {
        let opts = options(rank, ModeKind::Projected, 3);
        let engines: [&dyn TimeDelayMrdmd; 2] = [&DenseEngine, &HankelEngine::default()];
        for engine in engines {
            let dec = engine.decompose(signal, 300, &opts, &request).unwrap();
            let found = dec.rounding_limited();
            assert_eq!(found.is_some(), flagged, "{name}, {}", engine.name());
            if let Some(b) = found {
                assert!(b.sigma_ratio < mrdmd::ROUNDING_LIMITED_RATIO);
                let min = dec.levels.iter().flatten().map(|b| b.sigma_ratio);
                assert_eq!(b.sigma_ratio, min.fold(f64::INFINITY, f64::min));
            }
        }
    }
}

/// Seeded random tones: `k` sinusoids of random frequency, phase, damping
/// and amplitude, a random offset, and noise of a random level.
fn random_tones(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    let k = 2 + (rng.uniform() * 5.0) as usize;
    let tones: Vec<(f64, f64, f64, f64)> = (0..k)
        .map(|_| {
            (
                0.5 + rng.uniform(),
                0.002 + 0.3 * rng.uniform(),
                6.0 * rng.uniform(),
                (rng.uniform() - 0.5) * 4.0 / n as f64,
            )
        })
        .collect();
    let offset = rng.uniform() - 0.5;
    let noise = 10f64.powf(-1.0 - 2.0 * rng.uniform());
    (0..n)
        .map(|i| {
            let t = i as f64;
            tones
                .iter()
                .map(|&(a, w, p, g)| a * (g * t).exp() * (w * t + p).cos())
                .sum::<f64>()
                + offset
                + noise * rng.normal()
        })
        .collect()
}

/// Bins with few rows (`d + 1`) against their columns are fitted from the
/// row side (the thin SVD of their explicit data, issue 22): against the
/// dense engine on random and gear-like signals, the three rank rules used
/// most and both mode kinds, in shapes where every fitted bin is on the row
/// side and where the deeper levels switch to the Gram. `compare` holds them
/// to the 1e-6; where every fit is a row fit (the dense engine's
/// algorithm on the same data) `r_0` must agree to 1e-9.
#[test]
fn row_side_bins_match_dense() {
    let ranks = [
        Rank::OptimalHardThreshold,
        Rank::Fixed(12),
        Rank::Energy(0.99),
    ];
    let mut signals: Vec<(String, Vec<f64>)> = vec![
        ("gear".into(), gear_like(4000, 51)),
        ("chirp".into(), chirp(4000, 52)),
    ];
    for seed in 0..3 {
        signals.push((format!("random {seed}"), random_tones(4000, 60 + seed)));
    }
    // (delay, max_level): 101 rows × 3900 columns, levels 0–3 (L ≥ 488) on
    // the row side, 4–5 from the Gram; 401 × 3600 with level 0 only
    // (L = 3600) on the row side, level 1 (L = 1800) too, 2–4 from the Gram
    let shapes = [(100usize, 3usize), (100, 5), (400, 4)];
    let mut row_fits = 0;
    for (name, y) in &signals {
        for &(delay, max_level) in &shapes {
            for rank in ranks {
                for modes in [ModeKind::Projected, ModeKind::Exact] {
                    let opts = options(rank, modes, max_level);
                    let what = format!("{name} n=4000 d={delay} {rank:?} {modes:?} L={max_level}");
                    compare(y, delay, &opts, &Request::default(), &what);
                    let h = HankelEngine::default()
                        .decompose(y, delay, &opts, &Request::default())
                        .unwrap();
                    let fits: Vec<Fit> = h.levels.iter().map(|b| b[0].fit).collect();
                    assert_eq!(fits[0], Fit::Rows, "{what}: {fits:?}");
                    // the row side exactly where the cost rule puts it
                    for (l, bins) in h.levels.iter().enumerate() {
                        let side = choose_side(delay + 1, bins[0].len, modes);
                        assert_eq!(
                            bins[0].fit == Fit::Rows,
                            side == Side::Rows,
                            "{what}: level {l}"
                        );
                    }
                    row_fits += fits.iter().filter(|&&f| f == Fit::Rows).count();
                    if fits.iter().all(|&f| f == Fit::Rows) {
                        let d = DenseEngine
                            .decompose(y, delay, &opts, &Request::default())
                            .unwrap();
                        let e = rel_l2(h.residual(0).unwrap(), d.residual(0).unwrap());
                        assert!(e < 1e-9, "{what}: r_0 differs by {e:.2e}");
                    }
                }
            }
        }
    }
    assert!(row_fits > 100, "{row_fits}");
    // the fast mode takes the row side too (before any Krylov iteration)
    let opts = options(Rank::Fixed(12), ModeKind::Projected, 3);
    let y = gear_like(4000, 54);
    let f = HankelEngine::new(mrdmd::HankelMode::Fast)
        .decompose(&y, 100, &opts, &Request::default())
        .unwrap();
    let d = DenseEngine
        .decompose(&y, 100, &opts, &Request::default())
        .unwrap();
    assert!(f.levels.iter().all(|b| b[0].fit == Fit::Rows));
    let e = rel_l2(f.residual(0).unwrap(), d.residual(0).unwrap());
    assert!(e < 1e-9, "fast mode: r_0 differs by {e:.2e}");
    // every bin, components and slow modes on a mixed shape
    let request = Request {
        snapshots: vec![0, 1234, 3899],
        all_bins: true,
        components: true,
        modes: true,
    };
    for modes in [ModeKind::Projected, ModeKind::Exact] {
        let opts = options(Rank::OptimalHardThreshold, modes, 5);
        let y = gear_like(4000, 53);
        compare(
            &y,
            100,
            &opts,
            &request,
            &format!("gear all bins {modes:?}"),
        );
    }
}

/// The dense engine's decomposition and how far a `10⁻¹⁵` relative
/// perturbation of the input moves its `r_0` (relative L2): cases above
/// `10⁻⁷` have no reproducible answer to compare against.
fn dense_and_its_sensitivity(
    y: &[f64],
    d: usize,
    opts: &MrdmdOptions,
) -> (mrdmd::Decomposition, f64) {
    let a = DenseEngine
        .decompose(y, d, opts, &Request::default())
        .unwrap();
    let nudged: Vec<f64> = y
        .iter()
        .enumerate()
        .map(|(i, v)| v * (1.0 + 1e-15 * (((i * 7919) % 13) as f64 - 6.0) / 6.0))
        .collect();
    let b = DenseEngine
        .decompose(&nudged, d, opts, &Request::default())
        .unwrap();
    let sensitivity = rel_l2(b.residual(0).unwrap(), a.residual(0).unwrap());
    (a, sensitivity)
}

/// Where the Gram's eigenvalues do not resolve the optimal hard threshold
/// (strong tones over a faint, wide noise floor: the median singular value
/// lies within the Gram's error `δ` of many others), the hankel engine
/// decides the rank from the deflated Gram (`refine.rs`) instead of the
/// explicit data, and still matches the dense engine (cases where the
/// dense engine itself moves by more than `10⁻⁷` under `10⁻¹⁵` relative
/// perturbations of the input are not compared, as in
/// `low_noise_signals_match_dense`).
#[test]
fn deflated_gram_fits_match_dense() {
    let mut deflated = 0;
    let mut compared = 0;
    for (n, d, noise, offset, seed) in [
        (3000, 2000, 1e-7, 0.0, 3),
        (3000, 2000, 1e-7, 0.0, 13),
        (3000, 2000, 1e-7, 1.0, 23),
    ] {
        let y = tones_on_offset(n, (0.0221, 0.0569), (offset, 0.0), noise, seed);
        for modes in [ModeKind::Projected, ModeKind::Exact] {
            let opts = options(Rank::OptimalHardThreshold, modes, 4);
            let what = format!("two tones n={n} d={d} noise {noise:.0e} offset {offset} {modes:?}");
            let (_, sensitivity) = dense_and_its_sensitivity(&y, d, &opts);
            if sensitivity > 1e-7 {
                eprintln!("{what}: not compared (dense self-sensitivity {sensitivity:.1e})");
                continue;
            }
            let h = HankelEngine::default()
                .decompose(&y, d, &opts, &Request::default())
                .unwrap();
            let fits: Vec<&str> = h.levels.iter().flatten().map(|b| b.fit.name()).collect();
            eprintln!("{what}: fits {fits:?}");
            deflated += fits.iter().filter(|f| **f == "deflated").count();
            compare(&y, d, &opts, &Request::default(), &what);
            compared += 1;
        }
    }
    // 2 of the 6 on the project machine: the others are too sensitive to
    // their own rounding to be compared at all
    assert!(compared >= 2, "only {compared} well-conditioned cases");
    assert!(
        deflated >= 4,
        "only {deflated} bins fitted from the deflated Gram"
    );
}

/// The cancel flag (`decompose_cancellable`): unset, both engines give bit
/// for bit what `decompose` gives (residuals, components, every bin's
/// eigenvalues, amplitudes and rank); set, they return `Error::Cancelled`
/// without fitting.
#[test]
fn cancellable_runs_are_bit_identical_and_a_set_flag_cancels() {
    use std::sync::atomic::AtomicBool;
    let y = gear_like(3000, 41);
    let opts = options(Rank::OptimalHardThreshold, ModeKind::Projected, 5);
    let every_bin = Request {
        snapshots: vec![0, 17],
        all_bins: true,
        components: true,
        modes: false,
    };
    let engines: [(&str, Box<dyn TimeDelayMrdmd>); 2] = [
        ("dense", Box::new(DenseEngine)),
        ("hankel", Box::new(HankelEngine::default())),
    ];
    for (name, engine) in &engines {
        for request in [Request::default(), every_bin.clone()] {
            let plain = engine.decompose(&y, 2000, &opts, &request).unwrap();
            let unset = AtomicBool::new(false);
            let watched = engine
                .decompose_cancellable(&y, 2000, &opts, &request, &unset)
                .unwrap();
            let what = format!("{name}, all bins {}", request.all_bins);
            assert_eq!(plain.residuals, watched.residuals, "{what}");
            assert_eq!(plain.components, watched.components, "{what}");
            assert_eq!(plain.levels.len(), watched.levels.len(), "{what}");
            for (a, b) in plain
                .levels
                .iter()
                .flatten()
                .zip(watched.levels.iter().flatten())
            {
                assert_eq!(
                    (a.level, a.index, a.rank),
                    (b.level, b.index, b.rank),
                    "{what}"
                );
                assert_eq!(a.eigenvalues, b.eigenvalues, "{what}");
                assert_eq!(a.slow_amplitudes, b.slow_amplitudes, "{what}");
            }
            let set = AtomicBool::new(true);
            let e = engine
                .decompose_cancellable(&y, 2000, &opts, &request, &set)
                .unwrap_err();
            assert_eq!(e, mrdmd::Error::Cancelled, "{what}");
            assert_eq!(e.to_string(), "the mrDMD was cancelled");
        }
    }
}

/// The fallback allowance (`HankelEngine::with_fallback_memory`): on random
/// tones over a range of noise floors (some bins of which need their
/// explicit data), an allowance of zero fails exactly the runs with an
/// explicit refit, with the bin and the sizes in one sentence and before
/// anything is allocated for it, and changes nothing in the others; an
/// allowance above every refit's size changes nothing anywhere.
#[test]
fn explicit_refits_beyond_the_fallback_allowance_fail_with_one_sentence() {
    let request = Request::default();
    let (n, d) = (1200, 700);
    let (mut failed, mut passed) = (0, 0);
    for seed in 0..24u64 {
        let y = random_tones(n, 9100 + seed);
        let opts = options(Rank::OptimalHardThreshold, ModeKind::Projected, 4);
        let free = HankelEngine::default()
            .decompose(&y, d, &opts, &request)
            .unwrap();
        let explicit = free
            .levels
            .iter()
            .flatten()
            .find(|b| b.fit == Fit::ExplicitData);
        let roomy = HankelEngine::default()
            .with_fallback_memory(Some(u64::MAX))
            .decompose(&y, d, &opts, &request)
            .unwrap();
        assert_eq!(free.residuals, roomy.residuals, "seed {seed}");
        let tight = HankelEngine::default()
            .with_fallback_memory(Some(0))
            .decompose(&y, d, &opts, &request);
        match (explicit, tight) {
            (None, Ok(t)) => {
                assert_eq!(free.residuals, t.residuals, "seed {seed}");
                passed += 1;
            }
            (Some(_), Err(e)) => {
                // the first explicit refit of the run (in pass order) fails
                let text = e.to_string();
                let named = free
                    .levels
                    .iter()
                    .flatten()
                    .filter(|b| b.fit == Fit::ExplicitData)
                    .any(|b| {
                        let need = mrdmd::memory::explicit_refit_bytes(d + 1, b.len) as u64;
                        text == format!(
                            "level {}, bin {} needs its explicit data (a {} × {} matrix, about {} more) because the Gram does not resolve it, more than the 0 kB the memory budget leaves for it",
                            b.level,
                            b.index,
                            d + 1,
                            b.len,
                            mrdmd::error::bytes(need)
                        )
                    });
                assert!(
                    matches!(e, mrdmd::Error::MemoryBudget { .. }) && named,
                    "seed {seed}: {text}"
                );
                assert!(!text.contains('\n'), "seed {seed}: {text}");
                failed += 1;
            }
            (b, t) => panic!(
                "seed {seed}: explicit bin {:?} but the zero allowance gave {:?}",
                b.map(|b| (b.level, b.index)),
                t.map(|_| ())
            ),
        }
    }
    // both outcomes must occur, or the test checks nothing
    assert!(failed > 0 && passed > 0, "failed {failed}, passed {passed}");
}

/// A tone of angular frequency `edge (1 + eta)` per sample (with `edge`
/// the level-0 slow-mode boundary `2π max_cycles / L`) added to the
/// deflated-Gram signals of [`deflated_gram_fits_match_dense`]: its
/// eigenvalue lies a relative `eta` from the boundary, where the
/// slow-mode count of level 0 turns on the eigenvalue's error bound.
fn tone_at_the_boundary(n: usize, d: usize, eta: f64, amplitude: f64, seed: u64) -> Vec<f64> {
    let edge = 2.0 * std::f64::consts::PI / (n - d) as f64;
    tones_on_offset(n, (0.0221, 0.0569), (0.0, 0.0), 1e-7, seed)
        .into_iter()
        .enumerate()
        .map(|(i, v)| v + amplitude * (edge * (1.0 + eta) * i as f64 + 0.7).cos())
        .collect()
}

/// One near-boundary case: `None` when the dense engine is too sensitive
/// to its own rounding to be compared; otherwise the hankel engine's fits
/// and whether every bin's slow-mode count and `r_0` (to 10⁻⁶) agree.
fn near_boundary_case(y: &[f64], d: usize, modes: ModeKind) -> Option<(Vec<String>, bool, f64)> {
    let opts = options(Rank::OptimalHardThreshold, modes, 3);
    let (a, sensitivity) = dense_and_its_sensitivity(y, d, &opts);
    if sensitivity > 1e-7 {
        return None;
    }
    let h = HankelEngine::default()
        .decompose(y, d, &opts, &Request::default())
        .unwrap();
    let fits: Vec<String> = h
        .levels
        .iter()
        .flatten()
        .map(|b| b.fit.name().to_string())
        .collect();
    let counts = a
        .levels
        .iter()
        .flatten()
        .zip(h.levels.iter().flatten())
        .all(|(p, q)| p.rank == q.rank && p.slow.len() == q.slow.len());
    let e = rel_l2(h.residual(0).unwrap(), a.residual(0).unwrap());
    Some((fits, counts && e < 1e-6, e))
}

/// Deflated fits with a mode just inside and just outside the level-0
/// slow-mode boundary still match the dense engine: the boundary test of
/// a deflated fit bounds the eigenvalue's error through Euclidean norms
/// of its eigenvectors (`refine::Deflation`), and these cases are where
/// a bound too small would give another slow-mode count. The wide sweep is
/// [`near_boundary_sweep_matches_dense`] (ignored: run by hand).
#[test]
fn deflated_fits_near_the_slow_mode_boundary_match_dense() {
    let (n, d) = (3000, 2000);
    let mut compared = 0;
    for (eta, seed) in [(3e-3, 3), (-3e-3, 13)] {
        let y = tone_at_the_boundary(n, d, eta, 0.3, seed);
        let Some((fits, ok, e)) = near_boundary_case(&y, d, ModeKind::Projected) else {
            continue;
        };
        eprintln!("eta {eta:e} seed {seed}: fits {fits:?}, r_0 {e:.1e}");
        assert!(
            ok,
            "eta {eta:e} seed {seed}: differs from dense (r_0 {e:.1e})"
        );
        compared += 1;
    }
    assert!(compared >= 1, "no well-conditioned case");
}

/// A deflated fit whose slow modes its error model does not resolve is
/// refitted in its own subspace (`fit: "deflated-refined"`) and matches
/// the dense engine: a tone 10 % inside the level-0 slow-mode boundary on a
/// low-noise signal, where the deflated fit's slow reconstructions were
/// 10⁻⁴–10⁻³ of the residual from the explicit fit's and the refit's
/// within 4·10⁻¹¹ (both mode kinds, two amplitudes).
#[test]
fn deflated_refits_in_their_own_subspace_match_dense() {
    let (n, d) = (3000, 2000);
    let mut compared = 0;
    for amplitude in [0.3, 0.03] {
        for modes in [ModeKind::Projected, ModeKind::Exact] {
            let y = tone_at_the_boundary(n, d, -0.1, amplitude, 3);
            let Some((fits, ok, e)) = near_boundary_case(&y, d, modes) else {
                continue;
            };
            let what = format!("amplitude {amplitude} {modes:?}");
            eprintln!("{what}: fits {fits:?}, r_0 {e:.1e}");
            assert_eq!(fits[0], "deflated-refined", "{what}");
            assert!(ok && e < 1e-9, "{what}: differs from dense (r_0 {e:.1e})");
            compared += 1;
        }
    }
    assert!(compared >= 2, "only {compared} well-conditioned cases");
}

/// The sweep behind [`deflated_fits_near_the_slow_mode_boundary_match_dense`]:
/// relative distances `±10⁻¹ … ±10⁻⁴` from the boundary, four seeds, two
/// amplitudes, projected and exact modes. Run by hand
/// (`cargo test --release -p mrdmd --test engines -- --ignored near_boundary
/// --nocapture`); it prints every case and the counts, and fails on any
/// difference from the dense engine.
#[test]
#[ignore]
fn near_boundary_sweep_matches_dense() {
    let (n, d) = (3000, 2000);
    let (mut compared, mut deflated, mut misses) = (0, 0, Vec::new());
    for eta in [1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4] {
        for sign in [1.0, -1.0] {
            for seed in [3, 13, 23, 33] {
                for amplitude in [0.3, 0.03] {
                    for modes in [ModeKind::Projected, ModeKind::Exact] {
                        let y = tone_at_the_boundary(n, d, sign * eta, amplitude, seed);
                        let what = format!(
                            "eta {:+e} seed {seed} amplitude {amplitude} {modes:?}",
                            sign * eta
                        );
                        let Some((fits, ok, e)) = near_boundary_case(&y, d, modes) else {
                            eprintln!("{what}: not compared");
                            continue;
                        };
                        eprintln!("{what}: fits {fits:?}, r_0 {e:.1e}, match {ok}");
                        compared += 1;
                        deflated += fits.iter().any(|f| f == "deflated") as usize;
                        if !ok {
                            misses.push(what);
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "{compared} cases compared, {deflated} with a deflated fit, {} misses",
        misses.len()
    );
    assert!(misses.is_empty(), "{misses:?}");
}
