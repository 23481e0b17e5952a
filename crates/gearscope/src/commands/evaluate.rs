//! `gearscope evaluate`: the four methods compared on the simulator's
//! 18-scenario grid with many turbulence seeds (issue 7; protocol in
//! [`crate::evaluate`]).
//!
//! Writes `DIR/evaluation.json` (configuration, thresholds per condition,
//! per-scenario and per-wind metrics, timings), `DIR/table.md` (headline and
//! per-scenario tables), `DIR/indices.csv` (one row per recording and
//! method), `DIR/roc-w{5,13}.{png,svg}` and `DIR/calibration-{method}.json`
//! (pooled healthy calibration, usable with `gearscope detect --calibration`).
//!
//! Every outcome is appended to `DIR/outcomes.partial.jsonl` as soon as it
//! is computed (with the configuration it was computed under); a run killed
//! halfway and started again with the same command and `--out` resumes from
//! it, so a long evaluation (the paper's full rate) can be split over many
//! invocations and its checkpoint committed between them. The checkpoint is
//! removed once `outcomes.json` is written.

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;

use crate::detection::{roc, Method};
use crate::engines;
use crate::evaluate::{self, EvalConfig, Evaluation, Outcome, Role};
use crate::io;
use crate::pipeline::DetectOptions;
use crate::plot::{Figure, Panel, Rgb};
use mrdmd::Rank;

