//! `gearscope detect` (DESIGN.md section 3): the mrDMD residual pipeline
//! (paper Algorithm 2) on a vibration signal from a file, with the automated
//! damage index and a calibrated verdict.
//!
//! Writes `DIR/residual.npy` (`r_i`, float64, length `d + 1`),
//! `DIR/amplitude.npy` (`|H(r_i)|`), `DIR/summary.json` (input, parameters
//! and where each came from, snapshot count, rank and slow-mode count per
//! level, run time, the detector configuration, and the automated
//! detection: `damage_index`, `threshold`, `verdict`, `verdict_reason`,
//! `events`) and the figures `DIR/residual.{png,svg}` and
//! `DIR/amplitude.{png,svg}` (events marked). A recording longer than the
//! protocol's window is analysed as consecutive windows
//! ([`crate::recording`]); then each window's files go to
//! `DIR/window-NNN/` and `summary.json` lists the windows and gives the
//! recording's verdict.
//!
//! The verdict is `healthy` or `damaged` only under a calibration made for
//! the run's configuration ([`crate::detection::configuration`]): the one
//! given with `--calibration FILE` (whose settings the run then adopts), or
//! a built-in one that matches. Otherwise it is `uncalibrated`, with one
//! sentence naming the field that differs; the index and events are still
//! written. When the index cannot be computed the verdict is `unavailable`
//! and the residual, envelope and figures are still written.
//!
//! `--channels` runs this per channel with a combined verdict
//! ([`crate::channels`]); `--dry-run` stops after the protocol and the
//! window plan ([`crate::plan`]).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use serde_json::json;

use crate::detection::builtin::builtin_calibrations;
use crate::detection::calibrate::Calibration;
use crate::detection::mrdmd_index::MrdmdAnalysis;
use crate::detection::Method;
use crate::engines;
use crate::io;
use crate::pipeline::Detection;
use crate::plot::{Figure, Panel, Rgb, XUnit};
use crate::progress::Progress;
use crate::protocol::{Protocol, ProtocolArgs};
use crate::recording::{self, Assessment, CalibrationChoice, WindowResult};

/// Arguments of `gearscope detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// Input signal: CSV, NPY, WAV, MAT (v5 or v7.3), HDF5, TDMS, Parquet or
    /// whitespace-separated text (optionally gzip-compressed, e.g. `.csv.gz`).
    pub input: PathBuf,
    /// Detector options, calibration and figures (shared with `batch`).
    #[command(flatten)]
    pub run: DetectRunArgs,
    /// Order tracking: analyse in degrees of the monitored gear.
    #[command(flatten)]
    pub angle: crate::angle::AngleArgs,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Analyse several channels, each into `OUT/<channel>/`, with a combined
    /// verdict (any channel damaged under its own threshold at α/k; a
    /// calibration of `calibrate --channels` with the same channels):
    /// comma-separated column names or 0-based indices, or `all` (every
    /// column but t, time and angle_deg).
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["column", "variable"])]
    pub channels: Vec<String>,
    /// Check only: read the input, resolve the protocol, plan the windows
    /// and check the memory estimate, then write `OUT/summary.json` with the
    /// resolved parameters and the plan (with `--channels`, per channel);
    /// no mrDMD, no verdict.
    #[arg(long)]
    pub dry_run: bool,
}

/// The options of one detect run besides its input and output directory:
/// `detect`'s and `batch`'s (which flattens them).
#[derive(Debug, Args, Clone, Default)]
pub struct DetectRunArgs {
    /// Detector options.
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    /// Calibration file (JSON, as `gearscope calibrate` or `gearscope
    /// evaluate` write it); its settings become this run's defaults.
    /// Default: a built-in calibration made for the run's configuration,
    /// if there is one.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Skip the figures.
    #[arg(long)]
    pub no_figures: bool,
}

/// One recording made ready for the mrDMD: read, its protocol resolved, its
/// windows planned ([`prepare`]); [`run_prepared`] analyses it.
#[derive(Debug)]
pub struct Prepared {
    /// The signal.
    pub signal: io::Signal,
    /// The resolved protocol.
    pub protocol: Protocol,
    /// The `--calibration` file's calibration, when one was given.
    pub explicit: Option<Calibration>,
    /// The windows.
    pub specs: Vec<recording::WindowSpec>,
    /// Samples at the end that fill no window.
    pub unanalysed: usize,
    /// When set, every window is `uncalibrated` for this reason and the
    /// calibration is not looked for (`detect --channels` binds each channel
    /// to its own calibration, [`crate::channels`]).
    pub refused: Option<(String, Vec<crate::detection::configuration::Mismatch>)>,
}

