//! The native half of `gearscope.fleet` (`gearscope batch` on Dask
//! distributed): the same [`gearscope::commands::batch::Job`] the command
//! line runs, in four steps a Dask client and its workers call.
//!
//! - [`batch_plan`] (client): checks the options, locks `--out`, expands
//!   the inputs into units and says which rows the checkpoint already holds;
//! - [`batch_run_unit`] (worker): one unit -> its row, with the GIL
//!   released during the computation;
//! - [`batch_record`] (client): appends a finished row to
//!   `DIR/.batch.partial.jsonl`, the CLI's checkpoint line;
//! - [`batch_write`] (client): `results.parquet`, `results.csv` and
//!   `batch.json` through the CLI's writers; [`batch_release`] unlocks.
//!
//! Options travel as `gearscope batch`'s own argument list (parsed by the
//! CLI's clap definition), units, keys and rows as JSON text (serde_json
//! with `float_roundtrip`: floats cross unchanged), so the CLI and Dask
//! rows, keys and tables are the same bit for bit.
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

use gearscope::batch::{CheckpointLine, Key, Row};
use gearscope::commands::batch::{parse_args, Budget, Finished, Job, Unit};
use gearscope::out_lock::OutLock;
use pyo3::prelude::*;
use serde_json::{json, Value};

use crate::error::value_error as err;

/// The output directories this process has locked ([`batch_plan`]), until
/// [`batch_release`].
fn locks() -> &'static Mutex<HashMap<PathBuf, OutLock>> {
    static LOCKS: OnceLock<Mutex<HashMap<PathBuf, OutLock>>> = OnceLock::new();
    LOCKS.get_or_init(|| Mutex::new(HashMap::new()))
}

/// The memory budget of this (worker) process, shared by the recordings it
/// runs at once: the first call's limit.
fn budget(limit: Option<f64>) -> &'static Budget {
    static BUDGET: OnceLock<Budget> = OnceLock::new();
    BUDGET.get_or_init(|| Budget::new(limit))
}

fn job_of(argv: Vec<String>) -> PyResult<Job> {
    let args = parse_args(argv).map_err(err)?;
    Job::new(args).map_err(err)
}

/// Plans `gearscope batch ARGV` (`argv[0]` a program name) and locks its
/// `--out` for this process. Returns JSON text: `options`, `checkpoint`,
/// `torn` (unreadable checkpoint lines), `memory_budget_bytes` and
/// `units`, each `{"unit": <JSON text for batch_run_unit>, "key": <JSON
/// text for batch_record>, "row": the checkpoint's row or null, "empty_row":
/// the row without results}`.
#[pyfunction]
fn batch_plan(py: Python<'_>, argv: Vec<String>) -> PyResult<String> {
    let mut job = job_of(argv)?;
    let out = job.args.out.clone();
    let lock = OutLock::acquire(&out).map_err(err)?;
    let planned = py.detach(|| -> Result<String, String> {
        job.plan().map_err(|e| gearscope::commands::message(&e))?;
        let (rows, torn) = job.resume();
        let units: Vec<Value> = job
            .units
            .iter()
            .zip(rows)
            .map(|(u, row)| {
                Ok(json!({
                    "unit": serde_json::to_string(u)?,
                    "key": serde_json::to_string(&job.key_of(u))?,
                    "row": row,
                    "empty_row": job.empty_row(u),
                }))
            })
            .collect::<serde_json::Result<_>>()
            .map_err(|e| e.to_string())?;
        Ok(json!({
            "options": job.options,
            "checkpoint": job.checkpoint_path().display().to_string(),
            "torn": torn,
            "memory_budget_bytes": job.limit,
            "units": units,
        })
        .to_string())
    });
    match planned {
        Ok(text) => {
            locks()
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .insert(out, lock);
            Ok(text)
        }
        Err(e) => Err(err(e)),
    }
}

