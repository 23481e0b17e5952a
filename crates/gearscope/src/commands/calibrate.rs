//! `gearscope calibrate HEALTHY... --out calibration.json`: the damage-index
//! threshold of a user's own machine, from its healthy recordings, bound to
//! the detector configuration it is valid for.
//!
//! Every window of every healthy recording (files, directories, glob
//! patterns; [`crate::recording`] cuts long recordings into windows) is one
//! healthy sample; the threshold is the split-conformal order statistic of
//! [`crate::detection::calibrate`] (`k = ⌈(n + 1)(1 − α)⌉`), which needs at
//! least `⌈1/α⌉ − 1` windows (19 for α = 5 %) — fewer are refused before
//! any work. The options are `detect`'s; the calibration file records the
//! resulting configuration, and `detect --calibration FILE` reruns it.
//!
//! An input that is a `summary.json` of an earlier `detect` run contributes
//! its windows' indices without recomputing them (so a long calibration can
//! be run recording by recording, each result kept, and assembled at the end).
//!
//! `--channels` calibrates several channels of every recording, each at
//! `α/k`, for `detect --channels` ([`crate::channels`]).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use rayon::prelude::*;

use crate::detection::calibrate::{minimum_healthy, Calibration, HealthyWindow};
use crate::detection::configuration::Configuration;
use crate::detection::Method;
use crate::engines;
use crate::io;
use crate::progress::Progress;
use crate::protocol::{Protocol, ProtocolArgs};
use crate::recording::{self, WindowSpec};

/// Arguments of `gearscope calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Healthy recordings: files, directories (every recording in them),
    /// glob patterns (quoted), or `summary.json` files of earlier `detect`
    /// runs (their indices are reused).
    #[arg(required = true)]
    pub inputs: Vec<String>,
    /// Detector options (as for `detect`).
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    /// False-alarm rate α the threshold promises.
    #[arg(long, default_value_t = 0.05)]
    pub far: f64,
    /// Windows analysed at once (each mrDMD already uses every core; more
    /// jobs help for small windows and cost memory for large ones).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// The calibration file to write (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// Calibrate several channels of every recording for `detect
    /// --channels`: comma-separated column names or 0-based indices, or
    /// `all`; each channel gets its own threshold at α/k (k channels).
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["column", "variable"])]
    pub channels: Vec<String>,
}

/// File extensions a directory input is searched for.
pub const RECORDING_EXTENSIONS: &[&str] = &[
    "csv", "npy", "wav", "txt", "dat", "gz", "mat", "h5", "hdf5", "tdms", "parquet",
];

/// Expands files, directories and glob patterns into a sorted, deduplicated
/// list of files.
pub fn expand_inputs(inputs: &[String]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for input in inputs {
        let path = Path::new(input);
        if path.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(path)
                .with_context(|| format!("cannot list the directory {input}"))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.is_file()
                        && p.extension().and_then(|e| e.to_str()).is_some_and(|e| {
                            RECORDING_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str())
                        })
                })
                .collect();
            if found.is_empty() {
                bail!(
                    "the directory {input} holds no recordings (files ending in .{})",
                    RECORDING_EXTENSIONS.join(", .")
                );
            }
            found.sort();
            out.extend(found);
        } else if path.exists() {
            out.push(path.to_path_buf());
        } else if input.contains(['*', '?', '[']) {
            let mut found: Vec<PathBuf> = glob::glob(input)
                .with_context(|| format!("{input} is not a valid glob pattern"))?
                .filter_map(|p| p.ok())
                .filter(|p| p.is_file())
                .collect();
            if found.is_empty() {
                bail!("no file matches {input}");
            }
            found.sort();
            out.extend(found);
        } else {
            bail!("{input} does not exist");
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    out.retain(|p| seen.insert(p.clone()));
    Ok(out)
}

/// One healthy window's result (its fields are this module's).
#[derive(Debug)]
pub struct Healthy {
    recording: String,
    window: usize,
    start: usize,
    index: Result<f64, String>,
    configuration: Configuration,
}

