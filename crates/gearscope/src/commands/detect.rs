//! `gearscope detect` (DESIGN.md section 3): the mrDMD residual pipeline
//! (paper Algorithm 2) on a vibration signal from a file.
//!
//! Writes `DIR/residual.npy` (`r_i`, float64, length `d + 1`),
//! `DIR/amplitude.npy` (`|H(r_i)|`), `DIR/summary.json` (input, parameters,
//! snapshot count, rank and slow-mode count per level, run time, and the
//! automated detection: `damage_index`, `threshold`, `verdict`, `events`,
//! with the calibration's provenance under `detection`) and the figures
//! `DIR/residual.{png,svg}` and `DIR/amplitude.{png,svg}` (events marked).
//!
//! The threshold comes from `--calibration FILE` (a calibration JSON as
//! `gearscope evaluate` writes it, `calibration-mrdmd.json`) or, without it,
//! from the built-in calibration on the simulator's healthy scenarios
//! (`assets/calibration-mrdmd-simulator.json`), which a warning names: the
//! damage index is scale-free, but a threshold is only trustworthy for the
//! machine and operating condition it was calibrated on.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;
use serde_json::json;

use crate::detection::calibrate::Calibration;
use crate::detection::mrdmd_index::{self, IndexOptions, MrdmdAnalysis};
use crate::detection::{GearContext, Method};
use crate::engines;
use crate::io::{self, ColumnSel};
use crate::pipeline::{self, DetectOptions, Detection};
use crate::plot::{Figure, Panel, Rgb, XUnit};
use crate::progress::Progress;
use mrdmd::{ModeKind, Rank};

/// Arguments of `gearscope detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// Input signal: CSV, NPY, WAV or whitespace-separated text.
    pub input: PathBuf,
    /// Column to analyse: a header name or a 0-based index (default: `acc`,
    /// or the only column).
    #[arg(long)]
    pub column: Option<String>,
    /// Sampling interval (for seconds on the axes and the instantaneous frequency).
    #[arg(long, conflicts_with = "fs")]
    pub dt: Option<f64>,
    /// Sampling rate in Hz (alternative to --dt).
    #[arg(long)]
    pub fs: Option<f64>,
    /// Delay d of the time-delay embedding (default: the paper's fraction of
    /// the signal, round(0.796 n); 32000 for 40201 samples).
    #[arg(long)]
    pub delay: Option<usize>,
    /// Deepest mrDMD level (PyDMD's max_level; the paper's L = 11).
    #[arg(long, default_value_t = 11)]
    pub max_level: usize,
    /// Slow-mode threshold in cycles per bin (PyDMD's max_cycles).
    #[arg(long, default_value_t = 1.0)]
    pub max_cycles: f64,
    /// SVD rank rule: 0 (optimal hard threshold), a fraction in (0,1)
    /// (energy), an integer >= 1 (fixed), -1 (none); or oht, energy:F, fixed:R, full.
    #[arg(long, default_value = "0", allow_hyphen_values = true)]
    pub svd_rank: String,
    /// Use exact DMD modes instead of projected ones.
    #[arg(long)]
    pub exact: bool,
    /// Which residual r_i to analyse (the paper's r_0).
    #[arg(long, default_value_t = 0)]
    pub snapshot: usize,
    /// Degrees of the damaged gear per sample, for angle axes when the input
    /// has no angle_deg column.
    #[arg(long)]
    pub deg_per_sample: Option<f64>,
    /// Samples per revolution of the monitored gear, for the periodicity test
    /// when the input has no angle_deg column (default: --deg-per-sample, or
    /// estimated from the envelope).
    #[arg(long)]
    pub samples_per_rev: Option<f64>,
    /// Teeth of the monitored gear (sets the mesh period for the event widths).
    #[arg(long, default_value_t = 16)]
    pub teeth: usize,
    /// Calibration file (JSON, as `gearscope evaluate` writes
    /// calibration-mrdmd.json); default: the built-in simulator calibration.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// mrDMD engine.
    #[arg(long, default_value = engines::DEFAULT)]
    pub engine: String,
    /// Skip the figures.
    #[arg(long)]
    pub no_figures: bool,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Refuse the run when the mrDMD's estimated peak memory exceeds this
    /// (bytes, or e.g. 2G, 512M; none: no limit; default
    /// $GEARSCOPE_MEMORY_BUDGET, else the machine's available memory).
    #[arg(long)]
    pub memory_budget: Option<String>,
}

