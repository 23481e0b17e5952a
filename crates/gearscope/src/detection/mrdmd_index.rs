//! Events and the damage index of the mrDMD residual envelope (paper
//! Algorithm 2 output, automated as section 4.1 'Automation' asks).
//!
//! Input: the instantaneous amplitude `e_k = |H(r_0)|_k` of the residual and
//! what is known of the gear's rotation ([`GearContext`]).
//!
//! 1. **Robust level.** `m = median(e)`, noise `σ = 1.4826 · MAD(e)` (the
//!    normal-consistent median absolute deviation).
//! 2. **Events.** Peaks of `e` in the manner of `scipy.signal.find_peaks`
//!    ([`sigproc::peaks::find_peaks`]): prominence `≥ min_strength · σ`,
//!    width at half prominence `≤ max_width_mesh` mesh periods (an impact is
//!    short; slow swells of the envelope are not tooth events), and at least a
//!    quarter mesh period apart. Strength = prominence / σ.
//! 3. **Periodicity (synchronous envelope).** With the gear angle `θ_k`
//!    (given, or `k · 360 / N_rev` with `N_rev` known or estimated from the
//!    envelope's autocorrelation), every revolution `ρ = ⌊θ/360⌋` contributes
//!    `M_ρ(φ) = max { e_k : |θ_k mod 360 − φ| ≤ w }` on a 1° grid `φ`
//!    (`w` = half the angular tolerance, circular); the synchronous envelope is
//!    `S(φ) = mean_ρ M_ρ(φ)` over the revolutions that cover `φ` completely.
//!    An impulse that repeats once per revolution keeps its height in `S`; one
//!    that does not is divided by the number of revolutions.
//! 4. **Location.** `φ* = argmax S` finds the periodic response; within
//!    its window the strongest degree `φ_p` of the per-degree envelope
//!    `P(φ) = mean_ρ max { e_k : ⌊θ_k mod 360⌋ = φ }` is the response's
//!    peak. A crack is a stiffness change over an angular window, and the
//!    response has two transients, where the cracked tooth enters the mesh
//!    and where it leaves; the larger is often the exit (on the simulator,
//!    the window `[67°, 72°)` answers at 67° and, mostly stronger, at 72°).
//!    So the located degree is the **onset**: the earliest degree `φ_o` in
//!    the quarter mesh period before `φ_p` that is a local maximum of `P` (a
//!    response of its own, not the rising flank of the peak's), repeats
//!    (in more than half of the revolutions that cover both degrees, that
//!    revolution's excess there is at least `ONSET_FRACTION` of its excess
//!    at `φ_p` and at least `min_strength · σ`), and has
//!    `P(φ_o) − m ≥ ONSET_FRACTION · (P(φ_p) − m)` and
//!    `P(φ_o) − m ≥ min_strength · σ` (responses closer than a quarter mesh
//!    period belong to the same tooth; [`ONSET_FRACTION`] = 0.2), else
//!    `φ_p` itself. The location is refined to the amplitude-weighted
//!    circular mean of each revolution's maximum angle within ±1.5° of that
//!    degree's centre (of the revolutions whose maximum stands out), so one
//!    revolution's weaker ringing does not pull it. The periodicity test
//!    passes when at least two revolutions have an event within the
//!    tolerance of the location.
//! 5. **Damage index** `D = kurt(e²) = mean((e² − mean e²)⁴) / var(e²)²`, the
//!    (Pearson, biased — `scipy.stats.kurtosis(e**2, fisher=False)`) kurtosis
//!    of the squared envelope: scale-free, and large when a few short impacts
//!    carry the envelope's energy. Chosen over the synchronous peak-to-median
//!    ratio `max S / m` (kept as a feature) because on the simulator's
//!    turbulent scenarios the healthy gear rattles through its backlash and
//!    those impacts inflate `S`: on the evaluation grid (docs/detection.md,
//!    594 recordings) the mean scenario AUC is 0.954 / 0.843 (5 / 13 m/s) for
//!    the kurtosis against 0.842 / 0.729 for the ratio, 0.886 / 0.762 for the
//!    peak-to-median ratio and 0.952 / 0.845 for the crest factor.
//!
//! Secondary statistics (for the report, not the verdict): synchronous
//! peak-to-median ratio, peak-to-median ratio `max e / m`, crest factor of
//! `e`, event and periodic-revolution counts.

use std::collections::BTreeMap;

