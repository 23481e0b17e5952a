//! `gearscope batch INPUTS... --out DIR` (issue 24, the one-machine half):
//! `detect` on many recordings, several at once within a memory budget,
//! into one results table ([`crate::batch`]).
//!
//! - **Inputs** are files, directories (searched recursively for the
//!   extensions `calibrate` takes) and glob patterns (expanded here, so a
//!   quoted `'data/**/*.csv'` works); anything under `--out` is left out.
//!   `--channels a1,a2` (or `all`) makes every channel of a recording a
//!   row of its own.
//! - **Each recording** is one [`detect::prepare`] + [`detect::run_prepared`]
//!   (the code `gearscope detect` runs) into `DIR/<stem>[-<channel>]/`,
//!   with `-2`, `-3`, … added when names collide (in the sorted order of
//!   the paths, so the same inputs give the same directories).
//! - **Parallel within a memory budget**: `--jobs` worker threads (default:
//!   the cores) take recordings in order; a recording starts only when its
//!   estimated peak memory ([`crate::memory`]) fits into what the running
//!   ones leave of the budget (`--memory-budget`, else
//!   `GEARSCOPE_MEMORY_BUDGET`, else the available memory at the start),
//!   first come first served; one whose estimate exceeds the whole budget
//!   is a failed row with the memory check's sentence.
//! - **Failure isolation**: a recording that cannot be read or analysed (or
//!   that panics) is a row with its one sentence in `error`; the others go
//!   on. The exit status is 0 when every row is fine and
//!   [`ROWS_FAILED`] when some failed (1 stays for a batch that could not
//!   run at all, 2 is clap's for bad usage).
//! - **Resumption**: each finished recording is appended to
//!   `DIR/.batch.partial.jsonl` under its key (BLAKE3 of the file's bytes,
//!   the channel, BLAKE3 of the options that change results, the gearscope
//!   version). A later run with the same inputs and options reuses a row
//!   whose key matches and whose `DIR/<dir>/summary.json` still exists;
//!   failed rows are always retried. The tables are written atomically at
//!   the end, the directory is locked for the run ([`crate::out_lock`]).
//! - **Shared with Dask**: the steps are the public [`Job`] (check, plan,
//!   resume, analyse one unit, write the tables), which the Python
//!   package's `gearscope.fleet` (crates/gearscope-py/src/batch_py.rs)
//!   runs on Dask workers, so both produce the same rows and checkpoint.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::batch::{self, CheckpointLine, Key, Row};
use crate::commands::detect::{self, DetectRunArgs};
use crate::io::{self, ColumnSel};
use crate::progress::Progress;

/// The exit status of a batch in which some recordings failed (the table
/// is written and holds their sentences).
pub const ROWS_FAILED: u8 = 3;

/// The checkpoint's file name inside `--out`.
pub const CHECKPOINT: &str = ".batch.partial.jsonl";

/// Arguments of `gearscope batch`.
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Recordings: files, directories (searched recursively for .csv, .npy,
    /// .wav, .txt, .dat, .gz) and glob patterns (quoted, e.g. 'data/**/*.csv').
    #[arg(required = true)]
    pub inputs: Vec<String>,
    /// Channels to analyse, each a row of its own: comma-separated column
    /// names or 0-based indices, or `all` (every column but t, time and
    /// angle_deg). Default: detect's column rule (acc, or the only column).
    #[arg(long, value_delimiter = ',', conflicts_with = "column")]
    pub channels: Vec<String>,
    /// The options of `detect` (each recording is run as `detect` runs it).
    #[command(flatten)]
    pub run: DetectRunArgs,
    /// Recordings analysed at once (default: the number of cores); fewer
    /// run when the memory budget does not hold more.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output directory: results.parquet, results.csv, batch.json and one
    /// directory of detect outputs per recording and channel.
    #[arg(long)]
    pub out: PathBuf,
}

