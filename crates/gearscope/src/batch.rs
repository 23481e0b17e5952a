//! The results table of `gearscope batch` (issue 24): one [`Row`] per
//! recording and channel, built from the `summary.json` that `detect`
//! wrote for it ([`Row::from_summary`]) or from the one sentence that
//! explains why it has none; written as Parquet (`results.parquet`, the
//! `parquet` crate's Arrow writer, Snappy-compressed) and as a CSV twin
//! (`results.csv`), both atomically ([`crate::io::atomic`]).
//!
//! The checkpoint `DIR/.batch.partial.jsonl` holds one [`CheckpointLine`]
//! per finished recording (its key and its row), appended as soon as the
//! recording is done, so that a batch killed halfway and started again
//! skips what is complete ([`read_checkpoint`]).
//!
//! # Columns
//! See [`COLUMNS`]; a missing value is a Parquet null and an empty CSV
//! cell; `error` is the empty string for a recording that was analysed.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::io::{self, IoError};

/// One row of the results table: one channel of one recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The recording's path, as found from the inputs.
    pub recording: String,
    /// The analysed column (its header name, or its index).
    pub channel: String,
    /// BLAKE3 of the file's bytes (hex; empty when the file cannot be read).
    pub content_hash: String,
    /// Samples of the channel.
    pub samples: Option<u64>,
    /// The resolved detector parameters (`summary.json`'s `parameters`) as
    /// JSON; for a recording that failed before they were resolved, the
    /// options that were asked for.
    pub parameters: String,
    /// The damage index (the largest of the windows').
    pub damage_index: Option<f64>,
    /// The calibrated threshold, when a calibration matched.
    pub threshold: Option<f64>,
    /// `healthy`, `damaged`, `uncalibrated` or `unavailable`.
    pub verdict: Option<String>,
    /// Why (`summary.json`'s `verdict_reason`).
    pub verdict_reason: Option<String>,
    /// The located angle of the damage in degrees of the gear (the first
    /// window whose events repeat once per revolution).
    pub located_angle_deg: Option<f64>,
    /// Whether the events repeat once per revolution (in any window).
    pub periodic: Option<bool>,
    /// Events over all windows.
    pub event_count: Option<u64>,
    /// The sample (in the recording) of the event of the largest strength.
    pub strongest_event_sample: Option<u64>,
    /// Its angle in degrees of the gear, when known.
    pub strongest_event_angle_deg: Option<f64>,
    /// Its strength.
    pub strongest_event_strength: Option<f64>,
    /// Windows analysed.
    pub windows: Option<u64>,
    /// Wall-clock seconds of this recording (reading to summary).
    pub run_time_seconds: f64,
    /// The engine's estimate of the mrDMD's peak memory (bytes, one window).
    pub memory_estimate_bytes: Option<u64>,
    /// The batch process's peak resident set size (`VmHWM`) when this
    /// recording finished: a high-water mark of every recording run so far
    /// and of those running beside it, not this recording's own peak.
    pub process_peak_rss_bytes: Option<u64>,
    /// The gearscope version that computed the row.
    pub gearscope_version: String,
    /// The recording's output directory, relative to `--out`.
    pub output_dir: String,
    /// One sentence when the recording failed, else empty.
    pub error: String,
}

/// The columns of the table, in order, with their Arrow types.
pub const COLUMNS: &[(&str, DataType)] = &[
    ("recording", DataType::Utf8),
    ("channel", DataType::Utf8),
    ("content_hash", DataType::Utf8),
    ("samples", DataType::UInt64),
    ("parameters", DataType::Utf8),
    ("damage_index", DataType::Float64),
    ("threshold", DataType::Float64),
    ("verdict", DataType::Utf8),
    ("verdict_reason", DataType::Utf8),
    ("located_angle_deg", DataType::Float64),
    ("periodic", DataType::Boolean),
    ("event_count", DataType::UInt64),
    ("strongest_event_sample", DataType::UInt64),
    ("strongest_event_angle_deg", DataType::Float64),
    ("strongest_event_strength", DataType::Float64),
    ("windows", DataType::UInt64),
    ("run_time_seconds", DataType::Float64),
    ("memory_estimate_bytes", DataType::UInt64),
    ("process_peak_rss_bytes", DataType::UInt64),
    ("gearscope_version", DataType::Utf8),
    ("output_dir", DataType::Utf8),
    ("error", DataType::Utf8),
];

