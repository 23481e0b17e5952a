//! The fuzz targets' entry points: one function per parser gearscope has,
//! taking raw bytes, shared by the structure-aware `proptest` fuzzing in
//! `crates/gearscope/tests/fuzz.rs` and the coverage-guided AFL++ binaries
//! of the `fuzz/` crate, so both exercise exactly the same code.
//!
//! Each target parses the bytes as one format and then does what the
//! command does with the result right after (column selection, the torque
//! channel, the protocol a calibration implies, the memory check). An
//! accepted input is `Ok`; a rejected one is a [`Rejection`], whose message
//! must be one sentence ([`one_sentence`]). [`check`] turns a rejection
//! whose message is not one sentence into an `Err` describing the defect,
//! which the AFL binaries turn into a crash. A panic is always a defect.
//!
//! This module is not used by the commands; it is public for the fuzzers.

use std::path::{Path, PathBuf};

use clap::Parser as _;

/// A rejection: the message the user would see, and the path it names.
#[derive(Debug, Clone)]
pub struct Rejection {
    /// The error message (one sentence when the reader is correct).
    pub message: String,
    /// The file's path inside the message (not counted in its length).
    pub path: PathBuf,
}

/// The longest error message accepted, not counting the file's path.
pub const MAX_MESSAGE: usize = 600;

/// Every target's name, as `scripts/fuzz_afl.sh` and the `fuzz/` binaries use it.
pub const TARGETS: &[&str] = &[
    "text",
    "npy",
    "wav",
    "gzip",
    "openfast-out",
    "openfast-outb",
    "torque-csv",
    "calibration-json",
    "summary-json",
    "checkpoint-jsonl",
    "mat",
    "hdf5",
    "tdms",
    "parquet",
    "phm09",
];

/// Runs the target `name` on `bytes`; `scratch` is a directory for the
/// readers that take a path. Panics on an unknown target name.
pub fn run(name: &str, bytes: &[u8], scratch: &Path) -> Result<(), Rejection> {
    match name {
        // the extension changes the decision between CSV and text
        "text" => table(bytes, "x.csv").and_then(|()| table(bytes, "x.txt")),
        "npy" => table(bytes, "x.npy"),
        "wav" => table(bytes, "x.wav"),
        "gzip" => table(bytes, "x.csv.gz"),
        "openfast-out" => torque(bytes, scratch, "torque.out"),
        "openfast-outb" => torque(bytes, scratch, "torque.outb"),
        "torque-csv" => torque(bytes, scratch, "torque.csv"),
        "calibration-json" => calibration(bytes, scratch),
        "summary-json" => detect_summary(bytes, scratch),
        "checkpoint-jsonl" => checkpoint(bytes),
        "mat" => table(bytes, "x.mat"),
        // a v7.3 `.mat` and a plain `.h5` take the same reader
        "hdf5" => table(bytes, "x.h5"),
        "tdms" => table(bytes, "x.tdms"),
        "parquet" => table(bytes, "x.parquet"),
        "phm09" => phm09(bytes),
        other => panic!("no fuzz target {other:?}; the targets are {TARGETS:?}"),
    }
}

/// Runs the target and checks its rejection: `Err` describes a defect (an
/// error message that is not one sentence). Panics pass through.
pub fn check(name: &str, bytes: &[u8], scratch: &Path) -> Result<(), String> {
    match run(name, bytes, scratch) {
        Ok(()) => Ok(()),
        Err(r) => one_sentence(&r.message, &r.path),
    }
}

/// Checks that an error message is one sentence: one line, printable, at
/// most [`MAX_MESSAGE`] characters beside the file's path.
pub fn one_sentence(msg: &str, path: &Path) -> Result<(), String> {
    let rest = msg.replace(&path.display().to_string(), "");
    if msg.trim().is_empty() {
        return Err("an empty error message".into());
    }
    if let Some(c) = msg.chars().find(|c| c.is_control()) {
        return Err(format!(
            "the error message holds the control character {c:?}: {msg:?}"
        ));
    }
    if rest.chars().count() > MAX_MESSAGE {
        return Err(format!(
            "an error message of {} characters: {:?}…",
            rest.chars().count(),
            msg.chars().take(200).collect::<String>()
        ));
    }
    Ok(())
}

fn reject(message: String, path: &Path) -> Rejection {
    Rejection {
        message,
        path: path.to_path_buf(),
    }
}

