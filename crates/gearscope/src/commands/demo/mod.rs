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
//!
//! # Files
//! One file per part of the report it writes: `config.rs` (the two
//! configurations), `criterion.rs` (the summary criterion and the crack marks),
//! `tiling.rs` (figure 1), `signals.rs` (figures 4–8), `baselines.rs` (FFT, TSA,
//! EMD and figures 9–13), `residuals.rs` (figures 14–17), `counter.rs` (figure
//! 18), `modal.rs` (figures 19, 25, 26 and the per-level table) and `summary.rs`
//! (the summary and parameters tables). This file holds the command: it
//! simulates, runs the baselines and the mrDMD fits, calls the sections in
//! the report's order and writes `index.html` and `summary.json`.

mod baselines;
mod config;
mod counter;
mod criterion;
mod modal;
mod residuals;
mod signals;
mod summary;
mod tiling;

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, Context};
use clap::Args;
use serde_json::json;

pub use config::DemoConfig;
pub use criterion::{localisation, Localisation, CRACK_ANGLES, STANDS_OUT_RATIO};
pub use modal::{first_mode, FirstMode};

use crate::engines;
use crate::io;
use crate::pipeline::{self, DetectOptions};
use crate::progress::Progress;
use crate::report::{FigureSection, Report, Table};

use baselines::run_baselines;
use modal::{detect_modal, modal_figures};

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
    /// Memory budget for the mrDMD fits (e.g. 2G, 512M; default:
    /// GEARSCOPE_MEMORY_BUDGET, else the available memory); the demo is
    /// refused before any work when a fit's estimated peak exceeds it.
    #[arg(long)]
    pub memory_budget: Option<String>,
}

/// The load whose runs the modal analysis (figures 19, 25, 26) studies, as the paper (§4.2).
const MODAL_LOAD: &str = "wind 13 m/s";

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

/// The six headline scenarios: simulator preset, load, cracked.
const SCENARIOS: [(&str, &str, bool); 6] = [
    ("steady-healthy", "steady load", false),
    ("steady-cracked", "steady load", true),
    ("wind5-healthy", "wind 5 m/s", false),
    ("wind5-cracked", "wind 5 m/s", true),
    ("wind13-healthy", "wind 13 m/s", false),
    ("wind13-cracked", "wind 13 m/s", true),
];

/// A report section of one figure: its anchor `id`, title, caption and file stem.
fn fsec(id: &str, title: &str, caption: String, stem: &str) -> FigureSection {
    FigureSection {
        id: id.into(),
        title: title.into(),
        caption,
        stems: vec![stem.into()],
    }
}

/// Runs `gearscope demo`.
pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let cfg = DemoConfig::choose(args.quick);
    let engine = engines::by_name(cfg.engine)
        .ok_or_else(|| anyhow!("the mrDMD engine {} is not available", cfg.engine))?;
    // the memory estimate of one fit before any work (the fits run one
    // after another)
    crate::memory::check_detect(
        cfg.window,
        &crate::pipeline::DetectOptions {
            delay: Some(cfg.delay),
            max_level: cfg.max_level,
            ..crate::pipeline::DetectOptions::default()
        },
        cfg.engine,
        args.memory_budget.as_deref(),
    )?;
    io::ensure_out_dir(&args.out)?;
    let _lock = crate::out_lock::OutLock::acquire(&args.out)?;
    let out = &args.out;
    // summary.json is written last: removing the previous one first means a
    // summary.json in the directory always describes the files beside it
    io::remove_previous(&out.join("summary.json"))?;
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

    figs.extend(tiling::figures(out, &cfg, &scen, &dets, &full_tree)?);
    figs.extend(signals::figures(out, &scen)?);
    figs.extend(baselines::figures(out, &scen, &base)?);
    figs.extend(residuals::figures(out, &cfg, &scen, &dets)?);
    figs.extend(counter::figures(out, &cfg, &scen, &dets, &counter)?);

    // Figs 19, 25, 26: modal analysis of the 13 m/s runs (paper §4.2).
    let mut modal = modal_figures(out, &cfg, &scen, &dets, &counter, &opts)?;
    figs.append(&mut modal.sections);

    // 5. summary
    progress.stage("report");
    say("writing the report");
    let (summary_table, summary_json) = summary::summary(&cfg, &scen, &base, &dets, &counter);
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
    report.tables.push(summary_table);
    report.tables.push(modal.table);
    // the headline of the calibrated-detection evaluation (issue 7), as
    // recorded in the repository: the grid takes 42 min, too long for a demo
    report
        .tables
        .push(crate::evaluate::recorded_headline_table()?);
    report.tables.push(summary::parameters(&cfg, &scen));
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
