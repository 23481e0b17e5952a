//! The report's summary criterion ("Summary criterion" in the
//! [module docs](super)): the crack windows `[a − 5°, a + 10°]` around the
//! crack angles, the localisation ratio `ρ` of an envelope and its verdict
//! (`ρ > 2`: the damage stands out), and the crack-angle marks of every
//! angle-axis figure (paper §4, figures 4–18).
//!
//! What it may touch: nothing; pure functions of the envelopes.

use crate::plot::{Panel, Rgb};

/// Localisation ratio above which the damage "stands out" (see the module docs).
pub const STANDS_OUT_RATIO: f64 = 2.0;

/// Crack angles of the damaged gear within the paper's 3 revolutions (DESIGN.md §2).
pub const CRACK_ANGLES: [f64; 3] = [67.0, 427.0, 787.0];

/// Width of the crack's contact window in degrees (`[67°, 72°)`).
pub(super) const CRACK_WIDTH: f64 = 5.0;

/// Margin either side of the crack window for the localisation ratio, degrees.
pub(super) const CRACK_MARGIN: f64 = 5.0;

/// Localisation of an envelope around the crack angles (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Localisation {
    /// Largest envelope value inside the crack windows.
    pub max_in: f64,
    /// Largest envelope value outside them.
    pub max_out: f64,
    /// Angle of the largest value inside (degrees).
    pub peak_angle: f64,
    /// `max_in / max_out`.
    pub ratio: f64,
    /// Crack angles inside the analysed range.
    pub cracks: usize,
}

/// The localisation ratio of `env` over the angles `angle` (same length);
/// `None` when no crack angle lies in the range or one side is empty.
pub fn localisation(angle: &[f64], env: &[f64]) -> Option<Localisation> {
    let n = angle.len().min(env.len());
    if n == 0 {
        return None;
    }
    let (lo, hi) = (angle[0], angle[n - 1]);
    let cracks: Vec<f64> = CRACK_ANGLES
        .iter()
        .copied()
        .filter(|&a| a >= lo && a <= hi)
        .collect();
    if cracks.is_empty() {
        return None;
    }
    let inside = |t: f64| {
        cracks
            .iter()
            .any(|&a| t >= a - CRACK_MARGIN && t <= a + CRACK_WIDTH + CRACK_MARGIN)
    };
    let (mut max_in, mut max_out, mut peak_angle) =
        (f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NAN);
    for k in 0..n {
        if inside(angle[k]) {
            if env[k] > max_in {
                max_in = env[k];
                peak_angle = angle[k];
            }
        } else if env[k] > max_out {
            max_out = env[k];
        }
    }
    if !(max_in.is_finite() && max_out.is_finite() && max_out > 0.0) {
        return None;
    }
    Some(Localisation {
        max_in,
        max_out,
        peak_angle,
        ratio: max_in / max_out,
        cracks: cracks.len(),
    })
}

/// `p` with a red vertical line at each crack angle within `[lo, hi]`.
pub(super) fn crack_lines(mut p: Panel, lo: f64, hi: f64) -> Panel {
    for a in CRACK_ANGLES {
        if a >= lo && a <= hi {
            p = p.vline(a, format!("{a}°"), Rgb::RED);
        }
    }
    p
}

/// The summary-table cell of a localisation: `ρ`, its peak and the verdict.
pub(super) fn fmt_ratio(l: Option<Localisation>, cracked: bool) -> String {
    match l {
        None => "n/a (no crack angle in range)".into(),
        Some(l) => {
            let verdict = if l.ratio > STANDS_OUT_RATIO {
                if cracked {
                    "stands out"
                } else {
                    "false alarm"
                }
            } else if cracked {
                "does not stand out"
            } else {
                "quiet (control)"
            };
            format!(
                "ρ = {:.2} (peak at {:.1}°): {verdict}",
                l.ratio, l.peak_angle
            )
        }
    }
}

/// Whether a localisation stands out (`ρ > STANDS_OUT_RATIO`).
pub(super) fn stands_out(l: Option<Localisation>) -> bool {
    l.is_some_and(|l| l.ratio > STANDS_OUT_RATIO)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn localisation_finds_a_burst_at_the_crack() {
        let angle: Vec<f64> = (0..3000).map(|i| i as f64 * 0.05).collect();
        let mut env = vec![1.0; 3000];
        env[1400] = 5.0; // 70°
        let l = localisation(&angle, &env).unwrap();
        assert_eq!(l.cracks, 1);
        assert!((l.ratio - 5.0).abs() < 1e-12);
        assert!((l.peak_angle - 70.0).abs() < 1e-9);
        env[1400] = 1.0;
        env[200] = 3.0; // 10°: outside
        let l = localisation(&angle, &env).unwrap();
        assert!((l.ratio - 1.0 / 3.0).abs() < 1e-12);
        // No crack angle in range.
        assert!(localisation(&angle[..1000], &env[..1000]).is_none());
    }
}
