//! `gearscope bench --population`: the engine's cost on a population of
//! seeded simulator signals (project issue #22), as median, 90th percentile
//! and worst case, each signal beside the same run's PyDMD and dense
//! references where those can run.
//!
//! # Signals
//! The simulator's grid (crate `gearsim`, as `gearscope evaluate` builds it,
//! [`crate::evaluate::Recording`]): scenarios `eE-wW`, excitation setting
//! E ∈ {1, 2, 3} × mean wind W ∈ {5, 13} m/s, turbulence seed S. Cases:
//! - `healthy`;
//! - `cracked`: one signal per `--severities` value (default 0.10, 0.13,
//!   0.16), key `cracked-0.13`;
//! - `offset`: the healthy signal plus a DC offset of 5 and of 100 times its
//!   RMS (`offset-5`, `offset-100`, also selectable alone);
//! - `trend`: the healthy signal plus a linear trend rising from 0 to 5 times
//!   its RMS over the record (neither README.md nor engine.md gives a trend
//!   size in RMS units; engine.md's trends are of the benchmark signal).
//!
//! The RMS is `sqrt(mean(y²))` of the healthy signal at that scale. Default
//! seeds 30001, 30002, …: disjoint from the tests' and the evaluation's
//! (0–19, 10000–10018) and the development seeds 5001–5006.
//!
//! # Scales
//! | scale | simulator samples | `n` | `d` | `max_level` |
//! |---|---|---|---|---|
//! | `paper` | all | 40201 | 32000 | 11 (the `detect` defaults) |
//! | `medium` | every 4th | 10051 | 8001 | 10 (the evaluation grid: `d` the paper's fraction, `default_delay`; 11 lowered to PyDMD's level cap) |
//! | `small` | the first 3000 of every 13th | 3000 | 2000 | 6 (for tests) |
//!
//! Every configuration: optimal hard threshold rank (`--svd-rank`),
//! projected modes, `max_cycles 1`, engine `--engine` (default `hankel`).
//!
//! # What is measured
//! The engine's decomposition for `r_0` (`TimeDelayMrdmd::decompose` with
//! the default request), as the size bench measures it, not the whole
//! `detect` pipeline (no envelope, index or figures). Each signal runs in a
//! fresh child process (`bench --child ENGINE sim:SCALE:SCENARIO:CASE:SEED
//! ...`) that simulates the signal itself, resets its peak resident memory
//! (`/proc/self/clear_refs`), decomposes, and reports wall time, CPU time
//! (all threads), `VmHWM` and the first bin's `rank/slow modes` per level.
//!
//! # References
//! `pydmd` (`tests/oracle/bench_pydmd.py`, one run) and `dense` (the dense
//! engine in its own child) on the same signal, in the same invocation,
//! right after the engine's run. Per signal: speed-up = reference wall (CPU)
//! time / engine wall (CPU) time, and `r_0`'s relative L2 difference to the
//! reference's. Never at paper scale (PyDMD ran out of memory there after
//! 27 minutes; the dense engine needs a 2 GB Hankel matrix and its SVD):
//! the table says so. A reference that fails is recorded with its error and
//! the bench goes on; an engine run that fails stops the bench.
//!
//! # Output
//! One JSON line per signal appended to `--out` (default
//! `WORK_DIR/population-SCALE.jsonl`) as soon as it is measured. A later
//! invocation with the same `--out` skips the signals already in it, keyed
//! by scale, scenario, case, seed, engine and rank rule (a line is not
//! re-measured for a reference it lacks). A last line cut off by a kill is
//! ignored (and measured again); any other line that is not a record stops
//! the bench with one sentence. The Markdown summary on stdout covers every
//! record of the file at the invocation's scale, engine and rank rule
//! (measured now or earlier), grouped as healthy and cracked per wind speed,
//! each offset, trend, and all. Percentiles interpolate linearly between
//! order statistics (numpy's default, [`sigproc::stats::quantile`]).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

use super::{read_f64, rel_l2, write_f64, BenchArgs};
use crate::evaluate::{Recording, Role};

/// One population scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// `small`, `medium` or `paper`.
    pub name: &'static str,
    /// Every `step`-th simulator sample.
    pub step: usize,
    /// Samples kept (the first `samples` after the step).
    pub samples: usize,
    /// Delay `d`.
    pub delay: usize,
    /// Deepest level.
    pub max_level: usize,
}

