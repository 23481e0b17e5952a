//! Computed order tracking: a signal sampled uniformly in time, resampled
//! uniformly in shaft angle from tachometer pulse times (docs/order-tracking.md).
//!
//! Not from the paper (its signals are at constant speed); the standard
//! computed-order-tracking scheme (Fyfe & Munck 1997, with a spline instead
//! of their piecewise quadratic):
//!
//! 1. **Pulse angles** ([`pulse_angles`]): the `k`-th accepted pulse is at
//!    `θ_k = Q_k / P` revolutions of the tachometer shaft, `Q_k` the pulse
//!    periods counted from the first accepted pulse (an interval spanning
//!    missed pulses counts `round(Δ/M)` periods, [`crate::tach`]), so
//!    `θ_0 = 0`: **angle 0 is the first pulse**.
//! 2. **Time of angle** ([`ShaftAngle`]): the not-a-knot cubic spline `T(θ)`
//!    through `(θ_k, t_k)` ([`crate::spline`], scipy's `CubicSpline`),
//!    i.e. the time as a smooth function of angle; its inverse is the shaft
//!    angle as a smooth monotone function of time. For a shaft whose
//!    angle is a cubic in time between pulses the spline is exact up to its
//!    end conditions; it must be strictly increasing on the grid (checked).
//! 3. **Angle grid**: `φ_j = j / M` revolutions of the monitored shaft, which
//!    turns `R` times per tachometer revolution (`θ = φ / R`), over the
//!    pulses' span `[θ_0, θ_last]` only (no extrapolation), at the times
//!    `τ_j = T(φ_j / R)` (samples).
//! 4. **Anti-aliasing**: with `Δτ_max = max_j (τ_{j+1} − τ_j)` (the angle
//!    step at the lowest speed, in samples), the angle grid is coarser than
//!    the time grid somewhere when `Δτ_max > 1`; then content above the
//!    angular Nyquist frequency `f_N = 1 / (2 Δτ_max)` cycles per sample
//!    (M/2 orders at the lowest speed) would alias, and the signal is first
//!    low-passed, zero-phase, by an FFT mask that is 1 up to `0.8 f_N`, falls
//!    as a raised cosine to 0 at `f_N` and is 0 above (on the signal's even
//!    extension, so the ends do not ring from a wrap-around jump). At `Δτ_max ≤ 1` (the
//!    angular grid is at least as fine as the time grid at every speed)
//!    nothing is filtered.
//! 5. **Interpolation**: the (filtered) signal's not-a-knot cubic spline
//!    through `(i, x_i)` evaluated at `τ_j`.
//!
//! **Without a tachometer** ([`mesh_speed_track`]): the speed is read from
//! the mesh harmonic. Short-time FFT with Hann frames of `L` samples (the
//! power of two nearest `n/16`, 256 to 8192, at most `n`), hop `L/4`; the
//! strongest line of the frames' mean spectrum (above bin 2) is taken as the
//! mesh harmonic of the given order — or, when the nominal speed is given
//! ([`mesh_speed_track_near`]), the strongest line within ±30 %
//! ([`NOMINAL_SEARCH_BAND`], rounded to whole bins) of `order` times the
//! nominal speed, so that a stronger neighbouring harmonic is not taken for
//! it, and every frame's peak is then kept within that band too — and in
//! every frame its peak is tracked
//! within ±25 % (at least 3 bins) of the previous frame's, refined by a
//! parabola through the log magnitudes of the three bins around it. The
//! gear speed `f_i / order` (revolutions per sample) at the frame centres is
//! integrated by the trapezoid rule into knots `(c_i, θ_i)` that stand in for
//! tachometer pulses (angle 0 at the first frame centre). **Uncertainty**:
//! each frame's frequency is stated with the resolution-derived standard
//! error `σ_f = (1/L)/√12` (a uniform error within one bin; the parabola
//! usually does better, so this is an upper figure).
//!
//! **Conventions.** Times in samples, angles in revolutions (`× 360` for
//! degrees).

