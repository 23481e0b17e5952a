//! Many channels of one recording: `gearscope detect --channels` and
//! `gearscope calibrate --channels` (DESIGN.md section 3, the detector of
//! paper Algorithm 2 run once per channel).
//!
//! - **Selection**: comma-separated column names or 0-based indices, or
//!   `all` — every column but `t`, `time`, `angle_deg` and the PHM 2009
//!   layout's tachometer `tach`. A name no column has is one sentence that
//!   lists the columns, before any work.
//! - **Per channel**: the channel is the signal of an ordinary `detect` run
//!   ([`detect::prepare`] and [`detect::run_prepared`]) into
//!   `DIR/<channel>/` with the usual outputs and its own `summary.json`.
//! - **Combined verdict** (Bonferroni, [`CHANNELS_RULE`]): a calibration of
//!   `calibrate --channels` holds one threshold per channel, each at `α/k`
//!   for `k` channels, each bound to the configuration its channel was
//!   analysed in. Each channel's verdict is the single-channel verdict
//!   under its own threshold (windows combined as for one channel, at
//!   `α/k`); the recording is `damaged` when any channel is. By the union
//!   bound the false-alarm rate is at most the sum of the channel bounds,
//!   at most `α`, however the channels depend on each other. Any
//!   `uncalibrated` channel makes the recording `uncalibrated`; with no
//!   channel damaged, any `unavailable` channel makes it `unavailable`.
//! - **Calibration binding**: a calibration of other channels (another set
//!   of names), of one channel, or none at all leaves every channel
//!   `uncalibrated` with one sentence naming the field `channels`; the
//!   built-in calibrations (made for one channel at `α`) are not used.
//! - **Outputs**: `DIR/summary.json` lists the channels, their directories,
//!   indices and verdicts and the combined verdict; the previous one is
//!   removed before the first channel is written and the new one is written
//!   last, atomically ([`crate::io::write_json`]). The memory estimate is
//!   checked for every channel before any work (the channels run one after
//!   the other) and `DIR` is locked for the run ([`crate::out_lock`]).

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use serde_json::json;

use crate::commands::calibrate::{self, CalibrateArgs, Healthy};
use crate::commands::detect::{self, DetectArgs};
use crate::detection::calibrate::{
    minimum_healthy, Calibration, ChannelCalibration, ChannelCalibrations, Verdict, CHANNELS_RULE,
};
use crate::detection::configuration::Mismatch;
use crate::detection::Method;
use crate::io::{self, ColumnSel, Table};
use crate::progress::Progress;
use crate::protocol::Protocol;

/// Which channels `--channels` names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Selection {
    /// Every signal column.
    All,
    /// These columns (names or 0-based indices), in order.
    Named(Vec<String>),
}

/// Parses the values of `--channels` (already split at commas).
pub fn selection(raw: &[String]) -> anyhow::Result<Selection> {
    if raw.iter().any(|c| c.trim().is_empty()) {
        bail!("--channels has an empty name; give names or indices separated by commas, or all");
    }
    let all = raw.iter().any(|c| c.trim().eq_ignore_ascii_case("all"));
    if all && raw.len() > 1 {
        bail!("--channels all cannot be combined with channel names");
    }
    Ok(if all {
        Selection::All
    } else {
        Selection::Named(raw.iter().map(|c| c.trim().to_string()).collect())
    })
}

/// `true` for a column that `--channels all` leaves out: `t`, `time`,
/// `angle_deg` and the PHM 2009 tachometer `tach`.
fn not_a_channel(name: &str) -> bool {
    io::is_aux_name(name) || name.eq_ignore_ascii_case("tach")
}