impl Prepared {
    /// The engine's estimate of the mrDMD's peak memory in bytes (one window
    /// at a time), `None` for an engine without an estimate.
    pub fn memory_estimate(&self) -> anyhow::Result<Option<f64>> {
        crate::memory::estimate_detect(
            self.protocol.window,
            &self.protocol.options,
            &self.protocol.engine,
        )
    }

    /// Refuses the run when the estimate exceeds the budget `flag`
    /// ([`crate::memory::check_detect`]'s sentence).
    pub fn check_memory(&self, flag: Option<&str>) -> anyhow::Result<()> {
        crate::memory::check_detect(
            self.protocol.window,
            &self.protocol.options,
            &self.protocol.engine,
            flag,
        )
    }
}

/// What [`run_prepared`] returns: the `summary.json` it wrote and the
/// messages `detect` prints on stderr (notes, warnings, the verdict).
#[derive(Debug)]
pub struct Report {
    /// The summary, as written to `summary.json`.
    pub summary: serde_json::Value,
    /// The lines for stderr, in order.
    pub messages: Vec<String>,
}

/// Reads the `--calibration` file of `opts`, when one is given.
pub fn explicit_calibration(opts: &DetectRunArgs) -> anyhow::Result<Option<Calibration>> {
    opts.calibration
        .as_deref()
        .map(read_calibration)
        .transpose()
}

/// Resolves the protocol of `signal` under `opts` (and the calibration
/// `explicit` read from `opts.calibration`) and plans its windows; no mrDMD.
pub fn prepare(
    signal: io::Signal,
    opts: &DetectRunArgs,
    explicit: Option<Calibration>,
) -> anyhow::Result<Prepared> {
    let protocol = opts.protocol.resolve(
        &signal,
        explicit.as_ref().and_then(|c| c.configuration.as_ref()),
    )?;
    engines::by_name(&protocol.engine)
        .with_context(|| format!("unknown engine {:?}", protocol.engine))?;
    let (specs, unanalysed) = recording::windows(signal.len(), protocol.window, protocol.hop);
    if specs.is_empty() {
        bail!(
            "{} has {} samples, fewer than one window of {}",
            signal.path.display(),
            signal.len(),
            protocol.window
        );
    }
    Ok(Prepared {
        signal,
        protocol,
        explicit,
        specs,
        unanalysed,
        refused: None,
    })
}

/// Runs `gearscope detect`.
pub fn run(args: DetectArgs) -> anyhow::Result<()> {
    if !args.channels.is_empty() {
        if args.angle.active() {
            anyhow::bail!("--channels cannot be combined with --tach or --speed-from-mesh yet: run one channel at a time with --column");
        }
        return crate::channels::run_detect(&args);
    }
    let mut progress = Progress::new();
    progress.stage("reading input");
    args.run.protocol.validate()?;
    let explicit = explicit_calibration(&args.run)?;
    let preset = args.run.protocol.preset()?;
    // with --tach or --speed-from-mesh the signal is resampled onto
    // uniform gear angle first (crate::angle)
    let (signal, tracking) = crate::angle::read_signal(
        &args.run.protocol,
        &args.angle,
        &args.input,
        preset.as_ref(),
    )?;
    let run_opts = crate::angle::angle_domain_run_args(&args.run, tracking.as_ref());
    let prepared = prepare(signal, &run_opts, explicit)?;
    // the memory estimate before any work (one window at a time)
    prepared.check_memory(args.run.protocol.memory_budget.as_deref())?;
    io::ensure_out_dir(&args.out)?;
    let _lock = crate::out_lock::OutLock::acquire(&args.out)?;
    if args.dry_run {
        return crate::plan::write_plan(&prepared, &run_opts, &args.out);
    }
    let mut report = run_prepared(prepared, &run_opts, &args.out, progress)?;
    if let Some(t) = &tracking {
        crate::angle::annotate_summary(&args.out, &mut report.summary, t)?;
    }
    for line in &report.messages {
        eprintln!("{line}");
    }
    Ok(())
}

