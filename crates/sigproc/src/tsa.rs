//! Time-synchronous averaging (TSA), after MATLAB's `tsa` with its defaults
//! (linear interpolation, one pulse per rotation, one rotation per average;
//! BASELINES.md §3) and McFadden's textbook form
//! `y(t) = (1/K) Σ_{k=0}^{K-1} x(t + kT)` (paper section 4.1, "Time
//! Synchronous Averaging").
//!
//! # Algorithm (times in samples, `x_i` at `t = i`)
//! 1. Segment boundaries `b_0 < b_1 < … < b_K`: the tachometer pulse times
//!    ([`Period::Pulses`]), or `b_k = k·P` for `k = 0..=floor((n−1)/P)` for a
//!    period of `P` samples ([`Period::Samples`], non-integer allowed; this is
//!    MATLAB's `tMin:P:tMax` with `tMin = 0`, `tMax = n−1`). The `K` whole
//!    segments `[b_k, b_{k+1})` are averaged; the tail after `b_K` is ignored.
//! 2. `N = round(min_k (b_{k+1} − b_k))` (half away from zero).
//! 3. Segment `k` is linearly interpolated (numpy `interp`'s formula
//!    `x_j + (x_{j+1} − x_j)(t − j)`) at `t_{k,j} = b_k + j (b_{k+1} − b_k)/N`,
//!    `j = 0..N−1` (end point excluded).
//! 4. The average is `ȳ_j = (1/K) Σ_k x(t_{k,j})` (summed in segment order).
//!
//! # Conventions
//! Everything is in samples; convert a period in time units with `P = T·fs`.
//! At least two whole segments are required.
//!
//! The paper's "T_r = 1/Ω_mesh = 2" contradicts its own model; gearscope
//! uses the mesh period `2π/Ω_mesh = 4π` time units = `4π/0.015 ≈ 837.758`
//! samples for the simulator's signals (DESIGN.md §2).
use realfft::RealFftPlanner;

use crate::error::{check_finite, Error};

/// How the signal is cut into periods.
#[derive(Debug, Clone, PartialEq)]
pub enum Period {
    /// A constant period in samples (`> 0`, may be non-integer).
    Samples(f64),
    /// Tachometer pulse times in samples (strictly increasing, within the
    /// signal `[0, n−1]`); consecutive pulses bound one segment.
    Pulses(Vec<f64>),
}

/// Result of [`tsa`].
#[derive(Debug, Clone, PartialEq)]
pub struct Tsa {
    /// The synchronous average `ȳ_j`, `j = 0..N−1`.
    pub average: Vec<f64>,
    /// Number of whole segments averaged (`K`).
    pub segments: usize,
    /// The segment boundaries `b_0..=b_K` in samples.
    pub boundaries: Vec<f64>,
}

impl Tsa {
    /// Points per segment `N`.
    pub fn len(&self) -> usize {
        self.average.len()
    }

    /// Always false: an average has at least one point.
    pub fn is_empty(&self) -> bool {
        self.average.is_empty()
    }
}

/// MATLAB's `round` (half away from zero) — Rust's `f64::round`.
fn round_half_away(v: f64) -> f64 {
    v.round()
}

/// numpy `interp` at `t` on the grid `0..n−1` (no extrapolation needed here).
fn interp(x: &[f64], t: f64) -> f64 {
    let last = x.len() - 1;
    if t >= last as f64 {
        return x[last];
    }
    if t <= 0.0 {
        return x[0];
    }
    let j = t.floor() as usize;
    let slope = x[j + 1] - x[j];
    if t == j as f64 {
        x[j]
    } else {
        slope * (t - j as f64) + x[j]
    }
}