/// Arguments of `gearscope evaluate`.
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// Healthy test seeds and cracked seeds per scenario.
    #[arg(long, default_value_t = 20)]
    pub seeds: usize,
    /// Healthy calibration seeds per operating condition (≥ ⌈1/α⌉ − 1).
    #[arg(long, default_value_t = 19)]
    pub calibration_seeds: usize,
    /// Target false-alarm rate α of the calibrated thresholds.
    #[arg(long, default_value_t = 0.05)]
    pub far: f64,
    /// Analyse every N-th simulator sample (1 = the paper's 40201 samples,
    /// about 300 s of mrDMD per recording; the default 4 gives 10051 samples
    /// over the same 3 revolutions, about 5 s; 8 gives 5026, about 1 s, but
    /// loses most of the crack's signature).
    #[arg(long, default_value_t = 4)]
    pub decimate: usize,
    /// Excitation settings, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = vec![1u32, 2, 3])]
    pub excitations: Vec<u32>,
    /// Mean wind speeds in m/s, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = vec![5.0f64, 13.0])]
    pub winds: Vec<f64>,
    /// Crack severities, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.10f64, 0.13, 0.16])]
    pub severities: Vec<f64>,
    /// Methods, comma-separated (mrdmd, fft, tsa, emd).
    #[arg(long, value_delimiter = ',', default_values_t = vec!["mrdmd".to_string(), "fft".into(), "tsa".into(), "emd".into()])]
    pub methods: Vec<String>,
    /// Deepest mrDMD level (lowered to PyDMD's cap for the snapshot count).
    #[arg(long, default_value_t = 11)]
    pub max_level: usize,
    /// SVD rank rule of the mrDMD (as `detect --svd-rank`).
    #[arg(long, default_value = "0", allow_hyphen_values = true)]
    pub svd_rank: String,
    /// mrDMD engine.
    #[arg(long, default_value = engines::DEFAULT)]
    pub engine: String,
    /// Reuse the indicators of an earlier run's DIR/outcomes.json (same
    /// detector settings): only the missing recordings and methods are computed.
    #[arg(long)]
    pub reuse: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Memory budget for the mrDMD fits running at once (e.g. 2G, 512M;
    /// default: GEARSCOPE_MEMORY_BUDGET, else the available memory), shared
    /// by the worker threads; the evaluation is refused before any work
    /// when one recording's estimated peak exceeds its share.
    #[arg(long)]
    pub memory_budget: Option<String>,
    /// Compute the healthy calibration recordings only and write
    /// `OUT/calibration-<method>.json` from them (pooled over the conditions,
    /// as a full run writes it): how a built-in calibration is made. No test
    /// recordings, no metrics; the checkpoint is kept, so the full evaluation
    /// into the same directory continues from it.
    #[arg(long)]
    pub calibration_only: bool,
    /// Compute only the K-th of N interleaved parts of the recordings
    /// (`K/N`, K from 1: recordings K, K + N, K + 2N, … of the protocol's
    /// order) into the checkpoint, and stop there: several processes or
    /// machines split a long evaluation, each into its own directory; their
    /// `outcomes.partial.jsonl` files of the same configuration concatenated
    /// into one directory are what a run without `--shard` resumes from (a
    /// recording in two of them counts once).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

/// `K/N` of `--shard`, 1 ≤ K ≤ N.
fn parse_shard(s: &str) -> anyhow::Result<(usize, usize)> {
    let parsed = s.split_once('/').and_then(|(k, n)| {
        Some((
            k.trim().parse::<usize>().ok()?,
            n.trim().parse::<usize>().ok()?,
        ))
    });
    match parsed {
        Some((k, n)) if n >= 1 && (1..=n).contains(&k) => Ok((k, n)),
        _ => bail!("--shard takes K/N with 1 <= K <= N (for example 1/2), got {s:?}"),
    }
}

fn parse_method(s: &str) -> anyhow::Result<Method> {
    Method::ALL
        .into_iter()
        .find(|m| m.name() == s.trim().to_lowercase())
        .with_context(|| format!("unknown method {s:?}; known methods: mrdmd, fft, tsa, emd"))
}

/// Runs `gearscope evaluate`.
pub fn run(args: EvaluateArgs) -> anyhow::Result<()> {
    let rank = Rank::parse(&args.svd_rank)?;
    let mut methods = Vec::new();
    for m in &args.methods {
        let m = parse_method(m)?;
        if !methods.contains(&m) {
            methods.push(m);
        }
    }
    if methods.is_empty() {
        bail!("--methods names no method");
    }
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if args.seeds == 0 && !args.calibration_only {
        bail!("--seeds must be at least 1");
    }
    if args.decimate == 0 || args.decimate > 16 {
        bail!("--decimate must be between 1 and 16, got {}", args.decimate);
    }
    if !(args.far > 0.0 && args.far < 1.0) {
        bail!("--far must be in (0, 1), got {}", args.far);
    }
    let needed = crate::detection::calibrate::minimum_healthy(args.far);
    if args.calibration_seeds < needed {
        bail!(
            "a false-alarm rate of {} needs at least {needed} calibration seeds per condition, got {}",
            args.far,
            args.calibration_seeds
        );
    }
    for &e in &args.excitations {
        gearsim::model::Excitation::from_number(e)?;
    }
    for &w in &args.winds {
        if !(3.0..=25.0).contains(&w) {
            bail!("wind speeds must be within the turbine's 3 to 25 m/s, got {w}");
        }
    }
    for &s in &args.severities {
        gearsim::Crack::new(s)?;
    }
    let engine = engines::by_name(&args.engine).with_context(|| {
        format!(
            "unknown engine {:?}; known engines: {}",
            args.engine,
            engines::NAMES.join(", ")
        )
    })?;
    let cfg = EvalConfig {
        // the calibration recordings come first and do not depend on it
        seeds: if args.calibration_only { 0 } else { args.seeds },
        calibration_seeds: args.calibration_seeds,
        decimate: args.decimate,
        false_alarm_rate: args.far,
        excitations: args.excitations.clone(),
        winds: args.winds.clone(),
        severities: args.severities.clone(),
        methods,
        detect: DetectOptions {
            max_level: args.max_level,
            rank,
            ..DetectOptions::default()
        },
        engine: engine.name().to_string(),
        ..EvalConfig::default()
    };
    let mut reuse: Vec<Outcome> = match &args.reuse {
        None => Vec::new(),
        Some(dir) => {
            let path = dir.join("outcomes.json");
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            serde_json::from_str(&text).map_err(|e| {
                anyhow::anyhow!(
                    "{} is not an outcomes file of gearscope evaluate ({e})",
                    path.display()
                )
            })?
        }
    };
    // the memory estimate of one recording before any work: the worker
    // threads fit one recording each at once, so they share the budget
    if cfg.methods.contains(&Method::Mrdmd) {
        let c = cfg.mrdmd_configuration();
        let jobs = args
            .threads
            .unwrap_or_else(rayon::current_num_threads)
            .max(1);
        let share = match crate::memory::budget(args.memory_budget.as_deref())? {
            Some(b) if jobs > 1 => Some(format!("{}", (b / jobs as f64).floor())),
            _ => args.memory_budget.clone(),
        };
        crate::memory::check_detect(c.samples, &cfg.detect, &cfg.engine, share.as_deref())
            .map_err(|e| {
                if jobs > 1 {
                    e.context(format!(
                        "with {jobs} worker threads the budget is shared by {jobs} recordings (fewer with --threads)"
                    ))
                } else {
                    e
                }
            })?;
    }
    io::ensure_out_dir(&args.out)?;
    let _lock = crate::out_lock::OutLock::acquire(&args.out)?;
    // the checkpoint: every outcome is appended as it is computed, and a
    // later run into the same directory resumes from it
    let checkpoint_path = args.out.join("outcomes.partial.jsonl");
    let fingerprint = cfg.fingerprint();
    if let Ok(text) = std::fs::read_to_string(&checkpoint_path) {
        let (kept, skipped) = evaluate::read_checkpoint(&text, &fingerprint);
        eprintln!(
            "resuming from {}: {} outcomes{}",
            checkpoint_path.display(),
            kept.len(),
            if skipped > 0 {
                format!(" ({skipped} lines of another configuration or unreadable, not reused)")
            } else {
                String::new()
            }
        );
        reuse.extend(kept);
    }
    let checkpoint = std::sync::Mutex::new(
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&checkpoint_path)
            .with_context(|| format!("cannot open the checkpoint {}", checkpoint_path.display()))?,
    );
    let keep = |o: &Outcome| {
        let line = evaluate::CheckpointLine {
            fingerprint: fingerprint.clone(),
            outcome: o.clone(),
        };
        io::append_json_line(&checkpoint, &line, &checkpoint_path);
    };

    let recordings: Vec<evaluate::Recording> = evaluate::recordings(&cfg)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| shard.is_none_or(|(k, n)| i % n == k - 1))
        .map(|(_, r)| r)
        .collect();
    let total = recordings.len();
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} recordings, eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    eprintln!(
        "evaluating {} methods on {total} simulated recordings ({} threads)",
        cfg.methods.len(),
        args.threads.unwrap_or_else(rayon::current_num_threads)
    );
    let done = AtomicUsize::new(0);
    let quiet_bar = bar.is_hidden();
    let tick = || {
        bar.inc(1);
        let k = done.fetch_add(1, Ordering::SeqCst) + 1;
        if quiet_bar && (k % 25 == 0 || k == total) {
            eprintln!("  {k}/{total} recordings");
        }
    };
    let t0 = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let outcomes = pool.install(|| {
        evaluate::run_recordings(&cfg, &recordings, engine.as_ref(), &reuse, &tick, &keep)
    })?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    if let Some((k, n)) = shard {
        eprintln!(
            "part {k}/{n}: its {total} recordings are in {} ({wall:.0} s); the run without --shard over the concatenated checkpoints writes the evaluation",
            checkpoint_path.display()
        );
        return Ok(());
    }
    if args.calibration_only {
        let cals = evaluate::pooled_calibrations(&cfg, &outcomes);
        if cals.len() < cfg.methods.len() {
            bail!(
                "the {} calibration recordings give no calibration at a false-alarm rate of {}",
                outcomes.len(),
                cfg.false_alarm_rate
            );
        }
        for (c, path) in cals.iter().zip(write_calibrations(&args.out, &cals)?) {
            eprintln!(
                "wrote {} (threshold {} from {} healthy recordings; {} recordings in {wall:.0} s)",
                path.display(),
                c.threshold,
                c.n_healthy,
                outcomes.len()
            );
        }
        return Ok(());
    }
    let ev = evaluate::summarise(&cfg, &outcomes, wall)?;

    write_outputs(&args, &ev, &outcomes)?;
    // outcomes.json now holds every outcome; the checkpoint has done its job
    drop(checkpoint);
    let _ = std::fs::remove_file(&checkpoint_path);
    print!("{}", evaluate::markdown_table(&ev));
    let _ = std::io::stdout().flush();
    eprintln!(
        "wrote {} ({total} recordings in {wall:.0} s, median {:.2} s per recording)",
        args.out.display(),
        ev.median_recording_seconds
    );
    Ok(())
}