/// The scales of the population bench.
pub const SCALES: [Scale; 3] = [
    Scale {
        name: "small",
        step: 13,
        samples: 3000,
        delay: 2000,
        max_level: 6,
    },
    Scale {
        name: "medium",
        step: 4,
        samples: 10051,
        delay: 8001,
        max_level: 10,
    },
    Scale {
        name: "paper",
        step: 1,
        samples: 40201,
        delay: 32000,
        max_level: 11,
    },
];

fn scale(name: &str) -> anyhow::Result<Scale> {
    SCALES
        .iter()
        .copied()
        .find(|s| s.name == name)
        .with_context(|| format!("unknown scale {name:?}: use small, medium or paper"))
}

/// Seeds used elsewhere (tests and evaluation 0–19, development 5001–5006,
/// calibration 10000–10018): a population over them gets a note.
const RESERVED_SEEDS: [(u64, u64); 3] = [(0, 19), (5001, 5006), (10000, 10018)];

/// Offsets of the `offset` case, in RMS of the healthy signal.
pub const OFFSETS_RMS: [u32; 2] = [5, 100];
/// Height of the `trend` case's end, in RMS of the healthy signal.
pub const TREND_RMS: f64 = 5.0;

/// What is added to (or which) simulator signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Case {
    /// Healthy gear.
    Healthy,
    /// Cracked tooth of this severity.
    Cracked(f64),
    /// Healthy plus a DC offset of this many RMS.
    Offset(u32),
    /// Healthy plus a linear trend from 0 to [`TREND_RMS`] RMS.
    Trend,
}

impl Case {
    /// The record's key: `healthy`, `cracked-0.13`, `offset-5`, `trend`.
    pub fn key(&self) -> String {
        match self {
            Case::Healthy => "healthy".into(),
            Case::Cracked(s) => format!("cracked-{s:.2}"),
            Case::Offset(k) => format!("offset-{k}"),
            Case::Trend => "trend".into(),
        }
    }

    fn parse_key(key: &str) -> Option<Case> {
        match key {
            "healthy" => Some(Case::Healthy),
            "trend" => Some(Case::Trend),
            _ => {
                if let Some(s) = key.strip_prefix("cracked-") {
                    return s.parse().ok().map(Case::Cracked);
                }
                let k: u32 = key.strip_prefix("offset-")?.parse().ok()?;
                OFFSETS_RMS.contains(&k).then_some(Case::Offset(k))
            }
        }
    }
}

/// A grid scenario `eE-wW`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridScenario {
    /// Excitation setting.
    pub excitation: u32,
    /// Mean wind (m/s).
    pub wind: u32,
}

const EXCITATIONS: [u32; 3] = [1, 2, 3];
const WINDS: [u32; 2] = [5, 13];

impl GridScenario {
    /// `e1-w5`.
    pub fn key(&self) -> String {
        format!("e{}-w{}", self.excitation, self.wind)
    }

    fn all() -> Vec<GridScenario> {
        let mut v = Vec::new();
        for excitation in EXCITATIONS {
            for wind in WINDS {
                v.push(GridScenario { excitation, wind });
            }
        }
        v
    }

    fn parse(key: &str) -> anyhow::Result<GridScenario> {
        GridScenario::all()
            .into_iter()
            .find(|s| s.key() == key)
            .with_context(|| {
                format!(
                    "unknown scenario {key:?}: use all or any of e1-w5, e1-w13, e2-w5, e2-w13, e3-w5, e3-w13 (excitation setting 1–3, wind 5 or 13 m/s)"
                )
            })
    }
}

/// One signal of the population.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalSpec {
    /// Its scale.
    pub scale: Scale,
    /// Its grid scenario.
    pub scenario: GridScenario,
    /// Its case.
    pub case: Case,
    /// Turbulence seed.
    pub seed: u64,
}

impl SignalSpec {
    /// `sim:SCALE:SCENARIO:CASE:SEED`, as the child takes it.
    pub fn child_arg(&self) -> String {
        format!(
            "sim:{}:{}:{}:{}",
            self.scale.name,
            self.scenario.key(),
            self.case.key(),
            self.seed
        )
    }