/// What identifies a recording's result besides the code: its bytes, its
/// channel and the options (see `commands::batch`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Key {
    /// [`Row::content_hash`].
    pub content_hash: String,
    /// [`Row::channel`].
    pub channel: String,
    /// BLAKE3 of the options' JSON.
    pub options: String,
    /// The gearscope version.
    pub version: String,
}

/// One line of the checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointLine {
    /// What the row was computed from.
    pub key: Key,
    /// The row.
    pub row: Row,
}

/// The rows of a checkpoint's text by key (a later line replaces an
/// earlier one), and how many lines were unreadable (a torn last line of a
/// killed run).
pub fn read_checkpoint(text: &str) -> (HashMap<Key, Row>, usize) {
    let mut out = HashMap::new();
    let mut skipped = 0;
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        match serde_json::from_str::<CheckpointLine>(line) {
            Ok(c) => {
                out.insert(c.key, c.row);
            }
            Err(_) => skipped += 1,
        }
    }
    (out, skipped)
}

impl Row {
    /// A row without results: `error` is the sentence of a recording that
    /// failed (empty until then); [`Row::fill_from_summary`] adds the results.
    pub fn new(
        recording: String,
        channel: String,
        content_hash: String,
        parameters: String,
        output_dir: String,
        error: String,
    ) -> Row {
        Row {
            recording,
            channel,
            content_hash,
            samples: None,
            parameters,
            damage_index: None,
            threshold: None,
            verdict: None,
            verdict_reason: None,
            located_angle_deg: None,
            periodic: None,
            event_count: None,
            strongest_event_sample: None,
            strongest_event_angle_deg: None,
            strongest_event_strength: None,
            windows: None,
            run_time_seconds: 0.0,
            memory_estimate_bytes: None,
            process_peak_rss_bytes: None,
            gearscope_version: env!("CARGO_PKG_VERSION").to_string(),
            output_dir,
            error,
        }
    }

    /// Fills the result columns from a `detect` summary (one window or
    /// several: the `windows` array is in both).
    pub fn fill_from_summary(&mut self, summary: &Value) {
        self.samples = summary["recording"]["samples"].as_u64();
        self.parameters = summary["parameters"].to_string();
        self.damage_index = summary["damage_index"].as_f64();
        self.threshold = summary["threshold"].as_f64();
        self.verdict = summary["verdict"].as_str().map(String::from);
        self.verdict_reason = summary["verdict_reason"].as_str().map(String::from);
        let windows = summary["windows"].as_array().cloned().unwrap_or_default();
        self.windows = Some(windows.len() as u64);
        let periodic: Vec<bool> = windows
            .iter()
            .filter_map(|w| w["detection"]["periodic"].as_bool())
            .collect();
        self.periodic = (!periodic.is_empty()).then(|| periodic.iter().any(|&p| p));
        self.located_angle_deg = windows
            .iter()
            .filter(|w| w["detection"]["periodic"] == Value::Bool(true))
            .find_map(|w| w["detection"]["location_deg"].as_f64());
        let events: Vec<&Value> = windows
            .iter()
            .filter_map(|w| w["events"].as_array())
            .flatten()
            .collect();
        self.event_count = Some(events.len() as u64);
        let strongest = events
            .iter()
            .filter(|e| e["strength"].as_f64().is_some())
            .max_by(|a, b| {
                let (x, y) = (a["strength"].as_f64(), b["strength"].as_f64());
                x.unwrap_or(f64::NEG_INFINITY)
                    .total_cmp(&y.unwrap_or(f64::NEG_INFINITY))
            });
        self.strongest_event_sample = strongest.and_then(|e| e["sample"].as_u64());
        self.strongest_event_angle_deg = strongest.and_then(|e| e["angle_deg"].as_f64());
        self.strongest_event_strength = strongest.and_then(|e| e["strength"].as_f64());
    }

