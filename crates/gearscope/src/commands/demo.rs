//! `gearscope demo [--out DIR] [--quick]`: the paper's simulation study end to
//! end (paper §4), every figure regenerated, and an HTML report `DIR/index.html`.
//!
//! Stages: simulate the six headline scenarios (steady load, turbulent wind
//! 5 m/s and 13 m/s; healthy and cracked, severity 0.13), run the baselines
//! (FFT with the mesh harmonics, TSA over the mesh period, EMD + Hilbert), run
//! the mrDMD residual pipeline (Algorithm 2) on every scenario, and the
//! too-shallow counter-example of the paper's figure 18 on the cracked ones.
//!
//! # Configurations
//! * **paper**: the whole 40201-sample signal, delay 32000, `L = 11`,
//!   counter-example `L = 7`. Needs the structure-exploiting `hankel` engine
//!   (the dense engine would need a 32001 × 8201 SVD).
//! * **quick**: the first 6000 samples (0 … 161°, so the crack hit at 67° is
//!   inside `r_0`, which covers 0 … 129°), delay 4800 (the paper's fraction
//!   0.796 of the window), `L = 7`, counter-example `L = 3` (the paper's
//!   `11 → 7` shifted to the shallower tree of the smaller window), dense
//!   engine. The signal is not resampled: a shorter window keeps the physics
//!   and the method unchanged.
//!
//! Without `--quick` the paper configuration runs when the `hankel` engine is
//! registered, else the quick one, and the page says so.
//!
//! # Summary criterion (measured, never assumed)
//! For an envelope `e(θ)` over the gear angle θ, the crack windows are
//! `[a − 5°, a + 10°]` for the crack angles `a ∈ {67°, 427°, 787°}` inside the
//! analysed range (the contact window `[a, a + 5°)` widened by 5° either side).
//! The localisation ratio is `ρ = max_{θ ∈ windows} e / max_{θ ∉ windows} e`; the
//! damage *stands out* when `ρ > 2` ([`STANDS_OUT_RATIO`]): the envelope near the
//! crack is at least twice its largest value anywhere else. The healthy
//! scenarios are measured with the same windows as a control. The FFT has no
//! angle: its row gives the sideband energy ratio (amplitudes at the mesh
//! harmonics ± 1…3 revolution orders over the amplitudes at the harmonics) and
//! the damage stands out when the cracked ratio exceeds the healthy one of the
//! same load by [`STANDS_OUT_RATIO`].

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, Context};
use clap::Args;
use serde_json::json;

use crate::engines;
use crate::io;
use crate::pipeline::{self, DetectOptions};
use crate::plot::{self, Figure, Panel, Rect, Rgb, XUnit};
use crate::progress::Progress;
use crate::report::{FigureSection, Report, Table};

/// Localisation ratio above which the damage "stands out" (see the module docs).
pub const STANDS_OUT_RATIO: f64 = 2.0;

/// Crack angles of the damaged gear within the paper's 3 revolutions (DESIGN.md §2).
pub const CRACK_ANGLES: [f64; 3] = [67.0, 427.0, 787.0];

/// Width of the crack's contact window in degrees (`[67°, 72°)`).
const CRACK_WIDTH: f64 = 5.0;

/// Margin either side of the crack window for the localisation ratio, degrees.
const CRACK_MARGIN: f64 = 5.0;

/// Revolution orders of the sidebands used by the FFT sideband energy ratio.
const SIDEBAND_ORDERS: usize = 3;

/// Arguments of `gearscope demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output directory (created if needed); the report is DIR/index.html.
    #[arg(long, default_value = "gearscope-demo")]
    pub out: PathBuf,
    /// Reduced configuration for a fast look (first 6000 samples, delay 4800, L = 7, dense engine; about 1.5 min on 2 shared cores).
    /// Without it the paper configuration runs on the hankel engine (9 paper-scale mrDMD runs: 41 min measured on 2 shared cores).
    #[arg(long)]
    pub quick: bool,
}

/// The analysis configuration of a demo run.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoConfig {
    /// "paper" or "quick".
    pub mode: &'static str,
    /// Samples analysed by the mrDMD (the first `window` of each signal).
    pub window: usize,
    /// Delay of the time-delay embedding.
    pub delay: usize,
    /// Deepest mrDMD level.
    pub max_level: usize,
    /// The too-shallow level of the figure-18 counter-example; the partial
    /// reconstruction of figure 26 sums the components of levels
    /// `0..=counter_level` (the paper's "first eight levels" at paper scale).
    pub counter_level: usize,
    /// The levels whose first slow mode figure 19 shows (paper: 1, 5, 8).
    pub mode_levels: [usize; 3],
    /// Engine name (see [`engines::by_name`]).
    pub engine: &'static str,
    /// Why this configuration was chosen (shown on the page).
    pub note: String,
}

impl DemoConfig {
    /// The paper's configuration (needs the `hankel` engine).
    pub fn paper() -> DemoConfig {
        DemoConfig {
            mode: "paper",
            window: gearsim::model::PAPER_SAMPLES,
            delay: 32000,
            max_level: 11,
            counter_level: 7,
            mode_levels: [1, 5, 8],
            engine: "hankel",
            note: "Paper configuration: the whole signal (40201 samples), delay 32000, L = 11; counter-example L = 7.".into(),
        }
    }

    /// The reduced configuration (dense engine, a 6000-sample window).
    pub fn quick(reason: &str) -> DemoConfig {
        DemoConfig {
            mode: "quick",
            window: 6000,
            delay: 4800,
            max_level: 7,
            counter_level: 3,
            mode_levels: [1, 3, 5],
            engine: "dense",
            note: format!(
                "Reduced (quick) configuration: {reason} The mrDMD analyses the first 6000 samples of each 40201-sample signal \
                 (0 to 161 degrees of the damaged gear, not resampled), with delay 4800 (the paper's fraction 0.796), \
                 L = 7 and the counter-example L = 3, on the dense engine; r_0 then covers 0 to 129 degrees and contains \
                 one crack hit (67 degrees). The modal analysis shows the first modes of levels 1, 3 and 5 (the paper's \
                 1, 5 and 8 do not all exist in the 8-level tree) and the partial reconstruction sums levels 0 to 3 \
                 (the paper: the first eight levels, 0 to 7). The baselines (FFT, TSA, EMD) use the whole signal as in the paper."
            ),
        }
    }

