//! Tachometer pulses to instantaneous shaft speed (issue 25).
//!
//! Not from the paper (its rig recordings are analysed at the nominal
//! speed); the standard once-per-pulse method of order tracking:
//!
//! 1. **Pulses** ([`pulses_with_hysteresis`]): rising crossings of the mid
//!    level `m = (max + min)/2` with hysteresis — a pulse is counted only
//!    after the signal was below `m − h (max − min)/2` and then reaches
//!    `m + h (max − min)/2`, so noise around the mid level cannot count one
//!    edge twice (nor an edge at the very start, before the signal was
//!    seen low). Its time is the crossing of `m` itself, by linear
//!    interpolation between the two samples around it,
//!    `t = i + (m − x_i)/(x_{i+1} − x_i)` (in samples).
//! 2. **Outliers** ([`speed_from_pulses`]): with `Δ_k = t_{k+1} − t_k` and
//!    `M_k` the median of the intervals within 4 of `k`, a pulse that
//!    splits an interval (`Δ < (1 − tol) M`, a spurious pulse) is dropped,
//!    and an interval of about `q ≥ 2` medians (`|Δ/M − q| ≤ tol`, missed
//!    pulses) counts as `q` pulse periods; any other interval is an outlier
//!    and is left out. What was rejected is returned, for a warning.
//! 3. **Speed**: over an accepted interval of `q` pulse periods the shaft
//!    turns `q / P` revolutions (`P` pulses per revolution), so its mean
//!    speed is `q / (P Δ)` revolutions per sample, assigned to the
//!    interval's midpoint; for a speed that varies linearly in time this is
//!    the exact instantaneous speed at the midpoint. Between midpoints the
//!    speed is interpolated linearly, before the first and after the last
//!    it is held constant.
//!
//! **Conventions.** Times in samples, speeds in revolutions per sample
//! (multiply by `fs` for rev/s, i.e. Hz).

use crate::error::check_finite;
use crate::error::Error;

/// Rising mid-level crossings of `tach` with hysteresis `h` (a fraction of
/// the signal's range in `[0, 1)`), in samples (module docs, step 1).
pub fn pulses_with_hysteresis(tach: &[f64], h: f64) -> Result<Vec<f64>, Error> {
    check_finite(tach)?;
    if !(0.0..1.0).contains(&h) {
        return Err(Error::InvalidParameter {
            name: "hysteresis",
            reason: format!("must be in [0, 1), got {h}"),
        });
    }
    let mx = tach.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mn = tach.iter().copied().fold(f64::INFINITY, f64::min);
    if mx <= mn {
        return Err(Error::InvalidPulses {
            reason: format!("the tachometer signal is constant ({mx}), so it has no pulses"),
        });
    }
    let mid = 0.5 * (mx + mn);
    let half = 0.5 * h * (mx - mn);
    let (lo, hi) = (mid - half, mid + half);
    let mut out = Vec::new();
    // armed once the signal has been below the low threshold
    let mut armed = false;
    for i in 0..tach.len() {
        let x = tach[i];
        if x < lo || (h == 0.0 && x < mid) {
            armed = true;
        } else if armed && x >= hi {
            armed = false;
            // the mid-level crossing at or before i
            let mut j = i;
            while j > 0 && tach[j - 1] >= mid {
                j -= 1;
            }
            if j == 0 {
                continue;
            }
            let (a, b) = (tach[j - 1], tach[j]);
            out.push((j - 1) as f64 + (mid - a) / (b - a));
        }
    }
    Ok(out)
}

/// The instantaneous speed of a shaft from its pulse times (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Speed {
    /// The accepted pulse times (samples).
    pub pulses: Vec<f64>,
    /// Pulses dropped as spurious (samples).
    pub rejected_pulses: Vec<f64>,
    /// Intervals left out as outliers: (start, end) in samples.
    pub rejected_intervals: Vec<(f64, f64)>,
    /// Intervals that spanned missed pulses: (start, end, pulse periods).
    pub gaps: Vec<(f64, f64, usize)>,
    /// Midpoints of the accepted intervals (samples).
    pub at: Vec<f64>,
    /// Mean speed over each accepted interval (revolutions per sample).
    pub rev_per_sample: Vec<f64>,
}