use crate::error::{check_finite, Error};
use crate::spline::CubicSpline;
use crate::tach::Speed;
use realfft::RealFftPlanner;

/// Cumulative angle (tachometer-shaft revolutions, 0 at the first pulse) of
/// each accepted pulse of `speed` with `pulses_per_rev` pulses per
/// revolution (module docs, step 1).
pub fn pulse_angles(speed: &Speed, pulses_per_rev: usize) -> Result<Vec<f64>, Error> {
    if pulses_per_rev == 0 {
        return Err(Error::InvalidParameter {
            name: "pulses_per_rev",
            reason: "must be at least 1".into(),
        });
    }
    let p = &speed.pulses;
    if p.is_empty() {
        return Err(Error::InvalidPulses {
            reason: "no pulses".into(),
        });
    }
    let d: Vec<f64> = p.windows(2).map(|w| w[1] - w[0]).collect();
    let mut out = Vec::with_capacity(p.len());
    let mut q = 0usize;
    out.push(0.0);
    for (k, dk) in d.iter().enumerate() {
        // the interval's whole pulse periods, against the local median
        let lo = k.saturating_sub(4);
        let hi = (k + 5).min(d.len());
        let mut w: Vec<f64> = d[lo..hi].to_vec();
        w.sort_by(f64::total_cmp);
        let m = w.len();
        let med = if m % 2 == 1 {
            w[m / 2]
        } else {
            0.5 * (w[m / 2 - 1] + w[m / 2])
        };
        q += ((dk / med).round() as usize).max(1);
        out.push(q as f64 / pulses_per_rev as f64);
    }
    Ok(out)
}

/// The time of every shaft angle (module docs, step 2).
#[derive(Debug, Clone)]
pub struct ShaftAngle {
    spline: CubicSpline,
    first: f64,
    last: f64,
}

impl ShaftAngle {
    /// The spline `T(θ)` through the pulse times `times` (samples) at the
    /// pulse angles `angles` (revolutions, strictly increasing); at least 4
    /// pulses.
    pub fn new(times: &[f64], angles: &[f64]) -> Result<Self, Error> {
        if times.len() < 4 {
            return Err(Error::InvalidPulses {
                reason: format!(
                    "order tracking needs at least 4 tachometer pulses, got {}",
                    times.len()
                ),
            });
        }
        check_finite(times)?;
        if times.windows(2).any(|w| w[1] <= w[0]) {
            return Err(Error::InvalidPulses {
                reason: "the pulse times are not strictly increasing".into(),
            });
        }
        let spline = CubicSpline::not_a_knot(angles, times)?;
        Ok(ShaftAngle {
            spline,
            first: angles[0],
            last: angles[angles.len() - 1],
        })
    }

    /// The angle span `[θ_0, θ_last]` covered by pulses (revolutions).
    pub fn span(&self) -> (f64, f64) {
        (self.first, self.last)
    }

    /// The time (samples) at angle `theta` (revolutions).
    pub fn time_at(&self, theta: f64) -> f64 {
        self.spline.eval(theta)
    }

    /// The times of the grid `φ_j = j / samples_per_rev` revolutions of a
    /// shaft turning `ratio` times per tachometer revolution, over the
    /// pulses' span (module docs, step 3); errors when they do not increase.
    pub fn grid_times(&self, samples_per_rev: usize, ratio: f64) -> Result<Vec<f64>, Error> {
        if samples_per_rev < 2 {
            return Err(Error::InvalidParameter {
                name: "samples_per_rev",
                reason: format!("must be at least 2, got {samples_per_rev}"),
            });
        }
        if !(ratio > 0.0 && ratio.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "ratio",
                reason: format!("must be a positive number, got {ratio}"),
            });
        }
        let m = samples_per_rev as f64;
        let n = ((self.last - self.first) * ratio * m).floor() as usize + 1;
        let phis: Vec<f64> = (0..n).map(|j| self.first + j as f64 / m / ratio).collect();
        let tau = self.spline.eval_many(&phis);
        if let Some(j) = tau.windows(2).position(|w| w[1] <= w[0]) {
            return Err(Error::InvalidPulses {
                reason: format!(
                    "the shaft angle through the pulses is not monotone near sample {:.0}; the pulse times are too irregular for order tracking",
                    tau[j]
                ),
            });
        }
        Ok(tau)
    }
}

