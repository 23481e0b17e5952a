//! Empirical mode decomposition (Huang et al. 1998), exactly as PyEMD 1.10.0's
//! `EMD().emd(S, max_imf)` in its default configuration (paper section 4.1,
//! "Empirical mode decomposition"; reference semantics in BASELINES.md §1).
//!
//! The signal is written `S(t) = Σ_k c_k(t) + r(t)`: each intrinsic mode
//! function (IMF) `c_k` is obtained by *sifting*, `h ← h − (e_max + e_min)/2`,
//! where `e_max`, `e_min` are cubic-spline envelopes through the maxima and
//! minima of `h` (with `nbsym` points mirrored beyond each edge).
//!
//! # Conventions
//! * Time axis `0..N-1` (samples); "simple" extrema (a sample above/below both
//!   neighbours, plateaus at their rounded-half-even midpoint).
//! * Envelopes: not-a-knot cubic spline ([`crate::spline::CubicSpline`]) for
//!   more than 3 knots, PyEMD's natural 3-point spline for exactly 3.
//! * Stopping: PyEMD's `check_imf` (svar, std, energy-ratio tests) together
//!   with `|#extrema − #zero crossings| < 2`, at most `max_iteration − 1`
//!   sifts per IMF; the decomposition ends on PyEMD's range/total-power tests
//!   or after `max_imf` IMFs.
//! * Output rows ([`Decomposition::rows`]): the IMFs, then the residue unless
//!   every residue sample is within `1e-8` of zero (PyEMD's `np.allclose`).
//! * Sums use numpy's pairwise order so thresholds decide as in PyEMD.
//!
//! Differences from PyEMD: a constant signal is an error here
//! ([`Error::ConstantSignal`]); PyEMD returns the signal as its residue.
//! Where PyEMD would raise (envelope with fewer than 3 knots, or knots out of
//! order), this module returns [`Error::InvalidKnots`].
use crate::error::{check_finite, Error};
use crate::hilbert::{HilbertFeatures, HilbertTransform};
use crate::numeric::{np_sum, np_sum_map};
use crate::spline::{natural_spline_3pts, CubicSpline};

/// Thresholds and limits of the EMD; [`Default`] is PyEMD's default.
#[derive(Debug, Clone, PartialEq)]
pub struct EmdConfig {
    /// Standard-deviation test threshold (`std_thr`, 0.2).
    pub std_thr: f64,
    /// Scaled-variance test threshold (`svar_thr`, 0.001).
    pub svar_thr: f64,
    /// Energy-ratio test threshold (`energy_ratio_thr`, 0.2).
    pub energy_ratio_thr: f64,
    /// End when `Σ|r| <` this (`total_power_thr`, 0.005, absolute).
    pub total_power_thr: f64,
    /// End when `max r − min r <` this (`range_thr`, 0.001, absolute).
    pub range_thr: f64,
    /// Number of extrema mirrored beyond each edge (`nbsym`, 2).
    pub nbsym: usize,
    /// `MAX_ITERATION` (1000): at most `max_iteration − 1` sifts per IMF.
    pub max_iteration: usize,
    /// Stop after this many IMFs (`None`: no limit; PyEMD's `max_imf ≤ 0`).
    pub max_imf: Option<usize>,
}

impl Default for EmdConfig {
    fn default() -> Self {
        Self {
            std_thr: 0.2,
            svar_thr: 0.001,
            energy_ratio_thr: 0.2,
            total_power_thr: 0.005,
            range_thr: 0.001,
            nbsym: 2,
            max_iteration: 1000,
            max_imf: None,
        }
    }
}

/// Result of [`emd`].
#[derive(Debug, Clone, PartialEq)]
pub struct Decomposition {
    /// The IMFs, fastest first.
    pub imfs: Vec<Vec<f64>>,
    /// `S − Σ IMFs` (always present, possibly all ~0).
    pub residue: Vec<f64>,
    /// Number of sifts performed for each IMF (diagnostic).
    pub sifts: Vec<usize>,
}