/// Segment boundaries for `period` on a signal of `n` samples (step 1).
pub fn boundaries(period: &Period, n: usize) -> Result<Vec<f64>, Error> {
    if n == 0 {
        return Err(Error::Empty);
    }
    let last = (n - 1) as f64;
    let b = match period {
        Period::Samples(p) => {
            let p = *p;
            if !(p.is_finite() && p > 0.0) {
                return Err(Error::InvalidParameter {
                    name: "period",
                    reason: format!("the period must be finite and positive, got {p}"),
                });
            }
            if p > n as f64 {
                return Err(Error::PeriodTooLong { period: p, len: n });
            }
            let count = (last / p).floor() as usize;
            (0..=count).map(|k| k as f64 * p).collect()
        }
        Period::Pulses(t) => {
            if let Some(i) = t.iter().position(|v| !v.is_finite()) {
                return Err(Error::InvalidPulses {
                    reason: format!("pulse {i} is not a finite number"),
                });
            }
            if let Some(i) = t.windows(2).position(|w| w[1] <= w[0]) {
                return Err(Error::InvalidPulses {
                    reason: format!(
                        "pulse times must be strictly increasing, but pulse {} ({}) is not after pulse {} ({})",
                        i + 1,
                        t[i + 1],
                        i,
                        t[i]
                    ),
                });
            }
            if let Some(i) = t.iter().position(|&v| v < 0.0 || v > last) {
                return Err(Error::InvalidPulses {
                    reason: format!(
                        "pulse {i} at sample {} lies outside the signal [0, {last}]",
                        t[i]
                    ),
                });
            }
            t.clone()
        }
    };
    let segments = b.len().saturating_sub(1);
    if segments < 2 {
        return Err(Error::TooFewSegments {
            found: segments,
            needed: 2,
        });
    }
    Ok(b)
}

/// Pulse times (in samples) of a tachometer signal sampled with the
/// vibration: the rising crossings of the mid level `(max + min)/2`, located
/// between samples by linear interpolation
/// (`t = i + (m − x_i)/(x_{i+1} − x_i)` for `x_i < m ≤ x_{i+1}`).
pub fn tach_pulses(tach: &[f64]) -> Result<Vec<f64>, Error> {
    check_finite(tach)?;
    let mx = tach.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mn = tach.iter().copied().fold(f64::INFINITY, f64::min);
    if mx <= mn {
        return Err(Error::InvalidPulses {
            reason: format!("the tachometer signal is constant ({mx}), so it has no pulses"),
        });
    }
    let mid = 0.5 * (mx + mn);
    Ok(tach
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[0] < mid && w[1] >= mid)
        .map(|(i, w)| i as f64 + (mid - w[0]) / (w[1] - w[0]))
        .collect())
}

/// Time-synchronous average of `x` (module docs for the exact algorithm).
pub fn tsa(x: &[f64], period: &Period) -> Result<Tsa, Error> {
    check_finite(x)?;
    let b = boundaries(period, x.len())?;
    let min_len = b
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let n_pts = round_half_away(min_len) as usize;
    if n_pts < 1 {
        return Err(Error::InvalidParameter {
            name: "period",
            reason: format!("the shortest segment ({min_len} samples) rounds to zero samples"),
        });
    }
    let k = b.len() - 1;
    let mut sum = vec![0.0; n_pts];
    for w in b.windows(2) {
        let step = (w[1] - w[0]) / n_pts as f64;
        for (j, s) in sum.iter_mut().enumerate() {
            *s += interp(x, w[0] + j as f64 * step);
        }
    }
    let average = sum.iter().map(|s| s / k as f64).collect();
    Ok(Tsa {
        average,
        segments: k,
        boundaries: b,
    })
}