/// A signal resampled onto uniform shaft angle ([`resample_to_angle`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OrderTracked {
    /// The resampled signal, `samples_per_rev` samples per revolution of the
    /// monitored shaft.
    pub values: Vec<f64>,
    /// The angle of each sample in revolutions of the monitored shaft
    /// (`j / samples_per_rev`, 0 at the first pulse).
    pub angle_rev: Vec<f64>,
    /// The time of each sample in the input (samples).
    pub times: Vec<f64>,
    /// Samples per revolution of the monitored shaft.
    pub samples_per_rev: usize,
    /// Longest and shortest time between angle samples (samples): at the
    /// lowest and the highest speed.
    pub step_range: (f64, f64),
    /// The anti-aliasing low-pass's angular Nyquist frequency `f_N`
    /// (cycles per sample) when it was applied (module docs, step 4).
    pub lowpass_nyquist: Option<f64>,
}

/// Resamples `x` (uniform in time) onto `samples_per_rev` samples per
/// revolution of a shaft turning `ratio` times per tachometer revolution,
/// with the tachometer pulses at `times` (samples) and `angles`
/// (tachometer revolutions, [`pulse_angles`]) (module docs).
pub fn resample_to_angle(
    x: &[f64],
    times: &[f64],
    angles: &[f64],
    samples_per_rev: usize,
    ratio: f64,
) -> Result<OrderTracked, Error> {
    check_finite(x)?;
    if x.len() < 4 {
        return Err(Error::TooShort {
            len: x.len(),
            needed: 4,
            what: "order tracking",
        });
    }
    let shaft = ShaftAngle::new(times, angles)?;
    let tau = shaft.grid_times(samples_per_rev, ratio)?;
    let last = (x.len() - 1) as f64;
    if tau[0] < 0.0 || tau[tau.len() - 1] > last {
        return Err(Error::InvalidPulses {
            reason: format!(
                "the pulses span samples {:.1} to {:.1}, outside the signal's 0 to {last}",
                tau[0],
                tau[tau.len() - 1]
            ),
        });
    }
    let steps = tau.windows(2).map(|w| w[1] - w[0]);
    let (mut hi, mut lo) = (0.0f64, f64::INFINITY);
    for s in steps {
        hi = hi.max(s);
        lo = lo.min(s);
    }
    let (signal, lowpass_nyquist) = if hi > 1.0 {
        let f_n = 0.5 / hi;
        (lowpass(x, f_n), Some(f_n))
    } else {
        (x.to_vec(), None)
    };
    let knots: Vec<f64> = (0..signal.len()).map(|i| i as f64).collect();
    let values = CubicSpline::not_a_knot(&knots, &signal)?.eval_many(&tau);
    let m = samples_per_rev as f64;
    Ok(OrderTracked {
        values,
        angle_rev: (0..tau.len()).map(|j| j as f64 / m).collect(),
        times: tau,
        samples_per_rev,
        step_range: (hi, lo),
        lowpass_nyquist,
    })
}