/// The channels of `table` that `sel` names: (column index, column name).
pub fn resolve(table: &Table, sel: &Selection) -> anyhow::Result<Vec<(usize, String)>> {
    let out: Vec<(usize, String)> = match sel {
        Selection::All => table
            .names
            .iter()
            .enumerate()
            .filter(|(_, n)| !(table.has_header && not_a_channel(n)))
            .map(|(i, n)| (i, n.clone()))
            .collect(),
        Selection::Named(names) => {
            let mut out = Vec::with_capacity(names.len());
            for c in names {
                let sel: ColumnSel = c.parse().unwrap_or_else(|e| match e {});
                let i = table.resolve(Some(&sel))?;
                out.push((i, table.names[i].clone()));
            }
            out
        }
    };
    if out.is_empty() {
        bail!(
            "{} has no channel besides t, time, angle_deg and tach (its columns: {})",
            table.path.display(),
            table.describe_columns()
        );
    }
    let mut seen = HashSet::new();
    for (i, name) in &out {
        if !seen.insert(*i) {
            bail!("--channels names the column {name:?} twice");
        }
    }
    Ok(out)
}

/// The directory names of the channels inside `DIR`: the channel name with
/// characters other than letters, digits, `.`, `-` and `_` replaced by `_`,
/// and `-2`, `-3`, … added when two names collide.
pub fn directory_names(channels: &[(usize, String)]) -> Vec<String> {
    let mut used = HashSet::new();
    channels
        .iter()
        .map(|(i, name)| {
            let mut base: String = name
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            if base.is_empty() || base.chars().all(|c| c == '.') {
                base = format!("channel-{i}");
            }
            let mut dir = base.clone();
            let mut k = 2;
            while !used.insert(dir.clone()) {
                dir = format!("{base}-{k}");
                k += 1;
            }
            dir
        })
        .collect()
}

/// The channel names of a calibration file's `text` when it is a
/// multi-channel calibration ([`ChannelCalibrations`]), `None` otherwise.
pub fn calibration_channel_names(text: &str) -> Option<Vec<String>> {
    let v: serde_json::Value = serde_json::from_str(text).ok()?;
    v.get("rule")?;
    let channels = v.get("channels")?.as_array()?;
    Some(
        channels
            .iter()
            .map(|c| c["channel"].as_str().unwrap_or("?").to_string())
            .collect(),
    )
}

/// A calibration file as `detect --channels` reads it.
#[derive(Debug, Clone)]
pub enum CalibrationFile {
    /// A single-channel calibration (`calibrate` without `--channels`).
    Single(Calibration),
    /// A multi-channel calibration (`calibrate --channels`).
    Channels(ChannelCalibrations),
}

/// Reads a calibration file of either kind.
pub fn read_calibration_file(path: &Path) -> anyhow::Result<CalibrationFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the calibration file {}", path.display()))?;
    let name = path.display().to_string();
    if calibration_channel_names(&text).is_none() {
        return Ok(CalibrationFile::Single(detect::parse_calibration(
            &text, &name,
        )?));
    }
    let c: ChannelCalibrations = serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{name} is not a calibration file of channels ({}); use the calibration.json that gearscope calibrate --channels writes",
            io::shown_max(&e.to_string(), 240)
        )
    })?;
    if c.method != Method::Mrdmd {
        bail!(
            "{name} calibrates the {} indicator, not the mrDMD one",
            c.method.name()
        );
    }
    for ch in &c.channels {
        if !ch.calibration.threshold.is_finite() {
            bail!(
                "{name} has a threshold for channel {} that is not a finite number",
                ch.channel
            );
        }
    }
    Ok(CalibrationFile::Channels(c))
}

fn list(names: &[&str]) -> String {
    names.join(", ")
}

/// How to calibrate channels, for the `uncalibrated` sentences.
fn how_to(names: &[&str]) -> String {
    format!(
        "run `gearscope calibrate HEALTHY_RECORDINGS... --channels {} --out calibration.json` with the same options on healthy recordings of this machine, then `gearscope detect --channels {} --calibration calibration.json`",
        names.join(","),
        names.join(",")
    )
}

/// The calibration each channel of a run is bound to: `(explicit, refused)`
/// per channel, in the order of `names` — the calibration whose settings
/// the channel's protocol adopts, and the reason every window of the
/// channel is `uncalibrated` (when it is).
type Binding = (Option<Calibration>, Option<(String, Vec<Mismatch>)>);