    /// Parses [`SignalSpec::child_arg`]'s form.
    pub fn parse_child_arg(s: &str) -> anyhow::Result<SignalSpec> {
        let parts: Vec<&str> = s.split(':').collect();
        let [_, sc, scen, case, seed] = parts[..] else {
            bail!("a simulated signal is sim:SCALE:SCENARIO:CASE:SEED, not {s:?}");
        };
        Ok(SignalSpec {
            scale: scale(sc)?,
            scenario: GridScenario::parse(scen)?,
            case: Case::parse_key(case).with_context(|| format!("unknown case {case:?}"))?,
            seed: seed
                .parse()
                .with_context(|| format!("the seed {seed:?} is not a number"))?,
        })
    }

    /// The signal: simulated, stepped, cut to the scale's length, with the
    /// case's offset or trend added.
    pub fn signal(&self) -> anyhow::Result<Vec<f64>> {
        let rec = Recording {
            excitation: self.scenario.excitation,
            wind: self.scenario.wind as f64,
            severity: match self.case {
                Case::Cracked(s) => Some(s),
                _ => None,
            },
            seed: self.seed,
            role: match self.case {
                Case::Cracked(_) => Role::Cracked,
                _ => Role::Healthy,
            },
        };
        let out = rec.scenario()?.run()?;
        let mut y: Vec<f64> = out
            .signal
            .acc
            .iter()
            .step_by(self.scale.step)
            .take(self.scale.samples)
            .copied()
            .collect();
        if y.len() < self.scale.samples {
            bail!(
                "the simulator gave {} samples at scale {}, {} needed",
                y.len(),
                self.scale.name,
                self.scale.samples
            );
        }
        let rms = (y.iter().map(|v| v * v).sum::<f64>() / y.len() as f64).sqrt();
        let last = (y.len() - 1).max(1) as f64;
        match self.case {
            Case::Healthy | Case::Cracked(_) => {}
            Case::Offset(k) => y.iter_mut().for_each(|v| *v += k as f64 * rms),
            Case::Trend => y
                .iter_mut()
                .enumerate()
                .for_each(|(i, v)| *v += TREND_RMS * rms * i as f64 / last),
        }
        Ok(y)
    }
}

/// A reference's measurement of one signal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// Wall time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_seconds: Option<f64>,
    /// CPU time, all threads (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_seconds: Option<f64>,
    /// Peak resident memory (bytes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_rss_bytes: Option<u64>,
    /// Relative L2 difference of the engine's `r_0` to this reference's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r0_rel_diff: Option<f64>,
    /// Why it did not run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// One line of the JSONL file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Scale name.
    pub scale: String,
    /// Grid scenario `eE-wW`.
    pub scenario: String,
    /// Case key.
    pub case: String,
    /// Turbulence seed.
    pub seed: u64,
    /// Engine measured.
    pub engine: String,
    /// Rank rule (`--svd-rank`).
    pub svd_rank: String,
    /// Samples, delay, deepest level.
    pub samples: usize,
    /// Delay `d`.
    pub delay: usize,
    /// Deepest level.
    pub max_level: usize,
    /// Engine wall time (s).
    pub wall_seconds: f64,
    /// Engine CPU time, all threads (s).
    pub cpu_seconds: f64,
    /// Engine peak resident memory (bytes, `VmHWM` of the child).
    pub peak_rss_bytes: u64,
    /// First bin's `rank/slow modes` per level.
    pub ranks: Vec<String>,
    /// References by name (`pydmd`, `dense`).
    #[serde(default)]
    pub references: BTreeMap<String, Reference>,
    /// Unix time the line was written.
    pub finished_unix: u64,
}

type Key = (String, String, String, u64, String, String);

impl Record {
    fn key(&self) -> Key {
        (
            self.scale.clone(),
            self.scenario.clone(),
            self.case.clone(),
            self.seed,
            self.engine.clone(),
            self.svd_rank.clone(),
        )
    }
}

/// The `q`-th percentile (`0 ≤ q ≤ 100`) of the finite values of `v` with
/// linear interpolation between order statistics (numpy's default);
/// `None` when there are none.
pub fn percentile(v: &[f64], q: f64) -> Option<f64> {
    let finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    sigproc::stats::quantile(&finite, q / 100.0).ok()
}

/// The records of a JSONL file's text; a last line without its newline that
/// does not parse (cut off by a kill) is dropped and reported as `true`.
pub fn parse_records(text: &str, path: &Path) -> anyhow::Result<(Vec<Record>, bool)> {
    let mut out = Vec::new();
    let lines: Vec<&str> = text.split('\n').collect();
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Record>(line) {
            Ok(r) => out.push(r),
            Err(_) if i + 1 == lines.len() => return Ok((out, true)),
            Err(e) => bail!(
                "{} line {} is not a population-bench record ({e}); give another --out",
                path.display(),
                i + 1
            ),
        }
    }
    Ok((out, false))
}