/// One recording and channel to analyse (serialisable: `gearscope.fleet`
/// sends it to a Dask worker).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Unit {
    /// The recording, as found from the inputs.
    pub path: PathBuf,
    /// BLAKE3 of its bytes (empty when it cannot be read).
    pub hash: String,
    /// The column as resolved when planning (its index), or the error of
    /// the file or the channel.
    pub column: Result<usize, String>,
    /// The channel's name (empty for a file that could not be read).
    pub channel: String,
    /// Its output directory, relative to `--out`.
    pub dir: String,
}

/// `gearscope batch`'s arguments parsed from a command line of their own
/// (`argv[0]` is the program's name), as `gearscope.fleet` passes them.
#[derive(Debug, clap::Parser)]
#[command(name = "gearscope batch", no_binary_name = false)]
struct Standalone {
    #[command(flatten)]
    args: BatchArgs,
}

/// Parses `gearscope batch`'s arguments (`argv[0]` is a program name) with
/// the command line's own rules; an error is clap's first sentence.
pub fn parse_args<I, T>(argv: I) -> anyhow::Result<BatchArgs>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    use clap::Parser as _;
    match Standalone::try_parse_from(argv) {
        Ok(s) => Ok(s.args),
        Err(e) => {
            let text = e.to_string();
            let first = text
                .lines()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("the batch options are invalid");
            bail!("{}", first.trim_start_matches("error: ").trim())
        }
    }
}

/// Expands files, directories (recursively) and glob patterns into a
/// sorted, deduplicated list of files, leaving out everything under `exclude`.
pub fn expand_inputs(inputs: &[String], exclude: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let exclude = exclude.canonicalize().ok();
    let excluded = |p: &Path| {
        exclude
            .as_ref()
            .is_some_and(|x| p.canonicalize().is_ok_and(|c| c.starts_with(x)))
    };
    let is_recording = |p: &Path| {
        p.extension().and_then(|e| e.to_str()).is_some_and(|e| {
            super::calibrate::RECORDING_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str())
        })
    };
    let walk = |dir: &Path, out: &mut Vec<PathBuf>| -> anyhow::Result<usize> {
        let before = out.len();
        for entry in walkdir::WalkDir::new(dir)
            .sort_by_file_name()
            .into_iter()
            .filter_entry(|e| !excluded(e.path()))
        {
            let entry =
                entry.with_context(|| format!("cannot list the directory {}", dir.display()))?;
            let name = entry.file_name().to_string_lossy();
            if entry.file_type().is_file() && !name.starts_with('.') && is_recording(entry.path()) {
                out.push(entry.into_path());
            }
        }
        Ok(out.len() - before)
    };
    let mut out = Vec::new();
    for input in inputs {
        let path = Path::new(input);
        if path.is_dir() {
            if walk(path, &mut out)? == 0 {
                bail!(
                    "the directory {input} holds no recordings (files ending in .{})",
                    super::calibrate::RECORDING_EXTENSIONS.join(", .")
                );
            }
        } else if path.exists() {
            out.push(path.to_path_buf());
        } else if input.contains(['*', '?', '[']) {
            let before = out.len();
            for p in glob::glob(input)
                .with_context(|| format!("{input} is not a valid glob pattern"))?
                .filter_map(|p| p.ok())
            {
                if p.is_dir() {
                    walk(&p, &mut out)?;
                } else if p.is_file() && !excluded(&p) {
                    out.push(p);
                }
            }
            if out.len() == before {
                bail!("no recording matches {input}");
            }
        } else {
            bail!("{input} does not exist");
        }
    }
    out.sort();
    let mut seen = HashSet::new();
    out.retain(|p| seen.insert(p.clone()));
    Ok(out)
}

/// The directory name of a recording: its file name without `.gz` and its
/// extension, with characters other than letters, digits, `.`, `-` and `_`
/// replaced by `_`.
fn stem(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match name.len().checked_sub(3) {
        Some(k) if name[k..].eq_ignore_ascii_case(".gz") => name[..k].to_string(),
        _ => name,
    };
    let name = match name.rfind('.') {
        Some(k) if k > 0 => name[..k].to_string(),
        _ => name,
    };
    let clean = safe_name(name.trim_start_matches('.'));
    if clean.is_empty() {
        "recording".into()
    } else {
        clean
    }
}