fn bind(file: Option<&CalibrationFile>, cal_name: &str, names: &[&str]) -> Vec<Binding> {
    let channels_mismatch = |calibrated: String| Mismatch {
        field: "channels",
        calibrated,
        this_run: list(names),
    };
    match file {
        None => {
            let reason = format!(
                "uncalibrated: no calibration of the channels {} given (with --channels only a calibration made by calibrate --channels for the same channels gives a verdict; the built-in ones calibrate one channel); {}",
                list(names),
                how_to(names)
            );
            vec![(None, Some((reason, Vec::new()))); names.len()]
        }
        Some(CalibrationFile::Single(c)) => {
            let m = channels_mismatch("one channel".into());
            let reason = format!(
                "uncalibrated: {cal_name} calibrates one channel, not the {} channels of --channels ({m}); {}",
                names.len(),
                how_to(names)
            );
            vec![(Some(c.clone()), Some((reason, vec![m]))); names.len()]
        }
        Some(CalibrationFile::Channels(cc)) => {
            let calibrated = cc.names();
            let same_set = calibrated.len() == names.len()
                && names.iter().all(|n| cc.channel(n).is_some())
                && calibrated
                    .iter()
                    .all(|c| names.iter().any(|n| n == c || n.eq_ignore_ascii_case(c)));
            if same_set {
                return names
                    .iter()
                    .map(|n| (cc.channel(n).cloned(), None))
                    .collect();
            }
            let m = channels_mismatch(list(&calibrated));
            let reason = format!(
                "uncalibrated: {cal_name} was made for other channels ({m}); its thresholds split the false-alarm rate over its own channels; {}",
                how_to(names)
            );
            // the protocol still follows the calibration (the same settings)
            let adopt = |n: &str| {
                cc.channel(n)
                    .or_else(|| cc.channels.first().map(|c| &c.calibration))
                    .cloned()
            };
            names
                .iter()
                .map(|n| (adopt(n), Some((reason.clone(), vec![m.clone()]))))
                .collect()
        }
    }
}

/// One channel's signal: column `index` of `table` with the `t` and
/// `angle_deg` columns attached.
fn channel_signal(table: &Table, index: usize) -> anyhow::Result<io::Signal> {
    Ok(table.clone().into_signal(Some(&ColumnSel::Index(index)))?)
}

/// What one channel's run concluded (from its `summary.json`).
#[derive(Debug, Clone)]
struct ChannelOutcome {
    name: String,
    verdict: Verdict,
    reason: String,
}

/// The combined verdict of the channels (module docs) and its sentence.
fn combined_verdict(
    outcomes: &[ChannelOutcome],
    cal: Option<&ChannelCalibrations>,
) -> (Verdict, String) {
    let k = outcomes.len();
    let first = |v: Verdict| outcomes.iter().find(|o| o.verdict == v);
    if let Some(o) = first(Verdict::Uncalibrated) {
        return (
            Verdict::Uncalibrated,
            format!("channel {}: {}", o.name, o.reason),
        );
    }
    let (alpha, bound) = cal.map_or((f64::NAN, f64::NAN), |c| {
        (c.false_alarm_rate, c.false_alarm_bound)
    });
    let damaged: Vec<&str> = outcomes
        .iter()
        .filter(|o| o.verdict == Verdict::Damaged)
        .map(|o| o.name.as_str())
        .collect();
    if !damaged.is_empty() {
        return (
            Verdict::Damaged,
            format!(
                "{} of {k} channels damaged ({}); the recording is damaged when any channel is, each at its own threshold at α/k = {} (false-alarm rate at most {bound:.4} ≤ {alpha} by the union bound)",
                damaged.len(),
                list(&damaged),
                alpha / k as f64
            ),
        );
    }
    if let Some(o) = first(Verdict::Unavailable) {
        return (
            Verdict::Unavailable,
            format!(
                "no channel is damaged, but channel {} has no damage index ({})",
                o.name, o.reason
            ),
        );
    }
    (
        Verdict::Healthy,
        format!(
            "none of the {k} channels is damaged, each at its own threshold at α/k = {} (false-alarm rate at most {bound:.4} ≤ {alpha} by the union bound)",
            alpha / k as f64
        ),
    )
}

