//! Figures 19, 25 and 26 of the report and its per-level table (paper
//! §4.2, the modal analysis of the 13 m/s runs): the first slow mode of
//! chosen levels, the per-level components `p_0^l`, and the partial
//! reconstruction `y_0^{0..c}` with what it leaves.
//!
//! What it may touch: the figure files `fig19_…`, `fig25_…`, `fig26_…` in
//! the output directory; [`detect_modal`] fits the mrDMD (with modes and
//! components requested) for the orchestration in [`super::run`].

use std::time::Instant;

use anyhow::anyhow;
use serde_json::json;

use super::criterion::{crack_lines, localisation, Localisation, STANDS_OUT_RATIO};
use super::{DemoConfig, Scenario, MODAL_LOAD};
use crate::pipeline::{self, DetectOptions};
use crate::plot::{Figure, Panel, Rgb, XUnit};
use crate::report::{FigureSection, Table};

/// [`pipeline::detect`] with the slow modes and the per-level components
/// `p_0^l = Σ_k b_k^(l,1) φ_k^(l,1)` (paper §4.2) also requested from the
/// engine (`Request { modes: true, components: true }`; both the dense and
/// the hankel engine honour them), in the same single fit.
pub(super) fn detect_modal(
    signal: &[f64],
    opts: &DetectOptions,
    engine: &dyn mrdmd::TimeDelayMrdmd,
) -> anyhow::Result<pipeline::Detection> {
    let delay = opts
        .delay
        .unwrap_or_else(|| pipeline::default_delay(signal.len()));
    let request = mrdmd::Request {
        snapshots: vec![opts.snapshot],
        all_bins: false,
        components: true,
        modes: true,
    };
    let t0 = Instant::now();
    let decomposition = engine.decompose(signal, delay, &opts.mrdmd(), &request)?;
    let mrdmd_time = t0.elapsed();
    let residual = decomposition
        .residual(opts.snapshot)
        .ok_or_else(|| anyhow!("the mrDMD engine returned no residual"))?
        .to_vec();
    let t1 = Instant::now();
    let z = sigproc::analytic_signal(&residual)?;
    let phase = sigproc::instantaneous_phase(&z);
    let frequency = sigproc::instantaneous_frequency(&phase, opts.dt)?;
    Ok(pipeline::Detection {
        delay,
        snapshot: opts.snapshot,
        amplitude: sigproc::instantaneous_amplitude(&z),
        squared_amplitude: sigproc::squared_amplitude(&z),
        residual,
        phase,
        frequency,
        decomposition,
        mrdmd_time,
        hilbert_time: t1.elapsed(),
    })
}

/// The dominant slow mode of the first bin of one level (figure 19).
#[derive(Debug, Clone, PartialEq)]
pub struct FirstMode {
    /// Level `l`.
    pub level: usize,
    /// Snapshots in the level's first bin.
    pub bin_len: usize,
    /// DMD rank of the bin.
    pub rank: usize,
    /// Slow modes kept in the bin.
    pub n_slow: usize,
    /// `ω = ln λ / Δt` (paper Algorithm 1, eq. `def:omega_frequency`).
    pub omega: mrdmd::c64,
    /// `Re φ` (length `d + 1`).
    pub mode_re: Vec<f64>,
}

/// The first time bin (the one starting at snapshot 0) of `level`, whose
/// modes give `p_0^l` (paper §4.2); `None` when the level was not fitted.
fn first_bin(dec: &mrdmd::Decomposition, level: usize) -> Option<&mrdmd::BinSummary> {
    dec.levels.get(level)?.iter().find(|b| b.start == 0)
}