/// Analyses one prepared recording into the existing directory `out` (which
/// the caller has locked): the mrDMD of every window, the verdict, the
/// arrays, figures and `summary.json` (written last). `progress` records the
/// stage timings that go into the summary.
pub fn run_prepared(
    prepared: Prepared,
    opts: &DetectRunArgs,
    out: &Path,
    mut progress: Progress,
) -> anyhow::Result<Report> {
    let Prepared {
        signal,
        protocol,
        explicit,
        specs,
        unanalysed,
        refused,
    } = prepared;
    // the fallbacks may take what the budget leaves beyond the estimate
    let allowance = crate::memory::fallback_allowance(
        protocol.window,
        &protocol.options,
        &protocol.engine,
        opts.protocol.memory_budget.as_deref(),
    )?;
    let engine = engines::by_name_within(&protocol.engine, allowance)
        .with_context(|| format!("unknown engine {:?}", protocol.engine))?;
    io::ensure_out_dir(out)?;
    let builtins = builtin_calibrations()?;
    let mut messages = Vec::new();

    let m = specs.len();
    let mut results = Vec::with_capacity(m);
    for spec in &specs {
        progress.stage(format!(
            "mrDMD ({} engine, max_level {}){}",
            engine.name(),
            protocol.max_level_requested,
            if m > 1 {
                format!(", window {} of {m}", spec.index + 1)
            } else {
                String::new()
            }
        ));
        results.push(recording::analyse_window(
            &signal,
            *spec,
            &protocol,
            engine.as_ref(),
        )?);
    }

    let cal_name = opts
        .calibration
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    // every window has the same configuration up to the revolution an angle
    // column gives: each is checked on its own
    let choices: Vec<CalibrationChoice> = results
        .iter()
        .map(|w| match &refused {
            Some((reason, mismatches)) => CalibrationChoice::Uncalibrated {
                reason: reason.clone(),
                mismatches: mismatches.clone(),
            },
            None => recording::choose_calibration(
                explicit.as_ref().map(|c| (c, cal_name.as_str())),
                &builtins,
                &w.configuration,
            ),
        })
        .collect();
    let assessments: Vec<Assessment> = results
        .iter()
        .zip(&choices)
        .map(|(w, c)| recording::window_verdict(w, c))
        .collect();
    let (overall, needed) = recording::recording_verdict(&assessments, &choices[0]);

    progress.stage("writing outputs");
    // summary.json is written last: removing the previous one before the
    // first new file means a summary.json always describes the files beside it
    io::remove_previous(&out.join("summary.json"))?;
    let mut window_json = Vec::with_capacity(m);
    for (w, a) in results.iter().zip(&assessments) {
        let dir = if m == 1 {
            out.to_path_buf()
        } else {
            out.join(format!("window-{:03}", w.spec.index))
        };
        io::ensure_out_dir(&dir)?;
        let outputs = write_window_outputs(&dir, &signal, w, &protocol, opts.no_figures)?;
        let choice = &choices[w.spec.index];
        window_json.push(window_summary(
            w, a, choice, &signal, &protocol, &outputs, m,
        ));
    }
    let timings = progress.finish();
    let summary = summary_json(
        opts,
        &signal,
        &protocol,
        &results,
        window_json,
        &overall,
        needed,
        &choices[0],
        unanalysed,
        &timings,
    );
    io::write_json(out.join("summary.json"), &summary)?;

    for w in &results {
        if let Some(note) = rounding_limited_note(&w.detection.decomposition) {
            messages.push(format!("note: {note}"));
        }
    }
    let first = &results[0].detection.decomposition;
    if let Some(from) = first.clamped_from {
        messages.push(format!(
            "warning: max_level {from} is too deep for {} snapshots; lowered to {} (PyDMD's rule)",
            first.n_snapshots, first.max_level
        ));
    }
    if unanalysed > 0 {
        messages.push(format!(
            "note: the last {unanalysed} samples of {} do not fill a window of {} and are not analysed",
            signal.path.display(),
            protocol.window
        ));
    }
    let mrdmd_seconds: f64 = results
        .iter()
        .map(|w| w.detection.mrdmd_time.as_secs_f64())
        .sum();
    messages.push(format!(
        "wrote {} ({m} window{} of {} samples, {} snapshots of length {}, mrDMD {:.2} s)",
        out.display(),
        if m == 1 { "" } else { "s" },
        protocol.window,
        first.n_snapshots,
        protocol.delay() + 1,
        mrdmd_seconds
    ));
    if m > 1 {
        for (w, a) in results.iter().zip(&assessments) {
            messages.push(format!(
                "window {} (samples {}..{}): {} ({})",
                w.spec.index,
                w.spec.start,
                w.spec.start + w.spec.len,
                a.verdict.name(),
                w.damage_index().map_or_else(
                    || "no index".to_string(),
                    |d| format!("damage index {d:.1}")
                )
            ));
        }
    }
    let located = results
        .iter()
        .filter_map(|w| w.analysis.as_ref().ok())
        .find(|a| a.periodic && a.indicator.location_deg.is_some());
    messages.push(format!(
        "verdict: {} ({}{})",
        overall.verdict.name(),
        match (m, results[0].damage_index()) {
            (1, Some(d)) => format!(
                "damage index {d:.1}, {} events; ",
                results[0]
                    .analysis
                    .as_ref()
                    .map(|a| a.indicator.events.len())
                    .unwrap_or(0)
            ),
            _ => String::new(),
        },
        overall.reason
    ));
    if let Some(a) = located {
        messages.push(format!(
            "located: repeating once per revolution at {:.1}° in {} revolutions",
            a.indicator.location_deg.unwrap_or(f64::NAN),
            a.periodic_revolutions
        ));
    }
    Ok(Report { summary, messages })
}