/// Runs `gearscope detect --channels`.
pub fn run_detect(args: &DetectArgs) -> anyhow::Result<()> {
    let mut progress = Progress::new();
    progress.stage("reading input");
    args.run.protocol.validate()?;
    let sel = selection(&args.channels)?;
    let cal_name = args
        .run
        .calibration
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let file = args
        .run
        .calibration
        .as_deref()
        .map(read_calibration_file)
        .transpose()?;
    let preset = args.run.protocol.preset()?;
    let table = args.run.protocol.read_table(&args.input, preset.as_ref())?;
    let channels = resolve(&table, &sel)?;
    let names: Vec<&str> = channels.iter().map(|(_, n)| n.as_str()).collect();
    let dirs = directory_names(&channels);
    let bindings = bind(file.as_ref(), &cal_name, &names);

    // every channel read and planned, and its memory estimate checked,
    // before any work
    let mut prepared = Vec::with_capacity(channels.len());
    for ((index, name), (explicit, refused)) in channels.iter().zip(bindings) {
        let signal = channel_signal(&table, *index)?;
        let mut p = detect::prepare(signal, &args.run, explicit)
            .with_context(|| format!("channel {name}"))?;
        p.check_memory(args.run.protocol.memory_budget.as_deref())?;
        p.refused = refused;
        prepared.push(p);
    }
    drop(table);
    io::ensure_out_dir(&args.out)?;
    let _lock = crate::out_lock::OutLock::acquire(&args.out)?;
    // the summary describes the directories beside it: the old one goes
    // before the first channel is written, the new one is written last
    io::remove_previous(&args.out.join("summary.json"))?;
    if args.dry_run {
        return dry_run(args, &channels, &dirs, &prepared);
    }
    let first_protocol: Protocol = prepared[0].protocol.clone();
    let samples = prepared[0].signal.len();
    let input = prepared[0].signal.info();
    let columns = prepared[0].signal.columns.clone();

    let mut outcomes = Vec::with_capacity(channels.len());
    let mut rows = Vec::with_capacity(channels.len());
    for (((_, name), dir), p) in channels.iter().zip(&dirs).zip(prepared) {
        progress.stage(format!("channel {name}"));
        let out = args.out.join(dir);
        let report = detect::run_prepared(p, &args.run, &out, Progress::hidden())
            .with_context(|| format!("channel {name}"))?;
        for line in &report.messages {
            eprintln!("[{name}] {line}");
        }
        let s = &report.summary;
        let verdict: Verdict = serde_json::from_value(s["verdict"].clone())
            .context("a channel's summary has no verdict")?;
        let reason = s["verdict_reason"].as_str().unwrap_or_default().to_string();
        rows.push(json!({
            "channel": name,
            "column_index": s["input"]["column_index"],
            "directory": dir,
            "damage_index": s["damage_index"],
            "threshold": s["threshold"],
            "false_alarm_rate": match &file {
                Some(CalibrationFile::Channels(cc)) => cc.channel(name).map(|c| c.false_alarm_rate),
                _ => None,
            },
            "windows": s["recording"]["windows"],
            "damaged_windows": s["recording"]["damaged_windows"],
            "verdict": verdict,
            "verdict_reason": reason,
        }));
        outcomes.push(ChannelOutcome {
            name: name.clone(),
            verdict,
            reason,
        });
    }
    let cc = match &file {
        Some(CalibrationFile::Channels(cc)) => Some(cc),
        _ => None,
    };
    let (verdict, reason) = combined_verdict(&outcomes, cc);
    let timings = progress.finish();
    let mut outputs: Vec<String> = dirs.clone();
    outputs.push("summary.json".into());
    let summary = json!({
        "gearscope_version": env!("CARGO_PKG_VERSION"),
        "command": "detect",
        "input": {
            "path": input.path,
            "format": input.format,
            "columns": columns,
            "samples": samples,
        },
        "channels": rows,
        "rule": CHANNELS_RULE,
        "false_alarm_rate": cc.map(|c| c.false_alarm_rate),
        "false_alarm_bound": cc.map(|c| c.false_alarm_bound),
        "parameters": {
            "preset": args.run.protocol.preset,
            "calibration_file": args.run.calibration.as_ref().map(|p| p.display().to_string()),
            "window": first_protocol.window,
            "hop": first_protocol.hop,
            "delay": first_protocol.delay(),
            "max_level_requested": first_protocol.max_level_requested,
            "engine": first_protocol.engine,
        },
        "verdict": verdict,
        "verdict_reason": reason,
        "outputs": outputs,
        "run_time_seconds_total": timings.total_seconds,
        "run_time_stages": timings.stages,
    });
    io::write_json(args.out.join("summary.json"), &summary)?;
    eprintln!(
        "wrote {} ({} channels: {})",
        args.out.display(),
        names.len(),
        list(&names)
    );
    eprintln!("verdict: {} ({reason})", verdict.name());
    Ok(())
}