/// Runs `gearscope calibrate`.
pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    if !(args.far > 0.0 && args.far < 1.0) {
        bail!("--far must be in (0, 1), got {}", args.far);
    }
    if args.jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    args.protocol.validate()?;
    if args.out.is_dir() {
        bail!(
            "--out {} is a directory; give the calibration file's name (e.g. calibration.json)",
            args.out.display()
        );
    }
    // before any work: the calibration file's directory exists and no other
    // run is writing the same file
    let _lock = crate::out_lock::OutLock::acquire_file(&args.out)?;
    let paths = expand_inputs(&args.inputs)?;
    if !args.channels.is_empty() {
        return crate::channels::run_calibrate(&args, &paths);
    }
    let preset = args.protocol.preset()?;

    // read everything and plan the windows before any mrDMD
    let mut progress = Progress::new();
    progress.stage(format!("reading {} recordings", paths.len()));
    let mut reused: Vec<Healthy> = Vec::new();
    let mut recordings: Vec<(io::Signal, Protocol)> = Vec::new();
    for path in &paths {
        if path.extension().and_then(|e| e.to_str()) == Some("json") {
            reused.extend(read_detect_summary(path)?);
            continue;
        }
        let signal = args.protocol.read_signal(path, preset.as_ref())?;
        let protocol = args.protocol.resolve(&signal, None)?;
        recordings.push((signal, protocol));
    }
    let (windows, unanalysed_total) = plan_windows(&recordings);
    let total = windows + reused.len();
    let needed = minimum_healthy(args.far);
    if total < needed {
        bail!(
            "a false-alarm rate of {} needs at least {needed} healthy windows, but the {} inputs give {total}; add healthy recordings, use a shorter --window, or a larger --far",
            args.far,
            paths.len()
        );
    }
    let (cal, recordings) =
        healthy_calibration(&args, recordings, reused, args.far, &mut progress, "")?;
    let timings = progress.finish();
    io::write_json(&args.out, &cal)?;
    if unanalysed_total > 0 {
        eprintln!("note: {unanalysed_total} samples at the ends of recordings do not fill a window and are not analysed");
    }
    eprintln!(
        "wrote {}: threshold {:.2} at a false-alarm rate of {} (order statistic {} of {} healthy windows from {recordings} recordings; bound {:.4}), {:.1} s",
        args.out.display(),
        cal.threshold,
        cal.false_alarm_rate,
        cal.order_statistic,
        cal.n_healthy,
        cal.false_alarm_bound,
        timings.total_seconds
    );
    Ok(())
}

/// The number of windows the recordings give and the samples left over.
pub fn plan_windows(recordings: &[(io::Signal, Protocol)]) -> (usize, usize) {
    recordings.iter().fold((0, 0), |(n, rest), (signal, p)| {
        let (specs, r) = recording::windows(signal.len(), p.window, p.hop);
        (n + specs.len(), rest + r)
    })
}

