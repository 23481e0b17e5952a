//! EMD and Hilbert timings on the paper-scale 40201-sample signal.
//!
//! The signal is `gear_like(40201)` below; `benches/pyemd_time.py` builds the
//! bit-identical signal in Python and times PyEMD 1.10.0 on it.
use criterion::{criterion_group, criterion_main, Criterion};
use std::f64::consts::PI;
use std::hint::black_box;

/// splitmix64 → uniform in [-0.5, 0.5): identical in Python (integer arithmetic).
fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut state = seed;
    (0..n)
        .map(|_| {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect()
}

/// Gear-like signal: mesh tone (period 4π/0.015 samples) with 3 harmonics,
/// amplitude modulation once per revolution (13404 samples), a decaying
/// impulse once per revolution, and uniform noise.
pub fn gear_like(n: usize) -> Vec<f64> {
    let fm = 0.015 / (4.0 * PI);
    let rev = 13404.0;
    let w = noise(n, 42);
    (0..n)
        .map(|i| {
            let t = i as f64;
            let mesh: f64 = (1..=3)
                .map(|h| (2.0 * PI * h as f64 * fm * t + h as f64).sin() / h as f64)
                .sum();
            let am = 1.0 + 0.3 * (2.0 * PI * t / rev).sin();
            let k = (t % rev) - 4000.0;
            let imp = if k >= 0.0 {
                2.0 * (-k / 30.0).exp() * (0.8 * k).sin()
            } else {
                0.0
            };
            mesh * am + imp + 0.1 * w[i]
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let s = gear_like(40201);
    let cfg = sigproc::EmdConfig::default();
    let d = sigproc::emd(&s, &cfg).expect("emd");
    eprintln!(
        "gear_like(40201): {} IMFs, {} sifts in total",
        d.imfs.len(),
        d.sifts.iter().sum::<usize>()
    );
    let mut g = c.benchmark_group("paper_scale");
    g.sample_size(10);
    g.bench_function("emd_40201", |b| {
        b.iter(|| sigproc::emd(black_box(&s), &cfg).unwrap())
    });
    g.bench_function("hilbert_40201", |b| {
        b.iter(|| sigproc::analytic_signal(black_box(&s)).unwrap())
    });
    let plan = sigproc::HilbertTransform::new(s.len()).unwrap();
    g.bench_function("hilbert_40201_planned", |b| {
        b.iter(|| plan.process(black_box(&s)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