fn references(list: &[String]) -> anyhow::Result<Vec<String>> {
    let mut out: Vec<String> = Vec::new();
    for r in list {
        match r.as_str() {
            "pydmd" | "dense" => {
                if !out.contains(r) {
                    out.push(r.clone());
                }
            }
            "none" => {}
            other => bail!("unknown reference {other:?}: use pydmd, dense or none"),
        }
    }
    if list.iter().any(|r| r == "none") && !out.is_empty() {
        bail!("--references none cannot be combined with pydmd or dense");
    }
    Ok(out)
}

fn cases(list: &[String], severities: &[f64]) -> anyhow::Result<Vec<Case>> {
    let mut out = Vec::new();
    let mut push = |c: Case| {
        if !out.contains(&c) {
            out.push(c);
        }
    };
    for c in list {
        match c.as_str() {
            "healthy" => push(Case::Healthy),
            "cracked" => severities.iter().for_each(|&s| push(Case::Cracked(s))),
            "offset" => OFFSETS_RMS.iter().for_each(|&k| push(Case::Offset(k))),
            "trend" => push(Case::Trend),
            other => match Case::parse_key(other) {
                Some(Case::Offset(k)) => push(Case::Offset(k)),
                _ => bail!(
                    "unknown case {other:?}: use healthy, cracked, offset (or offset-5, offset-100) or trend"
                ),
            },
        }
    }
    Ok(out)
}

fn fmt_s(v: Option<f64>) -> String {
    match v {
        Some(x) if x >= 100.0 => format!("{x:.0}"),
        Some(x) if x >= 10.0 => format!("{x:.1}"),
        Some(x) => format!("{x:.2}"),
        None => "–".into(),
    }
}

fn fmt_mb(v: Option<f64>) -> String {
    match v {
        Some(x) if x >= 1e9 => format!("{:.2} GB", x / 1e9),
        Some(x) => format!("{:.0} MB", x / 1e6),
        None => "–".into(),
    }
}

fn fmt_x(v: Option<f64>) -> String {
    match v {
        Some(x) if x >= 10.0 => format!("{x:.0}×"),
        Some(x) => format!("{x:.1}×"),
        None => "–".into(),
    }
}

fn stats_cell(v: &[f64], f: fn(Option<f64>) -> String) -> String {
    format!(
        "{} / {} / {}",
        f(percentile(v, 50.0)),
        f(percentile(v, 90.0)),
        f(percentile(v, 100.0))
    )
}

fn group_name(r: &Record) -> String {
    let wind = r.scenario.rsplit_once("-w").map(|x| x.1).unwrap_or("?");
    match Case::parse_key(&r.case) {
        Some(Case::Healthy) => format!("healthy, {wind} m/s"),
        Some(Case::Cracked(_)) => format!("cracked, {wind} m/s"),
        Some(Case::Offset(k)) => format!("healthy + offset {k} × RMS"),
        Some(Case::Trend) => format!("healthy + trend 0→{TREND_RMS} × RMS"),
        None => r.case.clone(),
    }
}

fn group_order(r: &Record) -> (u8, u32, u32) {
    let wind: u32 = r
        .scenario
        .rsplit_once("-w")
        .and_then(|x| x.1.parse().ok())
        .unwrap_or(0);
    match Case::parse_key(&r.case) {
        Some(Case::Healthy) => (0, wind, 0),
        Some(Case::Cracked(_)) => (0, wind, 1),
        Some(Case::Offset(k)) => (1, k, 0),
        Some(Case::Trend) => (2, 0, 0),
        None => (3, 0, 0),
    }
}