    /// `true` when the recording was analysed.
    pub fn is_ok(&self) -> bool {
        self.error.is_empty()
    }
}

fn strings(rows: &[Row], f: impl Fn(&Row) -> Option<&str>) -> ArrayRef {
    Arc::new(rows.iter().map(f).collect::<StringArray>())
}
fn floats(rows: &[Row], f: impl Fn(&Row) -> Option<f64>) -> ArrayRef {
    Arc::new(rows.iter().map(f).collect::<Float64Array>())
}
fn ints(rows: &[Row], f: impl Fn(&Row) -> Option<u64>) -> ArrayRef {
    Arc::new(rows.iter().map(f).collect::<UInt64Array>())
}

/// The rows as one Arrow record batch of [`COLUMNS`].
pub fn record_batch(rows: &[Row]) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let arrays: Vec<ArrayRef> = vec![
        strings(rows, |r| Some(r.recording.as_str())),
        strings(rows, |r| Some(r.channel.as_str())),
        strings(rows, |r| Some(r.content_hash.as_str())),
        ints(rows, |r| r.samples),
        strings(rows, |r| Some(r.parameters.as_str())),
        floats(rows, |r| r.damage_index),
        floats(rows, |r| r.threshold),
        strings(rows, |r| r.verdict.as_deref()),
        strings(rows, |r| r.verdict_reason.as_deref()),
        floats(rows, |r| r.located_angle_deg),
        Arc::new(rows.iter().map(|r| r.periodic).collect::<BooleanArray>()),
        ints(rows, |r| r.event_count),
        ints(rows, |r| r.strongest_event_sample),
        floats(rows, |r| r.strongest_event_angle_deg),
        floats(rows, |r| r.strongest_event_strength),
        ints(rows, |r| r.windows),
        floats(rows, |r| Some(r.run_time_seconds)),
        ints(rows, |r| r.memory_estimate_bytes),
        ints(rows, |r| r.process_peak_rss_bytes),
        strings(rows, |r| Some(r.gearscope_version.as_str())),
        strings(rows, |r| Some(r.output_dir.as_str())),
        strings(rows, |r| Some(r.error.as_str())),
    ];
    let fields: Vec<Field> = COLUMNS
        .iter()
        .map(|(name, ty)| Field::new(*name, ty.clone(), true))
        .collect();
    RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
}

/// Writes the rows as a Parquet file (Snappy), atomically.
pub fn write_parquet(path: &Path, rows: &[Row]) -> Result<(), IoError> {
    use parquet::arrow::ArrowWriter;
    use parquet::basic::Compression;
    use parquet::file::properties::WriterProperties;
    let invalid = |reason: String| IoError::InvalidData {
        path: path.to_path_buf(),
        reason,
    };
    let batch =
        record_batch(rows).map_err(|e| invalid(format!("the table is inconsistent ({e})")))?;
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .build();
    let mut bytes = Vec::new();
    let mut w = ArrowWriter::try_new(&mut bytes, batch.schema(), Some(props))
        .map_err(|e| invalid(format!("the Parquet writer refused the schema ({e})")))?;
    w.write(&batch)
        .and_then(|_| w.close().map(|_| ()))
        .map_err(|e| invalid(format!("the Parquet writer failed ({e})")))?;
    io::write_atomic(path, &bytes)
}