fn safe_name(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// BLAKE3 of a file's bytes, hex.
fn hash_file(path: &Path) -> Result<String, String> {
    let mut hasher = blake3::Hasher::new();
    hasher
        .update_reader(
            std::fs::File::open(path)
                .map_err(|e| format!("could not read {}: {e}", path.display()))?,
        )
        .map_err(|e| format!("could not read {}: {e}", path.display()))?;
    Ok(hasher.finalize().to_hex().to_string())
}

/// The options that change a recording's result, as JSON: detect's
/// options less `--column` (the channel is its own column) and
/// `--memory-budget`, and the calibration file's BLAKE3.
fn options_json(args: &BatchArgs) -> anyhow::Result<String> {
    let mut protocol = args.run.protocol.clone();
    protocol.memory_budget = None;
    protocol.column = None;
    let calibration = match &args.run.calibration {
        Some(p) => Some(json!({
            "path": p.display().to_string(),
            "blake3": hash_file(p).map_err(anyhow::Error::msg)?,
        })),
        None => None,
    };
    Ok(json!({
        "protocol": protocol,
        "calibration": calibration,
        "no_figures": args.run.no_figures,
    })
    .to_string())
}

/// The recordings and channels of the inputs, each with its directory.
fn plan(args: &BatchArgs, paths: &[PathBuf]) -> anyhow::Result<Vec<Unit>> {
    let preset = args.run.protocol.preset()?;
    let default_sel = args.run.protocol.column_sel(preset.as_ref());
    let all = args.channels.len() == 1 && args.channels[0].eq_ignore_ascii_case("all");
    let mut units = Vec::new();
    for path in paths {
        let hash = hash_file(path);
        let table = match &hash {
            Ok(_) => args
                .run
                .protocol
                .read_table(path, preset.as_ref())
                .map_err(|e| format!("{e:#}")),
            Err(e) => Err(e.clone()),
        };
        let hash = hash.unwrap_or_default();
        let mut push = |column: Result<usize, String>, channel: String| {
            units.push(Unit {
                path: path.clone(),
                hash: hash.clone(),
                column,
                channel,
                dir: String::new(),
            })
        };
        match table {
            Err(e) if all || args.channels.is_empty() => push(Err(e), String::new()),
            Err(e) => {
                for c in &args.channels {
                    push(Err(e.clone()), c.clone());
                }
            }
            Ok(table) => {
                if all {
                    let mut any = false;
                    for (i, name) in table.names.iter().enumerate() {
                        if !(table.has_header && io::is_aux_name(name)) {
                            push(Ok(i), name.clone());
                            any = true;
                        }
                    }
                    if !any {
                        push(
                            Err(format!(
                                "{} has no channel besides t, time and angle_deg",
                                path.display()
                            )),
                            String::new(),
                        );
                    }
                } else if args.channels.is_empty() {
                    match table.resolve(default_sel.as_ref()) {
                        Ok(i) => push(Ok(i), table.names[i].clone()),
                        Err(e) => push(Err(e.to_string()), String::new()),
                    }
                } else {
                    for c in &args.channels {
                        let sel: ColumnSel = c.parse().unwrap_or_else(|e| match e {});
                        match table.resolve(Some(&sel)) {
                            Ok(i) => push(Ok(i), table.names[i].clone()),
                            Err(e) => push(Err(e.to_string()), c.clone()),
                        }
                    }
                }
            }
        }
    }
    // directory names: unique, in the sorted order of the paths
    let mut used = HashSet::new();
    for u in &mut units {
        let base = if args.channels.is_empty() || u.channel.is_empty() {
            stem(&u.path)
        } else {
            format!("{}-{}", stem(&u.path), safe_name(&u.channel))
        };
        let mut name = base.clone();
        let mut k = 2;
        while !used.insert(name.clone()) {
            name = format!("{base}-{k}");
            k += 1;
        }
        u.dir = name;
    }
    Ok(units)
}

/// The memory budget shared by the running recordings: a recording takes
/// its estimate when it fits into what is left, in the order the recordings
/// asked (a ticket each), so a large one is not overtaken for ever.
pub struct Budget {
    limit: Option<f64>,
    state: Mutex<BudgetState>,
    freed: Condvar,
}

struct BudgetState {
    used: f64,
    next_ticket: u64,
    serving: u64,
}

pub struct Slot<'a> {
    budget: &'a Budget,
    bytes: f64,
}