/// `detect --channels --dry-run`: each channel's plan ([`crate::plan`]) in
/// its directory, then `DIR/summary.json` listing them (no mrDMD, no verdict).
fn dry_run(
    args: &DetectArgs,
    channels: &[(usize, String)],
    dirs: &[String],
    prepared: &[detect::Prepared],
) -> anyhow::Result<()> {
    let mut rows = Vec::with_capacity(channels.len());
    for (((index, name), dir), p) in channels.iter().zip(dirs).zip(prepared) {
        let out = args.out.join(dir);
        io::ensure_out_dir(&out)?;
        crate::plan::write_plan(p, &args.run, &out)?;
        rows.push(json!({
            "channel": name,
            "column_index": index,
            "directory": dir,
            "windows": p.specs.len(),
            "samples": p.signal.len(),
        }));
    }
    let mut outputs: Vec<String> = dirs.to_vec();
    outputs.push("summary.json".into());
    let first = &prepared[0];
    io::write_json(
        args.out.join("summary.json"),
        &json!({
            "gearscope_version": env!("CARGO_PKG_VERSION"),
            "command": "detect",
            "dry_run": true,
            "input": {
                "path": first.signal.path.display().to_string(),
                "format": first.signal.format,
                "columns": first.signal.columns,
                "samples": first.signal.len(),
            },
            "channels": rows,
            "verdict": null,
            "verdict_reason": "dry run: every channel's protocol is resolved and its windows planned; no mrDMD was run",
            "outputs": outputs,
        }),
    )?;
    eprintln!(
        "wrote {} (dry run of {} channels)",
        args.out.display(),
        channels.len()
    );
    Ok(())
}