impl Decomposition {
    /// The rows PyEMD's `emd()` returns: IMFs, then the residue unless it is
    /// within `1e-8` of zero everywhere.
    pub fn rows(&self) -> Vec<Vec<f64>> {
        let mut rows = self.imfs.clone();
        if self.residue_is_returned() {
            rows.push(self.residue.clone());
        }
        rows
    }

    /// Whether the residue is a row of [`Decomposition::rows`].
    pub fn residue_is_returned(&self) -> bool {
        !self.residue.iter().all(|v| v.abs() <= 1e-8)
    }

    /// Hilbert amplitude, phase and frequency of every IMF (`dt`: time step).
    pub fn hilbert(&self, dt: f64) -> Result<Vec<HilbertFeatures>, Error> {
        let Some(first) = self.imfs.first() else {
            return Ok(Vec::new());
        };
        let plan = HilbertTransform::new(first.len())?;
        self.imfs
            .iter()
            .map(|imf| HilbertFeatures::from_analytic(&plan.process(imf)?, dt))
            .collect()
    }
}

/// Extrema of a signal by PyEMD's "simple" rule.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Extrema {
    /// Indices of maxima, increasing.
    pub max: Vec<usize>,
    /// Indices of minima, increasing.
    pub min: Vec<usize>,
    /// Number of zero crossings (sign changes plus runs of exact zeros).
    pub zero_crossings: usize,
}

impl Extrema {
    /// Total number of extrema.
    pub fn count(&self) -> usize {
        self.max.len() + self.min.len()
    }
}

/// `round((a + b) / 2)` with numpy's half-to-even rule, for integers.
fn mid_half_even(a: usize, b: usize) -> usize {
    let s = a + b;
    let q = s / 2;
    if s % 2 == 0 || q % 2 == 0 {
        q
    } else {
        q + 1
    }
}

/// PyEMD's `_find_extrema_simple`: strict extrema where `d[i-1]·d[i] < 0`
/// (`d = diff S`), plateau extrema at the midpoints of runs of `d = 0`
/// (see BASELINES.md §1 for the edge rules), and the zero-crossing count.
pub fn find_extrema(s: &[f64]) -> Extrema {
    let n = s.len();
    let mut ext = Extrema::default();
    if n == 0 {
        return ext;
    }
    // Zero crossings: strict sign changes plus runs of exact zeros.
    let mut zc = s.windows(2).filter(|w| w[0] * w[1] < 0.0).count();
    let mut in_zero = false;
    for &v in s {
        if v == 0.0 {
            if !in_zero {
                zc += 1;
            }
            in_zero = true;
        } else {
            in_zero = false;
        }
    }
    ext.zero_crossings = zc;
    if n < 2 {
        return ext;
    }
    let d: Vec<f64> = s.windows(2).map(|w| w[1] - w[0]).collect();
    for i in 1..d.len() {
        if d[i - 1] * d[i] < 0.0 {
            if d[i - 1] < 0.0 {
                ext.min.push(i);
            } else if d[i - 1] > 0.0 {
                ext.max.push(i);
            }
        }
    }
    // Plateaus: maximal runs d[a..b] == 0.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut i = 0;
    while i < d.len() {
        if d[i] == 0.0 {
            let a = i;
            while i < d.len() && d[i] == 0.0 {
                i += 1;
            }
            runs.push((a, i));
        } else {
            i += 1;
        }
    }
    if runs.first().is_some_and(|r| r.0 == 1) {
        runs.remove(0);
    }
    if runs.last().is_some_and(|r| r.1 == n - 1) {
        runs.pop();
    }
    if !runs.is_empty() {
        let mut pmax = Vec::new();
        let mut pmin = Vec::new();
        for &(a, b) in &runs {
            // d[a-1] wraps to d[-1] when a == 0, as in numpy.
            let before = if a == 0 { d[d.len() - 1] } else { d[a - 1] };
            let after = d[b];
            let mid = mid_half_even(a, b);
            if before > 0.0 && after < 0.0 {
                pmax.push(mid);
            }
            if before < 0.0 && after > 0.0 {
                pmin.push(mid);
            }
        }
        if !pmax.is_empty() {
            ext.max.extend(pmax);
            ext.max.sort_unstable();
        }
        if !pmin.is_empty() {
            ext.min.extend(pmin);
            ext.min.sort_unstable();
        }
    }
    ext
}