/// Runs `gearscope detect`.
pub fn run(args: DetectArgs) -> anyhow::Result<()> {
    let mut progress = Progress::new();
    progress.stage("reading input");
    let column = args
        .column
        .as_deref()
        .map(|c| c.parse::<ColumnSel>().unwrap_or_else(|e| match e {}));
    let signal = io::read_signal(&args.input, column.as_ref())?;
    let rank = Rank::parse(&args.svd_rank)?;
    if let Some(fs) = args.fs {
        if !(fs > 0.0 && fs.is_finite()) {
            bail!("the sampling rate --fs must be a positive number, got {fs}");
        }
    }
    if let Some(dt) = args.dt {
        if !(dt > 0.0 && dt.is_finite()) {
            bail!("the sampling interval --dt must be a positive number, got {dt}");
        }
    }
    if let Some(r) = args.deg_per_sample {
        if !(r > 0.0 && r.is_finite()) {
            bail!("--deg-per-sample must be a positive number, got {r}");
        }
    }
    if let Some(s) = args.samples_per_rev {
        if !(s > 1.0 && s.is_finite()) {
            bail!("--samples-per-rev must be a number above 1, got {s}");
        }
    }
    if args.teeth == 0 {
        bail!("--teeth must be at least 1");
    }
    let (calibration, calibration_is_builtin) = match &args.calibration {
        Some(path) => (read_calibration(path)?, false),
        None => (builtin_calibration()?, true),
    };
    let engine = engines::by_name(&args.engine).with_context(|| {
        format!(
            "unknown engine {:?}; known engines: {}",
            args.engine,
            engines::NAMES.join(", ")
        )
    })?;
    let (dt, dt_source) = match (args.dt, args.fs, signal.sample_interval()) {
        (Some(dt), _, _) => (Some(dt), "--dt"),
        (None, Some(fs), _) => (Some(1.0 / fs), "--fs"),
        (None, None, Some(dt)) => (
            Some(dt),
            if signal.sample_rate.is_some() {
                "wav sample rate"
            } else {
                "t column"
            },
        ),
        _ => (None, "none (per sample)"),
    };
    let n = signal.len();
    let delay = args.delay.unwrap_or_else(|| pipeline::default_delay(n));
    if delay + 2 > n {
        bail!(
            "the delay {delay} needs a signal of at least {} samples, but {} has {n}",
            delay + 2,
            args.input.display()
        );
    }
    if args.snapshot >= n - delay {
        bail!(
            "--snapshot {} is out of range: the embedding has {} snapshots (0 to {})",
            args.snapshot,
            n - delay,
            n - delay - 1
        );
    }
    let options = DetectOptions {
        delay: Some(delay),
        max_level: args.max_level,
        max_cycles: args.max_cycles,
        rank,
        modes: if args.exact {
            ModeKind::Exact
        } else {
            ModeKind::Projected
        },
        snapshot: args.snapshot,
        dt: dt.unwrap_or(1.0),
        components: false,
    };
    crate::memory::check_detect(n, &options, engine.name(), args.memory_budget.as_deref())?;
    io::ensure_out_dir(&args.out)?;

    progress.stage(format!(
        "mrDMD ({} engine, max_level {})",
        engine.name(),
        args.max_level
    ));
    let det = pipeline::detect(&signal.values, &options, engine.as_ref())?;

    progress.stage("damage index and events");
    let ctx = gear_context(
        &signal,
        &det,
        dt,
        args.deg_per_sample,
        args.samples_per_rev,
        args.teeth,
    );
    let analysis = mrdmd_index::mrdmd_indicator(&det.amplitude, &ctx, &IndexOptions::default())
        .context("cannot compute the damage index")?;
    let verdict = calibration.verdict(analysis.indicator.damage_index);
    if let Some(note) = rounding_limited_note(&det.decomposition) {
        eprintln!("note: {note}");
    }
    if calibration_is_builtin {
        eprintln!(
            "note: no --calibration given; the threshold is the built-in one ({}); calibrate on healthy recordings of your machine for a trustworthy verdict",
            calibration.source
        );
    }

    progress.stage("writing outputs");
    io::write_npy_1d(args.out.join("residual.npy"), &det.residual)?;
    io::write_npy_1d(args.out.join("amplitude.npy"), &det.amplitude)?;
    let mut outputs = vec!["residual.npy".to_string(), "amplitude.npy".to_string()];
    let axis = x_axis(&signal, &det, dt, args.deg_per_sample);
    if !args.no_figures {
        progress.stage("writing figures");
        for (stem, panel) in figures(&det, &axis, &analysis) {
            let fig = Figure::new().panel(panel);
            for p in fig.save(&args.out, stem)? {
                outputs.push(
                    p.file_name()
                        .map(|f| f.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                );
            }
        }
    }
    outputs.push("summary.json".into());
    let timings = progress.finish();
    let summary = summary_json(
        &args,
        &signal,
        &det,
        &options,
        engine.name(),
        dt,
        dt_source,
        &axis,
        &outputs,
        &timings,
        &analysis,
        &calibration,
        calibration_is_builtin,
    );
    io::write_json(args.out.join("summary.json"), &summary)?;
    if let Some(from) = det.decomposition.clamped_from {
        eprintln!(
            "warning: max_level {from} is too deep for {} snapshots; lowered to {} (PyDMD's rule)",
            det.decomposition.n_snapshots, det.decomposition.max_level
        );
    }
    eprintln!(
        "wrote {} ({} snapshots of length {}, mrDMD {:.2} s)",
        args.out.display(),
        det.decomposition.n_snapshots,
        det.delay + 1,
        det.mrdmd_time.as_secs_f64()
    );
    let ind = &analysis.indicator;
    eprintln!(
        "verdict: {} (damage index {:.1}, threshold {:.1} at a false-alarm rate of {}; {} events{})",
        match verdict {
            crate::detection::calibrate::Verdict::Damaged => "damaged",
            crate::detection::calibrate::Verdict::Healthy => "healthy",
        },
        ind.damage_index,
        calibration.threshold,
        calibration.false_alarm_rate,
        ind.events.len(),
        match (analysis.periodic, ind.location_deg) {
            (true, Some(a)) => format!(
                ", repeating once per revolution at {a:.1}° in {} revolutions",
                analysis.periodic_revolutions
            ),
            _ => String::new(),
        }
    );
    Ok(())
}

/// The x axis of the residual figures.
struct Axis {
    x: Vec<f64>,
    unit: XUnit,
    name: &'static str,
}

fn x_axis(
    signal: &io::Signal,
    det: &Detection,
    dt: Option<f64>,
    deg_per_sample: Option<f64>,
) -> Axis {
    let (i0, len) = (det.snapshot, det.residual.len());
    if let Some(angle) = &signal.angle_deg {
        return Axis {
            x: angle[i0..i0 + len].to_vec(),
            unit: XUnit::Degrees,
            name: "degrees (angle_deg column)",
        };
    }
    if let Some(rate) = deg_per_sample {
        return Axis {
            x: (i0..i0 + len).map(|k| k as f64 * rate).collect(),
            unit: XUnit::Degrees,
            name: "degrees (--deg-per-sample)",
        };
    }
    if let Some(dt) = dt {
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

fn figures(det: &Detection, axis: &Axis, analysis: &MrdmdAnalysis) -> Vec<(&'static str, Panel)> {
    let i = det.snapshot;
    let events = &analysis.indicator.events;
    let ev_x: Vec<f64> = events.iter().map(|e| axis.x[e.sample]).collect();
    let ev_y: Vec<f64> = events.iter().map(|e| e.amplitude).collect();
    let mut amplitude = Panel::new(format!("Instantaneous amplitude |H(r_{i})|"))
        .x_unit(axis.unit.clone())
        .y_label("amplitude")
        .line(axis.x.clone(), det.amplitude.clone(), format!("|H(r_{i})|"))
        .points(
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

#[allow(clippy::too_many_arguments)]
fn summary_json(
    args: &DetectArgs,
    signal: &io::Signal,
    det: &Detection,
    options: &DetectOptions,
    engine: &str,
    dt: Option<f64>,
    dt_source: &str,
    axis: &Axis,
    outputs: &[String],
    timings: &crate::progress::Timings,
    analysis: &MrdmdAnalysis,
    calibration: &Calibration,
    calibration_is_builtin: bool,
) -> serde_json::Value {
    let ind = &analysis.indicator;
    let verdict = calibration.verdict(ind.damage_index);
    // event positions in the input's samples (r_i starts at sample i)
    let events: Vec<_> = ind
        .events
        .iter()
        .map(|e| {
            json!({
                "sample": det.snapshot + e.sample,
                "time": e.time.map(|t| t + det.snapshot as f64 * dt.unwrap_or(1.0)),
                "angle_deg": e.angle_deg,
                "x": axis.x.get(e.sample),
                "amplitude": e.amplitude,
                "strength": e.strength,
            })
        })
        .collect();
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
                    "sigma_ratio": b.sigma_ratio, "fit": b.fit.name(),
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
    json!({
        "gearscope_version": env!("CARGO_PKG_VERSION"),
        "command": "detect",
        "input": signal.info(),
        "parameters": {
            "delay": det.delay,
            "delay_is_default": args.delay.is_none(),
            "max_level_requested": args.max_level,
            "max_level": dec.max_level,
            "max_cycles": options.max_cycles,
            "svd_rank": args.svd_rank,
            "rank_rule": format!("{:?}", options.rank),
            "modes": format!("{:?}", options.modes).to_lowercase(),
            "snapshot": det.snapshot,
            "dt": dt,
            "dt_source": dt_source,
            "engine": engine,
        },
        "warnings": warnings,
        "snapshots": dec.n_snapshots,
        "snapshot_length": det.delay + 1,
        "levels": levels,
        "residual": {
            "length": det.residual.len(),
            "rms": rms,
            "amplitude_max": amax,
            "amplitude_argmax_sample": det.snapshot + imax,
            "amplitude_argmax_x": axis.x.get(imax),
            "x_axis": axis.name,
        },
        "run_time_seconds": {
            "mrdmd": det.mrdmd_time.as_secs_f64(),
            "hilbert": det.hilbert_time.as_secs_f64(),
            "total": timings.total_seconds,
            "stages": timings.stages,
        },
        "damage_index": ind.damage_index,
        "threshold": calibration.threshold,
        "verdict": verdict,
        "events": events,
        "detection": {
            "index": "kurtosis of the squared envelope of r_i (Pearson, scipy.stats.kurtosis(e**2, fisher=False))",
            "location_deg": ind.location_deg,
            "periodic": analysis.periodic,
            "periodic_revolutions": analysis.periodic_revolutions,
            "samples_per_rev": analysis.samples_per_rev,
            "revolution_source": analysis.revolution_source,
            "features": ind.features,
            "calibration": {
                "builtin": calibration_is_builtin,
                "source": calibration.source,
                "false_alarm_rate": calibration.false_alarm_rate,
                "false_alarm_bound": calibration.false_alarm_bound,
                "n_healthy": calibration.n_healthy,
                "order_statistic": calibration.order_statistic,
            },
        },
        "outputs": outputs,
    })
}

/// What is known of the gear's rotation over the analysed residual `r_i`.
fn gear_context(
    signal: &io::Signal,
    det: &Detection,
    dt: Option<f64>,
    deg_per_sample: Option<f64>,
    samples_per_rev: Option<f64>,
    teeth: usize,
) -> GearContext {
    let (i0, len) = (det.snapshot, det.residual.len());
    GearContext {
        angle_deg: signal.angle_deg.as_ref().map(|a| a[i0..i0 + len].to_vec()),
        samples_per_rev: samples_per_rev.or(deg_per_sample.map(|r| 360.0 / r)),
        teeth: Some(teeth),
        dt,
    }
}

/// The built-in calibration of the mrDMD index (simulator healthy scenarios).
pub fn builtin_calibration() -> anyhow::Result<Calibration> {
    let c: Calibration = serde_json::from_str(include_str!(
        "../../assets/calibration-mrdmd-simulator.json"
    ))
    .context("the built-in calibration is corrupt")?;
    Ok(c)
}

/// Reads a calibration JSON file of the mrDMD index.
pub fn read_calibration(path: &std::path::Path) -> anyhow::Result<Calibration> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the calibration file {}", path.display()))?;
    let c: Calibration = serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{} is not a calibration file ({e}); use the calibration-mrdmd.json that gearscope evaluate writes",
            path.display()
        )
    })?;
    if c.method != Method::Mrdmd {
        bail!(
            "{} calibrates the {} indicator, not the mrDMD one",
            path.display(),
            c.method.name()
        );
    }
    if !c.threshold.is_finite() {
        bail!(
            "{} has a threshold that is not a finite number",
            path.display()
        );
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
