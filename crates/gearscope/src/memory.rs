//! The memory budget of `gearscope detect` (project issue 22; DESIGN.md §6,
//! where the cost is): the mrDMD's peak memory is estimated from the shape
//! of the Hankel embedding before any work ([`mrdmd::memory`]), and a run
//! whose estimate exceeds the budget is refused with one sentence naming
//! the estimate, the budget, the machine's available memory and the options
//! that lower the estimate.
//!
//! The budget is `--memory-budget SIZE`, else the environment variable
//! `GEARSCOPE_MEMORY_BUDGET`, else the machine's available memory
//! (`MemAvailable` in `/proc/meminfo`; no limit when that is unreadable).
//! A size is plain bytes or a number with `K`, `M`, `G` or `T` (powers of
//! 1024, optionally followed by `B` or `iB`), e.g. `2G`, `512M`, `1.5GiB`;
//! `none` means no limit.

use anyhow::{bail, Result};
use mrdmd::memory::{estimate_peak_memory, EngineKind, MemoryEstimate};
use mrdmd::{HankelMode, ModeKind, Rank};

/// The environment variable that sets the budget when `--memory-budget` is
/// not given.
pub const BUDGET_ENV: &str = "GEARSCOPE_MEMORY_BUDGET";

/// Parses a size: bytes, or a number with a binary unit; `None` for `none`.
pub fn parse_size(text: &str) -> Result<Option<f64>> {
    let t = text.trim();
    if t.eq_ignore_ascii_case("none") || t.eq_ignore_ascii_case("unlimited") {
        return Ok(None);
    }
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let unit = unit.trim().to_ascii_uppercase();
    let unit = unit
        .strip_suffix("IB")
        .or_else(|| unit.strip_suffix('B'))
        .unwrap_or(&unit);
    let scale = match unit {
        "" => 1.0,
        "K" => 1024.0,
        "M" => 1024.0f64.powi(2),
        "G" => 1024.0f64.powi(3),
        "T" => 1024.0f64.powi(4),
        _ => f64::NAN,
    };
    match num.parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() && scale.is_finite() => Ok(Some(v * scale)),
        _ => bail!(
            "cannot read the memory size {text:?}: give bytes or a number with K, M, G or T (for example 2G or 512M), or none"
        ),
    }
}

/// `MemAvailable` of `/proc/meminfo` in bytes, if readable.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// A size for people: `1.30 GiB`, `512.0 MiB`.
pub fn human(bytes: f64) -> String {
    let units = [
        (1024f64.powi(4), "TiB"),
        (1024f64.powi(3), "GiB"),
        (1024f64.powi(2), "MiB"),
        (1024.0, "KiB"),
    ];
    for (scale, unit) in units {
        if bytes >= scale {
            let v = bytes / scale;
            return if v < 10.0 {
                format!("{v:.2} {unit}")
            } else {
                format!("{v:.1} {unit}")
            };
        }
    }
    format!("{bytes:.0} B")
}

/// The engine kind of an engine name (`None` for an unknown one).
pub fn engine_kind(name: &str) -> Option<EngineKind> {
    match name {
        "dense" => Some(EngineKind::Dense),
        "hankel" => Some(EngineKind::Hankel(HankelMode::Exact)),
        "hankel-fast" => Some(EngineKind::Hankel(HankelMode::Fast)),
        _ => None,
    }
}

/// What the mrDMD of a detect run is: the shape and the rules.
#[derive(Debug, Clone, Copy)]
pub struct Job {
    /// Signal length.
    pub n: usize,
    /// Delay.
    pub delay: usize,
    /// `--max-level`.
    pub max_level: usize,
    /// Rank rule.
    pub rank: Rank,
    /// Mode kind.
    pub modes: ModeKind,
    /// Engine.
    pub engine: EngineKind,
}

impl Job {
    fn estimate(&self) -> Result<MemoryEstimate> {
        Ok(estimate_peak_memory(
            self.n,
            self.delay,
            self.max_level,
            &self.rank,
            self.modes,
            self.engine,
        )?)
    }
}

/// Changes of the command line that lower the estimate, with their
/// estimates, lowest first.
fn alternatives(job: &Job, est: &MemoryEstimate) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = Vec::new();
    let mut try_job = |what: String, j: Job| {
        if let Ok(e) = j.estimate() {
            if e.bytes < 0.9 * est.bytes {
                out.push((what, e.bytes));
            }
        }
    };
    // the hankel engine's cost falls with fewer columns (a larger delay)
    // on the snapshot side and with fewer rows (a smaller one) on the row
    // side; the dense engine's with either
    for d in [job.delay / 2, job.delay + (job.n - job.delay) / 2] {
        if d >= 1 && d + 2 <= job.n && d != job.delay {
            try_job(format!("--delay {d}"), Job { delay: d, ..*job });
        }
    }
    if est.level > 0 {
        try_job(
            format!("--max-level {}", est.level - 1),
            Job {
                max_level: est.level - 1,
                ..*job
            },
        );
    }
    if !matches!(job.rank, Rank::Fixed(k) if k <= 100) {
        try_job(
            "--svd-rank fixed:100".into(),
            Job {
                rank: Rank::Fixed(100),
                ..*job
            },
        );
    }
    if job.engine == EngineKind::Dense {
        try_job(
            "--engine hankel".into(),
            Job {
                engine: EngineKind::Hankel(HankelMode::Exact),
                ..*job
            },
        );
    }
    out.sort_by(|a, b| a.1.total_cmp(&b.1));
    out
}