/// Envelope knots: positions (in samples, possibly outside `0..N-1`) and values.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Knots {
    /// Knot times.
    pub t: Vec<f64>,
    /// Knot values.
    pub v: Vec<f64>,
}

/// Python slice `v[start:end]` of non-negative bounds (clamped; empty if start ≥ end).
fn sl(v: &[usize], start: isize, end: isize) -> Vec<usize> {
    let len = v.len() as isize;
    let s = start.clamp(0, len) as usize;
    let e = end.clamp(0, len) as usize;
    if s >= e {
        Vec::new()
    } else {
        v[s..e].to_vec()
    }
}

fn rev(mut v: Vec<usize>) -> Vec<usize> {
    v.reverse();
    v
}

/// PyEMD's `prepare_points_simple`: mirror `nbsym` extrema beyond each edge
/// (BASELINES.md §1, all branches and edge fixes) and return the maxima and
/// minima knots (left mirror ++ interior ++ right mirror, time duplicates
/// dropped). `ext` must hold at least one maximum and one minimum.
pub fn mirror_knots(s: &[f64], ext: &Extrema, nbsym: usize) -> Result<(Knots, Knots), Error> {
    let (m, nn) = (&ext.max, &ext.min);
    if m.is_empty() || nn.is_empty() {
        return Err(Error::InvalidKnots {
            reason: "mirroring needs at least one maximum and one minimum".to_string(),
        });
    }
    let n_s = s.len();
    let last = n_s - 1;
    let k = nbsym as isize;
    let em = m.len() as isize;
    let en = nn.len() as isize;
    let (mut lmax, mut lmin, mut lsym);
    if m[0] < nn[0] {
        if s[0] > s[nn[0]] {
            lmax = rev(sl(m, 1, em.min(k + 1)));
            lmin = rev(sl(nn, 0, en.min(k)));
            lsym = m[0];
        } else {
            lmax = rev(sl(m, 0, em.min(k)));
            lmin = rev(sl(nn, 0, en.min(k - 1)));
            lmin.push(0);
            lsym = 0;
        }
    } else if s[0] < s[m[0]] {
        lmax = rev(sl(m, 0, em.min(k)));
        lmin = rev(sl(nn, 1, en.min(k + 1)));
        lsym = nn[0];
    } else {
        lmax = rev(sl(m, 0, em.min(k - 1)));
        lmax.push(0);
        lmin = rev(sl(nn, 0, en.min(k)));
        lsym = 0;
    }
    let (mut rmax, mut rmin, mut rsym);
    let (m_last, n_last) = (m[m.len() - 1], nn[nn.len() - 1]);
    if m_last < n_last {
        if s[last] < s[m_last] {
            rmax = rev(sl(m, (em - k).max(0), em));
            rmin = rev(sl(nn, (en - k - 1).max(0), en - 1));
            rsym = n_last;
        } else {
            let mut v = sl(m, (em - k + 1).max(0), em);
            v.push(last);
            rmax = rev(v);
            rmin = rev(sl(nn, (en - k).max(0), en));
            rsym = last;
        }
    } else if s[last] > s[n_last] {
        rmax = rev(sl(m, (em - k - 1).max(0), em - 1));
        rmin = rev(sl(nn, (en - k).max(0), en));
        rsym = m_last;
    } else {
        rmax = rev(sl(m, (em - k).max(0), em));
        let mut v = sl(nn, (en - k + 1).max(0), en);
        v.push(last);
        rmin = rev(v);
        rsym = last;
    }
    // Empty lists fall back to all extrema, unreversed.
    if lmin.is_empty() {
        lmin = nn.clone();
    }
    if rmin.is_empty() {
        rmin = nn.clone();
    }
    if lmax.is_empty() {
        lmax = m.clone();
    }
    if rmax.is_empty() {
        rmax = m.clone();
    }
    let mirror = |sym: usize, idx: &[usize]| -> Vec<f64> {
        idx.iter().map(|&i| 2.0 * sym as f64 - i as f64).collect()
    };
    let mut tlmin = mirror(lsym, &lmin);
    let mut tlmax = mirror(lsym, &lmax);
    let mut trmin = mirror(rsym, &rmin);
    let mut trmax = mirror(rsym, &rmax);
    // Edge fix: the mirrored points must reach beyond the signal.
    if tlmin[0] > 0.0 || tlmax[0] > 0.0 {
        if lsym == m[0] {
            lmax = rev(sl(m, 0, em.min(k)));
        } else {
            lmin = rev(sl(nn, 0, en.min(k)));
        }
        if lsym == 0 {
            return Err(Error::InvalidKnots {
                reason: "left-edge mirroring failed (PyEMD's 'Left edge BUG')".to_string(),
            });
        }
        lsym = 0;
        tlmin = mirror(lsym, &lmin);
        tlmax = mirror(lsym, &lmax);
    }
    let lastf = last as f64;
    if trmin[trmin.len() - 1] < lastf || trmax[trmax.len() - 1] < lastf {
        if rsym == m_last {
            rmax = rev(sl(m, (em - k).max(0), em));
        } else {
            rmin = rev(sl(nn, (en - k).max(0), en));
        }
        if rsym == last {
            return Err(Error::InvalidKnots {
                reason: "right-edge mirroring failed (PyEMD's 'Right edge BUG')".to_string(),
            });
        }
        rsym = last;
        trmin = mirror(rsym, &rmin);
        trmax = mirror(rsym, &rmax);
    }
    let _ = rsym;
    let build = |tl: Vec<f64>, l: &[usize], mid: &[usize], tr: Vec<f64>, r: &[usize]| -> Knots {
        let mut t = tl;
        t.extend(mid.iter().map(|&i| i as f64));
        t.extend(tr);
        let v: Vec<f64> = l.iter().chain(mid).chain(r).map(|&i| s[i]).collect();
        // Drop element i when t[i+1] == t[i] (numpy.delete of those indices).
        let keep: Vec<bool> = (0..t.len())
            .map(|i| i + 1 == t.len() || t[i + 1] != t[i])
            .collect();
        let (t, v) = t
            .into_iter()
            .zip(v)
            .zip(keep)
            .filter(|(_, k)| *k)
            .map(|(p, _)| p)
            .unzip();
        Knots { t, v }
    };
    let max_knots = build(tlmax, &lmax, m, trmax, &rmax);
    let min_knots = build(tlmin, &lmin, nn, trmin, &rmin);
    Ok((max_knots, min_knots))
}