impl Budget {
    /// A budget of `limit` bytes (`None`: unlimited).
    pub fn new(limit: Option<f64>) -> Budget {
        Budget {
            limit,
            state: Mutex::new(BudgetState {
                used: 0.0,
                next_ticket: 0,
                serving: 0,
            }),
            freed: Condvar::new(),
        }
    }

    /// Waits until `bytes` fit (or nothing else runs) and takes them.
    pub fn acquire(&self, bytes: f64) -> Slot<'_> {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let ticket = s.next_ticket;
        s.next_ticket += 1;
        loop {
            let fits = match self.limit {
                None => true,
                Some(l) => s.used == 0.0 || s.used + bytes <= l,
            };
            if s.serving == ticket && fits {
                break;
            }
            s = self.freed.wait(s).unwrap_or_else(|e| e.into_inner());
        }
        s.used += bytes;
        s.serving += 1;
        self.freed.notify_all();
        Slot {
            budget: self,
            bytes,
        }
    }
}

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        let mut s = self.budget.state.lock().unwrap_or_else(|e| e.into_inner());
        s.used -= self.bytes;
        if s.used < 0.5 {
            s.used = 0.0;
        }
        self.budget.freed.notify_all();
    }
}

/// The text of a panic's payload.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into())
}

/// A checked batch: its arguments, the options that key its rows and,
/// after [`Job::plan`], its units. The CLI ([`run`]) and `gearscope.fleet`
/// (the Python package's Dask runner) share it, so that both compute the
/// same rows, keys and tables.
pub struct Job {
    /// The arguments.
    pub args: BatchArgs,
    /// `--jobs`, or the number of cores.
    pub jobs: usize,
    explicit: Option<crate::detection::calibrate::Calibration>,
    /// The memory budget (bytes) of this process's recordings.
    pub limit: Option<f64>,
    /// The options that change results, as JSON ([`Key::options`] hashes it).
    pub options: String,
    /// The recordings and channels, in the order of the table.
    pub units: Vec<Unit>,
}