    /// The configuration for the command-line flags.
    pub fn choose(quick: bool) -> DemoConfig {
        if quick {
            DemoConfig::quick("requested with --quick.")
        } else if engines::by_name("hankel").is_some() {
            DemoConfig::paper()
        } else {
            DemoConfig::quick(
                "the paper scale (a 32001 x 8201 Hankel matrix per signal) needs the structure-exploiting \"hankel\" \
                 engine, which is not registered in this build, so the quick configuration runs instead.",
            )
        }
    }
}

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

/// The load whose runs the modal analysis (figures 19, 25, 26) studies, as the paper (§4.2).
const MODAL_LOAD: &str = "wind 13 m/s";

/// [`pipeline::detect`] with the slow modes and the per-level components
/// `p_0^l = Σ_k b_k^(l,1) φ_k^(l,1)` (paper §4.2) also requested from the
/// engine (`Request { modes: true, components: true }`; both the dense and
/// the hankel engine honour them), in the same single fit.
fn detect_modal(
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
struct Modal {
    sections: Vec<FigureSection>,
    table: Table,
    json: serde_json::Value,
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
fn modal_figures(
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

/// One simulated scenario.
struct Scenario {
    name: &'static str,
    load: &'static str,
    cracked: bool,
    t: Vec<f64>,
    angle: Vec<f64>,
    acc: Vec<f64>,
    force: Option<Vec<f64>>,
    wind: Option<Vec<f64>>,
}

/// Baseline results of one scenario.
struct Baselines {
    freq: Vec<f64>,
    spectrum: Vec<f64>,
    harmonics: Vec<(usize, f64, f64)>,
    ser: f64,
    tsa_x: Vec<f64>,
    tsa_amp: Vec<f64>,
    tsa_phase: Vec<f64>,
    tsa_res_angle: Vec<f64>,
    tsa_res_env: Vec<f64>,
    imfs: Vec<Vec<f64>>,
    imf1_env: Vec<f64>,
}

const SCENARIOS: [(&str, &str, bool); 6] = [
    ("steady-healthy", "steady load", false),
    ("steady-cracked", "steady load", true),
    ("wind5-healthy", "wind 5 m/s", false),
    ("wind5-cracked", "wind 5 m/s", true),
    ("wind13-healthy", "wind 13 m/s", false),
    ("wind13-cracked", "wind 13 m/s", true),
];

fn crack_lines(mut p: Panel, lo: f64, hi: f64) -> Panel {
    for a in CRACK_ANGLES {
        if a >= lo && a <= hi {
            p = p.vline(a, format!("{a}°"), Rgb::RED);
        }
    }
    p
}

fn fmt_ratio(l: Option<Localisation>, cracked: bool) -> String {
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

/// The root mean square of `v` (0 when empty).
fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    }
}

/// The paper's figure-18 claim (§4.1): with `L = 7` instead of 11 the 13 m/s
/// crack cannot be detected in `r_0`. It is about this load only.
const PAPER_COUNTER_LOAD: &str = MODAL_LOAD;

/// One cracked scenario of the too-shallow counter-example (figure 18).
struct CounterRow<'a> {
    name: &'a str,
    load: &'a str,
    /// Localisation of `|H(r_0)|` at `L = cfg.counter_level`.
    shallow: Option<Localisation>,
    /// The same at `L = cfg.max_level`.
    deep: Option<Localisation>,
    /// RMS of `r_0` at the counter level over that at `max_level`.
    rms_ratio: f64,
}

fn stands_out(l: Option<Localisation>) -> bool {
    l.is_some_and(|l| l.ratio > STANDS_OUT_RATIO)
}

/// The caption of figure 18, from the measured localisation ratios of this
/// run: whether the crack stands out at the counter level, and whether that
/// agrees with the paper's figure 18 (13 m/s, `L = 7`: not detectable).
fn fig18_caption(cfg: &DemoConfig, rows: &[CounterRow]) -> String {
    let (c, big_l) = (cfg.counter_level, cfg.max_level);
    let which = if cfg.mode == "paper" {
        format!("L = {c}, as the paper's figure 18")
    } else {
        format!("L = {c}, the quick tree's analogue of the paper's L = 7 with L = 11")
    };
    let r = |l: Option<Localisation>| l.map_or("n/a".into(), |l| format!("{:.2}", l.ratio));
    let measured = rows
        .iter()
        .map(|w| format!("{} {} ({})", w.name, r(w.shallow), r(w.deep)))
        .collect::<Vec<_>>()
        .join(", ");
    let rms = rows
        .iter()
        .map(|w| format!("{:.2}× ({})", w.rms_ratio, w.name))
        .collect::<Vec<_>>()
        .join(", ");
    let paper = match rows.iter().find(|w| w.load == PAPER_COUNTER_LOAD) {
        None => format!("No {PAPER_COUNTER_LOAD} cracked run was fitted, so the paper's claim is not tested here."),
        Some(w) => match w.shallow {
            None => format!(
                "At {PAPER_COUNTER_LOAD}, the paper's case, ρ cannot be measured (no crack angle inside r_0), so the paper's claim is not tested here."
            ),
            Some(l) if l.ratio > STANDS_OUT_RATIO => format!(
                "At {PAPER_COUNTER_LOAD}, the paper's case, the crack still stands out at L = {c} (ρ = {:.2} > {STANDS_OUT_RATIO}, peak at {:.1}°): this run does not reproduce the paper, which finds the damage undetectable with L = 7.",
                l.ratio, l.peak_angle
            ),
            Some(l) => format!(
                "At {PAPER_COUNTER_LOAD}, the paper's case, the crack does not stand out at L = {c} (ρ = {:.2} ≤ {STANDS_OUT_RATIO}), as the paper finds with L = 7.",
                l.ratio
            ),
        },
    };
    let others: Vec<&CounterRow> = rows
        .iter()
        .filter(|w| w.load != PAPER_COUNTER_LOAD)
        .collect();
    let names = |v: Vec<&str>| v.join(", ");
    let out: Vec<&str> = others
        .iter()
        .filter(|w| stands_out(w.shallow))
        .map(|w| w.name)
        .collect();
    let quiet: Vec<&str> = others
        .iter()
        .filter(|w| !stands_out(w.shallow))
        .map(|w| w.name)
        .collect();
    let rest = match (out.is_empty(), quiet.is_empty()) {
        (true, true) => String::new(),
        (false, true) => format!(
            " Under the other loads, which the paper does not show at L = 7, it stands out too ({}).",
            names(out)
        ),
        (true, false) => format!(
            " Under the other loads, which the paper does not show at L = 7, it does not stand out either ({}).",
            names(quiet)
        ),
        (false, false) => format!(
            " Under the other loads, which the paper does not show at L = 7, it stands out in {} and not in {}.",
            names(out),
            names(quiet)
        ),
    };
    format!(
        "The envelope of r_0 for the cracked signals when the mrDMD stops at level {c} instead of {big_l} ({which}): the components of levels {} … {big_l} are not subtracted, so r_0 also keeps the slow modes of those levels (measured RMS of r_0 relative to L = {big_l}: {rms}); only the cracked runs are fitted at L = {c}, so unlike the paper's figure there is no healthy residual to compare with, and the summary criterion's ρ is the test. \
         Measured ρ at L = {c} (at L = {big_l}): {measured}. {paper}{rest}",
        c + 1
    )
}

/// The summary-table cell of the counter-example column for a cracked
/// scenario, with the paper's figure-18 verdict on its own load.
fn counter_cell(load: &str, l: Option<Localisation>) -> String {
    let cell = fmt_ratio(l, true);
    match l {
        Some(_) if load == PAPER_COUNTER_LOAD => {
            if stands_out(l) {
                format!("{cell}, unlike the paper's figure 18 (not detectable at L = 7)")
            } else {
                format!("{cell}, as in the paper's figure 18 (L = 7)")
            }
        }
        _ => cell,
    }
}

/// Sideband energy ratio of a spectrum: sidebands `h f_mesh ± k f_rev`
/// (`k = 1..=3`, maximum within ±1 bin) over the harmonics' amplitudes.
fn sideband_ratio(spec: &sigproc::Spectrum, harmonics: &[sigproc::Harmonic], f_rev: f64) -> f64 {
    let res = spec.resolution();
    let n = spec.value.len();
    let at = |f: f64| -> f64 {
        let b = (f / res).round();
        if b < 1.0 || b as usize + 1 >= n {
            return 0.0;
        }
        let b = b as usize;
        spec.value[b - 1].max(spec.value[b]).max(spec.value[b + 1])
    };
    let (mut side, mut main) = (0.0, 0.0);
    for h in harmonics {
        main += h.value;
        for k in 1..=SIDEBAND_ORDERS {
            side += at(h.frequency - k as f64 * f_rev) + at(h.frequency + k as f64 * f_rev);
        }
    }
    if main > 0.0 {
        side / main
    } else {
        f64::NAN
    }
}

fn run_baselines(s: &Scenario) -> anyhow::Result<Baselines> {
    let mesh_period = super::baseline::DEFAULT_MESH_PERIOD;
    let fmesh = 1.0 / mesh_period;
    let f_rev = fmesh / gearsim::model::TEETH as f64;
    let dt = gearsim::model::OUTPUT_STEP;
    let spec = sigproc::amplitude_spectrum(&s.acc).context("computing the spectrum")?;
    let marks =
        sigproc::mark_harmonics(&spec, fmesh, 5, 2).context("marking the mesh harmonics")?;
    let ser = sideband_ratio(&spec, &marks, f_rev);
    let freq: Vec<f64> = spec.frequency.iter().map(|f| f / dt).collect();
    let harmonics = marks
        .iter()
        .map(|m| (m.order, m.frequency / dt, m.value))
        .collect();

    let r = sigproc::tsa(&s.acc, &sigproc::Period::Samples(mesh_period))
        .context("time-synchronous averaging")?;
    let feats =
        sigproc::hilbert_features(&r.average, 1.0).context("Hilbert transform of the TSA")?;
    let b0 = r.boundaries[0];
    let seg = r.boundaries[1] - r.boundaries[0];
    let npts = r.len();
    let tsa_x: Vec<f64> = (0..npts)
        .map(|j| {
            let t = b0 + j as f64 * seg / npts as f64;
            let i = (t.floor() as usize).min(s.angle.len() - 2);
            s.angle[i] + (s.angle[i + 1] - s.angle[i]) * (t - i as f64)
        })
        .collect();
    let (first, residual) =
        sigproc::tsa_residual(&s.acc, &r).context("computing the TSA residual")?;
    let z = sigproc::analytic_signal(&residual)?;
    let tsa_res_env = sigproc::instantaneous_amplitude(&z);
    let tsa_res_angle = s.angle[first..first + residual.len()].to_vec();

    let d = sigproc::emd(&s.acc, &sigproc::EmdConfig::default())
        .context("empirical mode decomposition")?;
    let imf1 = d
        .imfs
        .first()
        .ok_or_else(|| anyhow!("EMD of {} returned no IMF", s.name))?;
    let zi = sigproc::analytic_signal(imf1)?;
    let imf1_env = sigproc::instantaneous_amplitude(&zi);
    Ok(Baselines {
        freq,
        spectrum: spec.value.clone(),
        harmonics,
        ser,
        tsa_x,
        tsa_amp: feats.amplitude,
        tsa_phase: feats.phase,
        tsa_res_angle,
        tsa_res_env,
        imfs: d.imfs.iter().take(4).cloned().collect(),
        imf1_env,
    })
}

/// Runs `gearscope demo`.
pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let cfg = DemoConfig::choose(args.quick);
    let engine = engines::by_name(cfg.engine)
        .ok_or_else(|| anyhow!("the mrDMD engine {} is not available", cfg.engine))?;
    io::ensure_out_dir(&args.out)?;
    let out = &args.out;
    let mut progress = Progress::new();
    let say = |msg: &str| eprintln!("[demo {:6.1} s] {msg}", start.elapsed().as_secs_f64());
    say(&format!(
        "{} configuration, output {}",
        cfg.mode,
        out.display()
    ));

    // 1. simulate
    progress.stage_with_len("simulating 6 scenarios", SCENARIOS.len() as u64);
    say("simulating the 6 scenarios");
    let mut scen = Vec::new();
    for (k, (name, load, cracked)) in SCENARIOS.iter().enumerate() {
        let o = gearsim::preset(name)?
            .run()
            .with_context(|| format!("simulating {name}"))?;
        scen.push(Scenario {
            name,
            load,
            cracked: *cracked,
            t: o.signal.t,
            angle: o.signal.angle_deg,
            acc: o.signal.acc,
            force: o.force.map(|f| f.values),
            wind: o.wind,
        });
        progress.set_position(k as u64 + 1);
    }
    if scen.iter().any(|s| s.acc.len() < cfg.window) {
        return Err(anyhow!(
            "a simulated signal is shorter than the analysis window of {} samples",
            cfg.window
        ));
    }

    // 2. baselines
    progress.stage_with_len("baselines (FFT, TSA, EMD)", SCENARIOS.len() as u64);
    say("baselines: FFT, TSA, EMD on the whole signals");
    let mut base = Vec::new();
    for (k, s) in scen.iter().enumerate() {
        base.push(run_baselines(s).with_context(|| format!("baselines of {}", s.name))?);
        progress.set_position(k as u64 + 1);
    }

    // 3. mrDMD
    let opts = DetectOptions {
        delay: Some(cfg.delay),
        max_level: cfg.max_level,
        dt: gearsim::model::OUTPUT_STEP,
        ..Default::default()
    };
    progress.stage_with_len(
        format!("mrDMD L = {} ({} engine)", cfg.max_level, cfg.engine),
        SCENARIOS.len() as u64,
    );
    let mut dets = Vec::new();
    for (k, s) in scen.iter().enumerate() {
        say(&format!(
            "mrDMD L = {} on {} ({} of 6)",
            cfg.max_level,
            s.name,
            k + 1
        ));
        // The 13 m/s runs also return the slow modes and the components
        // p_0^l of the modal analysis (figures 19, 25, 26) in the same fit.
        let d = if s.load == MODAL_LOAD {
            detect_modal(&s.acc[..cfg.window], &opts, engine.as_ref())
        } else {
            pipeline::detect(&s.acc[..cfg.window], &opts, engine.as_ref()).map_err(Into::into)
        }
        .with_context(|| format!("mrDMD of {}", s.name))?;
        dets.push(d);
        progress.set_position(k as u64 + 1);
    }
    progress.stage_with_len(
        format!("mrDMD counter-example L = {}", cfg.counter_level),
        3,
    );
    let counter_opts = DetectOptions {
        max_level: cfg.counter_level,
        ..opts.clone()
    };
    let mut counter = Vec::new();
    for (k, s) in scen.iter().filter(|s| s.cracked).enumerate() {
        say(&format!(
            "mrDMD counter-example L = {} on {}",
            cfg.counter_level, s.name
        ));
        let d = pipeline::detect(&s.acc[..cfg.window], &counter_opts, engine.as_ref())
            .with_context(|| format!("mrDMD (L = {}) of {}", cfg.counter_level, s.name))?;
        counter.push((s.name, d));
        progress.set_position(k as u64 + 1);
    }

    // The tiling of figure 1: the whole tree (every bin of every level) in the
    // quick configuration; at paper scale the bins fitted for r_0.
    let full_tree = if cfg.mode == "quick" {
        progress.stage("mrDMD full tree for figure 1");
        say("mrDMD full tree (every bin) of steady-cracked for the tiling of figure 1");
        let request = mrdmd::Request {
            snapshots: vec![0],
            all_bins: true,
            components: false,
            modes: false,
        };
        Some(
            engine
                .decompose(
                    &scen[1].acc[..cfg.window],
                    cfg.delay,
                    &opts.mrdmd(),
                    &request,
                )
                .context("mrDMD full tree of steady-cracked")?,
        )
    } else {
        None
    };

    // 4. figures
    progress.stage("figures");
    say("writing the figures");
    let mut figs: Vec<FigureSection> = Vec::new();
    let fsec = |id: &str, title: &str, caption: String, stem: &str| FigureSection {
        id: id.into(),
        title: title.into(),
        caption,
        stems: vec![stem.into()],
    };

    // Fig 1: tiling of the steady-cracked run.
    {
        let tree = full_tree.as_ref().unwrap_or(&dets[1].decomposition);
        let ang = &scen[1].angle;
        let mut rects = Vec::new();
        for (l, level) in tree.levels.iter().enumerate() {
            for b in level {
                let x0 = ang[b.start];
                let x1 = ang[(b.start + b.len).min(ang.len() - 1)];
                let fill = if b.slow.is_empty() {
                    Rgb(255, 255, 255)
                } else {
                    // skip the palette's grey (index 7)
                    Rgb::palette(if l >= 7 { l + 1 } else { l })
                };
                let label = if level.len() <= 16 {
                    Some(format!("r{} s{}", b.rank, b.slow.len()))
                } else {
                    None
                };
                rects.push(Rect {
                    x0,
                    x1,
                    y0: l as f64,
                    y1: l as f64 + 1.0,
                    label,
                    fill,
                });
            }
        }
        let nbins: usize = tree.levels.iter().map(|l| l.len()).sum();
        let which = if full_tree.is_some() {
            "every bin of every level was fitted for this figure"
        } else {
            "only the bins that r_0 depends on are fitted at paper scale (pruned fit), so each row shows one bin"
        };
        plot::tiling_figure(
            format!(
                "mrDMD tiling of steady-cracked: {} levels, {} bins (r = DMD rank, s = slow modes)",
                tree.levels.len(),
                nbins
            ),
            "snapshot start angle of the damaged gear [°]",
            "level ℓ (higher = shorter bins, faster slow modes)",
            rects,
        )
        .save(out, "fig01_tiling")?;
        figs.push(fsec(
            "fig1",
            "Figure 1: mrDMD time-frequency tiling",
            format!(
                "Each rectangle is one bin of the mrDMD fitted in this run on the steady-cracked signal (delay {}, L = {}; {which}): its horizontal extent is the bin's snapshots (by the angle of their first sample), its row the level, its label the DMD rank and the number of slow modes kept; white bins kept no slow mode. \
                 Level ℓ halves the bins of level ℓ − 1, so deeper rows resolve faster dynamics over shorter windows, as in the paper's figure 1.",
                cfg.delay, cfg.max_level
            ),
            "fig01_tiling",
        ));
    }

    // Figs 4-8: signals.
    let sig_panel = |s: &Scenario, title: String| {
        let (lo, hi) = (s.angle[0], s.angle[s.angle.len() - 1]);
        crack_lines(
            Panel::new(title)
                .x_unit(XUnit::Degrees)
                .y_label("ẍ")
                .line_color(
                    s.angle.clone(),
                    s.acc.clone(),
                    "",
                    if s.cracked { Rgb::RED } else { Rgb::BLUE },
                ),
            if s.cracked { lo } else { f64::INFINITY },
            hi,
        )
    };
    Figure::new()
        .title("Steady load: acceleration of the gear pair")
        .panel(sig_panel(&scen[0], "healthy".into()))
        .panel(sig_panel(&scen[1], "cracked (severity 0.13)".into()))
        .save(out, "fig04_steady")?;
    figs.push(fsec("fig4", "Figure 4: steady-load signals", "The simulated acceleration under steady load for the healthy and the cracked gear over the three revolutions (40201 samples), with the crack angles marked. The crack's short stiffness drop is hard to see by eye in the raw signal.".into(), "fig04_steady"));
    {
        let mut fig = Figure::new().title("Turbulent wind and the force F_var it produces");
        for s in [&scen[2], &scen[4]] {
            if let (Some(w), Some(f)) = (&s.wind, &s.force) {
                let n = s.t.len().min(w.len());
                fig = fig.panel(
                    Panel::new(format!("{}: hub wind", s.load))
                        .x_label("time [s]")
                        .y_label("wind [m/s]")
                        .line_color(s.t[..n].to_vec(), w[..n].to_vec(), "", Rgb::GREEN),
                );
                let m = s.t.len().min(f.len());
                fig = fig.panel(
                    Panel::new(format!("{}: F_var", s.load))
                        .x_label("time [s]")
                        .y_label("F_var")
                        .line_color(s.t[..m].to_vec(), f[..m].to_vec(), "", Rgb::PURPLE),
                );
            }
        }
        fig.save(out, "fig05_wind")?;
        figs.push(fsec("fig5", "Figure 5: wind and external force", "Kaimal turbulent hub wind (class A, seed 0) at 5 and 13 m/s and the force F_var derived from the NREL 5-MW high-speed-shaft torque. F_var is of the order of, or larger than, the mean force F_m = 0.1, so it dominates the signals of figures 6 and 7.".into(), "fig05_wind"));
    }
    for (stem, id, k, load) in [
        ("fig06_wind5", "fig6", 2usize, "5 m/s"),
        ("fig07_wind13", "fig7", 4usize, "13 m/s"),
    ] {
        Figure::new()
            .title(format!("Wind {load}: acceleration of the gear pair"))
            .panel(sig_panel(&scen[k], "healthy".into()))
            .panel(sig_panel(&scen[k + 1], "cracked (severity 0.13)".into()))
            .save(out, stem)?;
        figs.push(fsec(id, &format!("Figure {}: signals at {load}", &id[3..]), format!("The acceleration at a mean wind of {load} for the healthy and the cracked gear, crack angles marked. The turbulent load modulates the signal and the gears rattle through the backlash, which masks the crack."), stem));
    }
    {
        let mut fig = Figure::new().title("Cracked minus healthy acceleration");
        for k in [0usize, 2, 4] {
            let (h, c) = (&scen[k], &scen[k + 1]);
            let diff: Vec<f64> = c.acc.iter().zip(&h.acc).map(|(a, b)| a - b).collect();
            let hi = c.angle[c.angle.len() - 1];
            fig = fig.panel(crack_lines(
                Panel::new(c.load)
                    .x_unit(XUnit::Degrees)
                    .y_label("Δẍ")
                    .line_color(c.angle.clone(), diff, "", Rgb::BLACK),
                c.angle[0],
                hi,
            ));
        }
        fig.save(out, "fig08_difference")?;
        figs.push(fsec("fig8", "Figure 8: effect of the crack", "The difference between the cracked and the healthy acceleration for each load (same wind seed). Under steady load it is an impulse response at every crack hit; with wind the backlash makes the difference spread over the whole record, so the crack is not a simple additive signature.".into(), "fig08_difference"));
    }

    // Fig 9: spectra.
    {
        let mut fig = Figure::new().title("FFT amplitude spectra (mesh harmonics marked)");
        let fmax = 6.0 / super::baseline::DEFAULT_MESH_PERIOD / gearsim::model::OUTPUT_STEP;
        for (k, s) in scen.iter().enumerate() {
            let b = &base[k];
            let nz = b.freq.partition_point(|&f| f <= fmax).max(2);
            let mut p = Panel::new(s.name)
                .x_label("frequency [cycles per time unit]")
                .y_label("amplitude")
                .log_y(true)
                .line_color(
                    b.freq[..nz].to_vec(),
                    b.spectrum[..nz].iter().map(|v| v.max(1e-12)).collect(),
                    "",
                    Rgb::BLUE,
                );
            for &(o, f, _) in &b.harmonics {
                p = p.vline(
                    f,
                    if o == 1 {
                        "Ω_mesh".to_string()
                    } else {
                        format!("{o}Ω")
                    },
                    Rgb::RED,
                );
            }
            fig = fig.panel(p);
        }
        fig.size(1200, 240).save(out, "fig09_spectra")?;
        figs.push(fsec("fig9", "Figure 9: spectra", "The one-sided amplitude spectra of the six signals up to six times the mesh frequency, the mesh frequency and its harmonics marked in red. The crack adds weak sidebands at multiples of the revolution frequency (1/16 of the mesh frequency) around the harmonics; the summary table gives their measured energy ratio.".into(), "fig09_spectra"));
    }
    // Figs 10-11: TSA amplitude and phase.
    for (stem, id, what) in [
        ("fig10_tsa_amplitude", "fig10", "amplitude"),
        ("fig11_tsa_phase", "fig11", "phase"),
    ] {
        let mut fig =
            Figure::new().title(format!("TSA over the mesh period: instantaneous {what}"));
        for (k, s) in scen.iter().enumerate() {
            let b = &base[k];
            let y = if what == "amplitude" {
                b.tsa_amp.clone()
            } else {
                b.tsa_phase.clone()
            };
            fig = fig.panel(
                Panel::new(s.name)
                    .x_unit(XUnit::Degrees)
                    .y_label(if what == "amplitude" {
                        "|H|"
                    } else {
                        "phase [rad]"
                    })
                    .line_color(b.tsa_x.clone(), y, "", Rgb::palette(k)),
            );
        }
        fig.size(1200, 200).save(out, stem)?;
        figs.push(fsec(id, &format!("Figure {}: TSA {what}", &id[3..]), format!("The Hilbert {what} of the time-synchronous average over one mesh period (4π time units, 837.76 samples; the paper's T_r = 2 contradicts its own model) for the six scenarios. Averaging over all mesh periods spreads the once-per-revolution crack over the whole average, so healthy and cracked averages look alike."), stem));
    }
    // Figs 12-13: IMFs and IMF-1 envelope.
    {
        let s = &scen[1];
        let b = &base[1];
        let mut fig = Figure::new()
            .title("EMD of steady-cracked: first IMFs")
            .size(1200, 180);
        for (i, imf) in b.imfs.iter().enumerate() {
            fig = fig.panel(crack_lines(
                Panel::new(format!("IMF {}", i + 1))
                    .x_unit(XUnit::Degrees)
                    .line_color(s.angle.clone(), imf.clone(), "", Rgb::palette(i)),
                s.angle[0],
                s.angle[s.angle.len() - 1],
            ));
        }
        fig.save(out, "fig12_imfs")?;
        figs.push(fsec("fig12", "Figure 12: IMFs", "The first intrinsic mode functions of the EMD (PyEMD defaults) of the steady-load cracked signal, crack angles marked. IMF 1 holds the fastest oscillations, where a short stiffness drop would show first.".into(), "fig12_imfs"));
        let mut fig = Figure::new()
            .title("Instantaneous amplitude of IMF 1")
            .size(1200, 200);
        for (k, s) in scen.iter().enumerate() {
            fig = fig.panel(crack_lines(
                Panel::new(s.name)
                    .x_unit(XUnit::Degrees)
                    .y_label("|H(IMF 1)|")
                    .line_color(
                        s.angle.clone(),
                        base[k].imf1_env.clone(),
                        "",
                        Rgb::palette(k),
                    ),
                s.angle[0],
                s.angle[s.angle.len() - 1],
            ));
        }
        fig.save(out, "fig13_imf1_envelope")?;
        figs.push(fsec("fig13", "Figure 13: IMF-1 envelope", "The Hilbert amplitude of IMF 1 for the six scenarios, crack angles marked in red. The summary table gives the measured ratio of its largest value near the crack angles to its largest value elsewhere; that criterion looks for bursts, so where the crack shows as a dip of the IMF-1 envelope (mode mixing: the crack transient moves to another IMF) it does not count as standing out.".into(), "fig13_imf1_envelope"));
    }
    // Figs 14-17: mrDMD residuals and envelopes.
    let res_angle = |k: usize, len: usize| scen[k].angle[..len].to_vec();
    for (stem, id, k) in [
        ("fig14_residual_steady", "fig14", 0usize),
        ("fig15_residual_wind5", "fig15", 2),
        ("fig16_residual_wind13", "fig16", 4),
    ] {
        let mut fig = Figure::new()
            .title(format!(
                "mrDMD residual r_0 and its envelope, {} (delay {}, L = {})",
                scen[k].load, cfg.delay, cfg.max_level
            ))
            .size(1200, 220);
        for j in [k, k + 1] {
            let d = &dets[j];
            let x = res_angle(j, d.residual.len());
            let (lo, hi) = (x[0], x[x.len() - 1]);
            fig = fig.panel(crack_lines(
                Panel::new(format!("{}: r_0", scen[j].name))
                    .x_unit(XUnit::Degrees)
                    .y_label("r_0")
                    .line_color(x.clone(), d.residual.clone(), "", Rgb::BLUE),
                lo,
                hi,
            ));
            fig = fig.panel(crack_lines(
                Panel::new(format!("{}: |H(r_0)|", scen[j].name))
                    .x_unit(XUnit::Degrees)
                    .y_label("|H(r_0)|")
                    .line_color(x, d.amplitude.clone(), "", Rgb::ORANGE),
                lo,
                hi,
            ));
        }
        fig.save(out, stem)?;
        figs.push(fsec(id, &format!("Figure {}: mrDMD residual, {}", &id[3..], scen[k].load), format!("The residual r_0 (the first delay snapshot minus the mrDMD reconstruction of its slow modes) and its Hilbert amplitude for the healthy and the cracked gear under {}, crack angles inside r_0 marked. The damage shows as a localised burst of the envelope at the crack angle when it stands out; the summary table gives the measured ratio.", scen[k].load), stem));
    }
    {
        let mut fig = Figure::new()
            .title("Squared instantaneous amplitude |H(r_0)|² of the cracked signals")
            .size(1200, 220);
        for k in [1usize, 3, 5] {
            let d = &dets[k];
            let x = res_angle(k, d.residual.len());
            let (lo, hi) = (x[0], x[x.len() - 1]);
            fig = fig.panel(crack_lines(
                Panel::new(scen[k].name)
                    .x_unit(XUnit::Degrees)
                    .y_label("|H(r_0)|²")
                    .line_color(x, d.squared_amplitude.clone(), "", Rgb::RED),
                lo,
                hi,
            ));
        }
        fig.save(out, "fig17_squared_amplitude")?;
        figs.push(fsec("fig17", "Figure 17: squared envelope", "The squared Hilbert amplitude of r_0 for the three cracked scenarios. Squaring emphasises the largest bursts against the background, which makes a crack hit easier to pick out.".into(), "fig17_squared_amplitude"));
    }
    // Fig 18: counter-example.
    {
        let mut fig = Figure::new()
            .title(format!(
                "Too shallow: mrDMD with L = {} (counter-example)",
                cfg.counter_level
            ))
            .size(1200, 220);
        for (name, d) in &counter {
            let k = scen.iter().position(|s| s.name == *name).unwrap_or(0);
            let x = res_angle(k, d.residual.len());
            let (lo, hi) = (x[0], x[x.len() - 1]);
            fig = fig.panel(crack_lines(
                Panel::new(format!("{name}: |H(r_0)|, L = {}", cfg.counter_level))
                    .x_unit(XUnit::Degrees)
                    .y_label("|H(r_0)|")
                    .line_color(x, d.amplitude.clone(), "", Rgb::PURPLE),
                lo,
                hi,
            ));
        }
        fig.save(out, "fig18_shallow")?;
        let rows: Vec<CounterRow> = counter
            .iter()
            .map(|(name, d)| {
                let k = scen.iter().position(|s| s.name == *name).unwrap_or(0);
                CounterRow {
                    name,
                    load: scen[k].load,
                    shallow: localisation(&scen[k].angle[..d.amplitude.len()], &d.amplitude),
                    deep: localisation(
                        &scen[k].angle[..dets[k].amplitude.len()],
                        &dets[k].amplitude,
                    ),
                    rms_ratio: rms(&d.residual) / rms(&dets[k].residual),
                }
            })
            .collect();
        figs.push(fsec(
            "fig18",
            "Figure 18: too few levels",
            fig18_caption(&cfg, &rows),
            "fig18_shallow",
        ));
    }

    // Figs 19, 25, 26: modal analysis of the 13 m/s runs (paper §4.2).
    let mut modal = modal_figures(out, &cfg, &scen, &dets, &counter, &opts)?;
    figs.append(&mut modal.sections);

    // 5. summary
    progress.stage("report");
    say("writing the report");
    let mut rows = Vec::new();
    let mut summary_json = Vec::new();
    for (k, s) in scen.iter().enumerate() {
        let b = &base[k];
        let d = &dets[k];
        let l_mrdmd = localisation(&scen[k].angle[..d.amplitude.len()], &d.amplitude);
        let l_counter = counter
            .iter()
            .find(|(n, _)| *n == s.name)
            .and_then(|(_, c)| localisation(&scen[k].angle[..c.amplitude.len()], &c.amplitude));
        let l_emd = localisation(&s.angle, &b.imf1_env);
        let l_tsa = localisation(&b.tsa_res_angle, &b.tsa_res_env);
        let fft = if s.cracked {
            let href = base[k - 1].ser;
            let r = b.ser / href;
            format!(
                "SER {:.3} = {:.2} × healthy: {}",
                b.ser,
                r,
                if r > STANDS_OUT_RATIO {
                    "stands out"
                } else {
                    "does not stand out"
                }
            )
        } else {
            format!("SER {:.3} (reference)", b.ser)
        };
        rows.push(vec![
            s.name.to_string(),
            fft,
            fmt_ratio(l_tsa, s.cracked),
            fmt_ratio(l_emd, s.cracked),
            fmt_ratio(l_mrdmd, s.cracked),
            if s.cracked {
                counter_cell(s.load, l_counter)
            } else {
                "—".into()
            },
        ]);
        summary_json.push(json!({
            "scenario": s.name,
            "cracked": s.cracked,
            "fft_sideband_ratio": b.ser,
            "tsa_residual_ratio": l_tsa.map(|l| l.ratio),
            "emd_imf1_ratio": l_emd.map(|l| l.ratio),
            "mrdmd_ratio": l_mrdmd.map(|l| l.ratio),
            "mrdmd_peak_angle": l_mrdmd.map(|l| l.peak_angle),
            "mrdmd_counter_ratio": l_counter.map(|l| l.ratio),
            "mrdmd_seconds": d.mrdmd_time.as_secs_f64(),
        }));
    }
    let mut report = Report {
        title: "gearscope demo: mrDMD damage detection, the paper's simulation study".into(),
        intro: vec![
            "This page was generated by `gearscope demo`. It simulates the spur-gear pair of the paper (steady load and turbulent wind at 5 and 13 m/s, healthy and with a cracked tooth of severity 0.13 hitting at 67, 427 and 787 degrees of the damaged gear), runs the classical baselines and the mrDMD residual pipeline (Algorithm 2), and regenerates the figures of the simulation study.".into(),
            format!("Summary criterion: for an envelope over the gear angle, ρ = (largest value within [a − 5°, a + 10°] of a crack angle a) / (largest value elsewhere); the damage stands out when ρ > {STANDS_OUT_RATIO}. Healthy rows use the same windows as a control. FFT: SER = sideband amplitudes at the mesh harmonics ± 1..3 revolution orders over the harmonic amplitudes; it stands out when the cracked SER exceeds the healthy one of the same load by a factor > {STANDS_OUT_RATIO}."),
        ],
        notes: vec![cfg.note.clone()],
        tables: Vec::new(),
        figures: figs,
    };
    report.tables.push(Table {
        caption: "Summary: does the damage stand out? (measured in this run)".into(),
        header: [
            "scenario",
            "FFT (sidebands)",
            "TSA residual envelope",
            "EMD IMF-1 envelope",
            &format!("mrDMD |H(r_0)|, L = {}", cfg.max_level),
            &if cfg.mode == "paper" {
                format!("mrDMD, L = {} (figure 18)", cfg.counter_level)
            } else {
                format!(
                    "mrDMD, L = {} (figure 18; the paper's L = 7)",
                    cfg.counter_level
                )
            },
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows,
    });
    report.tables.push(modal.table);
    // the headline of the calibrated-detection evaluation (issue 7), as
    // recorded in the repository: the grid takes 42 min, too long for a demo
    report
        .tables
        .push(crate::evaluate::recorded_headline_table()?);
    let p = |a: &str, b: String| vec![a.to_string(), b];
    report.tables.push(Table {
        caption: "Parameters".into(),
        header: vec!["parameter".into(), "value".into()],
        rows: vec![
            p("configuration", cfg.mode.to_string()),
            p("mrDMD engine", cfg.engine.to_string()),
            p(
                "samples simulated",
                format!(
                    "{} (Δt = {})",
                    scen[0].acc.len(),
                    gearsim::model::OUTPUT_STEP
                ),
            ),
            p("samples analysed by the mrDMD", cfg.window.to_string()),
            p("delay d", cfg.delay.to_string()),
            p("snapshots n − d", (cfg.window - cfg.delay).to_string()),
            p("max level L", cfg.max_level.to_string()),
            p("counter-example level", cfg.counter_level.to_string()),
            p(
                "max cycles, SVD rank, modes",
                "1, optimal hard threshold, projected".into(),
            ),
            p("residual analysed", "r_0".into()),
            p(
                "TSA period",
                format!(
                    "mesh period {:.3} samples",
                    super::baseline::DEFAULT_MESH_PERIOD
                ),
            ),
            p("EMD", "PyEMD defaults".into()),
        ],
    });
    let mut trows: Vec<Vec<String>> = progress
        .timings()
        .iter()
        .map(|t| vec![t.name.clone(), format!("{:.2}", t.seconds)])
        .collect();
    for (k, d) in dets.iter().enumerate() {
        trows.push(vec![
            format!("  mrDMD of {}", scen[k].name),
            format!("{:.2}", d.mrdmd_time.as_secs_f64()),
        ]);
    }
    trows.push(vec![
        "total until the report".into(),
        format!("{:.2}", start.elapsed().as_secs_f64()),
    ]);
    report.tables.push(Table {
        caption: "Run times (wall clock, seconds)".into(),
        header: vec!["stage".into(), "seconds".into()],
        rows: trows,
    });
    report.write(out.join("index.html"))?;
    let timings = progress.finish();
    io::write_json(
        out.join("summary.json"),
        &json!({
            "command": "demo",
            "mode": cfg.mode,
            "engine": cfg.engine,
            "window": cfg.window,
            "delay": cfg.delay,
            "max_level": cfg.max_level,
            "counter_level": cfg.counter_level,
            "stands_out_ratio": STANDS_OUT_RATIO,
            "scenarios": summary_json,
            "modal": modal.json,
            "timings": timings,
        }),
    )?;
    say(&format!("wrote {}", out.join("index.html").display()));
    Ok(())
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
    fn fig18_says_from_the_data_whether_the_crack_stands_out() {
        let loc = |ratio: f64| {
            Some(Localisation {
                max_in: ratio,
                max_out: 1.0,
                peak_angle: 68.0,
                ratio,
                cracks: 3,
            })
        };
        let rows = |r13: f64| {
            vec![
                CounterRow {
                    name: "steady-cracked",
                    load: "steady load",
                    shallow: loc(6.55),
                    deep: loc(17.8),
                    rms_ratio: 3.0,
                },
                CounterRow {
                    name: "wind5-cracked",
                    load: "wind 5 m/s",
                    shallow: loc(1.35),
                    deep: loc(5.13),
                    rms_ratio: 2.0,
                },
                CounterRow {
                    name: "wind13-cracked",
                    load: MODAL_LOAD,
                    shallow: loc(r13),
                    deep: loc(9.38),
                    rms_ratio: 4.0,
                },
            ]
        };
        let paper = DemoConfig::paper();
        // the paper-scale values of this project's run: still visible at L = 7
        let t = fig18_caption(&paper, &rows(3.50));
        assert!(
            t.contains("the crack still stands out at L = 7 (ρ = 3.50 > 2")
                && t.contains("does not reproduce the paper")
                && t.contains("stands out in steady-cracked and not in wind5-cracked")
                && t.contains("wind13-cracked 3.50 (9.38)"),
            "{t}"
        );
        let t = fig18_caption(&paper, &rows(1.92));
        assert!(
            t.contains("does not stand out at L = 7 (ρ = 1.92 ≤ 2), as the paper finds")
                && !t.contains("does not reproduce"),
            "{t}"
        );
        let quick = DemoConfig::quick("test.");
        let t = fig18_caption(&quick, &rows(1.92));
        assert!(
            t.contains("L = 3, the quick tree's analogue of the paper's L = 7")
                && t.contains("does not stand out at L = 3"),
            "{t}"
        );
        assert!(
            counter_cell(MODAL_LOAD, loc(3.5)).contains("stands out, unlike the paper's figure 18")
        );
        assert!(counter_cell(MODAL_LOAD, loc(1.5))
            .contains("does not stand out, as in the paper's figure 18"));
        assert!(!counter_cell("steady load", loc(6.5)).contains("paper"));
        assert!(counter_cell(MODAL_LOAD, None).starts_with("n/a"));
    }

    #[test]
    fn correlation_is_normalised() {
        assert!((correlation(&[1.0, 2.0], &[-2.0, -4.0]) - 1.0).abs() < 1e-15);
        assert_eq!(correlation(&[1.0, 0.0], &[0.0, 3.0]), 0.0);
        assert_eq!(correlation(&[0.0, 0.0], &[1.0, 3.0]), 0.0);
    }

    #[test]
    fn default_mode_follows_the_engine_registry() {
        let c = DemoConfig::choose(false);
        let hankel = engines::by_name("hankel").is_some();
        assert_eq!(c.mode == "paper", hankel, "{c:?}");
        if !hankel {
            assert!(
                c.note.contains("hankel"),
                "the page must say why: {}",
                c.note
            );
        }
        assert_eq!(DemoConfig::choose(true).mode, "quick");
        let p = DemoConfig::paper();
        assert_eq!(
            (p.window, p.delay, p.max_level, p.counter_level),
            (40201, 32000, 11, 7)
        );
    }

    #[test]
    fn quick_configuration_keeps_a_crack_hit_in_r0() {
        let c = DemoConfig::quick("test.");
        let deg_per_sample =
            360.0 / (16.0 * 4.0 * std::f64::consts::PI / gearsim::model::OUTPUT_STEP);
        let r0_end = c.delay as f64 * deg_per_sample;
        assert!(
            r0_end > CRACK_ANGLES[0] + CRACK_WIDTH + CRACK_MARGIN,
            "r_0 ends at {r0_end}°"
        );
        assert!(c.delay < c.window);
    }
}