/// The "first mode" of figure 19 for `level` of `dec`: among the slow modes
/// of the level's first bin, the one with the largest contribution
/// `|b_k| ‖φ_k‖` to `p_0^l` (the engines' eigenvalue order is the
/// eigensolver's and not meaningful; of a conjugate pair, which has equal
/// contributions and equal `Re φ`, the one with `Im ω ≥ 0`). `None` when the
/// level was not fitted, kept no slow mode or carries no modes.
pub fn first_mode(dec: &mrdmd::Decomposition, level: usize, dt: f64) -> Option<FirstMode> {
    let bin = first_bin(dec, level)?;
    let modes = bin.slow_modes.as_ref()?;
    if bin.slow.is_empty() || modes.ncols() != bin.slow.len() {
        return None;
    }
    let weight = |c: usize| {
        let norm = (0..modes.nrows())
            .map(|r| modes[(r, c)].norm_sqr())
            .sum::<f64>()
            .sqrt();
        bin.slow_amplitudes[c].norm() * norm
    };
    let lambda = |c: usize| bin.eigenvalues[bin.slow[c]];
    let upper: Vec<usize> = (0..bin.slow.len())
        .filter(|&c| lambda(c).im >= -1e-14 * lambda(c).norm())
        .collect();
    let candidates = if upper.is_empty() {
        (0..bin.slow.len()).collect()
    } else {
        upper
    };
    let best = candidates
        .into_iter()
        .max_by(|&a, &b| weight(a).total_cmp(&weight(b)))?;
    Some(FirstMode {
        level,
        bin_len: bin.len,
        rank: bin.rank,
        n_slow: bin.slow.len(),
        omega: mrdmd::dmd::eig_ln(lambda(best)) / dt,
        mode_re: (0..modes.nrows()).map(|r| modes[(r, best)].re).collect(),
    })
}

/// What [`modal_figures`] produced: the report sections, the per-level
/// table and its JSON.
pub(super) struct Modal {
    pub(super) sections: Vec<FigureSection>,
    pub(super) table: Table,
    pub(super) json: serde_json::Value,
}