/// The Markdown summary of `records` (one scale): per group the count, wall,
/// CPU and peak RSS as median / 90th percentile / worst, and per reference
/// the speed-ups (median / worst), its own peak RSS (median / worst) and the
/// largest `r_0` difference.
pub fn summary(records: &[Record], scale: &Scale) -> String {
    let refs: BTreeSet<String> = records
        .iter()
        .flat_map(|r| {
            r.references
                .iter()
                .filter(|(_, v)| v.wall_seconds.is_some())
                .map(|(k, _)| k.clone())
        })
        .collect();
    let mut groups: BTreeMap<(u8, u32, u32), (String, Vec<&Record>)> = BTreeMap::new();
    for r in records {
        groups
            .entry(group_order(r))
            .or_insert_with(|| (group_name(r), Vec::new()))
            .1
            .push(r);
    }
    let mut rows: Vec<(String, Vec<&Record>)> = groups.into_values().collect();
    if rows.len() > 1 {
        rows.push(("all".into(), records.iter().collect()));
    }
    let mut s = String::new();
    let mut head = "| group | signals | wall (s) median / p90 / worst | CPU (s) median / p90 / worst | peak RSS median / p90 / worst |".to_string();
    let mut rule = "|---|---|---|---|---|".to_string();
    let name = |r: &str| if r == "pydmd" { "PyDMD" } else { r }.to_string();
    if refs.is_empty() {
        head.push_str(" references |");
        rule.push_str("---|");
    }
    for r in &refs {
        let n = name(r);
        let _ = write!(
            head,
            " wall speed-up vs {n} median / worst | CPU speed-up vs {n} median / worst | {n} peak RSS median / worst | largest r_0 rel. diff. vs {n} |"
        );
        rule.push_str("---|---|---|---|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for (label, recs) in rows {
        let wall: Vec<f64> = recs.iter().map(|r| r.wall_seconds).collect();
        let cpu: Vec<f64> = recs.iter().map(|r| r.cpu_seconds).collect();
        let peak: Vec<f64> = recs.iter().map(|r| r.peak_rss_bytes as f64).collect();
        let _ = write!(
            s,
            "| {label} | {} | {} | {} | {} |",
            recs.len(),
            stats_cell(&wall, fmt_s),
            stats_cell(&cpu, fmt_s),
            stats_cell(&peak, fmt_mb)
        );
        if refs.is_empty() {
            s.push_str(if scale.name == "paper" {
                " none at paper scale (PyDMD runs out of memory, the dense engine needs a 2 GB matrix and its SVD) |"
            } else {
                " none run |"
            });
        }
        for rn in &refs {
            let mut ws = Vec::new();
            let mut cs = Vec::new();
            let mut peaks = Vec::new();
            let mut diff: Option<f64> = None;
            for r in &recs {
                let Some(x) = r.references.get(rn) else {
                    continue;
                };
                if let Some(w) = x.wall_seconds {
                    ws.push(w / r.wall_seconds);
                }
                if let Some(c) = x.cpu_seconds {
                    cs.push(c / r.cpu_seconds);
                }
                if let Some(p) = x.peak_rss_bytes {
                    peaks.push(p as f64);
                }
                if let Some(d) = x.r0_rel_diff {
                    diff = Some(diff.map_or(d, |m: f64| m.max(d)));
                }
            }
            let pair = |v: &[f64]| {
                format!(
                    "{} / {} ({} of {})",
                    fmt_x(percentile(v, 50.0)),
                    fmt_x(percentile(v, 0.0)),
                    v.iter().filter(|x| x.is_finite()).count(),
                    recs.len()
                )
            };
            let d = diff.map_or("–".into(), |d| format!("{d:.1e}"));
            let peak = format!(
                "{} / {}",
                fmt_mb(percentile(&peaks, 50.0)),
                fmt_mb(percentile(&peaks, 100.0))
            );
            let _ = write!(s, " {} | {} | {peak} | {d} |", pair(&ws), pair(&cs));
        }
        s.push('\n');
    }
    s
}

fn now_unix() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// Runs `gearscope bench --population`.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let sc = scale(&args.scale)?;
    super::engine(&args.engine)?;
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    let last_seed = args
        .first_seed
        .checked_add(args.seeds - 1)
        .context("--first-seed + --seeds is beyond the largest seed")?;
    let scenarios = if args.scenarios.iter().any(|s| s == "all") {
        GridScenario::all()
    } else {
        args.scenarios
            .iter()
            .map(|s| GridScenario::parse(s))
            .collect::<anyhow::Result<Vec<_>>>()?
    };
    if scenarios.is_empty() {
        bail!("--scenarios names no scenario");
    }
    for &s in &args.severities {
        gearsim::model::Crack::new(s).map_err(|e| anyhow::anyhow!("--severities {s}: {e}"))?;
    }
    let cases = cases(&args.cases, &args.severities)?;
    if cases.is_empty() {
        bail!("--cases names no case");
    }
    let mut refs = references(&args.references)?;
    refs.retain(|r| r != &args.engine);
    if sc.name == "paper" && !refs.is_empty() {
        eprintln!(
            "no reference at paper scale: PyDMD runs out of memory there and the dense engine needs a 2 GB matrix and its SVD"
        );
        refs.clear();
    }
    if refs.iter().any(|r| r == "pydmd") {
        if args.python == "none" {
            bail!("the PyDMD reference needs --python (or give --references dense or none)");
        }
        if args.python.contains('/') && !Path::new(&args.python).exists() {
            bail!(
                "the PyDMD reference needs a Python with PyDMD, and {} does not exist (give --python, or --references dense or none)",
                args.python
            );
        }
        if !args.pydmd_script.is_file() {
            bail!(
                "the PyDMD timing script {} does not exist (give --pydmd-script)",
                args.pydmd_script.display()
            );
        }
    }
    if RESERVED_SEEDS
        .iter()
        .any(|&(lo, hi)| args.first_seed <= hi && last_seed >= lo)
    {
        eprintln!(
            "note: seeds {}–{last_seed} overlap the test, evaluation or development seeds (0–19, 5001–5006, 10000–10018)",
            args.first_seed
        );
    }
    let out_path = args
        .out
        .clone()
        .unwrap_or_else(|| args.work_dir.join(format!("population-{}.jsonl", sc.name)));
    if args.out.is_none() {
        std::fs::create_dir_all(&args.work_dir)
            .with_context(|| format!("cannot create {}", args.work_dir.display()))?;
    }
    let _lock = crate::out_lock::OutLock::acquire_file(&out_path)?;
    let text = if out_path.exists() {
        std::fs::read_to_string(&out_path)
            .with_context(|| format!("cannot read --out {}", out_path.display()))?
    } else {
        String::new()
    };
    let (mut records, cut) = parse_records(&text, &out_path)?;
    if cut {
        eprintln!(
            "{}: its last line was cut off (a killed run); that signal is measured again",
            out_path.display()
        );
        // the cut-off line removed (atomically), so the file stays all records
        let whole = text.rfind('\n').map_or("", |i| &text[..=i]);
        crate::io::write_atomic(&out_path, whole.as_bytes())
            .with_context(|| format!("cannot write --out {}", out_path.display()))?;
    }
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&out_path)
        .with_context(|| format!("cannot write --out {}", out_path.display()))?;
    // a complete last line without its newline is ended, so the next record
    // starts a line of its own
    if !cut && !text.is_empty() && !text.ends_with('\n') {
        file.write_all(b"\n")
            .with_context(|| format!("cannot write --out {}", out_path.display()))?;
    }
    let done: BTreeSet<Key> = records.iter().map(Record::key).collect();

    let mut todo = Vec::new();
    for &scenario in &scenarios {
        for &case in &cases {
            for seed in args.first_seed..=last_seed {
                todo.push(SignalSpec {
                    scale: sc,
                    scenario,
                    case,
                    seed,
                });
            }
        }
    }
    let key_of = |s: &SignalSpec| -> Key {
        (
            sc.name.to_string(),
            s.scenario.key(),
            s.case.key(),
            s.seed,
            args.engine.clone(),
            args.svd_rank.clone(),
        )
    };
    let skipped = todo.iter().filter(|s| done.contains(&key_of(s))).count();
    todo.retain(|s| !done.contains(&key_of(s)));
    eprintln!(
        "population bench, scale {} ({} samples, every {}simulator sample, d = {}, max_level {}), engine {}: {} signals to measure, {skipped} already in {}",
        sc.name,
        sc.samples,
        ordinal(sc.step),
        sc.delay,
        sc.max_level,
        args.engine,
        todo.len(),
        out_path.display()
    );
    let work = args.work_dir.join("population");
    std::fs::create_dir_all(&work).with_context(|| format!("cannot create {}", work.display()))?;
    let exe = std::env::current_exe().context("cannot find the gearscope binary")?;
    let total = todo.len();
    for (i, spec) in todo.iter().enumerate() {
        let stem = format!(
            "{}-{}-{}-{}",
            sc.name,
            spec.scenario.key(),
            spec.case.key(),
            spec.seed
        );
        let r0_path = work.join(format!("{stem}.{}.r0.f64", args.engine));
        let m = super::run_engine_child(
            &exe,
            &args.svd_rank,
            &args.engine,
            &spec.child_arg(),
            (sc.delay, sc.max_level),
            &r0_path,
        )
        .with_context(|| format!("the {} engine failed on {stem}", args.engine))?;
        let r0 = read_f64(&r0_path)?;
        let mut reference = BTreeMap::new();
        if !refs.is_empty() {
            let sig_path = work.join(format!("{stem}.f64"));
            write_f64(&sig_path, &spec.signal()?)?;
            for rn in &refs {
                let ref_r0 = work.join(format!("{stem}.{rn}.r0.f64"));
                let res = if rn == "pydmd" {
                    super::pydmd_rank(&args.svd_rank).and_then(|rank| {
                        super::run_pydmd(
                            args,
                            &sig_path,
                            (sc.delay, sc.max_level),
                            &rank,
                            1,
                            &ref_r0,
                        )
                    })
                } else {
                    super::run_engine_child(
                        &exe,
                        &args.svd_rank,
                        rn,
                        &sig_path.to_string_lossy(),
                        (sc.delay, sc.max_level),
                        &ref_r0,
                    )
                };
                let entry = match res.and_then(|x| Ok((x, read_f64(&ref_r0)?))) {
                    Ok((x, rr)) => Reference {
                        wall_seconds: Some(x.secs),
                        cpu_seconds: Some(x.cpu).filter(|c| c.is_finite()),
                        peak_rss_bytes: Some(x.peak),
                        r0_rel_diff: (rr.len() == r0.len()).then(|| rel_l2(&r0, &rr)),
                        error: None,
                    },
                    Err(e) => {
                        let msg = super::super::message(&e);
                        eprintln!("the {rn} reference did not run on {stem}: {msg}");
                        Reference {
                            wall_seconds: None,
                            cpu_seconds: None,
                            peak_rss_bytes: None,
                            r0_rel_diff: None,
                            error: Some(msg),
                        }
                    }
                };
                let _ = std::fs::remove_file(&ref_r0);
                reference.insert(rn.clone(), entry);
            }
            let _ = std::fs::remove_file(&sig_path);
        }
        let _ = std::fs::remove_file(&r0_path);
        let rec = Record {
            scale: sc.name.to_string(),
            scenario: spec.scenario.key(),
            case: spec.case.key(),
            seed: spec.seed,
            engine: args.engine.clone(),
            svd_rank: args.svd_rank.clone(),
            samples: sc.samples,
            delay: sc.delay,
            max_level: sc.max_level,
            wall_seconds: m.secs,
            cpu_seconds: m.cpu,
            peak_rss_bytes: m.peak,
            ranks: m.ranks.split(',').map(str::to_string).collect(),
            references: reference,
            finished_unix: now_unix(),
        };
        let mut line = serde_json::to_string(&rec)?;
        line.push('\n');
        file.write_all(line.as_bytes())
            .and_then(|()| file.flush())
            .with_context(|| format!("cannot write --out {}", out_path.display()))?;
        let mut msg = format!(
            "[{}/{total}] {stem}: {:.2} s wall, {:.2} s CPU, {}",
            i + 1,
            rec.wall_seconds,
            rec.cpu_seconds,
            fmt_mb(Some(rec.peak_rss_bytes as f64))
        );
        for (rn, x) in &rec.references {
            if let (Some(w), Some(d)) = (x.wall_seconds, x.r0_rel_diff) {
                let _ = write!(
                    msg,
                    "; {rn} {w:.2} s ({}), r_0 diff. {d:.1e}",
                    fmt_x(Some(w / rec.wall_seconds))
                );
            }
        }
        eprintln!("{msg}");
        records.push(rec);
    }
    let mine: Vec<Record> = records
        .into_iter()
        .filter(|r| r.scale == sc.name && r.engine == args.engine && r.svd_rank == args.svd_rank)
        .collect();
    println!(
        "Population bench, scale {} ({} samples, d = {}, max_level {}, svd rank {}), engine {}: {} signals in {}. Percentiles interpolate linearly (numpy's default).\n",
        sc.name,
        sc.samples,
        sc.delay,
        sc.max_level,
        args.svd_rank,
        args.engine,
        mine.len(),
        out_path.display()
    );
    print!("{}", summary(&mine, &sc));
    Ok(())
}