/// The budget from `--memory-budget`, the environment, or the available
/// memory (`None`: no limit).
pub fn budget(flag: Option<&str>) -> Result<Option<f64>> {
    if let Some(text) = flag {
        return parse_size(text);
    }
    match std::env::var(BUDGET_ENV) {
        Ok(text) => parse_size(&text),
        Err(_) => Ok(available_memory()),
    }
}

/// Refuses the job when its estimated peak memory exceeds the budget
/// (one sentence; the caller exits non-zero). Returns the estimate.
pub fn check(job: &Job, flag: Option<&str>) -> Result<MemoryEstimate> {
    let est = job.estimate()?;
    let Some(limit) = budget(flag)? else {
        return Ok(est);
    };
    if est.bytes <= limit {
        return Ok(est);
    }
    let source = match flag {
        Some(_) => "--memory-budget",
        None if std::env::var_os(BUDGET_ENV).is_some() => BUDGET_ENV,
        None => "the available memory",
    };
    let available = available_memory().map_or("unknown".to_string(), human);
    let side = match est.side {
        Some(mrdmd::hankel_engine::sides::Side::Rows) => "row side",
        Some(mrdmd::hankel_engine::sides::Side::Snapshots) => "snapshot side",
        None => "dense",
    };
    let options: Vec<String> = alternatives(job, &est)
        .into_iter()
        .map(|(what, bytes)| format!("{what} ({})", human(bytes)))
        .collect();
    let options = if options.is_empty() {
        "a shorter signal".to_string()
    } else {
        options.join(", ")
    };
    bail!(
        "the mrDMD is estimated to need {} at its peak (level {}, {} columns, {}, rank up to {}), more than the memory budget of {} ({source}; the machine has {available} available), so nothing was run: lower the estimate with {options}, or raise the budget with --memory-budget or {BUDGET_ENV}",
        human(est.bytes),
        est.level,
        est.len,
        side,
        est.rank,
        human(limit),
    )
}

/// The [`Job`] of `gearscope detect`'s options (`None` for an unknown engine name).
fn detect_job(n: usize, options: &crate::pipeline::DetectOptions, engine: &str) -> Option<Job> {
    let engine = engine_kind(engine)?;
    Some(Job {
        n,
        delay: options
            .delay
            .unwrap_or_else(|| crate::pipeline::default_delay(n)),
        max_level: options.max_level,
        rank: options.rank,
        modes: options.modes,
        engine,
    })
}

/// The estimated peak memory in bytes of one window of `n` samples under
/// `gearscope detect`'s options (`None` for an unknown engine name).
pub fn estimate_detect(
    n: usize,
    options: &crate::pipeline::DetectOptions,
    engine: &str,
) -> Result<Option<f64>> {
    match detect_job(n, options, engine) {
        Some(job) => Ok(Some(job.estimate()?.bytes)),
        None => Ok(None),
    }
}

/// [`check`] for `gearscope detect`'s options (engine by name; an unknown
/// name is left to the caller's own check).
pub fn check_detect(
    n: usize,
    options: &crate::pipeline::DetectOptions,
    engine: &str,
    flag: Option<&str>,
) -> Result<()> {
    match detect_job(n, options, engine) {
        Some(job) => check(&job, flag).map(|_| ()),
        None => Ok(()),
    }
}

/// What the memory budget leaves, beyond `gearscope detect`'s estimate, for
/// the engine's accuracy fallbacks ([`crate::engines::by_name_within`]):
/// the budget minus the estimate, at least zero; `None` without a budget or
/// for an unknown engine name.
pub fn fallback_allowance(
    n: usize,
    options: &crate::pipeline::DetectOptions,
    engine: &str,
    flag: Option<&str>,
) -> Result<Option<u64>> {
    let Some(limit) = budget(flag)? else {
        return Ok(None);
    };
    Ok(estimate_detect(n, options, engine)?.map(|est| (limit - est).max(0.0) as u64))
}

/// The peak resident set size of this process so far (`VmHWM` of
/// `/proc/self/status`) in bytes, if readable.
pub fn process_peak_rss() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_as_people_write_them() {
        assert_eq!(parse_size("2G").unwrap(), Some(2.0 * 1024f64.powi(3)));
        assert_eq!(parse_size("512M").unwrap(), Some(512.0 * 1024f64.powi(2)));
        assert_eq!(parse_size("1.5GiB").unwrap(), Some(1.5 * 1024f64.powi(3)));
        assert_eq!(parse_size("10kb").unwrap(), Some(10240.0));
        assert_eq!(parse_size("123456").unwrap(), Some(123456.0));
        assert_eq!(parse_size("none").unwrap(), None);
        for bad in ["", "G", "-1G", "2X", "1e9", "0"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
        assert_eq!(human(1.5 * 1024f64.powi(3)), "1.50 GiB");
        assert_eq!(human(12.0), "12 B");
    }

    #[test]
    fn a_paper_scale_refusal_names_what_lowers_it() {
        let job = Job {
            n: 40201,
            delay: 32000,
            max_level: 11,
            rank: Rank::OptimalHardThreshold,
            modes: ModeKind::Projected,
            engine: EngineKind::Hankel(HankelMode::Exact),
        };
        let err = check(&job, Some("100M")).unwrap_err().to_string();
        assert!(
            err.contains("more than the memory budget of 100.0 MiB"),
            "{err}"
        );
        assert!(err.contains("--svd-rank fixed:100"), "{err}");
        assert_eq!(err.matches(". ").count(), 0, "one sentence: {err}");
        assert!(check(&job, Some("none")).is_ok());
        assert!(check(&job, Some("1T")).is_ok());
    }
}