/// The envelope through `knots` evaluated at every sample `0..n-1`
/// (PyEMD's `spline_points` with `spline_kind="cubic"`).
pub fn envelope(knots: &Knots, n: usize) -> Result<Vec<f64>, Error> {
    let mut out = vec![0.0; n];
    envelope_into(knots, &mut out)?;
    Ok(out)
}

/// [`envelope`] into a caller-owned buffer of length `n`.
fn envelope_into(knots: &Knots, out: &mut [f64]) -> Result<(), Error> {
    let n = out.len();
    let kn = knots.t.len();
    if kn < 3 {
        return Err(Error::InvalidKnots {
            reason: format!("an envelope needs at least 3 knots, got {kn}"),
        });
    }
    let (first, last) = (knots.t[0], knots.t[kn - 1]);
    // PyEMD evaluates on the samples inside [first, last]; it needs them all.
    if !(first <= 0.0 && last >= (n - 1) as f64) {
        return Err(Error::InvalidKnots {
            reason: format!(
                "the envelope knots span [{first}, {last}], which does not cover the signal's {n} samples"
            ),
        });
    }
    if kn == 3 {
        let t: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let (_, v) = natural_spline_3pts(
            [knots.t[0], knots.t[1], knots.t[2]],
            [knots.v[0], knots.v[1], knots.v[2]],
            &t,
        )?;
        out.copy_from_slice(&v);
    } else {
        CubicSpline::not_a_knot(&knots.t, &knots.v)?.eval_samples_into(out);
    }
    Ok(())
}