use sigproc::peaks::{find_peaks, Bound, FindPeaks};

use super::{Event, GearContext, Indicator, Method};

/// Errors of the index computation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IndexError {
    /// Too short an envelope.
    #[error("the envelope has {0} samples; the damage index needs at least 16")]
    TooShort(usize),
    /// NaN or infinite values.
    #[error("the envelope contains a value that is not a finite number at sample {0}")]
    NotFinite(usize),
    /// An option out of range.
    #[error("{0}")]
    Invalid(String),
    /// From the signal-processing routines.
    #[error(transparent)]
    Signal(#[from] sigproc::Error),
}

/// The onset rule of the location (module documentation, step 4): an
/// earlier response within a quarter mesh period before the strongest one
/// is taken as the same tooth's onset when its excess over the envelope's
/// median is at least this fraction of the strongest one's (and stands out
/// of the noise like an event).
pub const ONSET_FRACTION: f64 = 0.2;

/// Parameters of [`mrdmd_indicator`].
#[derive(Debug, Clone, PartialEq)]
pub struct IndexOptions {
    /// Minimum event prominence in robust noise units σ.
    pub min_strength: f64,
    /// Maximum event width (at half prominence) in mesh periods.
    pub max_width_mesh: f64,
    /// Angular tolerance (degrees, full width) of the periodicity test and
    /// of the synchronous envelope's window.
    pub tolerance_deg: f64,
}

impl Default for IndexOptions {
    fn default() -> Self {
        IndexOptions {
            min_strength: 6.0,
            max_width_mesh: 0.5,
            tolerance_deg: 5.0,
        }
    }
}

/// How the revolution length was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RevolutionSource {
    /// From the angle column.
    AngleColumn,
    /// Given (rotation rate or tachometer).
    Given,
    /// Estimated from the envelope autocorrelation.
    Estimated,
}

/// The full outcome of [`mrdmd_indicator`].
#[derive(Debug, Clone, PartialEq)]
pub struct MrdmdAnalysis {
    /// The indicator (index, location, events, features).
    pub indicator: Indicator,
    /// Synchronous envelope `S(φ)` on the 1° grid (NaN where no revolution
    /// covers φ).
    pub synchronous: Vec<f64>,
    /// Revolution length in samples that was used.
    pub samples_per_rev: f64,
    /// Where it came from.
    pub revolution_source: RevolutionSource,
    /// Revolutions with an event within tolerance of the located angle.
    pub periodic_revolutions: usize,
    /// The periodicity test: at least two such revolutions.
    pub periodic: bool,
    /// Robust noise level σ of the envelope.
    pub noise: f64,
    /// Median of the envelope.
    pub median: f64,
}