/// The TSA residual `x_i − ȳ(φ_i)` for the samples `i` with
/// `b_0 ≤ i < b_K`, where `φ_i = N (i − b_k)/(b_{k+1} − b_k)` is the position
/// of sample `i` inside its segment `k`, and `ȳ(φ)` interpolates the average
/// linearly and periodically (`ȳ(N) = ȳ_0`). Returns `(first_sample, residual)`.
/// For an integer period this is exactly `x` minus the repeated average.
pub fn tsa_residual(x: &[f64], result: &Tsa) -> Result<(usize, Vec<f64>), Error> {
    check_finite(x)?;
    let b = &result.boundaries;
    let n_pts = result.average.len();
    if n_pts == 0 || b.len() < 2 {
        return Err(Error::InvalidParameter {
            name: "result",
            reason: "the average is empty".to_string(),
        });
    }
    let end = b[b.len() - 1];
    if end > (x.len() - 1) as f64 {
        return Err(Error::InvalidParameter {
            name: "x",
            reason: format!(
                "the signal has {} samples but the average's segments end at sample {end}",
                x.len()
            ),
        });
    }
    let first = b[0].ceil() as usize;
    let avg = &result.average;
    let mut out = Vec::new();
    let mut seg = 0;
    let mut i = first;
    while (i as f64) < end {
        let t = i as f64;
        while t >= b[seg + 1] {
            seg += 1;
        }
        let phi = n_pts as f64 * (t - b[seg]) / (b[seg + 1] - b[seg]);
        let j = (phi.floor() as usize).min(n_pts - 1);
        let frac = phi - j as f64;
        let next = avg[(j + 1) % n_pts];
        let y = if frac == 0.0 {
            avg[j]
        } else {
            avg[j] + (next - avg[j]) * frac
        };
        out.push(x[i] - y);
        i += 1;
    }
    Ok((first, out))
}

