//! `gearscope detect --dry-run`: the protocol a run would use (DESIGN.md
//! section 3; paper Algorithm 2's delay `d`, levels `L` and window), resolved
//! and planned without the mrDMD.
//!
//! Writes `DIR/summary.json` (atomically, [`crate::io::write_json`]) with
//! `"dry_run": true`, the input, the resolved parameters and where each one
//! came from, the planned windows, the snapshot count and length of the
//! time-delay embedding (`n - d` snapshots of length `d + 1`) and the
//! memory estimate; `verdict` is `null`. It is what a preset or a
//! calibration resolves to, checked in seconds where the mrDMD would take
//! minutes.

use std::path::Path;

use serde_json::json;

use crate::commands::detect::{DetectRunArgs, Prepared};
use crate::io;

/// Writes the plan of `prepared` into the locked directory `out`.
pub fn write_plan(prepared: &Prepared, opts: &DetectRunArgs, out: &Path) -> anyhow::Result<()> {
    let p = &prepared.protocol;
    let delay = p.delay();
    let windows: Vec<_> = prepared
        .specs
        .iter()
        .map(|s| json!({ "window": s.index, "start": s.start, "samples": s.len }))
        .collect();
    let memory = prepared.memory_estimate()?;
    let summary = json!({
        "gearscope_version": env!("CARGO_PKG_VERSION"),
        "command": "detect",
        "dry_run": true,
        "input": prepared.signal.info(),
        "parameters": {
            "delay": delay,
            "max_level_requested": p.max_level_requested,
            "max_cycles": p.options.max_cycles,
            "svd_rank": p.svd_rank,
            "snapshot": p.options.snapshot,
            "dt": p.dt,
            "dt_source": p.dt_source,
            "engine": p.engine,
            "window": p.window,
            "hop": p.hop,
            "teeth": p.teeth,
            "samples_per_rev": p.samples_per_rev,
            "preset": opts.protocol.preset,
            "calibration_file": opts.calibration.as_ref().map(|c| c.display().to_string()),
            "sources": p.sources,
        },
        "plan": {
            "windows": windows,
            "unanalysed_tail_samples": prepared.unanalysed,
            "snapshots": p.window.saturating_sub(delay),
            "snapshot_length": delay + 1,
            "memory_estimate_bytes": memory,
        },
        "verdict": null,
        "verdict_reason": "dry run: the protocol is resolved and the windows planned; no mrDMD was run",
        "outputs": ["summary.json"],
    });
    io::remove_previous(&out.join("summary.json"))?;
    io::write_json(out.join("summary.json"), &summary)?;
    eprintln!(
        "wrote {} (dry run: {} window{} of {} samples, delay {}, max_level {}; no mrDMD)",
        out.display(),
        prepared.specs.len(),
        if prepared.specs.len() == 1 { "" } else { "s" },
        p.window,
        delay,
        p.max_level_requested
    );
    Ok(())
}