/// Writes one window's arrays and figures into `dir`; returns the file names.
fn write_window_outputs(
    dir: &Path,
    signal: &io::Signal,
    w: &WindowResult,
    protocol: &Protocol,
    no_figures: bool,
) -> anyhow::Result<Vec<String>> {
    let det = &w.detection;
    io::write_npy_1d(dir.join("residual.npy"), &det.residual)?;
    io::write_npy_1d(dir.join("amplitude.npy"), &det.amplitude)?;
    let mut outputs = vec!["residual.npy".to_string(), "amplitude.npy".to_string()];
    if !no_figures {
        let axis = x_axis(signal, w, protocol);
        for (stem, panel) in figures(det, &axis, w.analysis.as_ref().ok()) {
            let fig = Figure::new().panel(panel);
            for p in fig.save(dir, stem)? {
                outputs.push(
                    p.file_name()
                        .map(|f| f.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                );
            }
        }
    }
    Ok(outputs)
}

/// The x axis of the residual figures.
struct Axis {
    x: Vec<f64>,
    unit: XUnit,
    name: &'static str,
}

fn x_axis(signal: &io::Signal, w: &WindowResult, protocol: &Protocol) -> Axis {
    let det = &w.detection;
    // sample indices of r_i in the recording
    let i0 = w.spec.start + det.snapshot;
    let len = det.residual.len();
    if let Some(angle) = &signal.angle_deg {
        return Axis {
            x: angle[i0..i0 + len].to_vec(),
            unit: XUnit::Degrees,
            name: "degrees (angle_deg column)",
        };
    }
    if let Some(rate) = protocol.deg_per_sample {
        return Axis {
            x: (i0..i0 + len).map(|k| k as f64 * rate).collect(),
            unit: XUnit::Degrees,
            name: "degrees (--deg-per-sample)",
        };
    }
    if let Some(dt) = protocol.dt {
        return Axis {
            x: (i0..i0 + len).map(|k| k as f64 * dt).collect(),
            unit: if signal.sample_rate.is_some() || signal.t.is_none() {
                XUnit::Seconds
            } else {
                XUnit::Custom("time (units of the input's t column)".into())
            },
            name: "time",
        };
    }
    Axis {
        x: (i0..i0 + len).map(|k| k as f64).collect(),
        unit: XUnit::Samples,
        name: "samples",
    }
}

fn figures(
    det: &Detection,
    axis: &Axis,
    analysis: Option<&MrdmdAnalysis>,
) -> Vec<(&'static str, Panel)> {
    let i = det.snapshot;
    let mut amplitude = Panel::new(format!("Instantaneous amplitude |H(r_{i})|"))
        .x_unit(axis.unit.clone())
        .y_label("amplitude")
        .line(axis.x.clone(), det.amplitude.clone(), format!("|H(r_{i})|"));
    if let Some(analysis) = analysis {
        let events = &analysis.indicator.events;
        let ev_x: Vec<f64> = events.iter().map(|e| axis.x[e.sample]).collect();
        let ev_y: Vec<f64> = events.iter().map(|e| e.amplitude).collect();
        amplitude = amplitude.points(
            ev_x,
            ev_y,
            format!("events ({})", events.len()),
            Rgb::palette(3),
        );
        if analysis.periodic && axis.unit == XUnit::Degrees {
            if let Some(loc) = analysis.indicator.location_deg {
                let (lo, hi) = (axis.x[0], axis.x[axis.x.len() - 1]);
                let mut a = loc + 360.0 * (lo / 360.0).floor();
                while a <= hi {
                    if a >= lo {
                        amplitude = amplitude.vline(a, format!("{:.0}°", a), Rgb::palette(1));
                    }
                    a += 360.0;
                }
            }
        }
    }
    vec![
        (
            "residual",
            Panel::new(format!(
                "mrDMD residual r_{i} (max_level {})",
                det.decomposition.max_level
            ))
            .x_unit(axis.unit.clone())
            .y_label(format!("r_{i}"))
            .line(axis.x.clone(), det.residual.clone(), format!("r_{i}")),
        ),
        ("amplitude", amplitude),
    ]
}

/// The summary of one window (also the top level of a one-window summary).
#[allow(clippy::too_many_arguments)]
fn window_summary(
    w: &WindowResult,
    assessment: &Assessment,
    choice: &CalibrationChoice,
    signal: &io::Signal,
    protocol: &Protocol,
    outputs: &[String],
    m: usize,
) -> serde_json::Value {
    let det = &w.detection;
    let dt = protocol.dt;
    let axis = x_axis(signal, w, protocol);
    let offset = w.spec.start + det.snapshot;
    let analysis = w.analysis.as_ref().ok();
    let events: Vec<_> = analysis
        .map(|a| {
            a.indicator
                .events
                .iter()
                .map(|e| {
                    json!({
                        "sample": offset + e.sample,
                        "time": e.time.map(|t| t + offset as f64 * dt.unwrap_or(1.0)),
                        "angle_deg": e.angle_deg,
                        "x": axis.x.get(e.sample),
                        "amplitude": e.amplitude,
                        "strength": e.strength,
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    let dec = &det.decomposition;
    let levels: Vec<_> = dec
        .levels
        .iter()
        .enumerate()
        .map(|(l, bins)| {
            let first = bins.iter().find(|b| b.index == 0);
            json!({
                "level": l,
                "bins_total": 1usize << l,
                "rank": first.map(|b| b.rank),
                "slow_modes": first.map(|b| b.slow.len()),
                "bins": bins.iter().map(|b| json!({
                    "index": b.index, "start": b.start, "len": b.len,
                    "rank": b.rank, "slow_modes": b.slow.len(),
                    "fit": b.fit.name(),
                    "sigma_ratio": b.sigma_ratio,
                    "slow_eigenvalues": b.slow_eigenvalues().iter().map(|z| [z.re, z.im]).collect::<Vec<_>>(),
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    let (imax, amax) =
        det.amplitude
            .iter()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |acc, (k, &a)| if a > acc.1 { (k, a) } else { acc },
            );
    let rms = (det.residual.iter().map(|v| v * v).sum::<f64>() / det.residual.len() as f64).sqrt();
    let mut warnings = Vec::new();
    if let Some(from) = dec.clamped_from {
        warnings.push(format!(
            "max_level {from} is too deep for {} snapshots; lowered to {} (PyDMD's rule int(log2(n/4)) + 1)",
            dec.n_snapshots, dec.max_level
        ));
    }
    warnings.extend(rounding_limited_note(dec));
    let (threshold, calibration) = match choice {
        CalibrationChoice::Matched {
            calibration,
            builtin,
        } => (
            Some(calibration.threshold),
            json!({
                "builtin": builtin,
                "source": calibration.source,
                "false_alarm_rate": calibration.false_alarm_rate,
                "false_alarm_bound": calibration.false_alarm_bound,
                "n_healthy": calibration.n_healthy,
                "order_statistic": calibration.order_statistic,
            }),
        ),
        CalibrationChoice::Uncalibrated { mismatches, .. } => (
            None,
            json!({ "builtin": false, "matched": false, "mismatches": mismatches }),
        ),
    };
    let dir = if m == 1 {
        ".".to_string()
    } else {
        format!("window-{:03}", w.spec.index)
    };
    json!({
        "window": w.spec.index,
        "start": w.spec.start,
        "samples": w.spec.len,
        "directory": dir,
        "outputs": outputs,
        "configuration": w.configuration,
        "warnings": warnings,
        "snapshots": dec.n_snapshots,
        "snapshot_length": det.delay + 1,
        "levels": levels,
        "residual": {
            "length": det.residual.len(),
            "rms": rms,
            "amplitude_max": amax,
            "amplitude_argmax_sample": offset + imax,
            "amplitude_argmax_x": axis.x.get(imax),
            "x_axis": axis.name,
        },
        "run_time_seconds": {
            "mrdmd": det.mrdmd_time.as_secs_f64(),
            "hilbert": det.hilbert_time.as_secs_f64(),
        },
        "damage_index": w.damage_index(),
        "threshold": threshold,
        "verdict": assessment.verdict,
        "verdict_reason": assessment.reason,
        "events": events,
        "detection": {
            "index": "kurtosis of the squared envelope of r_i (Pearson, scipy.stats.kurtosis(e**2, fisher=False))",
            "location_deg": analysis.and_then(|a| a.indicator.location_deg),
            "periodic": analysis.map(|a| a.periodic),
            "periodic_revolutions": analysis.map(|a| a.periodic_revolutions),
            "samples_per_rev": analysis.map(|a| a.samples_per_rev),
            "revolution_source": analysis.map(|a| a.revolution_source),
            "features": analysis.map(|a| &a.indicator.features),
            "calibration": calibration,
        },
    })
}

#[allow(clippy::too_many_arguments)]
fn summary_json(
    opts: &DetectRunArgs,
    signal: &io::Signal,
    protocol: &Protocol,
    results: &[WindowResult],
    windows: Vec<serde_json::Value>,
    overall: &Assessment,
    needed: Option<usize>,
    choice: &CalibrationChoice,
    unanalysed: usize,
    timings: &crate::progress::Timings,
) -> serde_json::Value {
    let m = results.len();
    let first = &results[0];
    let parameters = json!({
        "delay": protocol.delay(),
        "delay_is_default": protocol.sources.get("delay") == Some(&"default"),
        "max_level_requested": protocol.max_level_requested,
        "max_level": first.detection.decomposition.max_level,
        "max_cycles": protocol.options.max_cycles,
        "svd_rank": protocol.svd_rank,
        "rank_rule": format!("{:?}", protocol.options.rank),
        "modes": format!("{:?}", protocol.options.modes).to_lowercase(),
        "snapshot": protocol.options.snapshot,
        "dt": protocol.dt,
        "dt_source": protocol.dt_source,
        "engine": protocol.engine,
        "window": protocol.window,
        "hop": protocol.hop,
        "teeth": protocol.teeth,
        "samples_per_rev": protocol.samples_per_rev,
        "preset": opts.protocol.preset,
        "calibration_file": opts.calibration.as_ref().map(|p| p.display().to_string()),
        "sources": protocol.sources,
    });
    let recording = json!({
        "samples": signal.len(),
        "windows": m,
        "window": protocol.window,
        "hop": protocol.hop,
        "unanalysed_tail_samples": unanalysed,
        "damaged_windows": windows.iter().filter(|w| w["verdict"] == "damaged").count(),
        "damaged_windows_needed": needed,
        "rule": "damaged when at least ceil(m * bound / alpha) of the m windows are damaged (Markov's inequality keeps the false-alarm rate at most alpha; docs/detection.md)",
    });
    let base = json!({
        "gearscope_version": env!("CARGO_PKG_VERSION"),
        "command": "detect",
        "input": signal.info(),
        "parameters": parameters,
        "recording": recording,
        "verdict": overall.verdict,
        "verdict_reason": overall.reason,
        "run_time_seconds_total": timings.total_seconds,
        "run_time_stages": timings.stages,
    });
    let mut summary = base.as_object().cloned().unwrap_or_default();
    if m == 1 {
        // one window: its fields at the top level (the layout of earlier releases)
        if let Some(obj) = windows[0].as_object() {
            for (k, v) in obj {
                if k == "verdict" || k == "verdict_reason" {
                    continue;
                }
                summary.insert(k.clone(), v.clone());
            }
        }
        if let Some(rt) = summary
            .get_mut("run_time_seconds")
            .and_then(|v| v.as_object_mut())
        {
            rt.insert("total".into(), json!(timings.total_seconds));
            rt.insert("stages".into(), json!(timings.stages));
        }
        let mut outputs: Vec<String> = windows[0]["outputs"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|v| v.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default();
        outputs.push("summary.json".into());
        summary.insert("outputs".into(), json!(outputs));
    } else {
        let indices: Vec<f64> = results.iter().filter_map(|w| w.damage_index()).collect();
        summary.insert(
            "damage_index".into(),
            json!(indices
                .iter()
                .copied()
                .fold(None, |acc: Option<f64>, v| Some(
                    acc.map_or(v, |a| a.max(v))
                ))),
        );
        summary.insert(
            "threshold".into(),
            match choice {
                CalibrationChoice::Matched { calibration, .. } => json!(calibration.threshold),
                _ => serde_json::Value::Null,
            },
        );
        summary.insert("configuration".into(), json!(first.configuration));
        summary.insert("windows".into(), json!(windows.clone()));
        summary.insert(
            "outputs".into(),
            json!(windows
                .iter()
                .map(|w| w["directory"].clone())
                .chain(std::iter::once(json!("summary.json")))
                .collect::<Vec<_>>()),
        );
    }
    if m == 1 {
        summary.insert("windows".into(), json!(windows));
    }
    serde_json::Value::Object(summary)
}

/// The built-in calibration of the evaluation grid's configuration (every
/// 4th simulator sample); see [`crate::detection::builtin`].
pub fn builtin_calibration() -> anyhow::Result<Calibration> {
    builtin_calibrations()?
        .into_iter()
        .next()
        .context("gearscope has no built-in calibration")
}

/// Reads a calibration JSON file of the mrDMD index.
pub fn read_calibration(path: &std::path::Path) -> anyhow::Result<Calibration> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the calibration file {}", path.display()))?;
    parse_calibration(&text, &path.display().to_string())
}

/// Parses the JSON `text` of a calibration of the mrDMD index; `name` (a
/// file name) is what the error sentences call it.
pub fn parse_calibration(text: &str, name: &str) -> anyhow::Result<Calibration> {
    if let Some(names) = crate::channels::calibration_channel_names(text) {
        bail!(
            "{name} is a calibration of the channels {} (gearscope calibrate --channels); give detect the same --channels",
            names.join(", ")
        );
    }
    let c: Calibration = serde_json::from_str(text).map_err(|e| {
        // serde quotes an unexpected value whole: keep the start of the
        // reason and its position ("at line L column C")
        let why = e.to_string();
        let n = why.chars().count();
        let why = if n > 240 {
            let tail: String = why.chars().skip(n - 60).collect();
            format!("{}{}", io::shown_max(&why, 160), io::shown_max(&tail, 60))
        } else {
            io::shown_max(&why, 240)
        };
        anyhow::anyhow!(
            "{name} is not a calibration file ({why}); use the calibration.json that gearscope calibrate writes"
        )
    })?;
    if c.method != Method::Mrdmd {
        bail!(
            "{name} calibrates the {} indicator, not the mrDMD one",
            c.method.name()
        );
    }
    if !c.threshold.is_finite() {
        bail!("{name} has a threshold that is not a finite number");
    }
    Ok(c)
}

/// The note for a decomposition whose deepest-reaching bin keeps singular
/// values near the rounding level ([`mrdmd::Decomposition::rounding_limited`]).
fn rounding_limited_note(dec: &mrdmd::Decomposition) -> Option<String> {
    dec.rounding_limited().map(|b| {
        format!(
            "level {} bin {} keeps singular values down to {:.1e} of the largest (rank {}), so rounding errors alone move its modes by about {:.0e} and another implementation can give a different residual; choose a fixed rank no larger than the signal's rank, or add noise",
            b.level,
            b.index,
            b.sigma_ratio,
            b.rank,
            f64::EPSILON / b.sigma_ratio,
        )
    })
}