/// The zero-phase FFT low-pass of step 4: gain 1 up to `0.8 f_n`, a raised
/// cosine down to 0 at `f_n` (cycles per sample), 0 above; applied to the
/// even extension `[x, reversed x]` so that the FFT's wrap adds no jump.
pub fn lowpass(x: &[f64], f_n: f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return x.to_vec();
    }
    // the even extension [x, reversed x] has no jump at the FFT's wrap
    let x_len = n;
    let n = 2 * x_len;
    let mut planner = RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(n);
    let inv = planner.plan_fft_inverse(n);
    let mut input: Vec<f64> = x.iter().chain(x.iter().rev()).copied().collect();
    let mut spec = fwd.make_output_vec();
    // lengths match the plan, so the transforms cannot fail
    if fwd.process(&mut input, &mut spec).is_err() {
        return x.to_vec();
    }
    let f_pass = 0.8 * f_n;
    for (k, c) in spec.iter_mut().enumerate() {
        let f = k as f64 / n as f64;
        let g = if f <= f_pass {
            1.0
        } else if f >= f_n {
            0.0
        } else {
            0.5 * (1.0 + (std::f64::consts::PI * (f - f_pass) / (f_n - f_pass)).cos())
        };
        *c *= g / n as f64;
    }
    // the DC and Nyquist bins of a real signal's spectrum are real
    // (n = 2 x_len is even, so the last bin is the Nyquist one)
    spec[0].im = 0.0;
    let last = spec.len() - 1;
    spec[last].im = 0.0;
    let mut out = inv.make_output_vec();
    if inv.process(&mut spec, &mut out).is_err() {
        return x.to_vec();
    }
    out.truncate(x_len);
    out
}

/// The speed track of a mesh harmonic ([`mesh_speed_track`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MeshSpeed {
    /// Frame length `L` (samples).
    pub frame: usize,
    /// Hop between frames (samples).
    pub hop: usize,
    /// Frame centres (samples).
    pub centres: Vec<f64>,
    /// The mesh harmonic's frequency in each frame (cycles per sample).
    pub frequency: Vec<f64>,
    /// Bin width `1/L` (cycles per sample).
    pub resolution: f64,
    /// Standard error of one frame's frequency, `(1/L)/√12`.
    pub std_error: f64,
    /// Mean of `frequency`.
    pub mean_frequency: f64,
    /// Lowest and highest tracked frequency.
    pub band: (f64, f64),
    /// Knot times standing in for pulses (the frame centres, samples).
    pub pulses: Vec<f64>,
    /// Their angles in revolutions of the monitored gear (0 at the first).
    pub pulse_revs: Vec<f64>,
}

/// Relative half-width of the band around `order ×` the nominal speed in
/// which [`mesh_speed_track_near`] looks for the mesh harmonic: the mean
/// speed may differ from the nominal one by up to 30 %, and the nearest
/// other mesh harmonics (`order ± order/h` for the `h`-th one, at least 33 %
/// away up to the third harmonic) stay outside.
pub const NOMINAL_SEARCH_BAND: f64 = 0.3;

/// Tracks the mesh harmonic of `order` (orders of the monitored gear) in `x`
/// and integrates it into an angle track (module docs, "Without a
/// tachometer"), starting from the strongest line of the mean spectrum.
pub fn mesh_speed_track(x: &[f64], order: f64) -> Result<MeshSpeed, Error> {
    mesh_speed_track_near(x, order, None)
}