/// Figures 19, 25 and 26 (paper §4.2, modal analysis) from the 13 m/s runs
/// fitted by [`detect_modal`]:
/// * 19: `Re φ` of the first mode ([`first_mode`]) of the first bin of the
///   levels `cfg.mode_levels`, cracked and healthy, with `|ω| = |ln λ| / Δt`;
///   a requested level whose first bin kept no slow mode (the rule
///   `|ln λ| < 2π · max_cycles / n`) has no first mode: its panel says why,
///   and the nearest level that has one is added;
/// * 25: the components `p_0^l` (`l = 0..=L`) of the cracked run;
/// * 26: the partial reconstruction `y_0^{0..c} = Σ_{l=0}^{c} p_0^l`
///   (`c = cfg.counter_level`; the paper's `y_0^{1-8}`, its first eight
///   levels, at paper scale) against the first snapshot `ỹ_0`, and what it
///   leaves, `ỹ_0 − y_0^{0..c}`, which is the residual of the mrDMD stopped
///   at level `c` (figure 18) because the levels up to `c` do not depend on
///   the deeper ones.
pub(super) fn modal_figures(
    out: &std::path::Path,
    cfg: &DemoConfig,
    scen: &[Scenario],
    dets: &[pipeline::Detection],
    counter: &[(&str, pipeline::Detection)],
    opts: &DetectOptions,
) -> anyhow::Result<Modal> {
    let (dt, max_cycles) = (opts.dt, opts.max_cycles);
    let find = |cracked: bool| {
        scen.iter()
            .position(|s| s.load == MODAL_LOAD && s.cracked == cracked)
            .ok_or_else(|| anyhow!("no {MODAL_LOAD} scenario"))
    };
    let (kc, kh) = (find(true)?, find(false)?);
    let (sc, dc, dh) = (&scen[kc], &dets[kc].decomposition, &dets[kh].decomposition);
    let d = dc.delay;
    let x = sc.angle[..=d].to_vec();
    let (lo, hi) = (x[0], x[d]);
    let omega_mesh = gearsim::model::MESH_FREQUENCY;
    let levels = dc.levels.len();
    let mut sections = Vec::new();

    // Figure 19.
    let mut fig = Figure::new()
        .title(format!(
            "First modes of the first bins, {MODAL_LOAD} (delay {d}, L = {}): Re φ",
            cfg.max_level
        ))
        .size(1200, 220);
    // per shown level: (level, |ω| cracked, |ω| healthy, correlation of Re φ)
    let mut shown: Vec<(usize, f64, Option<f64>, Option<f64>)> = Vec::new();
    let list = |v: &[usize]| {
        v.iter()
            .map(|l| l.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    // Under the slow-mode rule |ln λ| < 2π · max_cycles / n (PyDMD; mrdmd
    // crate `slow_mode_indices`), a bin of n snapshots keeps the modes with
    // |ω| = |ln λ| / Δt < 2π · max_cycles / (n Δt); a level's first bin may
    // keep none, and then the level has no first mode and p_0^l = 0.
    let bound = |n: usize| 2.0 * std::f64::consts::PI * max_cycles / (n as f64 * dt);
    let rule = if max_cycles == 1.0 {
        "2π/(n Δt)".to_string()
    } else {
        format!("2π·{max_cycles}/(n Δt)")
    };
    // why the cracked run has no first mode at level l
    let none_with = |n: usize| format!("none with |ω| < {rule} = {:.4}", bound(n));
    let why_none = |l: usize| match first_bin(dc, l) {
        None if l >= levels => format!(
            "not fitted (the tree has levels 0 … {})",
            levels.saturating_sub(1)
        ),
        None => "no first bin was returned".to_string(),
        Some(b) if b.slow.is_empty() => format!(
            "its first bin ({} snapshots, rank {}) kept no slow mode ({})",
            b.len,
            b.rank,
            none_with(b.len)
        ),
        Some(_) => "the engine returned no slow modes".to_string(),
    };
    let has_mode = |l: usize| first_mode(dc, l, dt).is_some();
    // A requested level without a first mode is shown with the reason, and
    // the level nearest to it (the shallower on a tie) that has one is added
    // unless it is already shown.
    let empty: Vec<usize> = cfg
        .mode_levels
        .iter()
        .copied()
        .filter(|&l| !has_mode(l))
        .collect();
    let mut panel_levels = cfg.mode_levels.to_vec();
    // (added level, the requested levels it stands in for)
    let mut added: Vec<(usize, Vec<usize>)> = Vec::new();
    for &l in &empty {
        let nearest = (0..levels)
            .filter(|&m| has_mode(m))
            .min_by_key(|&m| (m.abs_diff(l), m));
        if let Some(m) = nearest {
            if let Some(a) = added.iter_mut().find(|a| a.0 == m) {
                a.1.push(l);
            } else if !panel_levels.contains(&m) {
                panel_levels.push(m);
                added.push((m, vec![l]));
            }
        }
    }
    panel_levels.sort_unstable();
    panel_levels.dedup();
    let shallowest = (0..levels).find(|&m| has_mode(m));
    for &l in &panel_levels {
        let mc = first_mode(dc, l, dt);
        let mh = first_mode(dh, l, dt);
        let title = match &mc {
            Some(m) => format!(
                "level {l}, first bin ({} snapshots, rank {}, {} slow modes): |ω| = {:.4} = {:.3} Ω_mesh (cracked){}",
                m.bin_len,
                m.rank,
                m.n_slow,
                m.omega.norm(),
                m.omega.norm() / omega_mesh,
                if mh.is_none() { "; healthy: none" } else { "" }
            ),
            None => format!("level {l}, cracked: {}, so no first mode", why_none(l)),
        };
        let title = match added.iter().find(|a| a.0 == l) {
            Some((_, r)) => format!(
                "{title} [added for level{} {}]",
                if r.len() == 1 { "" } else { "s" },
                list(r)
            ),
            None => title,
        };
        let mut p = Panel::new(title)
            .x_unit(XUnit::Degrees)
            .y_label("Re φ")
            .x_range(lo, hi);
        if let Some(m) = &mh {
            p = p.line_color(
                x.clone(),
                m.mode_re.clone(),
                format!("healthy, |ω| = {:.4}", m.omega.norm()),
                Rgb::GREY,
            );
        }
        if let Some(m) = &mc {
            p = p.line_color(
                x.clone(),
                m.mode_re.clone(),
                format!("cracked, |ω| = {:.4}", m.omega.norm()),
                Rgb::RED,
            );
            shown.push((
                l,
                m.omega.norm(),
                mh.as_ref().map(|h| h.omega.norm()),
                mh.as_ref().map(|h| correlation(&m.mode_re, &h.mode_re)),
            ));
        }
        fig = fig.panel(crack_lines(p, lo, hi));
    }
    fig.save(out, "fig19_modes")?;
    let lv = list(&cfg.mode_levels);
    let which = if cfg.mode == "paper" {
        "the paper's levels".to_string()
    } else {
        format!(
            "levels {lv} of the quick {levels}-level tree, since the paper's 1, 5, 8 do not all exist there"
        )
    };
    let empty_txt = if empty.is_empty() {
        String::new()
    } else {
        // every level of the cracked run whose first bin kept no slow mode
        let no_slow: Vec<usize> = (0..levels)
            .filter(|&l| first_bin(dc, l).is_some_and(|b| b.slow.is_empty()))
            .collect();
        let reasons = match empty.as_slice() {
            [l] => format!("level {l}: {}", why_none(*l)),
            _ => format!(
                "levels {} ({})",
                list(&empty),
                empty
                    .iter()
                    .map(|&l| format!("level {l}: {}", why_none(l)))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        };
        let adds = added
            .iter()
            .map(|(m, r)| {
                format!(
                    " Level {m}, the level nearest to {} whose first bin has a slow mode{}, is added.",
                    list(r),
                    if Some(*m) == shallowest {
                        " (the shallowest such level)"
                    } else {
                        ""
                    }
                )
            })
            .collect::<String>();
        format!(
            "In this run the cracked signal has no first mode at {reasons}, so {} only the reason{}.{adds} ",
            if empty.len() == 1 {
                "that panel shows"
            } else {
                "those panels show"
            },
            if no_slow.iter().any(|l| !empty.contains(l)) {
                format!(
                    " (of all its levels, the first bins of levels {} kept no slow mode)",
                    list(&no_slow)
                )
            } else {
                String::new()
            },
        )
    };
    let measured = shown
        .iter()
        .map(|(l, wc, wh, r)| {
            format!(
                "level {l}: |ω| = {wc:.3} cracked, {} healthy, correlation of Re φ {}",
                wh.map_or("—".into(), |w| format!("{w:.3}")),
                r.map_or("—".into(), |r| format!("{r:.2}"))
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let increasing = shown.windows(2).all(|w| w[1].1 > w[0].1);
    let alike: Vec<usize> = shown
        .iter()
        .filter(|s| s.3.is_some_and(|r| r >= MODE_ALIKE))
        .map(|s| s.0)
        .collect();
    let verdict = format!(
        "{}, and {}",
        if shown.len() < 2 {
            "|ω| cannot be compared across levels here (fewer than two shown levels have a first mode)"
        } else if increasing {
            "|ω| grows with the level, as the paper finds (deeper levels have shorter bins, so their slow modes may be faster)"
        } else {
            "|ω| does not grow monotonically with the level, unlike the paper's modes (deeper levels have shorter bins, so their slow modes may be faster, not must)"
        },
        if shown.is_empty() {
            "the healthy and cracked first modes cannot be compared".to_string()
        } else if alike.len() == shown.len() {
            format!("the healthy and cracked first modes are alike (|correlation| ≥ {MODE_ALIKE} at every shown level with a first mode), as the paper observes")
        } else if alike.is_empty() {
            format!("unlike the paper's observation, the healthy and cracked first modes differ at every shown level with a first mode (|correlation| < {MODE_ALIKE}; the crack and the wind change which slow mode dominates)")
        } else {
            format!(
                "the healthy and cracked first modes are alike (|correlation| ≥ {MODE_ALIKE}) only at {} {}, unlike the paper's observation for all of its levels",
                if alike.len() == 1 { "level" } else { "levels" },
                list(&alike)
            )
        }
    );
    sections.push(FigureSection {
        id: "fig19".into(),
        title: format!("Figure 19: first modes of levels {}", list(&panel_levels)),
        caption: format!(
            "The real part of the first slow mode of the first time bin of levels {} ({which}) of the {MODAL_LOAD} runs, cracked (red) and healthy (grey), over the snapshot's d + 1 = {} samples in degrees of the damaged gear; the first mode is the slow mode with the largest contribution |b_k|·‖φ_k‖ to p_0^l (the eigensolver's order is arbitrary), and each panel gives its |ω| = |ln λ|/Δt, the modulus of the paper's ω = ln(λ)/Δt (Algorithm 1) with Δt = {dt} model time units per sample (Ω_mesh = {omega_mesh}). \
             {empty_txt}Measured ({}): {verdict}.",
            list(&panel_levels),
            d + 1,
            if measured.is_empty() { "no shown level has a first mode".to_string() } else { measured },
        ),
        stems: vec!["fig19_modes".into()],
    });

    // Figure 25 and the per-level table.
    let comps = dc
        .components
        .iter()
        .find(|(i, _)| *i == 0)
        .map(|(_, c)| c)
        .ok_or_else(|| anyhow!("the mrDMD engine returned no components p_0^l"))?;
    let mut fig = Figure::new()
        .title(format!(
            "Components p_0^l of {} (delay {d}, L = {})",
            sc.name, cfg.max_level
        ))
        .size(1200, 150);
    let mut rows = Vec::new();
    let mut json_levels = Vec::new();
    let mut standing = Vec::new();
    for (l, p) in comps.iter().enumerate() {
        let bin = first_bin(dc, l);
        let n_slow = bin.map_or(0, |b| b.slow.len());
        let max_abs = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let env = sigproc::instantaneous_amplitude(&sigproc::analytic_signal(p)?);
        let loc = localisation(&x, &env);
        if loc.is_some_and(|r| r.ratio > STANDS_OUT_RATIO) {
            standing.push(l);
        }
        let m = first_mode(dc, l, dt);
        fig = fig.panel(crack_lines(
            Panel::new(if bin.is_some_and(|b| b.slow.is_empty()) {
                format!("l = {l}: the first bin kept no slow mode, so p_0^{l} = 0")
            } else {
                format!("l = {l}: {n_slow} slow modes, max |p_0^{l}| = {max_abs:.3e}")
            })
            .x_unit(XUnit::Degrees)
            .y_label(format!("p_0^{l}"))
            .line_color(
                x.clone(),
                p.clone(),
                "",
                Rgb::palette(if l >= 7 { l + 1 } else { l }),
            ),
            lo,
            hi,
        ));
        rows.push(vec![
            l.to_string(),
            bin.map_or("—".into(), |b| b.len.to_string()),
            bin.map_or("—".into(), |b| b.rank.to_string()),
            n_slow.to_string(),
            m.as_ref()
                .map_or("—".into(), |m| format!("{:.4}", m.omega.norm())),
            format!("{max_abs:.3e}"),
            match loc {
                Some(l) => format!("{:.2} (peak at {:.1}°)", l.ratio, l.peak_angle),
                None => "n/a".into(),
            },
        ]);
        json_levels.push(json!({
            "level": l,
            "bin_snapshots": bin.map(|b| b.len),
            "rank": bin.map(|b| b.rank),
            "slow_modes": n_slow,
            "first_mode_abs_omega": m.as_ref().map(|m| m.omega.norm()),
            "max_abs_component": max_abs,
            "component_envelope_ratio": loc.map(|l| l.ratio),
        }));
    }
    fig.save(out, "fig25_components")?;
    // levels whose first bin kept no slow mode, so that p_0^l = 0
    let zero_levels: Vec<usize> = (0..levels)
        .filter(|&l| first_bin(dc, l).is_some_and(|b| b.slow.is_empty()))
        .collect();
    let zero_txt = match zero_levels.len() {
        0 => String::new(),
        1 => format!(
            "The first bin of level {} kept no slow mode (a slow mode of a bin of n snapshots needs |ω| < {rule}, and no DMD eigenvalue of that bin met it), so that component is zero. ",
            zero_levels[0]
        ),
        _ => format!(
            "The first bins of levels {} kept no slow mode (a slow mode of a bin of n snapshots needs |ω| < {rule}, and no DMD eigenvalue of those bins met it), so those components are zero. ",
            list(&zero_levels)
        ),
    };
    sections.push(FigureSection {
        id: "fig25".into(),
        title: "Figure 25: per-level components p_0^l".into(),
        caption: format!(
            "The components p_0^l = Σ_k b_k φ_k of the first time bin of every level l = 0 … {} of {} (the paper's equation for p_0^l, §4.2; the paper shows them for the experimental gearbox, here for the simulated {MODAL_LOAD} cracked run), crack angles marked; together with r_0 they add up to the first snapshot ỹ_0. \
             {zero_txt}Deeper levels have shorter bins and so admit faster slow modes; measured on the Hilbert envelope of p_0^l (table 'Modal analysis'), the crack stands out (ρ > {STANDS_OUT_RATIO}) {}.",
            levels - 1,
            sc.name,
            match standing.len() {
                0 => "in no level".to_string(),
                1 => format!("in level {}", standing[0]),
                _ => format!("in levels {}", list(&standing)),
            }
        ),
        stems: vec!["fig25_components".into()],
    });

    // Figure 26.
    let c = cfg.counter_level.min(comps.len().saturating_sub(1));
    let mut partial = vec![0.0; d + 1];
    for p in &comps[..=c] {
        for (a, v) in partial.iter_mut().zip(p) {
            *a += v;
        }
    }
    let first = &sc.acc[..=d];
    let left: Vec<f64> = first.iter().zip(&partial).map(|(y, p)| y - p).collect();
    let check = counter
        .iter()
        .find(|(n, _)| *n == sc.name)
        .filter(|(_, det)| det.residual.len() == left.len() && det.decomposition.max_level == c)
        .map(|(_, det)| {
            let diff = left
                .iter()
                .zip(&det.residual)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            let scale = det.residual.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            diff / scale.max(f64::MIN_POSITIVE)
        });
    let left_env = sigproc::instantaneous_amplitude(&sigproc::analytic_signal(&left)?);
    let left_loc = localisation(&x, &left_env);
    let part_env = sigproc::instantaneous_amplitude(&sigproc::analytic_signal(&partial)?);
    let part_loc = localisation(&x, &part_env);
    // the signal drawn thick and light under the partial reconstruction, so
    // that both show where they differ
    let mut top = Panel::new(format!(
        "first snapshot ỹ_0 (thick grey) and y_0^(0-{c}) (blue)"
    ))
    .x_unit(XUnit::Degrees)
    .y_label("ẍ")
    .line_color(x.clone(), first.to_vec(), "ỹ_0", Rgb(180, 180, 180));
    if let Some(sr) = top.series.last_mut() {
        sr.width = 4;
    }
    let top = top.line_color(
        x.clone(),
        partial.clone(),
        format!("y_0^(0-{c})"),
        Rgb::BLUE,
    );
    let fig = Figure::new()
        .title(format!(
            "Partial reconstruction y_0^(0-{c}) = Σ_(l=0..{c}) p_0^l of {}",
            sc.name
        ))
        .size(1200, 240)
        .panel(crack_lines(top, lo, hi))
        .panel(crack_lines(
            Panel::new(format!(
                "what it leaves: ỹ_0 − y_0^(0-{c}) (levels {} … {} and r_0) and its envelope",
                c + 1,
                levels - 1
            ))
            .x_unit(XUnit::Degrees)
            .y_label(format!("ỹ_0 − y_0^(0-{c})"))
            .line_color(x.clone(), left.clone(), "", Rgb::BLACK)
            .line_color(x.clone(), left_env.clone(), "envelope", Rgb::ORANGE),
            lo,
            hi,
        ));
    fig.save(out, "fig26_partial")?;
    let paper_levels = if cfg.mode == "paper" {
        "the paper's y_0^{1-8}, its first eight levels, numbered from 1 there".to_string()
    } else {
        format!("quick: the levels of the L = {c} counter-example, as the paper's first eight levels, y_0^{{1-8}}, are those of its L = 7 one")
    };
    let check_txt = match check {
        Some(0.0) => format!(" (measured: bit for bit the L = {c} residual of figure 18)"),
        Some(e) => format!(" (measured: the L = {c} residual of figure 18 to a relative {e:.1e})"),
        None => String::new(),
    };
    let full_loc = localisation(&sc.angle[..dets[kc].amplitude.len()], &dets[kc].amplitude);
    let rho = |l: Option<Localisation>| match l {
        Some(l) => format!("ρ = {:.2}, peak at {:.1}°", l.ratio, l.peak_angle),
        None => "ρ n/a".into(),
    };
    sections.push(FigureSection {
        id: "fig26".into(),
        title: format!("Figure 26: partial reconstruction from levels 0 … {c}"),
        caption: format!(
            "The sum of the components of the first {} levels, y_0^(0-{c}) = Σ_(l=0..{c}) p_0^l ({paper_levels}), against the first snapshot ỹ_0 of {}, and below what it leaves, ỹ_0 − y_0^(0-{c}) with its Hilbert envelope, which is exactly the residual of an mrDMD stopped at level {c}{check_txt}. \
             By the summary criterion the crack, measured on the envelopes, {} in the partial reconstruction ({}) and {} in what it leaves ({}); the paper's point is that the damage lives in the deeper levels and r_0, and in this run's r_0 at L = {} (figure 16) it {} ({}).",
            c + 1,
            sc.name,
            if part_loc.is_some_and(|l| l.ratio > STANDS_OUT_RATIO) { "stands out" } else { "does not stand out" },
            rho(part_loc),
            if left_loc.is_some_and(|l| l.ratio > STANDS_OUT_RATIO) { "stands out" } else { "does not stand out" },
            rho(left_loc),
            cfg.max_level,
            if full_loc.is_some_and(|l| l.ratio > STANDS_OUT_RATIO) { "stands out" } else { "does not stand out" },
            rho(full_loc),
        ),
        stems: vec!["fig26_partial".into()],
    });

    let table = Table {
        caption: format!(
            "Modal analysis of {} (first bin of each level; figures 19, 25)",
            sc.name
        ),
        header: [
            "level l",
            "snapshots in the first bin",
            "DMD rank",
            "slow modes",
            "|ω| of the first mode",
            "max |p_0^l|",
            "ρ of |H(p_0^l)|",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows,
    };
    let json = json!({
        "scenario": sc.name,
        "mode_levels": cfg.mode_levels,
        "levels": json_levels,
        "partial_levels": c,
        "partial_equals_counter_residual_rel": check,
        "partial_leftover_ratio": left_loc.map(|l| l.ratio),
        "partial_ratio": part_loc.map(|l| l.ratio),
    });
    Ok(Modal {
        sections,
        table,
        json,
    })
}

/// |correlation| of the healthy and cracked `Re φ` above which figure 19
/// calls the first modes alike.
const MODE_ALIKE: f64 = 0.9;

/// The normalised correlation `|⟨a, b⟩| / (‖a‖ ‖b‖)` (0 when either is zero).
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    if na > 0.0 && nb > 0.0 {
        dot.abs() / (na * nb)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_mode_gives_the_papers_omega_of_a_known_tone() {
        // y = cos(0.01 k): λ = e^{±0.01 i}, so ω = ln λ / Δt = ±0.01 i / Δt;
        // slow at level 0 (|ln λ| = 0.01 < 2π / 200 snapshots)
        let dt = 0.5;
        let y: Vec<f64> = (0..600).map(|k| (0.01 * k as f64).cos()).collect();
        let opts = DetectOptions {
            delay: Some(400),
            max_level: 0,
            rank: mrdmd::Rank::Fixed(2),
            dt,
            ..Default::default()
        };
        let det = detect_modal(&y, &opts, &mrdmd::DenseEngine).unwrap();
        let m = first_mode(&det.decomposition, 0, dt).unwrap();
        assert_eq!((m.level, m.bin_len, m.n_slow), (0, 200, 2));
        assert!((m.omega.norm() - 0.02).abs() < 1e-8, "{}", m.omega);
        assert!(m.omega.im > 0.0, "the upper mode of the pair: {}", m.omega);
        assert_eq!(m.mode_re.len(), 401);
        // Re φ is a sinusoid of the same frequency over the snapshot's rows:
        // its least-squares fit by a·cos + b·sin leaves (almost) nothing
        let (c, sn): (Vec<f64>, Vec<f64>) = (0..401)
            .map(|k| ((0.01 * k as f64).cos(), (0.01 * k as f64).sin()))
            .unzip();
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let (cc, cs, ss) = (dot(&c, &c), dot(&c, &sn), dot(&sn, &sn));
        let (rc, rs) = (dot(&m.mode_re, &c), dot(&m.mode_re, &sn));
        let det2 = cc * ss - cs * cs;
        let (a, b) = ((rc * ss - rs * cs) / det2, (rs * cc - rc * cs) / det2);
        let misfit = m
            .mode_re
            .iter()
            .enumerate()
            .fold(0.0f64, |e, (k, v)| e.max((v - a * c[k] - b * sn[k]).abs()));
        let scale = m.mode_re.iter().fold(0.0f64, |e, v| e.max(v.abs()));
        assert!(misfit < 1e-8 * scale, "{misfit} vs {scale}");
        // p_0^0 is the whole first snapshot and r_0 vanishes
        let p0 = &det.decomposition.components[0].1[0];
        let err = p0
            .iter()
            .zip(&y)
            .fold(0.0f64, |e, (p, v)| e.max((p - v).abs()));
        assert!(err < 1e-8, "{err}");
        assert!(first_mode(&det.decomposition, 1, dt).is_none());
    }

    #[test]
    fn modal_figures_explain_levels_without_slow_modes() {
        // a tone with |ln λ| = 0.045 over 400 snapshots: not slow in the bins
        // of levels 0 (400) and 1 (200), slow in those of level 2 (100)
        let (n, d) = (1200usize, 800usize);
        let make = |name: &'static str, cracked: bool| {
            let acc: Vec<f64> = (0..n)
                .map(|k| {
                    (0.045 * k as f64).cos()
                        + if cracked && (300..305).contains(&k) {
                            0.5
                        } else {
                            0.0
                        }
                })
                .collect();
            Scenario {
                name,
                load: MODAL_LOAD,
                cracked,
                t: (0..n).map(|k| k as f64).collect(),
                angle: (0..n).map(|k| k as f64 * 0.1).collect(),
                acc,
                force: None,
                wind: None,
            }
        };
        let scen = vec![make("wind13-healthy", false), make("wind13-cracked", true)];
        let opts = DetectOptions {
            delay: Some(d),
            max_level: 3,
            rank: mrdmd::Rank::Fixed(2),
            dt: 1.0,
            ..Default::default()
        };
        let dets: Vec<_> = scen
            .iter()
            .map(|s| detect_modal(&s.acc, &opts, &mrdmd::DenseEngine).unwrap())
            .collect();
        let mut cfg = DemoConfig::quick("test.");
        cfg.delay = d;
        cfg.max_level = 3;
        cfg.counter_level = 1;
        cfg.mode_levels = [0, 1, 3];
        let dir = tempfile::tempdir().unwrap();
        let m = modal_figures(dir.path(), &cfg, &scen, &dets, &[], &opts).unwrap();
        let f19 = &m.sections[0];
        assert_eq!(f19.title, "Figure 19: first modes of levels 0, 1, 2, 3");
        // level 2 stands in for 0 and 1 (nearest) and 3 (nearest, on a tie
        // the shallower), and is added once
        assert!(
            f19.caption.contains(
                "no first mode at levels 0, 1, 3 (level 0: its first bin (400 snapshots, rank 2) kept no slow mode (none with |ω| < 2π/(n Δt) = 0.0157); level 1:"
            ) && f19.caption.contains("; level 3: its first bin (50 snapshots")
                && f19.caption.contains("so those panels show only the reason.")
                && f19.caption.contains(
                    "Level 2, the level nearest to 0, 1, 3 whose first bin has a slow mode (the shallowest such level), is added."
                ),
            "{}",
            f19.caption
        );
        assert!(
            m.sections[1]
                .caption
                .contains("The first bins of levels 0, 1, 3 kept no slow mode (a slow mode of a bin of n snapshots needs |ω| < 2π/(n Δt)"),
            "{}",
            m.sections[1].caption
        );
        for stem in ["fig19_modes", "fig25_components", "fig26_partial"] {
            assert!(dir.path().join(format!("{stem}.png")).is_file(), "{stem}");
        }
        assert_eq!(m.json["levels"].as_array().unwrap().len(), 4);
        assert_eq!(m.table.rows.len(), 4);
    }

    #[test]
    fn correlation_is_normalised() {
        assert!((correlation(&[1.0, 2.0], &[-2.0, -4.0]) - 1.0).abs() < 1e-15);
        assert_eq!(correlation(&[1.0, 0.0], &[0.0, 3.0]), 0.0);
        assert_eq!(correlation(&[0.0, 0.0], &[1.0, 3.0]), 0.0);
    }
}