/// The table readers under the file name `name` (its extension counts),
/// then what every command does next: choose a column.
fn table(bytes: &[u8], name: &str) -> Result<(), Rejection> {
    let path = PathBuf::from(name);
    let table =
        super::parse_table(&path, bytes.to_vec()).map_err(|e| reject(e.to_string(), &path))?;
    for s in [None, Some("acc"), Some("1"), Some("ACC")] {
        let sel = s.map(|s| s.parse::<super::ColumnSel>().expect("a valid selection"));
        match table.clone().into_signal(sel.as_ref()) {
            Ok(sig) => {
                let _ = sig.sample_interval();
                let _ = sig.info();
            }
            // a selection that does not fit is normal; a message that is
            // not one sentence is handed on, so that `check` reports it
            Err(e) => {
                if one_sentence(&e.to_string(), &path).is_err() {
                    return Err(reject(e.to_string(), &path));
                }
            }
        }
    }
    Ok(())
}

/// Writes `bytes` to `scratch/name` for the readers that take a path.
fn scratch_file(scratch: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, Rejection> {
    let p = scratch.join(name);
    std::fs::write(&p, bytes)
        .map_err(|e| reject(format!("cannot write {}: {e}", p.display()), &p))?;
    Ok(p)
}

/// OpenFAST `.out`/`.outb` and torque CSV, then the torque channel and unit.
fn torque(bytes: &[u8], scratch: &Path, name: &str) -> Result<(), Rejection> {
    let p = scratch_file(scratch, name, bytes)?;
    gearsim::torque::read_torque(&p, None).map_err(|e| reject(e.to_string(), &p))?;
    Ok(())
}

#[derive(clap::Parser)]
struct Cli {
    #[command(flatten)]
    protocol: crate::protocol::ProtocolArgs,
}

/// A gear-like signal of `n` samples, with `t` and `angle_deg`.
fn signal(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.5).collect();
    let a: Vec<f64> = (0..n).map(|k| k as f64 * 0.9).collect();
    let acc: Vec<f64> = (0..n)
        .map(|k| (k as f64 / 4.0).sin() + if k % 40 == 0 { 0.3 } else { 0.0 })
        .collect();
    (t, a, acc)
}

/// `detect --calibration`: the file, the verdict, the protocol it implies
/// for a 3000-sample signal, the windows, the memory check.
fn calibration(bytes: &[u8], scratch: &Path) -> Result<(), Rejection> {
    let p = scratch_file(scratch, "calibration.json", bytes)?;
    let err = |e: anyhow::Error| reject(format!("{e:#}"), &p);
    let cal = crate::commands::detect::read_calibration(&p).map_err(err)?;
    let _ = cal.verdict(1.0);
    let _ = cal.threshold_at(0.05);
    let (t, a, acc) = signal(3000);
    let sig = super::Signal {
        path: PathBuf::from("s.csv"),
        format: super::Format::Csv,
        values: acc,
        name: "acc".into(),
        index: 2,
        columns: vec!["t".into(), "angle_deg".into(), "acc".into()],
        t: Some(t),
        angle_deg: Some(a),
        sample_rate: None,
    };
    let args = Cli::parse_from(["x"]).protocol;
    let protocol = args
        .resolve(&sig, cal.configuration.as_ref())
        .map_err(err)?;
    let _ = crate::recording::windows(sig.len(), protocol.window, protocol.hop);
    crate::memory::check_detect(protocol.window, &protocol.options, &protocol.engine, None)
        .map_err(err)?;
    Ok(())
}

/// A `detect` summary given to `calibrate`.
fn detect_summary(bytes: &[u8], scratch: &Path) -> Result<(), Rejection> {
    let p = scratch_file(scratch, "summary.json", bytes)?;
    crate::commands::calibrate::read_detect_summary(&p)
        .map_err(|e| reject(format!("{e:#}"), &p))?;
    Ok(())
}

/// `evaluate`'s checkpoint lines: infallible by design (unreadable lines
/// are counted, never an error), so the target checks the count.
fn checkpoint(bytes: &[u8]) -> Result<(), Rejection> {
    let text = String::from_utf8_lossy(bytes);
    let (kept, skipped) = crate::evaluate::read_checkpoint(&text, "fp");
    assert!(
        kept.len() + skipped <= text.lines().count(),
        "read_checkpoint counted {} outcomes and {skipped} skipped lines in {} lines",
        kept.len(),
        text.lines().count()
    );
    Ok(())
}

/// `--layout phm09`: the table, the layout's names, then `--column acc2`.
fn phm09(bytes: &[u8]) -> Result<(), Rejection> {
    let path = PathBuf::from("Spur 1 30hz High 1.txt");
    let err = |e: super::IoError| reject(e.to_string(), &path);
    let table = super::parse_table(&path, bytes.to_vec()).map_err(err)?;
    let table = super::apply_phm09_layout(table).map_err(err)?;
    let sel = "acc2"
        .parse::<super::ColumnSel>()
        .expect("a valid selection");
    let sig = table.into_signal(Some(&sel)).map_err(err)?;
    let _ = sig.info();
    Ok(())
}