/// PyEMD's `check_imf`: is the sifted `new` (from `old`, whose envelope knots
/// are `emax`, `emin`) an IMF? `tmp` is scratch of the signal's length.
fn check_imf(
    new: &[f64],
    old: &[f64],
    emax: &Knots,
    emin: &Knots,
    c: &EmdConfig,
    tmp: &mut [f64],
) -> bool {
    if emax.v.iter().any(|&v| v < 0.0) || emin.v.iter().any(|&v| v > 0.0) {
        return false;
    }
    for (t, &v) in tmp.iter_mut().zip(new) {
        *t = v * v;
    }
    if np_sum(tmp) < 1e-10 {
        return false;
    }
    for ((t, &a), &b) in tmp.iter_mut().zip(new).zip(old) {
        let d = a - b;
        *t = d * d;
    }
    let diff_sq = np_sum(tmp);
    let (mx, mn) = min_max(old);
    if diff_sq / (mx - mn) < c.svar_thr {
        return true;
    }
    for ((t, &a), &b) in tmp.iter_mut().zip(new).zip(old) {
        let q = (a - b) / a;
        *t = q * q;
    }
    if np_sum(tmp) < c.std_thr {
        return true;
    }
    for (t, &v) in tmp.iter_mut().zip(old) {
        *t = v * v;
    }
    diff_sq / np_sum(tmp) < c.energy_ratio_thr
}

fn min_max(x: &[f64]) -> (f64, f64) {
    let mx = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mn = x.iter().copied().fold(f64::INFINITY, f64::min);
    (mx, mn)
}

/// `S − Σ_k imfs[k]`, rows summed in order (numpy's axis-0 sum).
fn residue_of(s: &[f64], imfs: &[Vec<f64>]) -> Vec<f64> {
    let mut acc = vec![0.0; s.len()];
    for imf in imfs {
        for (a, v) in acc.iter_mut().zip(imf) {
            *a += v;
        }
    }
    s.iter().zip(&acc).map(|(x, a)| x - a).collect()
}