/// What [`Job::write_tables`] records in `batch.json` besides the job.
pub struct Finished {
    /// The command line (or call) that ran the batch.
    pub command: Vec<String>,
    /// Rows taken from the checkpoint.
    pub reused: usize,
    /// Rows computed in this run.
    pub computed: usize,
    /// Recordings analysed at once.
    pub jobs: usize,
    /// Wall seconds of the run.
    pub wall_seconds: f64,
    /// The timed stages.
    pub stages: serde_json::Value,
    /// More keys of `batch.json` (e.g. the Dask scheduler), merged in.
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Job {
    /// Checks the arguments, reads the calibration, resolves the memory
    /// budget and creates `--out`; reads no recording and takes no lock.
    pub fn new(args: BatchArgs) -> anyhow::Result<Job> {
        args.run.protocol.validate()?;
        let jobs = match args.jobs {
            Some(0) => bail!("--jobs must be at least 1"),
            Some(j) => j,
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        };
        if args.channels.iter().any(|c| c.trim().is_empty()) {
            bail!(
                "--channels has an empty name; give names or indices separated by commas, or all"
            );
        }
        if args.channels.len() > 1 && args.channels.iter().any(|c| c.eq_ignore_ascii_case("all")) {
            bail!("--channels all cannot be combined with channel names");
        }
        let explicit = detect::explicit_calibration(&args.run)?;
        let limit = crate::memory::budget(args.run.protocol.memory_budget.as_deref())?;
        io::ensure_out_dir(&args.out)?;
        let options = options_json(&args)?;
        Ok(Job {
            args,
            jobs,
            explicit,
            limit,
            options,
            units: Vec::new(),
        })
    }

    /// Expands the inputs (leaving out `--out`) and plans their units.
    pub fn plan(&mut self) -> anyhow::Result<()> {
        let paths = self.expand()?;
        self.plan_paths(&paths)
    }

    /// The recordings of the inputs (leaving out `--out`), sorted.
    pub fn expand(&self) -> anyhow::Result<Vec<PathBuf>> {
        let paths = expand_inputs(&self.args.inputs, &self.args.out)?;
        if paths.is_empty() {
            bail!("the inputs name no recording");
        }
        Ok(paths)
    }

    /// Plans the units of `paths` (reads each file once).
    pub fn plan_paths(&mut self, paths: &[PathBuf]) -> anyhow::Result<()> {
        self.units = plan(&self.args, paths)?;
        Ok(())
    }

    /// The checkpoint key of a unit's row.
    pub fn key_of(&self, u: &Unit) -> Key {
        Key {
            content_hash: u.hash.clone(),
            channel: u.channel.clone(),
            options: blake3::hash(self.options.as_bytes()).to_hex().to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }

    /// `DIR/.batch.partial.jsonl`.
    pub fn checkpoint_path(&self) -> PathBuf {
        self.args.out.join(CHECKPOINT)
    }

    /// Per unit, the row an earlier run finished (same key, analysed, the
    /// same directory, whose `summary.json` still exists), and how many
    /// checkpoint lines were unreadable.
    pub fn resume(&self) -> (Vec<Option<Row>>, usize) {
        let (done_before, torn) = match std::fs::read_to_string(self.checkpoint_path()) {
            Ok(text) => batch::read_checkpoint(&text),
            Err(_) => (HashMap::new(), 0),
        };
        let rows = self
            .units
            .iter()
            .map(|u| {
                done_before
                    .get(&self.key_of(u))
                    .filter(|r| {
                        u.column.is_ok()
                            && r.is_ok()
                            && r.output_dir == u.dir
                            && self.args.out.join(&u.dir).join("summary.json").is_file()
                    })
                    .cloned()
            })
            .collect();
        (rows, torn)
    }

    /// The row of a unit before it ran: no results, no error.
    pub fn empty_row(&self, unit: &Unit) -> Row {
        Row::new(
            unit.path.display().to_string(),
            unit.channel.clone(),
            unit.hash.clone(),
            self.options.clone(),
            unit.dir.clone(),
            String::new(),
        )
    }

    /// Analyses one unit into `out/<dir>`; every failure is the row's
    /// sentence.
    pub fn analyse(&self, unit: &Unit, budget: &Budget) -> Row {
        let t0 = Instant::now();
        let args = &self.args;
        let mut row = self.empty_row(unit);
        let work = || -> anyhow::Result<(detect::Report, Option<f64>)> {
            let column = unit.column.clone().map_err(anyhow::Error::msg)?;
            let preset = args.run.protocol.preset()?;
            let signal = args
                .run
                .protocol
                .read_table(&unit.path, preset.as_ref())?
                .into_signal(Some(&ColumnSel::Index(column)))?;
            let prepared = detect::prepare(signal, &args.run, self.explicit.clone())?;
            let estimate = prepared.memory_estimate()?;
            if let (Some(e), Some(limit)) = (estimate, budget.limit) {
                if e > limit {
                    prepared.check_memory(args.run.protocol.memory_budget.as_deref())?;
                    bail!(
                        "the mrDMD is estimated to need {}, more than the batch's memory budget of {}, so it was not run",
                        crate::memory::human(e),
                        crate::memory::human(limit)
                    );
                }
            }
            let _slot = budget.acquire(estimate.unwrap_or(0.0));
            let dir = args.out.join(&unit.dir);
            let report = detect::run_prepared(prepared, &args.run, &dir, Progress::hidden())?;
            Ok((report, estimate))
        };
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)) {
            Ok(Ok((report, estimate))) => {
                row.fill_from_summary(&report.summary);
                row.memory_estimate_bytes = estimate.map(|e| e.ceil() as u64);
            }
            Ok(Err(e)) => row.error = super::message(&e),
            Err(p) => {
                row.error = format!(
                    "gearscope failed on this recording ({}); please report it",
                    io::shown_max(&panic_text(p.as_ref()), 200)
                )
            }
        }
        row.run_time_seconds = t0.elapsed().as_secs_f64();
        row.process_peak_rss_bytes = crate::memory::process_peak_rss();
        row
    }