/// [`mesh_speed_track`] with, when `nominal_rev_per_sample` is given (the
/// monitored gear's nominal speed in revolutions per sample), the starting
/// line searched only within ±[`NOMINAL_SEARCH_BAND`] of
/// `order × nominal_rev_per_sample` cycles per sample.
pub fn mesh_speed_track_near(
    x: &[f64],
    order: f64,
    nominal_rev_per_sample: Option<f64>,
) -> Result<MeshSpeed, Error> {
    check_finite(x)?;
    if let Some(v) = nominal_rev_per_sample {
        if !(v > 0.0 && v.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "nominal speed",
                reason: format!("must be a positive number of revolutions per sample, got {v}"),
            });
        }
    }
    if !(order > 0.0 && order.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "order",
            reason: format!("must be a positive number, got {order}"),
        });
    }
    let n = x.len();
    if n < 1024 {
        return Err(Error::TooShort {
            len: n,
            needed: 1024,
            what: "the mesh-harmonic speed track",
        });
    }
    let target = (n as f64 / 16.0).clamp(256.0, 8192.0);
    let mut frame = 256usize;
    while frame * 2 <= n && (frame * 2) as f64 <= target * std::f64::consts::SQRT_2 {
        frame *= 2;
    }
    let hop = frame / 4;
    let frames = (n - frame) / hop + 1;
    let window: Vec<f64> = (0..frame)
        .map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / frame as f64).cos())
        .collect();
    let mut planner = RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(frame);
    let mut spectra: Vec<Vec<f64>> = Vec::with_capacity(frames);
    for i in 0..frames {
        let mut buf: Vec<f64> = x[i * hop..i * hop + frame]
            .iter()
            .zip(&window)
            .map(|(a, w)| a * w)
            .collect();
        let mut out = fwd.make_output_vec();
        fwd.process(&mut buf, &mut out)
            .map_err(|e| Error::InvalidParameter {
                name: "frame",
                reason: e.to_string(),
            })?;
        spectra.push(out.iter().map(|c| c.norm()).collect());
    }
    let bins = frame / 2 + 1;
    let mut mean = vec![0.0; bins];
    for s in &spectra {
        for (m, v) in mean.iter_mut().zip(s) {
            *m += v;
        }
    }
    // the bins searched for the starting line: above bin 2, and with a
    // nominal speed within the band around the expected mesh frequency
    let (first, last) = match nominal_rev_per_sample {
        None => (3, bins - 2),
        Some(v) => {
            let f = order * v * frame as f64;
            let lo = ((f * (1.0 - NOMINAL_SEARCH_BAND)).round() as usize).max(3);
            let hi = ((f * (1.0 + NOMINAL_SEARCH_BAND)).round() as usize).min(bins - 2);
            if lo > hi {
                return Err(Error::InvalidParameter {
                    name: "nominal speed",
                    reason: format!(
                        "puts the mesh harmonic of order {order} at {:.4} cycles per sample, outside the {frame}-sample frames' usable bins 3 to {} (frequencies {:.4} to {:.4})",
                        order * v,
                        bins - 2,
                        3.0 / frame as f64,
                        (bins - 2) as f64 / frame as f64
                    ),
                });
            }
            (lo, hi)
        }
    };
    let start = (first..=last)
        .max_by(|&a, &b| mean[a].total_cmp(&mean[b]))
        .unwrap_or(first);
    if mean[start] <= 0.0 {
        return Err(Error::ConstantSignal { value: x[0] });
    }
    let mut prev = start as f64;
    let mut frequency = Vec::with_capacity(frames);
    for s in &spectra {
        let half = (0.25 * prev).max(3.0);
        let mut lo = ((prev - half).floor().max(1.0)) as usize;
        let mut hi = ((prev + half).ceil() as usize).min(bins - 2);
        if nominal_rev_per_sample.is_some() {
            // with a nominal speed every frame stays within the band too
            lo = lo.max(first);
            hi = hi.min(last).max(lo);
        }
        let k = (lo..=hi)
            .max_by(|&a, &b| s[a].total_cmp(&s[b]))
            .unwrap_or(lo);
        let (a, b, c) = (
            s[k - 1].max(1e-300).ln(),
            s[k].max(1e-300).ln(),
            s[k + 1].max(1e-300).ln(),
        );
        let den = a - 2.0 * b + c;
        let delta = if den < 0.0 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        prev = k as f64 + delta;
        frequency.push(prev / frame as f64);
    }
    let centres: Vec<f64> = (0..frames)
        .map(|i| (i * hop) as f64 + 0.5 * (frame - 1) as f64)
        .collect();
    let mut revs = Vec::with_capacity(frames);
    revs.push(0.0);
    for i in 1..frames {
        let v = 0.5 * (frequency[i - 1] + frequency[i]) / order;
        revs.push(revs[i - 1] + v * (centres[i] - centres[i - 1]));
    }
    let resolution = 1.0 / frame as f64;
    let mean_frequency = frequency.iter().sum::<f64>() / frames as f64;
    let band = frequency
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &f| {
            (l.min(f), h.max(f))
        });
    Ok(MeshSpeed {
        frame,
        hop,
        pulses: centres.clone(),
        centres,
        frequency,
        resolution,
        std_error: resolution / 12f64.sqrt(),
        mean_frequency,
        band,
        pulse_revs: revs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tach::speed_from_pulses;
    use std::f64::consts::PI;

    /// A shaft at `f0 + a t` revolutions per sample: angle `f0 t + a t²/2`.
    struct Chirp {
        f0: f64,
        a: f64,
    }
    impl Chirp {
        fn angle(&self, t: f64) -> f64 {
            self.f0 * t + 0.5 * self.a * t * t
        }
        fn time(&self, theta: f64) -> f64 {
            (-self.f0 + (self.f0 * self.f0 + 2.0 * self.a * theta).sqrt()) / self.a
        }
    }

    fn pulses(c: &Chirp, ppr: usize, t0: f64, n: usize) -> Vec<f64> {
        let th0 = c.angle(t0);
        let k0 = (th0 * ppr as f64).ceil() as usize;
        (k0..)
            .map(|k| c.time(k as f64 / ppr as f64))
            .take_while(|&t| t < (n - 1) as f64)
            .collect()
    }

    #[test]
    fn a_chirp_of_known_phase_becomes_a_pure_tone_in_the_order_domain() {
        // speed rises 40 %: 1/500 -> 1/357 rev per sample over 20000 samples
        let n = 20_000;
        let c = Chirp {
            f0: 1.0 / 500.0,
            a: 0.4 / 500.0 / n as f64,
        };
        let order = 7.0;
        let x: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * order * c.angle(i as f64)).cos())
            .collect();
        let p = pulses(&c, 4, 10.0, n);
        let s = speed_from_pulses(&p, 4, 0.2).unwrap();
        let ang = pulse_angles(&s, 4).unwrap();
        let m = 512;
        let r = resample_to_angle(&x, &s.pulses, &ang, m, 1.0).unwrap();
        // at most 500 samples per rev < 512: no anti-aliasing needed
        assert_eq!(r.lowpass_nyquist, None);
        let theta0 = c.angle(s.pulses[0]);
        // closed form: cos(2π·7·(θ0 + φ_j))
        let mut err = 0.0f64;
        for (v, phi) in r.values.iter().zip(&r.angle_rev) {
            err = err.max((v - (2.0 * PI * order * (theta0 + phi)).cos()).abs());
        }
        assert!(err < 1e-4, "max error {err}");
        // a pure tone: the order spectrum's energy sits in the order-7 bin
        let revs = (r.values.len() / m) as f64;
        let len = (revs as usize) * m;
        let spec = crate::spectrum::amplitude_spectrum(&r.values[..len]).unwrap();
        let k7 = (order * revs).round() as usize;
        let total: f64 = spec.value.iter().map(|a| a * a).sum();
        assert!(spec.value[k7].powi(2) / total > 0.999);
        // without tracking the same signal is smeared over many bins
        let spec_t = crate::spectrum::amplitude_spectrum(&x).unwrap();
        let tot_t: f64 = spec_t.value.iter().map(|a| a * a).sum();
        let peak_t = spec_t.value.iter().fold(0.0f64, |m, a| m.max(a * a));
        assert!(peak_t / tot_t < 0.1, "{}", peak_t / tot_t);
    }

    #[test]
    fn gear_ratio_and_missed_pulses_keep_the_angle() {
        let n = 30_000;
        let c = Chirp {
            f0: 1.0 / 800.0,
            a: -0.2 / 800.0 / n as f64,
        };
        let mut p = pulses(&c, 2, 5.0, n);
        p.remove(10); // a missed pulse
        let s = speed_from_pulses(&p, 2, 0.2).unwrap();
        assert_eq!(s.gaps.len(), 1);
        let ang = pulse_angles(&s, 2).unwrap();
        let th0 = c.angle(s.pulses[0]);
        for (t, a) in s.pulses.iter().zip(&ang) {
            assert!((c.angle(*t) - th0 - a).abs() < 1e-9);
        }
        // the monitored shaft turns 0.25 times per tachometer revolution
        let x: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * 3.0 * 0.25 * c.angle(i as f64)).sin())
            .collect();
        // 3200 to 4000 samples per gear revolution, 4096 angle samples: no filter
        let r = resample_to_angle(&x, &s.pulses, &ang, 4096, 0.25).unwrap();
        assert_eq!(r.lowpass_nyquist, None);
        for (v, phi) in r.values.iter().zip(&r.angle_rev) {
            let exact = (2.0 * PI * 3.0 * (0.25 * th0 + phi)).sin();
            assert!((v - exact).abs() < 1e-4);
        }
    }

    #[test]
    fn coarse_angle_grids_are_low_passed_before_resampling() {
        // 1000 samples per rev at the lowest speed, 40 samples per rev: f_N = 20 orders
        let n = 40_000;
        let c = Chirp {
            f0: 1.0 / 1000.0,
            a: 0.2 / 1000.0 / n as f64,
        };
        let low = |i: f64| (2.0 * PI * 5.0 * c.angle(i)).cos();
        let x: Vec<f64> = (0..n)
            .map(|i| low(i as f64) + (2.0 * PI * 33.0 * c.angle(i as f64)).cos())
            .collect();
        let p = pulses(&c, 1, 1.0, n);
        let s = speed_from_pulses(&p, 1, 0.2).unwrap();
        let ang = pulse_angles(&s, 1).unwrap();
        let r = resample_to_angle(&x, &s.pulses, &ang, 40, 1.0).unwrap();
        let f_n = r.lowpass_nyquist.expect("filtered");
        assert!((f_n - 0.5 / r.step_range.0).abs() < 1e-15);
        assert!(
            (r.step_range.0 - 1000.0 / 40.0).abs() < 0.5, // the first pulse is one revolution in
            "{:?}",
            r.step_range
        );
        // order 33 would alias onto order 7; order 5 passes (0.8 f_N = 16 orders)
        let th0 = c.angle(s.pulses[0]);
        let k = r.values.len();
        let mut err = 0.0f64;
        for j in k / 10..9 * k / 10 {
            let exact = (2.0 * PI * 5.0 * (th0 + r.angle_rev[j])).cos();
            err = err.max((r.values[j] - exact).abs());
        }
        assert!(err < 0.02, "{err}");
        // without the filter the alias is there
        let unfiltered = {
            let knots: Vec<f64> = (0..n).map(|i| i as f64).collect();
            CubicSpline::not_a_knot(&knots, &x)
                .unwrap()
                .eval_many(&r.times)
        };
        let mut alias = 0.0f64;
        for j in k / 10..9 * k / 10 {
            let exact = (2.0 * PI * 5.0 * (th0 + r.angle_rev[j])).cos();
            alias = alias.max((unfiltered[j] - exact).abs());
        }
        assert!(alias > 0.5, "{alias}");
    }

    /// Mean speed of [`drifting_lines`], revolutions per sample.
    const DRIFT_F0: f64 = 1.0 / 2000.0;

    /// 60 000 samples of lines `(order, amplitude)` of a shaft at
    /// [`DRIFT_F0`] drifting ±15 % over 30 000 samples, with the exact angle
    /// (revolutions) and speed (revolutions per sample) as functions of the
    /// sample time.
    #[allow(clippy::type_complexity)]
    fn drifting_lines(
        lines: &[(f64, f64)],
    ) -> (Vec<f64>, Box<dyn Fn(f64) -> f64>, Box<dyn Fn(f64) -> f64>) {
        let (f0, amp, per) = (DRIFT_F0, 0.15, 30_000.0);
        let angle =
            move |t: f64| f0 * (t + amp * per / (2.0 * PI) * (1.0 - (2.0 * PI * t / per).cos()));
        let speed = move |t: f64| f0 * (1.0 + amp * (2.0 * PI * t / per).sin());
        let x: Vec<f64> = (0..60_000)
            .map(|i| {
                let a = angle(i as f64);
                lines
                    .iter()
                    .map(|&(o, c)| c * (2.0 * PI * o * a).cos())
                    .sum()
            })
            .collect();
        (x, Box::new(angle), Box::new(speed))
    }

    #[test]
    fn the_mesh_harmonic_track_follows_a_drifting_speed() {
        // a 16-tooth gear at 1/2000 rev per sample drifting ±15 %, mesh order 16
        let (x, angle, speed) = drifting_lines(&[(16.0, 1.0), (3.0, 0.3)]);
        let est = mesh_speed_track(&x, 16.0).unwrap();
        assert!((est.std_error - est.resolution / 12f64.sqrt()).abs() < 1e-18);
        for (c, f) in est.centres.iter().zip(&est.frequency) {
            let exact = 16.0 * speed(*c);
            // the frame's mean frequency: within a bin of the exact one
            assert!((f - exact).abs() < est.resolution, "{c}: {f} vs {exact}");
        }
        // the integrated angle tracks the true one to a small fraction of a revolution
        let a0 = angle(est.pulses[0]);
        for (t, r) in est.pulses.iter().zip(&est.pulse_revs) {
            assert!((angle(*t) - a0 - r).abs() < 0.02, "{t}");
        }
        assert!(mesh_speed_track(&x[..500], 16.0).is_err());
        assert!(mesh_speed_track(&x, 0.0).is_err());
    }

    #[test]
    fn a_nominal_speed_keeps_the_track_off_a_stronger_harmonic() {
        // the second mesh harmonic (order 32) twice as strong as the first
        let (x, _, speed) = drifting_lines(&[(16.0, 1.0), (32.0, 2.0)]);
        let f0 = DRIFT_F0;
        // without the nominal speed the strongest line is taken as order 16
        let wrong = mesh_speed_track(&x, 16.0).unwrap();
        let c = wrong.centres.len() / 2;
        let at = wrong.centres[c];
        assert!((wrong.frequency[c] - 32.0 * speed(at)).abs() < wrong.resolution);
        // with it (10 % off the true mean) the order-16 line is followed
        let est = mesh_speed_track_near(&x, 16.0, Some(1.1 * f0)).unwrap();
        for (c, f) in est.centres.iter().zip(&est.frequency) {
            let exact = 16.0 * speed(*c);
            assert!((f - exact).abs() < est.resolution, "{c}: {f} vs {exact}");
        }
        assert!(mesh_speed_track_near(&x, 16.0, Some(0.0)).is_err());
        // a nominal speed whose mesh line falls outside the frames' bins
        assert!(mesh_speed_track_near(&x, 16.0, Some(0.1)).is_err());
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(ShaftAngle::new(&[1.0, 2.0, 3.0], &[0.0, 1.0, 2.0]).is_err());
        assert!(ShaftAngle::new(&[1.0, 3.0, 2.0, 4.0], &[0.0, 1.0, 2.0, 3.0]).is_err());
        let a = ShaftAngle::new(&[0.0, 10.0, 20.0, 30.0], &[0.0, 1.0, 2.0, 3.0]).unwrap();
        assert!(a.grid_times(1, 1.0).is_err());
        assert!(a.grid_times(8, 0.0).is_err());
        let x = vec![0.0; 20];
        // pulses beyond the signal
        assert!(
            resample_to_angle(&x, &[0.0, 10.0, 20.0, 30.0], &[0.0, 1.0, 2.0, 3.0], 8, 1.0).is_err()
        );
        assert!(resample_to_angle(
            &[f64::NAN; 40],
            &[0.0, 10.0, 20.0, 30.0],
            &[0.0, 1.0, 2.0, 3.0],
            8,
            1.0
        )
        .is_err());
    }
}