impl Speed {
    /// The speed at every sample `0..n` (revolutions per sample), linear
    /// between interval midpoints and constant beyond them.
    pub fn per_sample(&self, n: usize) -> Vec<f64> {
        let (at, v) = (&self.at, &self.rev_per_sample);
        let mut out = Vec::with_capacity(n);
        let mut k = 0;
        for i in 0..n {
            let t = i as f64;
            while k + 1 < at.len() && at[k + 1] <= t {
                k += 1;
            }
            out.push(if t <= at[0] {
                v[0]
            } else if k + 1 >= at.len() {
                v[v.len() - 1]
            } else {
                let w = (t - at[k]) / (at[k + 1] - at[k]);
                v[k] + w * (v[k + 1] - v[k])
            });
        }
        out
    }

    /// `true` when some pulse or interval was rejected (for a warning).
    pub fn has_rejections(&self) -> bool {
        !self.rejected_pulses.is_empty() || !self.rejected_intervals.is_empty()
    }
}

fn local_median(d: &[f64], k: usize) -> f64 {
    let lo = k.saturating_sub(4);
    let hi = (k + 5).min(d.len());
    let mut w: Vec<f64> = d[lo..hi].to_vec();
    w.sort_by(f64::total_cmp);
    let m = w.len();
    if m % 2 == 1 {
        w[m / 2]
    } else {
        0.5 * (w[m / 2 - 1] + w[m / 2])
    }
}