/// Wraps an angle to `[0, 360)`.
pub fn wrap360(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

/// Circular distance of two angles in degrees, in `[0, 180]`.
pub fn angular_distance(a: f64, b: f64) -> f64 {
    let d = wrap360(a - b);
    d.min(360.0 - d)
}

/// The revolution length that maximises the autocorrelation of `e − mean e`
/// over lags `[len/6, len/2]` (at least two revolutions must fit in the
/// record for a periodicity to be visible at all).
pub fn estimate_revolution(e: &[f64]) -> Option<f64> {
    let n = e.len();
    let (lo, hi) = (n / 6, n / 2);
    if lo < 2 || hi <= lo {
        return None;
    }
    let mean = e.iter().sum::<f64>() / n as f64;
    let c: Vec<f64> = e.iter().map(|v| v - mean).collect();
    let acf = |lag: usize| -> f64 {
        c[..n - lag]
            .iter()
            .zip(&c[lag..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / (n - lag) as f64
    };
    let mut best = (lo, f64::NEG_INFINITY);
    for lag in lo..=hi {
        let v = acf(lag);
        if v > best.1 {
            best = (lag, v);
        }
    }
    (best.1 > 0.0).then_some(best.0 as f64)
}

/// Events, damage index and located fault angle of an mrDMD residual
/// envelope (see the module documentation for the definitions).
pub fn mrdmd_indicator(
    envelope: &[f64],
    ctx: &GearContext,
    opts: &IndexOptions,
) -> Result<MrdmdAnalysis, IndexError> {
    let e = envelope;
    if e.len() < 16 {
        return Err(IndexError::TooShort(e.len()));
    }
    if let Some(i) = e.iter().position(|v| !v.is_finite()) {
        return Err(IndexError::NotFinite(i));
    }
    if e.iter().all(|&v| v == 0.0) {
        return Err(IndexError::Invalid(
            "the residual's envelope is zero everywhere (the slow modes reconstruct the whole signal, as for a constant or all-zero input), so there is nothing to index".into(),
        ));
    }
    if !(opts.min_strength > 0.0 && opts.max_width_mesh > 0.0 && opts.tolerance_deg > 0.0) {
        return Err(IndexError::Invalid(
            "the event strength, width and angular tolerance must be positive".into(),
        ));
    }
    let median = sigproc::stats::median(e)?;
    let mut noise = 1.4826 * sigproc::stats::mad(e)?;
    if !(noise > 0.0) {
        // a (piecewise) constant envelope: fall back to its spread
        noise = sigproc::stats::rms(e)?.max(f64::MIN_POSITIVE);
    }

    // revolution and angles
    let (samples_per_rev, revolution_source) = match (&ctx.angle_deg, ctx.samples_per_rev) {
        (Some(_), _) => (
            ctx.samples_per_rev()
                .ok_or_else(|| IndexError::Invalid("the angle column does not advance".into()))?,
            RevolutionSource::AngleColumn,
        ),
        (None, Some(s)) => (s, RevolutionSource::Given),
        (None, None) => (
            estimate_revolution(e).ok_or_else(|| {
                IndexError::Invalid(
                    "the revolution length is unknown and cannot be estimated from so short an envelope; give an angle column or the samples per revolution".into(),
                )
            })?,
            RevolutionSource::Estimated,
        ),
    };
    if !(samples_per_rev > 1.0 && samples_per_rev.is_finite()) {
        return Err(IndexError::Invalid(format!(
            "the revolution length must be more than one sample, got {samples_per_rev}"
        )));
    }
    if ctx.angle_deg.as_ref().is_some_and(|a| a.len() < e.len()) {
        return Err(IndexError::Invalid(format!(
            "the angle column has fewer samples than the envelope ({})",
            e.len()
        )));
    }
    let angle = |k: usize| -> f64 {
        match &ctx.angle_deg {
            Some(a) => a[k],
            None => k as f64 * 360.0 / samples_per_rev,
        }
    };
    let mesh = ctx
        .teeth
        .map(|t| samples_per_rev / t as f64)
        .unwrap_or(samples_per_rev / 16.0);

    // events
    let peaks = find_peaks(
        e,
        &FindPeaks {
            prominence: Some(Bound::min(opts.min_strength * noise)),
            width: Some(Bound::range(0.0, opts.max_width_mesh * mesh)),
            distance: Some((mesh / 4.0).max(1.0)),
            ..FindPeaks::default()
        },
    )?;
    let prominences = peaks.prominences.clone().unwrap_or_default();
    let events: Vec<Event> = peaks
        .indices
        .iter()
        .zip(&prominences)
        .map(|(&k, &p)| Event {
            sample: k,
            time: ctx.dt.map(|dt| k as f64 * dt),
            angle_deg: Some(angle(k)),
            amplitude: e[k],
            strength: p / noise,
        })
        .collect();

    // synchronous envelope on the 1° grid
    let half = opts.tolerance_deg / 2.0;
    let first = angle(0);
    let last = angle(e.len() - 1);
    let (lo_rev, hi_rev) = (
        (first.min(last) / 360.0).floor() as i64,
        (first.max(last) / 360.0).floor() as i64,
    );
    let n_rev = (hi_rev - lo_rev + 1) as usize;
    // per revolution and degree: the maximum over that degree's samples
    let mut per_degree = vec![vec![f64::NAN; 360]; n_rev];
    for (k, &v) in e.iter().enumerate() {
        let a = angle(k);
        let r = ((a / 360.0).floor() as i64 - lo_rev) as usize;
        let d = (wrap360(a).floor() as usize).min(359);
        let slot = &mut per_degree[r][d];
        if slot.is_nan() || v > *slot {
            *slot = v;
        }
    }
    // Fewer than 360 samples per revolution leave degrees without a sample
    // between two samples that span them; there the envelope is the linear
    // interpolation at the degree's centre (degrees that hold a sample keep
    // their maximum, so finer sampling gives the same result as before).
    for k in 0..e.len().saturating_sub(1) {
        let (a0, a1) = (angle(k), angle(k + 1));
        let (lo, hi) = (a0.min(a1), a0.max(a1));
        if !(hi - lo > 0.0) || !(hi - lo).is_finite() {
            continue;
        }
        let mut c = (lo - 0.5).ceil() + 0.5; // first degree centre ≥ lo
        while c < hi {
            let r = ((c / 360.0).floor() as i64 - lo_rev) as usize;
            let d = (wrap360(c).floor() as usize).min(359);
            if let Some(slot) = per_degree.get_mut(r).map(|rev| &mut rev[d]) {
                if slot.is_nan() {
                    *slot = e[k] + (e[k + 1] - e[k]) * (c - a0) / (a1 - a0);
                }
            }
            c += 1.0;
        }
    }
    let w = half.ceil() as i64;
    let mut synchronous = vec![f64::NAN; 360];
    for (phi, s) in synchronous.iter_mut().enumerate() {
        let mut sum = 0.0;
        let mut count = 0usize;
        for rev in &per_degree {
            // the window must be completely covered by this revolution
            let mut m = f64::NEG_INFINITY;
            let mut covered = true;
            for off in -w..=w {
                let d = (phi as i64 + off).rem_euclid(360) as usize;
                if rev[d].is_nan() {
                    covered = false;
                    break;
                }
                m = m.max(rev[d]);
            }
            if covered {
                sum += m;
                count += 1;
            }
        }
        if count > 0 {
            *s = sum / count as f64;
        }
    }
    let (phi_star, s_max) = synchronous
        .iter()
        .enumerate()
        .filter(|(_, v)| !v.is_nan())
        .fold((0usize, f64::NEG_INFINITY), |acc, (i, &v)| {
            if v > acc.1 {
                (i, v)
            } else {
                acc
            }
        });
    if !s_max.is_finite() {
        return Err(IndexError::Invalid(
            "no revolution covers a whole angular window; the record is too short".into(),
        ));
    }
    let synchronous_ratio = if median > 0.0 {
        s_max / median
    } else {
        f64::INFINITY
    };

    // Location: the strongest degree of the window around φ* in the
    // per-degree synchronous envelope P(φ) = mean_ρ (max of e over degree φ
    // of revolution ρ), then the onset of that response (the module
    // documentation, step 4), refined to the amplitude-weighted circular mean
    // of the revolutions' maxima around it.
    let per_degree_mean: Vec<f64> = (0..360)
        .map(|d| {
            let (sum, count) = per_degree
                .iter()
                .filter(|rev| !rev[d].is_nan())
                .fold((0.0, 0usize), |(s, c), rev| (s + rev[d], c + 1));
            if count > 0 {
                sum / count as f64
            } else {
                f64::NAN
            }
        })
        .collect();
    let degree = |phi: i64| phi.rem_euclid(360) as usize;
    let peak_degree = (-w..=w)
        .map(|off| degree(phi_star as i64 + off))
        .filter(|&d| per_degree_mean[d].is_finite())
        .fold(phi_star, |best, d| {
            if per_degree_mean[d] > per_degree_mean[best] || per_degree_mean[best].is_nan() {
                d
            } else {
                best
            }
        });
    let peak_excess = per_degree_mean[peak_degree] - median;
    let onset_span = (360.0 / ctx.teeth.unwrap_or(16).max(1) as f64 / 4.0).floor() as i64;
    let onset_degree = (1..=onset_span)
        .rev()
        .map(|back| degree(peak_degree as i64 - back))
        .find(|&d| {
            // a response of its own (a local maximum of P), not the rising
            // flank of the peak's
            let p = per_degree_mean[d];
            let below = |n: usize| !(per_degree_mean[n] > p);
            let own = below(degree(d as i64 - 1)) && below(degree(d as i64 + 1));
            let excess = p - median;
            // and repeating: in most revolutions that cover both degrees,
            // that revolution's response there is a fraction of its peak's
            let (covering, repeating) = per_degree
                .iter()
                .filter(|rev| !rev[d].is_nan() && !rev[peak_degree].is_nan())
                .fold((0usize, 0usize), |(c, r), rev| {
                    let x = rev[d] - median;
                    let repeats = x >= ONSET_FRACTION * (rev[peak_degree] - median)
                        && x >= opts.min_strength * noise;
                    (c + 1, r + repeats as usize)
                });
            own && 2 * repeating > covering
                && excess >= ONSET_FRACTION * peak_excess
                && excess >= opts.min_strength * noise
        })
        .unwrap_or(peak_degree);
    let centre = onset_degree as f64 + 0.5;
    let mut best_per_rev: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
    for (k, &v) in e.iter().enumerate() {
        let a = angle(k);
        if angular_distance(wrap360(a), centre) <= 1.5 {
            let r = (a / 360.0).floor() as i64;
            let entry = best_per_rev.entry(r).or_insert((f64::NEG_INFINITY, 0.0));
            if v > entry.0 {
                *entry = (v, wrap360(a));
            }
        }
    }
    // revolutions without an impulse there would pull the mean towards their
    // ripple maxima: use those whose maximum stands out (if any does)
    let floor = median + opts.min_strength * noise;
    let standing: Vec<(f64, f64)> = best_per_rev
        .values()
        .copied()
        .filter(|p| p.0 >= floor)
        .collect();
    let chosen: Vec<(f64, f64)> = if standing.is_empty() {
        best_per_rev.values().copied().collect()
    } else {
        standing
    };
    let (sx, sy) = chosen.iter().fold((0.0, 0.0), |(x, y), &(v, a)| {
        let t = a.to_radians();
        let weight = v.max(0.0);
        (x + weight * t.cos(), y + weight * t.sin())
    });
    let location = if sx == 0.0 && sy == 0.0 {
        centre
    } else {
        wrap360(sy.atan2(sx).to_degrees())
    };

    // periodicity test
    let mut revs_with_event: Vec<i64> = events
        .iter()
        .filter(|ev| {
            angular_distance(wrap360(ev.angle_deg.unwrap_or(0.0)), location) <= opts.tolerance_deg
        })
        .map(|ev| (ev.angle_deg.unwrap_or(0.0) / 360.0).floor() as i64)
        .collect();
    revs_with_event.sort_unstable();
    revs_with_event.dedup();
    let periodic_revolutions = revs_with_event.len();

    let squared: Vec<f64> = e.iter().map(|v| v * v).collect();
    // a constant envelope has no impulsiveness: index 0 (scipy gives NaN,
    // sigproc an error; the input is known to be finite here)
    let damage_index = match sigproc::stats::kurtosis(&squared, false, true) {
        Ok(k) if k.is_finite() => k,
        _ => 0.0,
    };
    let peak = e.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let mut features = BTreeMap::new();
    features.insert("squared_envelope_kurtosis".into(), damage_index);
    features.insert("synchronous_peak_ratio".into(), synchronous_ratio);
    features.insert(
        "peak_to_median".into(),
        if median > 0.0 {
            peak / median
        } else {
            f64::INFINITY
        },
    );
    features.insert("crest_factor".into(), sigproc::stats::crest_factor(e)?);
    features.insert("synchronous_peak".into(), s_max);
    features.insert("envelope_median".into(), median);
    features.insert("noise_sigma".into(), noise);
    features.insert("periodic_revolutions".into(), periodic_revolutions as f64);
    features.insert("events".into(), events.len() as f64);

    Ok(MrdmdAnalysis {
        indicator: Indicator {
            method: Method::Mrdmd,
            damage_index,
            location_deg: Some(location),
            events,
            features,
        },
        synchronous,
        samples_per_rev,
        revolution_source,
        periodic_revolutions,
        periodic: periodic_revolutions >= 2,
        noise,
        median,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Envelope-like test signal: a floor with small mesh ripple, and
    /// impulses of height `h` at `angles` (degrees, cumulative).
    fn envelope(n: usize, spr: f64, impulses: &[(f64, f64)]) -> Vec<f64> {
        let mesh = spr / 16.0;
        let mut e: Vec<f64> = (0..n)
            .map(|k| 1.0 + 0.1 * (2.0 * std::f64::consts::PI * k as f64 / mesh).cos())
            .collect();
        for &(a, h) in impulses {
            let c = a / 360.0 * spr;
            for (k, v) in e.iter_mut().enumerate() {
                let x = (k as f64 - c) / 4.0;
                *v += h * (-x * x).exp();
            }
        }
        e
    }

    fn ctx(spr: f64) -> GearContext {
        GearContext {
            angle_deg: None,
            samples_per_rev: Some(spr),
            teeth: Some(16),
            dt: Some(0.06),
        }
    }

    #[test]
    fn a_once_per_revolution_impulse_is_found_located_and_periodic() {
        let spr = 3351.0;
        let n = 8001; // 860°
        let e = envelope(n, spr, &[(69.0, 5.0), (429.0, 5.0), (789.0, 5.0)]);
        let a = mrdmd_indicator(&e, &ctx(spr), &IndexOptions::default()).unwrap();
        let loc = a.indicator.location_deg.unwrap();
        assert!(angular_distance(loc, 69.0) < 0.5, "located at {loc}");
        assert!(a.periodic);
        assert_eq!(a.periodic_revolutions, 3);
        assert_eq!(a.indicator.events.len(), 3);
        for (ev, want) in a.indicator.events.iter().zip([69.0, 429.0, 789.0]) {
            assert!((ev.angle_deg.unwrap() - want).abs() < 0.2);
            assert!(ev.strength > 6.0);
        }
        // S(φ*) ≈ 1 + ripple + 5, median ≈ 1
        assert!(
            a.indicator.damage_index > 5.0,
            "{}",
            a.indicator.damage_index
        );
    }

    /// Impulses of height `h` at `deg` in every one of three revolutions.
    fn every_revolution(pairs: &[(f64, f64)]) -> Vec<(f64, f64)> {
        (0..3)
            .flat_map(|r| pairs.iter().map(move |&(d, h)| (d + 360.0 * r as f64, h)))
            .collect()
    }

    #[test]
    fn a_crack_windows_entry_is_located_before_its_stronger_exit() {
        // entry at 67° with 30 % of the exit's height at 72°: the onset
        let spr = 3351.0;
        let e = envelope(8001, spr, &every_revolution(&[(67.0, 1.5), (72.0, 5.0)]));
        let a = mrdmd_indicator(&e, &ctx(spr), &IndexOptions::default()).unwrap();
        let loc = a.indicator.location_deg.unwrap();
        assert!(angular_distance(loc, 67.0) < 0.3, "located at {loc}");
        assert!(a.periodic);
    }

    #[test]
    fn a_much_weaker_or_distant_earlier_response_is_not_the_onset() {
        let spr = 3351.0;
        // 16 % of the peak (above the noise floor, below ONSET_FRACTION)
        let weak = envelope(8001, spr, &every_revolution(&[(67.0, 0.8), (72.0, 5.0)]));
        // as strong as the peak's 60 %, but 12° before it: more than a
        // quarter mesh period (5.6°), another response
        let distant = envelope(8001, spr, &every_revolution(&[(60.0, 3.0), (72.0, 5.0)]));
        for e in [weak, distant] {
            let a = mrdmd_indicator(&e, &ctx(spr), &IndexOptions::default()).unwrap();
            let loc = a.indicator.location_deg.unwrap();
            assert!(angular_distance(loc, 72.0) < 0.3, "located at {loc}");
        }
    }

    #[test]
    fn one_revolutions_weaker_ringing_does_not_pull_the_location() {
        // revolutions 0 and 1 answer at 72°, revolution 2 only weakly, with
        // its own maximum at 73.2°: the weighted mean stays near 72° (an
        // unweighted mean of the three maxima would be 72.4°)
        let spr = 3351.0;
        let e = envelope(
            8001,
            spr,
            &[(72.0, 5.0), (432.0, 5.0), (792.0, 0.8), (793.2, 1.0)],
        );
        let a = mrdmd_indicator(&e, &ctx(spr), &IndexOptions::default()).unwrap();
        let loc = a.indicator.location_deg.unwrap();
        assert!(angular_distance(loc, 72.0) < 0.15, "located at {loc}");
    }

    #[test]
    fn fewer_samples_per_revolution_than_degrees_still_give_an_index() {
        // 160 samples per revolution (2.25° per sample): degrees between
        // samples are interpolated instead of leaving every window uncovered
        let spr = 160.0;
        let n = 480; // three revolutions
        let mut e = envelope(n, spr, &[]);
        for rev in 0..3 {
            e[rev * 160 + 50] += 6.0; // 112.5° in every revolution
        }
        let a = mrdmd_indicator(&e, &ctx(spr), &IndexOptions::default()).unwrap();
        let loc = a.indicator.location_deg.unwrap();
        assert!(angular_distance(loc, 112.5) < 3.0, "located at {loc}");
        assert!(a.periodic, "{a:?}");
        assert!(a.synchronous.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn finer_sampling_is_unchanged_by_the_interpolation() {
        // with at least one sample in every degree nothing is interpolated:
        // the synchronous envelope is the per-degree maximum of the samples
        let spr = 3351.0;
        let e = envelope(8001, spr, &[(69.0, 5.0), (429.0, 5.0)]);
        let a = mrdmd_indicator(&e, &ctx(spr), &IndexOptions::default()).unwrap();
        let deg_max = |rev: usize, d: usize| {
            (0..e.len())
                .filter(|&k| {
                    let ang = k as f64 * 360.0 / spr;
                    (ang / 360.0).floor() as usize == rev && (ang % 360.0).floor() as usize == d
                })
                .map(|k| e[k])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        // φ = 180 with w = 3 (tolerance 5°): revolutions 0 and 1 cover it
        let want = ((0..2)
            .map(|r| {
                (177..=183)
                    .map(|d| deg_max(r, d))
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .sum::<f64>())
            / 2.0;
        assert_eq!(a.synchronous[180], want);
    }

    #[test]
    fn a_single_impulse_scores_lower_than_a_periodic_one_and_is_not_periodic() {
        let spr = 3351.0;
        let single = envelope(8001, spr, &[(200.0, 5.0)]);
        let periodic = envelope(8001, spr, &[(200.0, 5.0), (560.0, 5.0)]);
        let s = mrdmd_indicator(&single, &ctx(spr), &IndexOptions::default()).unwrap();
        let p = mrdmd_indicator(&periodic, &ctx(spr), &IndexOptions::default()).unwrap();
        assert!(!s.periodic);
        assert!(p.periodic);
        assert!(
            p.indicator.features["synchronous_peak_ratio"]
                > 1.6 * s.indicator.features["synchronous_peak_ratio"]
        );
    }

    #[test]
    fn the_revolution_is_estimated_when_unknown() {
        let spr = 3351.0;
        let e = envelope(8001, spr, &[(69.0, 5.0), (429.0, 5.0), (789.0, 5.0)]);
        let est = estimate_revolution(&e).unwrap();
        assert!((est - spr).abs() <= 2.0, "estimated {est}");
        let no_rev = GearContext {
            samples_per_rev: None,
            ..ctx(spr)
        };
        let a = mrdmd_indicator(&e, &no_rev, &IndexOptions::default()).unwrap();
        assert_eq!(a.revolution_source, RevolutionSource::Estimated);
        assert!(a.periodic);
    }

    #[test]
    fn angle_column_drives_the_angles() {
        let spr = 3351.0;
        let e = envelope(8001, spr, &[(69.0, 5.0), (429.0, 5.0)]);
        // the same rotation, but the column starts at 100°: impulse at 169°
        let angles: Vec<f64> = (0..8001).map(|k| 100.0 + k as f64 * 360.0 / spr).collect();
        let c = GearContext {
            angle_deg: Some(angles),
            samples_per_rev: None,
            ..ctx(spr)
        };
        let a = mrdmd_indicator(&e, &c, &IndexOptions::default()).unwrap();
        assert_eq!(a.revolution_source, RevolutionSource::AngleColumn);
        let loc = a.indicator.location_deg.unwrap();
        assert!(angular_distance(loc, 169.0) < 0.5, "located at {loc}");
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            mrdmd_indicator(&[1.0; 5], &ctx(100.0), &IndexOptions::default()),
            Err(IndexError::TooShort(5))
        ));
        let mut e = vec![1.0; 100];
        e[7] = f64::NAN;
        assert!(matches!(
            mrdmd_indicator(&e, &ctx(30.0), &IndexOptions::default()),
            Err(IndexError::NotFinite(7))
        ));
        // an all-zero envelope: one sentence about the residual, not the
        // statistics routines' message about intrinsic mode functions
        let err =
            mrdmd_indicator(&[0.0; 4000], &ctx(1000.0), &IndexOptions::default()).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("the residual's envelope is zero everywhere"),
            "{err}"
        );
    }

    #[test]
    fn a_constant_envelope_has_index_zero_and_no_events() {
        let a = mrdmd_indicator(&[0.5; 4000], &ctx(1000.0), &IndexOptions::default()).unwrap();
        assert_eq!(a.indicator.damage_index, 0.0);
        assert!(a.indicator.events.is_empty());
        assert!(!a.periodic);
    }

    #[test]
    fn circular_helpers() {
        assert_eq!(wrap360(-1.0), 359.0);
        assert_eq!(wrap360(787.0), 67.0);
        assert_eq!(angular_distance(359.0, 1.0), 2.0);
        assert_eq!(angular_distance(72.0, 427.0), 5.0);
    }
}