/// The difference signal of an average: the average with its mesh harmonics
/// removed. With `mesh_periods` `M` mesh periods per averaged period (e.g. the
/// tooth count when averaging over one revolution), the real FFT `Y_m` of the
/// average (length `N`) has the bins `m = h·M + s`, `h ≥ 1`, `|s| ≤ sidebands`,
/// `0 < m ≤ N/2`, set to zero, and the result is the inverse FFT. The DC bin
/// (the mean) is kept. With `M = 1` every non-DC bin is a mesh harmonic.
pub fn difference_signal(
    average: &[f64],
    mesh_periods: usize,
    sidebands: usize,
) -> Result<Vec<f64>, Error> {
    check_finite(average)?;
    if mesh_periods == 0 {
        return Err(Error::InvalidParameter {
            name: "mesh_periods",
            reason: "the number of mesh periods per average must be at least 1".to_string(),
        });
    }
    let n = average.len();
    let mut planner = RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(n);
    let inv = planner.plan_fft_inverse(n);
    let mut buf = average.to_vec();
    let mut spec = fwd.make_output_vec();
    let fft_err = |e: realfft::FftError| Error::InvalidParameter {
        name: "average",
        reason: e.to_string(),
    };
    fwd.process(&mut buf, &mut spec).map_err(fft_err)?;
    let half = n / 2;
    let mut h = 1;
    while h * mesh_periods <= half + sidebands {
        let c = h * mesh_periods;
        for m in c.saturating_sub(sidebands)..=c + sidebands {
            if m > 0 && m <= half {
                spec[m] = num_complex::Complex64::new(0.0, 0.0);
            }
        }
        h += 1;
    }
    // realfft's inverse requires real DC/Nyquist bins: they are (input real).
    spec[0].im = 0.0;
    if n % 2 == 0 {
        spec[half].im = 0.0;
    }
    let mut out = inv.make_output_vec();
    inv.process(&mut spec, &mut out).map_err(fft_err)?;
    let scale = 1.0 / n as f64;
    Ok(out.into_iter().map(|v| v * scale).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Deterministic standard normal noise (Box–Muller on splitmix64).
    fn gaussian(n: usize, seed: u64) -> Vec<f64> {
        let mut state = seed;
        let mut next = || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let (u1, u2) = (next(), next());
                (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
            })
            .collect()
    }

    fn periodic(i: usize, p: f64) -> f64 {
        let ph = 2.0 * PI * i as f64 / p;
        ph.sin() + 0.5 * (3.0 * ph + 0.4).cos()
    }

    #[test]
    fn integer_period_noise_free_returns_the_period() {
        let p = 50usize;
        let x: Vec<f64> = (0..p * 7 + 13).map(|i| periodic(i, p as f64)).collect();
        let r = tsa(&x, &Period::Samples(p as f64)).unwrap();
        // floor((n-1)/P) = 7 segments (the 13-sample tail is dropped).
        assert_eq!(r.segments, 7);
        assert_eq!(r.len(), p);
        for (j, v) in r.average.iter().enumerate() {
            assert!((v - periodic(j, p as f64)).abs() < 1e-12);
        }
        let (first, res) = tsa_residual(&x, &r).unwrap();
        assert_eq!(first, 0);
        assert_eq!(res.len(), 7 * p);
        assert!(res.iter().all(|v| v.abs() < 1e-12));
    }

    #[test]
    fn mesh_period_non_integer() {
        // The simulator's mesh period 4π/0.015 ≈ 837.758 samples.
        let p = 4.0 * PI / 0.015;
        let n = 40201;
        let x: Vec<f64> = (0..n).map(|i| periodic(i, p)).collect();
        let r = tsa(&x, &Period::Samples(p)).unwrap();
        assert_eq!(r.segments, 47);
        assert_eq!(r.len(), 838);
        // Resampled point j sits at phase j/N of the period; the error is the
        // linear-interpolation error, ≤ (2π·3/P)² · 1.5 / 8 ≈ 9e-5.
        for (j, v) in r.average.iter().enumerate() {
            let expected = periodic(j, 838.0);
            assert!((v - expected).abs() < 1e-4, "{j}: {v} vs {expected}");
        }
        let (_, res) = tsa_residual(&x, &r).unwrap();
        assert_eq!(res.len(), (47.0 * p).ceil() as usize);
        assert!(res.iter().all(|v| v.abs() < 2e-4));
    }

    #[test]
    fn pulses_with_varying_speed() {
        // A signal whose period drifts; pulses at the period starts let TSA
        // resample every segment onto the same phase grid.
        let starts: Vec<f64> = (0..9)
            .map(|k| 100.0 * k as f64 + 2.0 * (k * k) as f64)
            .collect();
        let n = *starts.last().unwrap() as usize + 1;
        let phase = |t: f64| {
            let k = starts
                .iter()
                .rposition(|&s| s <= t)
                .unwrap()
                .min(starts.len() - 2);
            (t - starts[k]) / (starts[k + 1] - starts[k])
        };
        let x: Vec<f64> = (0..n).map(|i| (2.0 * PI * phase(i as f64)).sin()).collect();
        let r = tsa(&x, &Period::Pulses(starts.clone())).unwrap();
        assert_eq!(r.segments, 8);
        assert_eq!(r.len(), 102); // shortest segment 100 + 2·1 = 102 samples
        for (j, v) in r.average.iter().enumerate() {
            let e = (2.0 * PI * j as f64 / 102.0).sin();
            assert!((v - e).abs() < 2e-3, "{j}: {v} vs {e}");
        }
    }

    #[test]
    fn noise_shrinks_like_one_over_sqrt_k() {
        // x = periodic + σ·noise with an integer period: the average's error
        // is the mean of K independent noise samples, standard deviation
        // σ/√K. Its RMS over N = 400 points estimates that within a relative
        // standard error of 1/√(2N) ≈ 3.5%, so ±15% is > 4 standard errors.
        let p = 400usize;
        let sigma = 0.5;
        let mut rms = Vec::new();
        for (idx, &k) in [4usize, 16, 64, 256].iter().enumerate() {
            let n = p * k + 1;
            let w = gaussian(n, 1000 + idx as u64);
            let x: Vec<f64> = (0..n)
                .map(|i| periodic(i, p as f64) + sigma * w[i])
                .collect();
            let r = tsa(&x, &Period::Samples(p as f64)).unwrap();
            assert_eq!(r.segments, k);
            let e = (r
                .average
                .iter()
                .enumerate()
                .map(|(j, v)| (v - periodic(j, p as f64)).powi(2))
                .sum::<f64>()
                / p as f64)
                .sqrt();
            let expected = sigma / (k as f64).sqrt();
            assert!(
                (e / expected - 1.0).abs() < 0.15,
                "K={k}: rms {e}, σ/√K {expected}"
            );
            rms.push(((k as f64).ln(), e.ln()));
        }
        // Least-squares slope of ln(rms) against ln(K): −1/2.
        let m = rms.len() as f64;
        let (sx, sy) = rms.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let (mx, my) = (sx / m, sy / m);
        let slope = rms.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
            / rms.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
        assert!((slope + 0.5).abs() < 0.05, "slope {slope}");
    }

    #[test]
    fn difference_signal_removes_mesh_harmonics() {
        // One revolution of N = 320 points holds M = 16 mesh periods; a local
        // defect adds a short bump. The difference signal keeps the bump and
        // the mean, and removes the mesh tone and its harmonics.
        let n = 320;
        let m = 16;
        let bump = |j: usize| if (100..104).contains(&j) { 0.5 } else { 0.0 };
        let avg: Vec<f64> = (0..n)
            .map(|j| {
                let ph = 2.0 * PI * (m * j) as f64 / n as f64;
                1.0 + ph.sin() + 0.3 * (2.0 * ph).cos() + bump(j)
            })
            .collect();
        let d = difference_signal(&avg, m, 0).unwrap();
        let bump_only: Vec<f64> = (0..n).map(bump).collect();
        let reference = difference_signal(&bump_only, m, 0).unwrap();
        for j in 0..n {
            // mesh tone removed exactly (up to FFT rounding), DC 1 kept
            assert!((d[j] - 1.0 - reference[j]).abs() < 1e-12);
        }
        // The bump survives mostly: it is broadband, only 10 of 161 bins go.
        assert!(d[101] - 1.0 > 0.35);
    }

    #[test]
    fn tach_pulses_at_rising_mid_crossings() {
        // Square pulses 0 → 5 V starting at samples 10, 60, 110; the mid level
        // 2.5 V is crossed half-way between samples 9 and 10 when the edge is
        // a one-sample ramp 0 → 5.
        let mut tach = vec![0.0; 150];
        for start in [10usize, 60, 110] {
            for v in tach.iter_mut().skip(start).take(5) {
                *v = 5.0;
            }
        }
        let p = tach_pulses(&tach).unwrap();
        assert_eq!(p, vec![9.5, 59.5, 109.5]);
        assert!(tach_pulses(&[1.0; 10]).is_err());
    }

    #[test]
    fn bad_input() {
        let x: Vec<f64> = (0..100).map(|i| (i as f64).sin()).collect();
        assert!(matches!(
            tsa(&x, &Period::Samples(150.0)),
            Err(Error::PeriodTooLong { .. })
        ));
        assert!(matches!(
            tsa(&x, &Period::Samples(60.0)),
            Err(Error::TooFewSegments {
                found: 1,
                needed: 2
            })
        ));
        assert!(tsa(&x, &Period::Samples(0.0)).is_err());
        assert!(tsa(&x, &Period::Samples(f64::NAN)).is_err());
        assert!(matches!(
            tsa(&x, &Period::Pulses(vec![0.0, 10.0])),
            Err(Error::TooFewSegments { found: 1, .. })
        ));
        assert!(matches!(
            tsa(&x, &Period::Pulses(vec![0.0, 30.0, 20.0])),
            Err(Error::InvalidPulses { .. })
        ));
        assert!(matches!(
            tsa(&x, &Period::Pulses(vec![0.0, 50.0, 120.0])),
            Err(Error::InvalidPulses { .. })
        ));
        let mut y = x.clone();
        y[3] = f64::NAN;
        assert!(matches!(
            tsa(&y, &Period::Samples(10.0)),
            Err(Error::NonFinite { index: 3, .. })
        ));
        assert!(difference_signal(&x, 0, 0).is_err());
    }
}