/// Empirical mode decomposition of `s` with PyEMD's algorithm (module docs).
///
/// Errors: empty or non-finite input, a constant signal, invalid
/// configuration, or an envelope PyEMD itself could not build.
pub fn emd(s: &[f64], config: &EmdConfig) -> Result<Decomposition, Error> {
    check_finite(s)?;
    if s.iter().all(|&v| v == s[0]) {
        return Err(Error::ConstantSignal { value: s[0] });
    }
    if config.nbsym == 0 {
        return Err(Error::InvalidParameter {
            name: "nbsym",
            reason: "at least one extremum must be mirrored at each edge".to_string(),
        });
    }
    if config.max_imf == Some(0) {
        return Err(Error::InvalidParameter {
            name: "max_imf",
            reason: "the IMF limit must be positive (use no limit for all IMFs)".to_string(),
        });
    }
    let n = s.len();
    let mut upper = vec![0.0; n];
    let mut lower = vec![0.0; n];
    let mut old = vec![0.0; n];
    let mut tmp = vec![0.0; n];
    let mut imfs: Vec<Vec<f64>> = Vec::new();
    let mut sifts = Vec::new();
    let mut ext_no;
    loop {
        let residue = residue_of(s, &imfs);
        let mut imf = residue;
        let mut it = 0usize;
        let mut ext = find_extrema(&imf);
        let mut finished = false;
        let mut done_sifts = 0;
        loop {
            it += 1;
            if it >= config.max_iteration {
                break;
            }
            ext_no = ext.count();
            if ext_no > 2 {
                let (emax, emin) = mirror_knots(&imf, &ext, config.nbsym)?;
                envelope_into(&emax, &mut upper)?;
                envelope_into(&emin, &mut lower)?;
                old.copy_from_slice(&imf);
                for ((h, u), l) in imf.iter_mut().zip(&upper).zip(&lower) {
                    *h -= 0.5 * (u + l);
                }
                done_sifts += 1;
                ext = find_extrema(&imf);
                let f1 = check_imf(&imf, &old, &emax, &emin, config, &mut tmp);
                let f2 = (ext.count() as isize - ext.zero_crossings as isize).abs() < 2;
                if f1 && f2 {
                    break;
                }
            } else {
                finished = true;
                break;
            }
        }
        ext_no = ext.count();
        imfs.push(imf);
        sifts.push(done_sifts);
        if finished {
            break;
        }
        let r = residue_of(s, &imfs);
        let (mx, mn) = min_max(&r);
        let end = mx - mn < config.range_thr || np_sum_map(&r, f64::abs) < config.total_power_thr;
        if end || config.max_imf == Some(imfs.len()) {
            break;
        }
    }
    // The last row is a trend, not an IMF, if its last sift left ≤ 2 extrema.
    if ext_no <= 2 {
        imfs.pop();
        sifts.pop();
    }
    let residue = residue_of(s, &imfs);
    Ok(Decomposition {
        imfs,
        residue,
        sifts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strict_extrema_and_zero_crossings() {
        let s = [0.0, 1.0, -1.0, 2.0, -2.0, 0.5];
        let e = find_extrema(&s);
        assert_eq!(e.max, vec![1, 3]);
        assert_eq!(e.min, vec![2, 4]);
        // 0 starts a zero run (1), then sign changes 1→-1, -1→2, 2→-2, -2→0.5.
        assert_eq!(e.zero_crossings, 5);
    }

    #[test]
    fn plateau_midpoints_round_half_even() {
        // Plateau S[2..=3] (run a=2, b=3): midpoint round(2.5) = 2.
        let s = [0.0, 1.0, 3.0, 3.0, 1.0, 0.0];
        assert_eq!(find_extrema(&s).max, vec![2]);
        // Plateau S[2..=4] (a=2, b=4): midpoint 3.
        let s = [0.0, 1.0, 3.0, 3.0, 3.0, 1.0, 0.0];
        assert_eq!(find_extrema(&s).max, vec![3]);
        // Plateau S[3..=4] (a=3, b=4): round(3.5) = 4.
        let s = [5.0, 4.0, 3.0, 1.0, 1.0, 2.0, 2.5];
        assert_eq!(find_extrema(&s).min, vec![4]);
        // A plateau that is not an extremum (a step) gives nothing.
        let s = [0.0, 1.0, 2.0, 2.0, 3.0, 4.0];
        let e = find_extrema(&s);
        assert!(e.max.is_empty() && e.min.is_empty());
    }

    #[test]
    fn plateau_edge_rules() {
        // Run starting at a = 1 is dropped (PyEMD quirk).
        let s = [0.0, 2.0, 2.0, 1.0, 3.0, 0.0];
        let e = find_extrema(&s);
        assert_eq!(e.max, vec![4]);
        assert_eq!(e.min, vec![3]);
        // Run reaching the last sample is dropped.
        let s = [0.0, 2.0, 1.0, 3.0, 3.0];
        let e = find_extrema(&s);
        assert_eq!(e.max, vec![1]);
        assert_eq!(e.min, vec![2]);
        // Run starting at a = 0 is kept; "before" wraps to the last difference:
        // d = [0, 0, -1, 1, 1]: before = d[-1] = 1 > 0, after = d[2] = -1 < 0
        // → maximum at round(1) = 1.
        let s = [2.0, 2.0, 2.0, 1.0, 2.0, 3.0];
        let e = find_extrema(&s);
        assert_eq!(e.max, vec![1]);
        assert_eq!(e.min, vec![3]);
        // Runs of exact zeros count once each as a zero crossing.
        let s = [1.0, 0.0, 0.0, -1.0, 0.0, 1.0, -1.0];
        assert_eq!(find_extrema(&s).zero_crossings, 3);
    }

    #[test]
    fn tiny_products_underflow_like_numpy() {
        // d[i-1]·d[i] underflows to -0.0: not an extremum in PyEMD either.
        let s = [0.0, 1e-200, 0.0];
        assert!(find_extrema(&s).max.is_empty());
    }

    fn sine(n: usize, period: f64, phase: f64) -> Vec<f64> {
        (0..n)
            .map(|i| (2.0 * std::f64::consts::PI * i as f64 / period + phase).sin())
            .collect()
    }

    #[test]
    fn mirroring_branches() {
        // Starts rising (first extremum a maximum, S[0] below the first min?)
        for phase in [0.0, 0.7, 1.6, 2.5, 3.3, 4.0, 5.5] {
            for n in [50usize, 53, 57] {
                let s = sine(n, 12.0, phase);
                let e = find_extrema(&s);
                let (mx, mn) = mirror_knots(&s, &e, 2).unwrap();
                for k in [&mx, &mn] {
                    // Knots strictly increasing and reaching beyond both edges.
                    assert!(k.t.windows(2).all(|w| w[1] > w[0]), "{phase} {n} {:?}", k.t);
                    assert!(k.t[0] <= 0.0 && *k.t.last().unwrap() >= (n - 1) as f64);
                    // Values are signal samples (not mirrored in value).
                    assert!(k.v.iter().all(|v| s.contains(v)));
                }
            }
        }
    }

    #[test]
    fn mirroring_hand_example() {
        // S: max at 2, min at 5, max at 8, min at 11 (n = 14).
        let s = [
            0.5, 0.8, 1.0, 0.2, -0.5, -1.0, 0.1, 0.7, 1.0, 0.0, -0.6, -1.0, -0.4, 0.0,
        ];
        let e = find_extrema(&s);
        assert_eq!(e.max, vec![2, 8]);
        assert_eq!(e.min, vec![5, 11]);
        let (mx, mn) = mirror_knots(&s, &e, 2).unwrap();
        // Left: m0 < n0 and S[0] = 0.5 > S[5] = -1 → lmax = rev(m[1:2]) = [8],
        // lmin = rev(n[0:2]) = [11, 5], lsym = 2: tlmax = [-4], tlmin = [-7, -1].
        // Right: m[-1] = 8 < n[-1] = 11 and S[13] = 0 < S[8] = 1 →
        // rmax = rev(m[0:]) = [8, 2], rmin = rev(n[0:1]) = [5], rsym = 11:
        // trmax = [14, 20], trmin = [17].
        assert_eq!(mx.t, vec![-4.0, 2.0, 8.0, 14.0, 20.0]);
        assert_eq!(mx.v, vec![1.0, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!(mn.t, vec![-7.0, -1.0, 5.0, 11.0, 17.0]);
        assert_eq!(mn.v, vec![-1.0, -1.0, -1.0, -1.0, -1.0]);
    }

    #[test]
    fn mirroring_to_the_edge_sample() {
        // S[0] above the first max → mirror about sample 0, which becomes a
        // max knot: lmax = rev(m[0:1]) ++ [0] = [2, 0]… (first extremum is a min).
        let s = [2.0, 1.0, -1.0, 0.0, 1.0, 0.0, -1.0, 0.5, 1.0, 0.2];
        let e = find_extrema(&s);
        assert_eq!(e.min, vec![2, 6]);
        assert_eq!(e.max, vec![4, 8]);
        let (mx, mn) = mirror_knots(&s, &e, 2).unwrap();
        // Left: n0 = 2 < m0 = 4, S[0] = 2 ≥ S[4] = 1 → lmax = rev(m[0:1]) ++ [0]
        // = [4, 0], lmin = rev(n[0:2]) = [6, 2], lsym = 0: tlmax = [-4, 0],
        // tlmin = [-6, -2].
        assert_eq!(&mx.t[..2], &[-4.0, 0.0]);
        assert_eq!(&mx.v[..2], &[1.0, 2.0]);
        assert_eq!(&mn.t[..2], &[-6.0, -2.0]);
    }

    #[test]
    fn edge_fix_recomputes_about_the_edge() {
        // First extremum a max far from the start with the first min close
        // behind it: 2·m0 − n1 > 0 triggers the fix (mirror about sample 0).
        let mut s = vec![0.0; 40];
        for (i, v) in s.iter_mut().enumerate() {
            *v = -((i as f64) - 10.0).powi(2) / 100.0; // rises to a max at 10
        }
        s[11] = -0.5;
        s[12] = 0.8;
        s[13] = -0.6;
        for (i, v) in s.iter_mut().enumerate().skip(14) {
            *v = (i as f64 * 0.9).sin();
        }
        let e = find_extrema(&s);
        assert_eq!(e.max[0], 10);
        assert_eq!(e.min[0], 11);
        let (mx, mn) = mirror_knots(&s, &e, 2).unwrap();
        assert!(mx.t[0] <= 0.0 && mn.t[0] <= 0.0, "{:?} {:?}", mx.t, mn.t);
    }

    #[test]
    fn two_tone_separates() {
        let n = 1000;
        let fast = sine(n, 10.0, 0.0);
        let slow: Vec<f64> = sine(n, 97.0, 0.3).iter().map(|v| 2.0 * v).collect();
        let s: Vec<f64> = fast.iter().zip(&slow).map(|(a, b)| a + b).collect();
        let d = emd(&s, &EmdConfig::default()).unwrap();
        assert!(d.imfs.len() >= 2);
        let err: f64 = d.imfs[0][100..900]
            .iter()
            .zip(&fast[100..900])
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
            / fast[100..900].iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(err < 0.05, "first IMF vs fast tone: {err}");
        // Completeness: rows sum back to the signal.
        let rows = d.rows();
        for i in 0..n {
            let sum: f64 = rows.iter().map(|r| r[i]).sum();
            assert!((sum - s[i]).abs() < 1e-10);
        }
        let feats = d.hilbert(1.0).unwrap();
        let mean_f: f64 = feats[0].frequency[100..900].iter().sum::<f64>() / 800.0;
        assert!((mean_f - 0.1).abs() < 0.005, "{mean_f}");
    }

    #[test]
    fn bad_input() {
        assert_eq!(emd(&[], &EmdConfig::default()), Err(Error::Empty));
        assert!(matches!(
            emd(&[3.0; 100], &EmdConfig::default()),
            Err(Error::ConstantSignal { .. })
        ));
        assert!(matches!(
            emd(&[1.0, f64::NAN, 2.0], &EmdConfig::default()),
            Err(Error::NonFinite { index: 1, .. })
        ));
        let cfg = EmdConfig {
            max_imf: Some(0),
            ..EmdConfig::default()
        };
        assert!(emd(&[1.0, 2.0, 1.0, 2.0], &cfg).is_err());
        // A monotonic signal has no IMF: only the residue.
        let ramp: Vec<f64> = (0..50).map(|i| i as f64).collect();
        let d = emd(&ramp, &EmdConfig::default()).unwrap();
        assert!(d.imfs.is_empty());
        assert_eq!(d.rows(), vec![ramp]);
    }

    #[test]
    fn max_imf_limits_the_count() {
        let s: Vec<f64> = (0..800)
            .map(|i| {
                let t = i as f64;
                (t * 0.9).sin() + (t * 0.2).sin() + (t * 0.03).sin()
            })
            .collect();
        let cfg = EmdConfig {
            max_imf: Some(1),
            ..EmdConfig::default()
        };
        let d = emd(&s, &cfg).unwrap();
        assert_eq!(d.imfs.len(), 1);
        assert_eq!(d.rows().len(), 2);
    }
}