/// The healthy windows of the channel in directory `dir` of a `detect
/// --channels` summary, or of a single-channel summary (an error: it holds
/// one channel).
fn reused_windows(path: &Path, channel: &str) -> anyhow::Result<Vec<Healthy>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{} is not JSON ({e})", path.display()))?;
    let Some(rows) = v["channels"].as_array() else {
        bail!(
            "{} is the summary of a detect run of one channel; calibrate --channels reuses the summaries of detect --channels runs",
            path.display()
        );
    };
    let row = rows
        .iter()
        .find(|r| r["channel"].as_str() == Some(channel))
        .or_else(|| {
            rows.iter().find(|r| {
                r["channel"]
                    .as_str()
                    .is_some_and(|c| c.eq_ignore_ascii_case(channel))
            })
        })
        .with_context(|| {
            format!(
                "{} has no channel {channel} (its channels: {})",
                path.display(),
                rows.iter()
                    .filter_map(|r| r["channel"].as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
    let dir = row["directory"].as_str().unwrap_or(channel);
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    calibrate::read_detect_summary(&base.join(dir).join("summary.json"))
}

/// Runs `gearscope calibrate --channels` on the expanded `paths`.
pub fn run_calibrate(args: &CalibrateArgs, paths: &[PathBuf]) -> anyhow::Result<()> {
    let sel = selection(&args.channels)?;
    let preset = args.protocol.preset()?;
    let mut progress = Progress::new();
    progress.stage(format!("reading {} recordings", paths.len()));
    // the channels of the first recording name them for all: every
    // recording must have the same ones
    let mut names: Option<Vec<String>> = None;
    let mut per_channel: Vec<(Vec<(io::Signal, Protocol)>, Vec<Healthy>)> = Vec::new();
    let mut json_inputs = Vec::new();
    for path in paths {
        if path.extension().and_then(|e| e.to_str()) == Some("json") {
            json_inputs.push(path.clone());
            continue;
        }
        let table = args.protocol.read_table(path, preset.as_ref())?;
        let channels = resolve(&table, &sel)?;
        let these: Vec<String> = channels.iter().map(|(_, n)| n.clone()).collect();
        match &names {
            None => {
                per_channel = channels.iter().map(|_| (Vec::new(), Vec::new())).collect();
                names = Some(these);
            }
            Some(n) if *n != these => bail!(
                "{} has the channels {} where the first recording has {}; calibrate recordings with the same channels together",
                path.display(),
                these.join(", "),
                n.join(", ")
            ),
            Some(_) => {}
        }
        for ((index, _), (recs, _)) in channels.iter().zip(per_channel.iter_mut()) {
            let signal = channel_signal(&table, *index)?;
            let protocol = args.protocol.resolve(&signal, None)?;
            recs.push((signal, protocol));
        }
    }
    let names = match (names, &sel) {
        (Some(n), _) => n,
        (None, Selection::Named(n)) => {
            per_channel = n.iter().map(|_| (Vec::new(), Vec::new())).collect();
            n.clone()
        }
        (None, Selection::All) => bail!(
            "--channels all needs at least one recording to name the channels; give the channel names with summary.json inputs"
        ),
    };
    for path in &json_inputs {
        for (name, (_, reused)) in names.iter().zip(per_channel.iter_mut()) {
            reused.extend(reused_windows(path, name)?);
        }
    }
    let k = names.len();
    let rate = args.far / k as f64;
    let needed = minimum_healthy(rate);
    let windows = per_channel.first().map_or(0, |(recs, reused)| {
        calibrate::plan_windows(recs).0 + reused.len()
    });
    if windows < needed {
        bail!(
            "a false-alarm rate of {} split over {k} channels is {rate} per channel, which needs at least {needed} healthy windows per channel, but the {} inputs give {windows}; add healthy recordings, use a shorter --window, fewer channels or a larger --far",
            args.far,
            paths.len()
        );
    }
    let unanalysed = per_channel
        .first()
        .map_or(0, |(recs, _)| calibrate::plan_windows(recs).1);
    let mut calibrated = Vec::with_capacity(k);
    let mut recordings = 0;
    for (name, (recs, reused)) in names.iter().zip(per_channel) {
        let (cal, n) = calibrate::healthy_calibration(
            args,
            recs,
            reused,
            rate,
            &mut progress,
            &format!(", channel {name}"),
        )?;
        recordings = recordings.max(n);
        calibrated.push(ChannelCalibration {
            channel: name.clone(),
            calibration: cal,
        });
    }
    let cal = ChannelCalibrations::from_channels(
        Method::Mrdmd,
        args.far,
        format!("gearscope calibrate --channels {}", names.join(",")),
        calibrated,
    );
    let timings = progress.finish();
    io::write_json(&args.out, &cal)?;
    if unanalysed > 0 {
        eprintln!("note: {unanalysed} samples at the ends of recordings do not fill a window and are not analysed");
    }
    for c in &cal.channels {
        eprintln!(
            "channel {}: threshold {:.2} at {} (order statistic {} of {} healthy windows; bound {:.4})",
            c.channel,
            c.calibration.threshold,
            c.calibration.false_alarm_rate,
            c.calibration.order_statistic,
            c.calibration.n_healthy,
            c.calibration.false_alarm_bound
        );
    }
    eprintln!(
        "wrote {}: {k} channels from {recordings} recordings, false-alarm rate {} split as {rate} per channel (bound {:.4}), {:.1} s",
        args.out.display(),
        cal.false_alarm_rate,
        cal.false_alarm_bound,
        timings.total_seconds
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(name: &str, v: Verdict) -> ChannelOutcome {
        ChannelOutcome {
            name: name.into(),
            verdict: v,
            reason: format!("{} reason", v.name()),
        }
    }

    #[test]
    fn the_selection_is_checked() {
        assert_eq!(selection(&["all".into()]).unwrap(), Selection::All);
        assert!(selection(&["all".into(), "a1".into()]).is_err());
        assert!(selection(&["a1".into(), " ".into()]).is_err());
        assert_eq!(
            selection(&["a1".into(), "2".into()]).unwrap(),
            Selection::Named(vec!["a1".into(), "2".into()])
        );
    }

    #[test]
    fn directory_names_are_safe_and_unique() {
        let d = directory_names(&[
            (0, "a 1".into()),
            (1, "a_1".into()),
            (2, "..".into()),
            (3, "a4".into()),
        ]);
        assert_eq!(d, vec!["a_1", "a_1-2", "channel-2", "a4"]);
    }

    #[test]
    fn the_combined_verdict_follows_the_documented_order() {
        use Verdict::*;
        let v = |o: &[ChannelOutcome]| combined_verdict(o, None).0;
        assert_eq!(v(&[outcome("a", Healthy), outcome("b", Healthy)]), Healthy);
        assert_eq!(v(&[outcome("a", Healthy), outcome("b", Damaged)]), Damaged);
        assert_eq!(
            v(&[outcome("a", Unavailable), outcome("b", Damaged)]),
            Damaged
        );
        assert_eq!(
            v(&[outcome("a", Unavailable), outcome("b", Healthy)]),
            Unavailable
        );
        assert_eq!(
            v(&[outcome("a", Damaged), outcome("b", Uncalibrated)]),
            Uncalibrated
        );
        assert!(
            combined_verdict(&[outcome("a", Healthy), outcome("b", Uncalibrated)], None)
                .1
                .starts_with("channel b: ")
        );
    }

    #[test]
    fn another_channel_set_is_refused_naming_the_field() {
        let cal = |name: &str| ChannelCalibration {
            channel: name.into(),
            calibration: Calibration::from_healthy(Method::Mrdmd, &[1.0; 19], 0.05, "t").unwrap(),
        };
        let cc = CalibrationFile::Channels(ChannelCalibrations::from_channels(
            Method::Mrdmd,
            0.1,
            "t",
            vec![cal("a1"), cal("a2")],
        ));
        // the same set, in another order and case: bound to each channel's own
        let b = bind(Some(&cc), "c.json", &["A2", "a1"]);
        assert!(b.iter().all(|(e, r)| e.is_some() && r.is_none()));
        for names in [&["a1"][..], &["a1", "a3"], &["a1", "a2", "a3"]] {
            let b = bind(Some(&cc), "c.json", names);
            let (reason, m) = b[0].1.clone().unwrap();
            assert_eq!(m[0].field, "channels");
            assert!(
                reason.contains("channels is a1, a2 in the calibration"),
                "{reason}"
            );
        }
        let single = CalibrationFile::Single(cal("a1").calibration);
        let (reason, m) = bind(Some(&single), "c.json", &["a1", "a2"])[0]
            .1
            .clone()
            .unwrap();
        assert_eq!(m[0].field, "channels");
        assert!(reason.contains("calibrates one channel"), "{reason}");
        assert!(bind(None, "", &["a1"])[0].1.is_some());
    }
}