    /// Writes `results.parquet`, `results.csv` and (last, after removing
    /// the previous one) `batch.json`, each atomically.
    pub fn write_tables(&self, rows: &[Row], info: Finished) -> anyhow::Result<()> {
        let out = &self.args.out;
        let n_failed = rows.iter().filter(|r| !r.is_ok()).count();
        // batch.json is written last: removed first, it describes the tables beside it
        io::remove_previous(&out.join("batch.json"))?;
        batch::write_parquet(&out.join("results.parquet"), rows)?;
        batch::write_csv(&out.join("results.csv"), rows)?;
        let mut meta = json!({
            "gearscope_version": env!("CARGO_PKG_VERSION"),
            "command": info.command,
            "inputs": self.args.inputs,
            "options": serde_json::from_str::<serde_json::Value>(&self.options).unwrap_or_default(),
            "recordings": rows.len(),
            "reused": info.reused,
            "computed": info.computed,
            "failed": n_failed,
            "jobs": info.jobs,
            "memory_budget_bytes": self.limit,
            "process_peak_rss_bytes": crate::memory::process_peak_rss(),
            "wall_seconds": info.wall_seconds,
            "stages": info.stages,
            "outputs": ["results.parquet", "results.csv", "batch.json"],
        });
        if let Some(m) = meta.as_object_mut() {
            m.extend(info.extra);
        }
        io::write_json(out.join("batch.json"), &meta)?;
        Ok(())
    }
}