/// Writes the rows as CSV with a header of [`COLUMNS`], atomically (floats
/// in Rust's shortest round-trip form, missing values as empty cells).
pub fn write_csv(path: &Path, rows: &[Row]) -> Result<(), IoError> {
    fn o<T: ToString>(v: &Option<T>) -> String {
        v.as_ref().map(|x| x.to_string()).unwrap_or_default()
    }
    io::write_atomic_with(path, |w| {
        let mut cw = csv::Writer::from_writer(w);
        cw.write_record(COLUMNS.iter().map(|c| c.0))
            .map_err(std::io::Error::other)?;
        for r in rows {
            cw.write_record([
                r.recording.clone(),
                r.channel.clone(),
                r.content_hash.clone(),
                o(&r.samples),
                r.parameters.clone(),
                o(&r.damage_index),
                o(&r.threshold),
                o(&r.verdict),
                o(&r.verdict_reason),
                o(&r.located_angle_deg),
                o(&r.periodic),
                o(&r.event_count),
                o(&r.strongest_event_sample),
                o(&r.strongest_event_angle_deg),
                o(&r.strongest_event_strength),
                o(&r.windows),
                r.run_time_seconds.to_string(),
                o(&r.memory_estimate_bytes),
                o(&r.process_peak_rss_bytes),
                r.gearscope_version.clone(),
                r.output_dir.clone(),
                r.error.clone(),
            ])
            .map_err(std::io::Error::other)?;
        }
        cw.flush()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_fills_the_result_columns() {
        let summary = serde_json::json!({
            "recording": {"samples": 100},
            "parameters": {"delay": 80},
            "damage_index": 12.5,
            "threshold": 9.0,
            "verdict": "damaged",
            "verdict_reason": "above",
            "windows": [
                {"detection": {"periodic": false, "location_deg": 10.0},
                 "events": [{"sample": 3, "strength": 1.0, "angle_deg": null}]},
                {"detection": {"periodic": true, "location_deg": 68.5},
                 "events": [{"sample": 70, "strength": 4.0, "angle_deg": 68.0},
                            {"sample": 90, "strength": 2.0, "angle_deg": 88.0}]}
            ]
        });
        let mut r = Row::new(
            "a".into(),
            "acc".into(),
            "h".into(),
            "{}".into(),
            "a".into(),
            String::new(),
        );
        r.fill_from_summary(&summary);
        assert_eq!(r.samples, Some(100));
        assert_eq!(r.parameters, r#"{"delay":80}"#);
        assert_eq!(r.damage_index, Some(12.5));
        assert_eq!(r.verdict.as_deref(), Some("damaged"));
        assert_eq!(r.periodic, Some(true));
        assert_eq!(r.located_angle_deg, Some(68.5));
        assert_eq!(r.event_count, Some(3));
        assert_eq!(r.strongest_event_sample, Some(70));
        assert_eq!(r.strongest_event_angle_deg, Some(68.0));
        assert_eq!(r.windows, Some(2));
        let batch = record_batch(&[r.clone(), r]).unwrap();
        assert_eq!(batch.num_columns(), COLUMNS.len());
        assert_eq!(batch.num_rows(), 2);
    }

    #[test]
    fn a_torn_checkpoint_line_is_skipped() {
        let r = Row::new(
            "a".into(),
            "acc".into(),
            "h".into(),
            "{}".into(),
            "a".into(),
            String::new(),
        );
        let key = Key {
            content_hash: "h".into(),
            channel: "acc".into(),
            options: "o".into(),
            version: "v".into(),
        };
        let line = serde_json::to_string(&CheckpointLine {
            key: key.clone(),
            row: r.clone(),
        })
        .unwrap();
        let text = format!("{line}\n{}", &line[..line.len() / 2]);
        let (rows, skipped) = read_checkpoint(&text);
        assert_eq!(skipped, 1);
        assert_eq!(rows.get(&key), Some(&r));
    }
}