/// The shaft speed from pulse times with `pulses_per_rev` pulses per
/// revolution, rejecting outliers at the relative tolerance `tol` in
/// `(0, 0.5)` (module docs, steps 2 and 3).
pub fn speed_from_pulses(pulses: &[f64], pulses_per_rev: usize, tol: f64) -> Result<Speed, Error> {
    if pulses_per_rev == 0 {
        return Err(Error::InvalidParameter {
            name: "pulses_per_rev",
            reason: "must be at least 1".into(),
        });
    }
    if !(tol > 0.0 && tol < 0.5) {
        return Err(Error::InvalidParameter {
            name: "tol",
            reason: format!("must be in (0, 0.5), got {tol}"),
        });
    }
    check_finite(pulses)?;
    if pulses.windows(2).any(|w| w[1] <= w[0]) {
        return Err(Error::InvalidPulses {
            reason: "the pulse times are not strictly increasing".into(),
        });
    }
    // step 2a: drop spurious pulses (those that make an interval too short)
    let mut kept: Vec<f64> = pulses.to_vec();
    let mut rejected_pulses = Vec::new();
    loop {
        if kept.len() < 3 {
            break;
        }
        let d: Vec<f64> = kept.windows(2).map(|w| w[1] - w[0]).collect();
        let short = (0..d.len()).find(|&k| d[k] < (1.0 - tol) * local_median(&d, k));
        let Some(k) = short else { break };
        // of the interval's two pulses drop the one whose removal leaves the
        // merged interval nearest the median
        let m = local_median(&d, k);
        let merged_left = if k > 0 {
            d[k - 1] + d[k]
        } else {
            f64::INFINITY
        };
        let merged_right = if k + 1 < d.len() {
            d[k] + d[k + 1]
        } else {
            f64::INFINITY
        };
        let drop = if (merged_left - m).abs() <= (merged_right - m).abs() {
            k
        } else {
            k + 1
        };
        rejected_pulses.push(kept.remove(drop));
    }
    if kept.len() < 2 {
        return Err(Error::InvalidPulses {
            reason: format!(
                "{} pulse(s) remain after rejecting outliers, and a speed needs at least 2",
                kept.len()
            ),
        });
    }
    // step 2b and 3: intervals in whole pulse periods
    let d: Vec<f64> = kept.windows(2).map(|w| w[1] - w[0]).collect();
    let mut at = Vec::new();
    let mut v = Vec::new();
    let mut gaps = Vec::new();
    let mut rejected_intervals = Vec::new();
    for k in 0..d.len() {
        let m = local_median(&d, k);
        let ratio = d[k] / m;
        let q = ratio.round();
        if q < 1.0 || (ratio - q).abs() > tol * q.max(1.0) {
            rejected_intervals.push((kept[k], kept[k + 1]));
            continue;
        }
        let q = q as usize;
        if q > 1 {
            gaps.push((kept[k], kept[k + 1], q));
        }
        at.push(0.5 * (kept[k] + kept[k + 1]));
        v.push(q as f64 / (pulses_per_rev as f64 * d[k]));
    }
    if at.is_empty() {
        return Err(Error::InvalidPulses {
            reason: "every pulse interval is an outlier".into(),
        });
    }
    Ok(Speed {
        pulses: kept,
        rejected_pulses,
        rejected_intervals,
        gaps,
        at,
        rev_per_sample: v,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A square-ish tachometer: a sine through `tanh`, phase `phi(i)`, pulses
    /// (rising zero crossings) at `phi = 2 pi k`.
    fn tach(n: usize, phi: impl Fn(f64) -> f64) -> Vec<f64> {
        (0..n).map(|i| (3.0 * phi(i as f64).sin()).tanh()).collect()
    }

    #[test]
    fn pulses_of_a_constant_speed_are_at_their_closed_form_times() {
        // 1 pulse every 100.25 samples, phase offset so crossings fall between samples
        let f = 1.0 / 100.25;
        let x = tach(5000, |t| 2.0 * PI * f * (t - 0.3));
        let p = pulses_with_hysteresis(&x, 0.2).unwrap();
        // the edge at 0.3 comes before the signal was ever below the low
        // threshold, so it is not a pulse: 49 of the 50 edges count
        assert_eq!(p.len(), 49);
        for (k, t) in p.iter().enumerate() {
            let exact = 0.3 + (k + 1) as f64 / f;
            // linear interpolation of a steep tanh edge
            assert!((t - exact).abs() < 2e-3, "pulse {k}: {t} vs {exact}");
        }
    }

    #[test]
    fn hysteresis_ignores_noise_at_the_mid_level() {
        // a slow ramp edge with a ripple around the mid level: one pulse per edge
        let mut x = Vec::new();
        for _ in 0..5 {
            x.extend(std::iter::repeat_n(0.0, 20));
            for j in 0..20 {
                let ramp = j as f64 / 19.0;
                let ripple = if (8..12).contains(&j) {
                    0.08 * if j % 2 == 0 { 1.0 } else { -1.0 }
                } else {
                    0.0
                };
                x.push(ramp + ripple);
            }
            x.extend(std::iter::repeat_n(1.0, 20));
        }
        assert_eq!(pulses_with_hysteresis(&x, 0.3).unwrap().len(), 5);
        assert!(pulses_with_hysteresis(&x, 0.0).unwrap().len() > 5);
    }

    #[test]
    fn a_linearly_rising_speed_is_exact_at_interval_midpoints() {
        // f(t) = f0 + a t cycles per sample: phase 2 pi (f0 t + a t^2 / 2)
        let (f0, a) = (1.0 / 200.0, 1.0 / 200.0 / 40_000.0);
        let ppr = 4;
        let n = 40_000;
        let x = tach(n, |t| 2.0 * PI * (f0 * t + 0.5 * a * t * t));
        let p = pulses_with_hysteresis(&x, 0.2).unwrap();
        let s = speed_from_pulses(&p, ppr, 0.2).unwrap();
        assert!(!s.has_rejections());
        for (t, v) in s.at.iter().zip(&s.rev_per_sample) {
            let exact = (f0 + a * t) / ppr as f64;
            assert!((v / exact - 1.0).abs() < 1e-4, "at {t}: {v} vs {exact}");
        }
        let per = s.per_sample(n);
        let mid = n / 2;
        let exact = (f0 + a * mid as f64) / ppr as f64;
        assert!((per[mid] / exact - 1.0).abs() < 1e-4);
    }

    #[test]
    fn spurious_and_missed_pulses_are_handled() {
        let mut p: Vec<f64> = (0..40).map(|k| 10.0 + 50.0 * k as f64).collect();
        p.insert(11, 10.0 + 50.0 * 10.0 + 7.0); // a spurious pulse 7 samples after pulse 10
        p.remove(25); // pulse 24 missed (index shifted by the insertion)
        let s = speed_from_pulses(&p, 1, 0.2).unwrap();
        assert_eq!(s.rejected_pulses, [517.0]);
        assert_eq!(s.gaps.len(), 1);
        assert_eq!(s.gaps[0].2, 2);
        for v in &s.rev_per_sample {
            assert!((v - 1.0 / 50.0).abs() < 1e-12, "{v}");
        }
        assert!(s.has_rejections());
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(pulses_with_hysteresis(&[1.0; 10], 0.1).is_err());
        assert!(pulses_with_hysteresis(&[0.0, 1.0], 1.0).is_err());
        assert!(speed_from_pulses(&[1.0, 2.0], 0, 0.1).is_err());
        assert!(speed_from_pulses(&[2.0, 1.0], 1, 0.1).is_err());
        assert!(speed_from_pulses(&[1.0], 1, 0.1).is_err());
        assert!(speed_from_pulses(&[1.0, 2.0], 1, 0.7).is_err());
    }
}