/// Runs one unit of `batch_plan`'s (`unit`: its JSON text) into
/// `--out/<dir>/` as `gearscope batch` does, the GIL released; returns the
/// row as JSON text. A recording that fails is a row with its sentence, not
/// an exception. `memory_limit` (bytes, e.g. the Dask worker's) lowers the
/// process's memory budget.
#[pyfunction]
#[pyo3(signature = (argv, unit, memory_limit=None))]
fn batch_run_unit(
    py: Python<'_>,
    argv: Vec<String>,
    unit: String,
    memory_limit: Option<f64>,
) -> PyResult<String> {
    let job = job_of(argv)?;
    let unit: Unit = serde_json::from_str(&unit)
        .map_err(|e| err(format!("the unit is not one of batch_plan's ({e})")))?;
    let limit = match (job.limit, memory_limit) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    let row = py.detach(|| job.analyse(&unit, budget(limit)));
    serde_json::to_string(&row).map_err(err)
}

/// Appends a finished row (`row`: JSON text) under its key (`key`: JSON
/// text of `batch_plan`) to the checkpoint file, one line in one write.
#[pyfunction]
fn batch_record(checkpoint: PathBuf, key: String, row: String) -> PyResult<()> {
    let key: Key =
        serde_json::from_str(&key).map_err(|e| err(format!("the key is not a batch key ({e})")))?;
    let row: Row =
        serde_json::from_str(&row).map_err(|e| err(format!("the row is not a batch row ({e})")))?;
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&checkpoint)
        .map_err(|e| {
            err(format!(
                "cannot open the checkpoint {}: {e}",
                checkpoint.display()
            ))
        })?;
    gearscope::io::append_json_line(&Mutex::new(file), &CheckpointLine { key, row }, &checkpoint);
    Ok(())
}

/// Writes the table of `rows` (JSON text each, in `batch_plan`'s order) as
/// `gearscope batch` does: results.parquet, results.csv, then batch.json
/// with `info` (JSON text: `command`, `reused`, `computed`, `jobs`,
/// `wall_seconds`, and any further keys, which are added to batch.json).
#[pyfunction]
fn batch_write(py: Python<'_>, argv: Vec<String>, rows: Vec<String>, info: String) -> PyResult<()> {
    let job = job_of(argv)?;
    let rows: Vec<Row> = rows
        .iter()
        .map(|r| serde_json::from_str(r))
        .collect::<serde_json::Result<_>>()
        .map_err(|e| err(format!("a row is not a batch row ({e})")))?;
    let Value::Object(mut extra) = serde_json::from_str(&info).map_err(err)? else {
        return Err(err("info is not a JSON object"));
    };
    let mut take = |k: &str| extra.remove(k).unwrap_or(Value::Null);
    let command = serde_json::from_value(take("command")).unwrap_or_default();
    let reused = take("reused").as_u64().unwrap_or(0) as usize;
    let computed = take("computed").as_u64().unwrap_or(0) as usize;
    let jobs = take("jobs").as_u64().unwrap_or(0) as usize;
    let wall_seconds = take("wall_seconds").as_f64().unwrap_or(0.0);
    let stages = match take("stages") {
        Value::Null => json!([]),
        v => v,
    };
    let info = Finished {
        command,
        reused,
        computed,
        jobs,
        wall_seconds,
        stages,
        extra,
    };
    py.detach(|| job.write_tables(&rows, info))
        .map_err(|e| err(gearscope::commands::message(&e)))
}

/// Unlocks the `--out` of `gearscope batch ARGV` that [`batch_plan`] locked
/// (nothing when it is not locked by this process).
#[pyfunction]
fn batch_release(argv: Vec<String>) -> PyResult<()> {
    let args = parse_args(argv).map_err(err)?;
    locks()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .remove(&args.out);
    Ok(())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(batch_plan, m)?)?;
    m.add_function(wrap_pyfunction!(batch_run_unit, m)?)?;
    m.add_function(wrap_pyfunction!(batch_record, m)?)?;
    m.add_function(wrap_pyfunction!(batch_write, m)?)?;
    m.add_function(wrap_pyfunction!(batch_release, m)?)?;
    Ok(())
}