/// The calibration at rate `far` of the healthy `recordings` (every window
/// analysed, `--jobs` at once) and of the `reused` windows of earlier
/// `detect` summaries: one configuration for all, checked before and after
/// the mrDMD; the memory estimate of one window checked before any work.
/// `what` names the channel in the messages (empty for one channel).
/// Returns the calibration and the number of recordings it drew on.
pub fn healthy_calibration(
    args: &CalibrateArgs,
    recordings: Vec<(io::Signal, Protocol)>,
    reused: Vec<Healthy>,
    far: f64,
    progress: &mut Progress,
    what: &str,
) -> anyhow::Result<(Calibration, usize)> {
    let mut planned: Vec<(usize, WindowSpec)> = Vec::new();
    for (i, (signal, protocol)) in recordings.iter().enumerate() {
        let (specs, _) = recording::windows(signal.len(), protocol.window, protocol.hop);
        planned.extend(specs.into_iter().map(|spec| (i, spec)));
    }
    // one configuration for all (checked before the mrDMD where it can be)
    if let Some((first_signal, first)) = recordings.first() {
        for (signal, p) in &recordings {
            if p.window != first.window || p.delay() != first.delay() {
                bail!(
                    "{} and {} give different configurations (window {} vs {}, delay {} vs {}); give --window (and --delay) so that every recording is analysed alike",
                    first_signal.path.display(),
                    signal.path.display(),
                    first.window,
                    p.window,
                    first.delay(),
                    p.delay()
                );
            }
        }
    }

    // the memory estimate of one window before any work (`--jobs` windows
    // run at once, so the budget is shared among them)
    if let Some((_, p)) = recordings.first() {
        let share = match crate::memory::budget(args.protocol.memory_budget.as_deref())? {
            Some(b) if args.jobs > 1 => Some(format!("{}", (b / args.jobs as f64).floor())),
            _ => args.protocol.memory_budget.clone(),
        };
        crate::memory::check_detect(p.window, &p.options, &p.engine, share.as_deref()).map_err(
            |e| {
                if args.jobs > 1 {
                    e.context(format!(
                        "with --jobs {} the budget is shared by {} windows",
                        args.jobs, args.jobs
                    ))
                } else {
                    e
                }
            },
        )?;
    }
    progress.stage_with_len(
        format!("mrDMD of {} healthy windows{what}", planned.len()),
        planned.len() as u64,
    );
    let progress = &*progress;
    let analyse = |&(rec, spec): &(usize, WindowSpec)| -> anyhow::Result<Healthy> {
        let (signal, protocol) = &recordings[rec];
        let engine = engines::by_name(&protocol.engine)
            .with_context(|| format!("unknown engine {:?}", protocol.engine))?;
        let w = recording::analyse_window(signal, spec, protocol, engine.as_ref())
            .with_context(|| format!("{} window {}", signal.path.display(), spec.index))?;
        progress.inc(1);
        Ok(Healthy {
            recording: signal.path.display().to_string(),
            window: spec.index,
            start: spec.start,
            index: w.analysis.map(|a| a.indicator.damage_index),
            configuration: w.configuration,
        })
    };
    let computed: Vec<anyhow::Result<Healthy>> = if args.jobs > 1 {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(args.jobs)
            .build()
            .context("cannot start the worker threads")?;
        pool.install(|| planned.par_iter().map(analyse).collect())
    } else {
        planned.iter().map(analyse).collect()
    };
    let mut all = reused;
    for r in computed {
        all.push(r?);
    }
    if all.is_empty() {
        bail!("no healthy windows to calibrate{what}");
    }

    let reference = all[0].configuration.clone();
    for h in &all {
        let m = h.configuration.mismatches(&reference);
        if let Some(first) = m.first() {
            bail!(
                "{} window {} was analysed under another configuration than {} ({first}); calibrate recordings of one configuration together",
                h.recording,
                h.window,
                all[0].recording
            );
        }
    }
    let mut indices = Vec::new();
    let mut windows = Vec::new();
    let mut excluded = Vec::new();
    for h in &all {
        match &h.index {
            Ok(d) => {
                indices.push(*d);
                windows.push(HealthyWindow {
                    recording: h.recording.clone(),
                    window: h.window,
                    start: h.start,
                    damage_index: *d,
                });
            }
            Err(e) => excluded.push(format!("{} window {}: {e}", h.recording, h.window)),
        }
    }
    for e in &excluded {
        eprintln!("warning: excluded {e}{what}");
    }
    let recordings = all
        .iter()
        .map(|h| h.recording.as_str())
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    let mut cal = Calibration::from_healthy(
        Method::Mrdmd,
        &indices,
        far,
        format!(
            "gearscope calibrate: {} healthy windows of {recordings} recordings{what} ({})",
            indices.len(),
            reference.describe()
        ),
    )
    .map_err(|e| {
        anyhow::anyhow!(
            "{e} with a damage index{what} ({} of {} windows excluded); add healthy recordings",
            excluded.len(),
            all.len()
        )
    })?
    .for_configuration(reference);
    cal.healthy_windows = windows;
    cal.excluded_windows = excluded;
    Ok((cal, recordings))
}

/// The windows of a `detect` summary.json (an input of `calibrate`).
pub fn read_detect_summary(path: &Path) -> anyhow::Result<Vec<Healthy>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{} is not JSON ({e})", path.display()))?;
    if v["command"] != "detect" {
        bail!(
            "{} is not the summary.json of a gearscope detect run",
            path.display()
        );
    }
    if v["dry_run"] == true {
        bail!(
            "{} is the summary of a detect --dry-run, which computes no damage index",
            path.display()
        );
    }
    if v["channels"].is_array() {
        bail!(
            "{} is the summary of a detect --channels run; calibrate it with the same --channels (or give one channel's summary.json from its directory)",
            path.display()
        );
    }
    let Some(windows) = v["windows"].as_array() else {
        bail!(
            "{} lists no windows (it was written by an older gearscope; rerun detect)",
            path.display()
        );
    };
    let recording = v["input"]["path"]
        .as_str()
        .unwrap_or(&path.display().to_string())
        .to_string();
    windows
        .iter()
        .map(|w| {
            let configuration: Configuration = serde_json::from_value(w["configuration"].clone())
                .map_err(|e| {
                anyhow::anyhow!(
                    "{} has a window without a valid configuration ({e})",
                    path.display()
                )
            })?;
            Ok(Healthy {
                recording: recording.clone(),
                window: w["window"].as_u64().unwrap_or(0) as usize,
                start: w["start"].as_u64().unwrap_or(0) as usize,
                index: w["damage_index"].as_f64().ok_or_else(|| {
                    w["verdict_reason"]
                        .as_str()
                        .unwrap_or("no damage index")
                        .to_string()
                }),
                configuration,
            })
        })
        .collect()
}