fn ordinal(n: usize) -> String {
    match n {
        1 => String::new(),
        2 => "2nd ".into(),
        3 => "3rd ".into(),
        n => format!("{n}th "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_is_numpys_linear_interpolation() {
        // numpy.percentile(v, q), default method "linear"
        assert_eq!(percentile(&[1.0, 2.0, 3.0, 4.0], 50.0), Some(2.5));
        assert!((percentile(&[1.0, 2.0, 3.0, 4.0], 90.0).unwrap() - 3.7).abs() < 1e-12);
        assert!((percentile(&[10.0, 1.0, 7.0, 3.0, 100.0], 90.0).unwrap() - 64.0).abs() < 1e-12);
        assert_eq!(
            percentile(&[10.0, 1.0, 7.0, 3.0, 100.0], 100.0),
            Some(100.0)
        );
        assert_eq!(percentile(&[10.0, 1.0, 7.0, 3.0, 100.0], 0.0), Some(1.0));
        assert_eq!(percentile(&[5.0], 90.0), Some(5.0));
        assert!((percentile(&[3.0, 1.0, 2.0], 90.0).unwrap() - 2.8).abs() < 1e-12);
        // non-finite values are left out; nothing left gives None
        assert_eq!(percentile(&[f64::NAN, 2.0, 4.0], 50.0), Some(3.0));
        assert_eq!(percentile(&[], 50.0), None);
        assert_eq!(percentile(&[f64::NAN], 50.0), None);
    }

    #[test]
    fn the_scales_are_the_detect_and_evaluation_configurations() {
        let paper = scale("paper").unwrap();
        assert_eq!(paper.samples, gearsim::model::PAPER_SAMPLES);
        assert_eq!(paper.delay, crate::pipeline::default_delay(paper.samples));
        let medium = scale("medium").unwrap();
        assert_eq!(
            medium.samples,
            gearsim::model::PAPER_SAMPLES.div_ceil(medium.step)
        );
        assert_eq!(medium.delay, crate::pipeline::default_delay(medium.samples));
        let (l, _) = mrdmd::mrdmd::effective_max_level(medium.samples - medium.delay, 11).unwrap();
        assert_eq!(medium.max_level, l);
        assert!(scale("huge").is_err());
    }

    #[test]
    fn child_arguments_and_case_keys_round_trip() {
        let spec = SignalSpec {
            scale: SCALES[1],
            scenario: GridScenario {
                excitation: 2,
                wind: 13,
            },
            case: Case::Cracked(0.13),
            seed: 30002,
        };
        assert_eq!(spec.child_arg(), "sim:medium:e2-w13:cracked-0.13:30002");
        assert_eq!(
            SignalSpec::parse_child_arg(&spec.child_arg()).unwrap(),
            spec
        );
        for c in [
            Case::Healthy,
            Case::Offset(5),
            Case::Offset(100),
            Case::Trend,
        ] {
            assert_eq!(Case::parse_key(&c.key()), Some(c));
        }
        assert_eq!(Case::parse_key("offset-7"), None);
        assert!(SignalSpec::parse_child_arg("sim:medium:e4-w5:healthy:1").is_err());
        let cs = cases(&["cracked".into(), "offset".into()], &[0.1, 0.16]).unwrap();
        assert_eq!(
            cs,
            vec![
                Case::Cracked(0.1),
                Case::Cracked(0.16),
                Case::Offset(5),
                Case::Offset(100)
            ]
        );
        assert!(references(&["none".into(), "dense".into()]).is_err());
    }

    #[test]
    fn a_cut_off_last_line_is_dropped_and_another_bad_line_refused() {
        let rec = Record {
            scale: "small".into(),
            scenario: "e1-w5".into(),
            case: "healthy".into(),
            seed: 1,
            engine: "hankel".into(),
            svd_rank: "0".into(),
            samples: 3000,
            delay: 2000,
            max_level: 6,
            wall_seconds: 1.0,
            cpu_seconds: 1.5,
            peak_rss_bytes: 1 << 20,
            ranks: vec!["3/1".into()],
            references: BTreeMap::new(),
            finished_unix: 0,
        };
        let line = serde_json::to_string(&rec).unwrap();
        let p = Path::new("x.jsonl");
        let (v, cut) = parse_records(&format!("{line}\n{}", &line[..20]), p).unwrap();
        assert_eq!((v.len(), cut), (1, true));
        let e = parse_records(&format!("{}\n{line}\n", &line[..20]), p).unwrap_err();
        assert!(e.to_string().contains("x.jsonl line 1"), "{e}");
        let table = summary(&v, &SCALES[0]);
        assert!(
            table.contains("| healthy, 5 m/s | 1 | 1.00 / 1.00 / 1.00 |"),
            "{table}"
        );
    }
}