/// Runs `gearscope batch`; the exit status is 0, or [`ROWS_FAILED`] when
/// some recordings failed.
pub fn run(args: BatchArgs) -> anyhow::Result<ExitCode> {
    let t0 = Instant::now();
    let mut job = Job::new(args)?;
    let _lock = crate::out_lock::OutLock::acquire(&job.args.out)?;
    let paths = job.expand()?;
    let mut progress = Progress::new();
    progress.stage(format!("reading {} recordings", paths.len()));
    job.plan_paths(&paths)?;
    let (jobs, limit) = (job.jobs, job.limit);
    let job = &job;
    let units = &job.units;

    // what an earlier run into this directory finished
    let checkpoint_path = job.checkpoint_path();
    let (mut rows, torn) = job.resume();
    let reused = rows.iter().filter(|r| r.is_some()).count();
    let todo: Vec<usize> = (0..units.len()).filter(|&i| rows[i].is_none()).collect();
    if reused > 0 || torn > 0 {
        eprintln!(
            "resuming from {}: {reused} of {} recordings already done{}",
            checkpoint_path.display(),
            units.len(),
            if torn > 0 {
                format!(" ({torn} unreadable lines skipped)")
            } else {
                String::new()
            }
        );
    }
    eprintln!(
        "batch: {} recordings to analyse with {} jobs{}",
        todo.len(),
        jobs.min(todo.len().max(1)),
        limit.map_or(String::new(), |l| format!(
            " within a memory budget of {}",
            crate::memory::human(l)
        ))
    );

    let checkpoint = Mutex::new(
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&checkpoint_path)
            .with_context(|| format!("cannot open the checkpoint {}", checkpoint_path.display()))?,
    );
    let budget = Budget::new(limit);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let total = todo.len();
    progress.stage_with_len("batch", total as u64);
    progress.set_message(format!("done 0, failed 0, remaining {total}"));
    let results: Mutex<Vec<(usize, Row)>> = Mutex::new(Vec::with_capacity(total));
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(total) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(&i) = todo.get(k) else { break };
                let unit = &units[i];
                let row = job.analyse(unit, &budget);
                if row.is_ok() {
                    let line = CheckpointLine {
                        key: job.key_of(unit),
                        row: row.clone(),
                    };
                    io::append_json_line(&checkpoint, &line, &checkpoint_path);
                }
                let nd = done.fetch_add(1, Ordering::SeqCst) + 1;
                let nf = if row.is_ok() {
                    failed.load(Ordering::SeqCst)
                } else {
                    failed.fetch_add(1, Ordering::SeqCst) + 1
                };
                progress.inc(1);
                progress.set_message(format!(
                    "done {}, failed {nf}, remaining {}",
                    nd - nf,
                    total - nd
                ));
                progress.println(row_line(&row, nd, total));
                results
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push((i, row));
            });
        }
    });
    for (i, row) in results.into_inner().unwrap_or_else(|e| e.into_inner()) {
        rows[i] = Some(row);
    }
    let rows: Vec<Row> = rows.into_iter().flatten().collect();
    let timings = progress.finish();

    let n_failed = rows.iter().filter(|r| !r.is_ok()).count();
    let wall = t0.elapsed().as_secs_f64();
    job.write_tables(
        &rows,
        Finished {
            command: std::env::args().collect(),
            reused,
            computed: total,
            jobs,
            wall_seconds: wall,
            stages: serde_json::to_value(&timings.stages).unwrap_or_default(),
            extra: serde_json::Map::new(),
        },
    )?;
    eprintln!(
        "wrote {} ({} rows: {} analysed now, {reused} reused, {n_failed} failed; {wall:.1} s)",
        job.args.out.join("results.parquet").display(),
        rows.len(),
        total,
    );
    Ok(if n_failed > 0 {
        ExitCode::from(ROWS_FAILED)
    } else {
        ExitCode::SUCCESS
    })
}

/// The progress line of a finished row: `[k/n] path (channel): verdict,
/// damage index D in S s` or `… failed: sentence`.
pub fn row_line(row: &Row, nd: usize, total: usize) -> String {
    let channel = if row.channel.is_empty() {
        String::new()
    } else {
        format!(" ({})", row.channel)
    };
    if row.is_ok() {
        format!(
            "[{nd}/{total}] {}{channel}: {}{} in {:.1} s",
            row.recording,
            row.verdict.as_deref().unwrap_or("?"),
            row.damage_index
                .map_or(String::new(), |d| format!(", damage index {d:.1}")),
            row.run_time_seconds
        )
    } else {
        format!(
            "[{nd}/{total}] {}{channel}: failed: {}",
            row.recording, row.error
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stems_drop_gz_and_the_extension() {
        assert_eq!(stem(Path::new("a/b/t01.csv.gz")), "t01");
        assert_eq!(stem(Path::new("x.npy")), "x");
        assert_eq!(stem(Path::new("we ird#.wav")), "we_ird_");
        assert_eq!(stem(Path::new(".csv")), "csv");
        assert_eq!(stem(Path::new("...")), "recording");
    }

    #[test]
    fn the_budget_waits_for_room_in_order() {
        let b = Budget::new(Some(10.0));
        let a = b.acquire(6.0);
        std::thread::scope(|s| {
            let h = s.spawn(|| {
                let _c = b.acquire(6.0);
                // a local: the guard is dropped before _c, whose drop locks too
                let used = b.state.lock().unwrap().used;
                used
            });
            std::thread::sleep(std::time::Duration::from_millis(50));
            assert_eq!(b.state.lock().unwrap().used, 6.0, "the second waits");
            drop(a);
            assert_eq!(h.join().unwrap(), 6.0);
        });
        assert_eq!(b.state.lock().unwrap().used, 0.0);
    }
}