/// Writes each pooled calibration to `OUT/calibration-METHOD.json`; the paths.
fn write_calibrations(
    out: &std::path::Path,
    cals: &[crate::detection::calibrate::Calibration],
) -> anyhow::Result<Vec<PathBuf>> {
    let mut paths = Vec::new();
    for c in cals {
        let path = out.join(format!("calibration-{}.json", c.method.name()));
        io::write_json(&path, c)?;
        paths.push(path);
    }
    Ok(paths)
}

fn write_outputs(args: &EvaluateArgs, ev: &Evaluation, outcomes: &[Outcome]) -> anyhow::Result<()> {
    let out = &args.out;
    // evaluation.json is written last: removing the previous one first means
    // an evaluation.json always describes the files beside it
    io::remove_previous(&out.join("evaluation.json"))?;
    // indices.csv
    let mut csv = String::from(
        "excitation,wind,severity,seed,role,method,damage_index,location_deg,events,seconds,cpu_seconds,peak_rss_bytes\n",
    );
    for o in outcomes {
        let r = &o.recording;
        for i in &o.indicators {
            csv.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{:.3},{},{}\n",
                r.excitation,
                r.wind,
                r.severity.map(|s| s.to_string()).unwrap_or_default(),
                r.seed,
                match r.role {
                    Role::Calibration => "calibration",
                    Role::Healthy => "healthy",
                    Role::Cracked => "cracked",
                },
                i.method.name(),
                i.damage_index,
                i.location_deg.map(|a| a.to_string()).unwrap_or_default(),
                i.events.len(),
                o.seconds,
                o.cpu_seconds.map(|c| format!("{c:.2}")).unwrap_or_default(),
                o.peak_rss_bytes.map(|b| b.to_string()).unwrap_or_default()
            ));
        }
    }
    io::write_atomic(out.join("indices.csv"), csv.as_bytes())?;
    io::write_json(out.join("outcomes.json"), outcomes)?;

    // tables
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let md = format!(
        "# gearscope evaluate\n\nCommand: `{command}`\n\n{} recordings, {:.0} s wall, median {:.2} s per recording.\n\n## Per wind speed (pooled over excitations and severities)\n\n{}\n## Per scenario\n\n{}\n## Cost per recording\n\nSimulation included. CPU time and peak memory are recorded only when one recording runs at a time (`--threads 1`).\n\n{}",
        outcomes.len(),
        ev.wall_seconds,
        ev.median_recording_seconds,
        evaluate::markdown_table(ev),
        evaluate::markdown_scenarios(ev),
        evaluate::markdown_cost(outcomes)
    );
    io::write_atomic(out.join("table.md"), md.as_bytes())?;

    write_calibrations(out, &ev.pooled_calibration)?;

    // ROC figures per wind speed, pooled over the wind's scenarios
    for &w in &ev.config.winds {
        let mut panel = Panel::new(format!(
            "ROC at {w} m/s (healthy test vs cracked, all excitations and severities)"
        ))
        .x_label("false-positive rate")
        .y_label("true-positive rate")
        .x_range(0.0, 1.0)
        .y_range(0.0, 1.0);
        for (mi, &m) in ev.config.methods.iter().enumerate() {
            let pick = |role: Role| -> Vec<f64> {
                outcomes
                    .iter()
                    .filter(|o| o.recording.wind == w && o.recording.role == role)
                    .filter_map(|o| o.indicators.iter().find(|i| i.method == m))
                    .map(|i| i.damage_index)
                    .collect()
            };
            let (h, c) = (pick(Role::Healthy), pick(Role::Cracked));
            if h.is_empty() || c.is_empty() {
                continue;
            }
            let curve = roc::roc_curve(&h, &c)?;
            let auc = roc::auc(&h, &c)?;
            panel = panel.line_color(
                curve.iter().map(|p| p.fpr).collect(),
                curve.iter().map(|p| p.tpr).collect(),
                format!("{} (pooled AUC {auc:.3})", m.name()),
                Rgb::palette(mi),
            );
        }
        panel = panel.line_color(vec![0.0, 1.0], vec![0.0, 1.0], "chance", Rgb(160, 160, 160));
        Figure::new()
            .size(760, 640)
            .panel(panel)
            .save(out, &format!("roc-w{}", w as u32))?;
    }

    let json = json!({
        "gearscope_version": env!("CARGO_PKG_VERSION"),
        "command": std::env::args().collect::<Vec<_>>(),
        "machine": { "threads": rayon::current_num_threads() },
        "evaluation": ev,
    });
    io::write_json(out.join("evaluation.json"), &json)?;
    Ok(())
}
