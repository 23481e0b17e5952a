//! `gearscope batch` end to end (issue 24): rows for good and broken
//! recordings, the table against the per-recording `detect` summaries,
//! glob and directory inputs, channels, resumption after a deleted output
//! and after a kill, a second concurrent batch refused, the Parquet file
//! read back with its column types.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use arrow_array::{Array, BooleanArray, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::DataType;
use common::run;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gearscope"))
}

/// Runs gearscope: (exit code, stderr).
fn run_code(args: &[&str]) -> (i32, String) {
    let out = bin().args(args).output().expect("run gearscope");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A simulator recording taken every 4th sample (10051 samples of t,
/// angle_deg, acc over 3 revolutions: the evaluation grid's configuration,
/// so the built-in calibration gives a verdict), cut to `keep` rows.
fn simulated(dir: &Path, name: &str, seed: &str, crack: bool, keep: usize) -> PathBuf {
    let full = dir.join(format!("{name}.full.csv"));
    let mut args = vec![
        "simulate",
        "--wind",
        "13",
        "--seed",
        seed,
        "--out",
        full.to_str().unwrap(),
    ];
    if crack {
        args.push("--crack");
    }
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&full).unwrap();
    std::fs::remove_file(&full).unwrap();
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for l in lines.step_by(4).take(keep) {
        out.push_str(l);
        out.push('\n');
    }
    let path = dir.join(format!("{name}.csv"));
    std::fs::write(&path, out).unwrap();
    path
}

/// The recordings every test copies from (made once per test process).
struct Fixtures {
    healthy: PathBuf,
    cracked: PathBuf,
    short: [PathBuf; 4],
    two_channels: PathBuf,
}

fn fixtures() -> &'static Fixtures {
    static F: OnceLock<Fixtures> = OnceLock::new();
    F.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("batch-fixtures");
        std::fs::create_dir_all(&dir).unwrap();
        let healthy = simulated(&dir, "healthy", "4242", false, 10051);
        let cracked = simulated(&dir, "cracked", "4243", true, 10051);
        let short = ["4301", "4302", "4303", "4304"]
            .map(|s| simulated(&dir, &format!("short{s}"), s, s == "4302", 3000));
        // t, angle_deg, a1 (the healthy acc), a2 (the cracked acc)
        let h = std::fs::read_to_string(&healthy).unwrap();
        let c = std::fs::read_to_string(&cracked).unwrap();
        let mut two = String::from("t,angle_deg,a1,a2\n");
        for (lh, lc) in h.lines().skip(1).zip(c.lines().skip(1)) {
            let fh: Vec<&str> = lh.split(',').collect();
            let fc: Vec<&str> = lc.split(',').collect();
            two.push_str(&format!("{},{},{},{}\n", fh[0], fh[1], fh[2], fc[2]));
        }
        let two_channels = dir.join("two.csv");
        std::fs::write(&two_channels, two).unwrap();
        Fixtures {
            healthy,
            cracked,
            short,
            two_channels,
        }
    })
}

fn copy(from: &Path, to: &Path) -> PathBuf {
    std::fs::create_dir_all(to.parent().unwrap()).unwrap();
    std::fs::copy(from, to).unwrap();
    to.to_path_buf()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The table of DIR/results.parquet (one batch; the writer writes one).
fn table(out: &Path) -> RecordBatch {
    let f = std::fs::File::open(out.join("results.parquet")).unwrap();
    let reader = ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap();
    let batches: Vec<RecordBatch> = reader.map(|b| b.unwrap()).collect();
    assert_eq!(batches.len(), 1);
    batches.into_iter().next().unwrap()
}

fn col<'a, T: 'static>(t: &'a RecordBatch, name: &str) -> &'a T {
    t.column_by_name(name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .as_any()
        .downcast_ref::<T>()
        .unwrap_or_else(|| {
            panic!(
                "column {name} has type {}",
                t.column_by_name(name).unwrap().data_type()
            )
        })
}

fn strings(t: &RecordBatch, name: &str) -> Vec<String> {
    let c = col::<StringArray>(t, name);
    (0..c.len()).map(|i| c.value(i).to_string()).collect()
}

fn f64s(t: &RecordBatch, name: &str) -> Vec<Option<f64>> {
    let c = col::<Float64Array>(t, name);
    (0..c.len())
        .map(|i| c.is_valid(i).then(|| c.value(i)))
        .collect()
}

fn u64s(t: &RecordBatch, name: &str) -> Vec<Option<u64>> {
    let c = col::<UInt64Array>(t, name);
    (0..c.len())
        .map(|i| c.is_valid(i).then(|| c.value(i)))
        .collect()
}

fn row_of(t: &RecordBatch, recording_suffix: &str, channel: &str) -> usize {
    let recs = strings(t, "recording");
    let chans = strings(t, "channel");
    (0..t.num_rows())
        .find(|&i| recs[i].ends_with(recording_suffix) && chans[i] == channel)
        .unwrap_or_else(|| panic!("no row {recording_suffix} {channel}: {recs:?} {chans:?}"))
}

fn checkpoint_lines(out: &Path) -> usize {
    std::fs::read_to_string(out.join(".batch.partial.jsonl"))
        .unwrap_or_default()
        .lines()
        .count()
}

#[test]
fn good_corrupt_and_truncated_recordings_give_rows_equal_to_detect() {
    let fx = fixtures();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    copy(&fx.healthy, &data.join("healthy.csv"));
    copy(&fx.cracked, &data.join("cracked.csv"));
    // a cell that is not a number in the middle of the file
    let text = std::fs::read_to_string(&fx.short[0]).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<&str> = lines[1500].split(',').collect();
    cells[2] = "x"; // the acc column
    lines[1500] = cells.join(",");
    std::fs::write(data.join("corrupt.csv"), lines.join("\n")).unwrap();
    // an NPY cut short (simulate writes it, half of it is kept)
    let npy = dir.path().join("whole.npy");
    let (ok, _, err) = run(&[
        "simulate",
        "--samples",
        "3000",
        "--out",
        npy.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let bytes = std::fs::read(&npy).unwrap();
    std::fs::write(data.join("truncated.npy"), &bytes[..bytes.len() / 2]).unwrap();

    let out = dir.path().join("out");
    let (code, err) = run_code(&[
        "batch",
        data.to_str().unwrap(),
        "--no-figures",
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "some rows failed: exit 3\n{err}");
    let t = table(&out);
    assert_eq!(t.num_rows(), 4);
    // column types
    let schema = t.schema();
    for (name, ty) in [
        ("recording", DataType::Utf8),
        ("samples", DataType::UInt64),
        ("damage_index", DataType::Float64),
        ("periodic", DataType::Boolean),
        ("event_count", DataType::UInt64),
        ("run_time_seconds", DataType::Float64),
        ("memory_estimate_bytes", DataType::UInt64),
        ("error", DataType::Utf8),
    ] {
        assert_eq!(
            schema.field_with_name(name).unwrap().data_type(),
            &ty,
            "{name}"
        );
    }
    let errors = strings(&t, "error");
    let c = row_of(&t, "corrupt.csv", "");
    assert!(
        errors[c].contains("line 1501") && errors[c].contains("\"x\" is not a number"),
        "{}",
        errors[c]
    );
    let tr = row_of(&t, "truncated.npy", "");
    assert!(
        errors[tr].contains("truncated.npy is not a readable NPY file"),
        "{}",
        errors[tr]
    );
    for e in [&errors[c], &errors[tr]] {
        assert!(!e.contains('\n'), "one line: {e}");
    }
    // the good rows equal their detect summaries, and a separate detect run
    let dirs = strings(&t, "output_dir");
    let index = f64s(&t, "damage_index");
    let threshold = f64s(&t, "threshold");
    let verdict = strings(&t, "verdict");
    let events = u64s(&t, "event_count");
    let samples = u64s(&t, "samples");
    let periodic = col::<BooleanArray>(&t, "periodic");
    for name in ["healthy", "cracked"] {
        let i = row_of(&t, &format!("{name}.csv"), "acc");
        assert_eq!(errors[i], "");
        assert_eq!(dirs[i], name);
        let s = json(&out.join(name).join("summary.json"));
        assert_eq!(index[i], s["damage_index"].as_f64());
        assert_eq!(threshold[i], s["threshold"].as_f64());
        assert!(threshold[i].is_some(), "the built-in calibration matches");
        assert_eq!(verdict[i], s["verdict"].as_str().unwrap());
        assert_eq!(
            events[i],
            Some(s["events"].as_array().unwrap().len() as u64)
        );
        assert_eq!(samples[i], Some(10051));
        assert_eq!(
            periodic.value(i),
            s["detection"]["periodic"].as_bool().unwrap()
        );
        let alone = dir.path().join(format!("detect-{name}"));
        let (ok, _, err) = run(&[
            "detect",
            data.join(format!("{name}.csv")).to_str().unwrap(),
            "--no-figures",
            "--out",
            alone.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        let d = json(&alone.join("summary.json"));
        assert_eq!(
            index[i],
            d["damage_index"].as_f64(),
            "{name}: batch = detect, bit for bit"
        );
        assert_eq!(verdict[i], d["verdict"].as_str().unwrap());
    }
    let h = row_of(&t, "healthy.csv", "acc");
    let k = row_of(&t, "cracked.csv", "acc");
    assert!(
        index[k].unwrap() > index[h].unwrap(),
        "cracked above healthy"
    );
    // calibrated verdicts (which one is the detector's business, not the batch's)
    for i in [h, k] {
        assert!(
            verdict[i] == "healthy" || verdict[i] == "damaged",
            "{}",
            verdict[i]
        );
    }
    assert!(errors.iter().filter(|e| e.is_empty()).count() == 2);
    // the CSV twin holds the same rows
    let mut rdr = csv::Reader::from_path(out.join("results.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 4);
    let hdr = rdr.headers().unwrap().clone();
    let di = hdr.iter().position(|h| h == "damage_index").unwrap();
    let ri = hdr.iter().position(|h| h == "recording").unwrap();
    for (j, r) in rows.iter().enumerate() {
        assert!(r[ri].ends_with(strings(&t, "recording")[j].rsplit('/').next().unwrap()));
        assert_eq!(
            r[di].parse::<f64>().ok(),
            index[j],
            "CSV round-trips the index"
        );
    }
    let b = json(&out.join("batch.json"));
    assert_eq!(b["failed"], 2);
    assert_eq!(b["recordings"], 4);
    // no temporary file or lock left
    for e in std::fs::read_dir(&out).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            !n.ends_with(".gearscope-tmp") && n != ".gearscope.lock",
            "{n}"
        );
    }
}

#[test]
fn glob_and_directory_inputs_with_colliding_stems() {
    let fx = fixtures();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    copy(&fx.short[0], &data.join("a/x.csv"));
    copy(&fx.short[1], &data.join("b/deeper/x.csv"));
    copy(&fx.short[2], &data.join("b/y.csv"));
    std::fs::write(data.join("b/notes.md"), "not a recording").unwrap();
    let small = ["--max-level", "4", "--no-figures"];
    // a directory, recursively
    let out1 = dir.path().join("out1");
    let mut args = vec![
        "batch",
        data.to_str().unwrap(),
        "--out",
        out1.to_str().unwrap(),
    ];
    args.extend(small);
    let (code, err) = run_code(&args);
    assert_eq!(code, 0, "{err}");
    let t1 = table(&out1);
    assert_eq!(t1.num_rows(), 3);
    let mut dirs = strings(&t1, "output_dir");
    dirs.sort();
    assert_eq!(dirs, ["x", "x-2", "y"]);
    for d in &dirs {
        assert!(out1.join(d).join("summary.json").is_file(), "{d}");
    }
    // a quoted glob (expanded by gearscope, not the shell) and a file
    let out2 = dir.path().join("out2");
    let pattern = format!("{}/*/x.csv", data.display());
    let y = data.join("b/y.csv");
    let mut args = vec![
        "batch",
        &pattern,
        y.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
    ];
    args.extend(small);
    let (code, err) = run_code(&args);
    assert_eq!(code, 0, "{err}");
    let t2 = table(&out2);
    // b/deeper/x.csv is not matched by */x.csv
    assert_eq!(t2.num_rows(), 2);
    let recs = strings(&t2, "recording");
    assert!(
        recs.iter().any(|r| r.ends_with("a/x.csv")) && recs.iter().any(|r| r.ends_with("b/y.csv")),
        "{recs:?}"
    );
    // the same recording gives the same row in both batches
    let i1 = row_of(&t1, "b/y.csv", "acc");
    let i2 = row_of(&t2, "b/y.csv", "acc");
    assert_eq!(f64s(&t1, "damage_index")[i1], f64s(&t2, "damage_index")[i2]);
    assert_eq!(
        strings(&t1, "content_hash")[i1],
        strings(&t2, "content_hash")[i2]
    );
    // an --out inside an input directory is not read back as recordings
    let inside = data.join("results");
    let mut args = vec![
        "batch",
        data.to_str().unwrap(),
        "--out",
        inside.to_str().unwrap(),
    ];
    args.extend(small);
    assert_eq!(run_code(&args).0, 0);
    let (code, err) = run_code(&args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(table(&inside).num_rows(), 3);
    // a pattern that matches nothing is one sentence
    let (code, err) = run_code(&[
        "batch",
        "/nonexistent/*.csv",
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("no recording matches /nonexistent/*.csv"),
        "{err}"
    );
}

#[test]
fn channels_are_rows_of_their_own() {
    let fx = fixtures();
    let dir = tempfile::tempdir().unwrap();
    let two = copy(&fx.two_channels, &dir.path().join("two.csv"));
    let one = copy(&fx.healthy, &dir.path().join("healthy.csv"));
    let out = dir.path().join("out");
    let (code, err) = run_code(&[
        "batch",
        two.to_str().unwrap(),
        one.to_str().unwrap(),
        "--channels",
        "a1,a2,acc",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    // two.csv has no acc, healthy.csv no a1/a2: three failed rows
    assert_eq!(code, 3, "{err}");
    let t = table(&out);
    assert_eq!(t.num_rows(), 6);
    let errors = strings(&t, "error");
    let index = f64s(&t, "damage_index");
    let a1 = row_of(&t, "two.csv", "a1");
    let a2 = row_of(&t, "two.csv", "a2");
    let acc = row_of(&t, "healthy.csv", "acc");
    assert_eq!(strings(&t, "output_dir")[a1], "two-a1");
    assert_eq!(strings(&t, "output_dir")[acc], "healthy-acc");
    for i in [a1, a2, acc] {
        assert_eq!(errors[i], "", "row {i}");
    }
    // a1 is the healthy recording's acc (with its t and angle_deg): the same index
    assert_eq!(index[a1], index[acc]);
    assert!(index[a2].unwrap() > index[a1].unwrap());
    let missing = row_of(&t, "two.csv", "acc");
    assert!(
        errors[missing].contains("has no column \"acc\""),
        "{}",
        errors[missing]
    );
    // all: every column but t and angle_deg
    let out_all = dir.path().join("all");
    let (code, err) = run_code(&[
        "batch",
        two.to_str().unwrap(),
        "--channels",
        "all",
        "--no-figures",
        "--out",
        out_all.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let ta = table(&out_all);
    assert_eq!(strings(&ta, "channel"), ["a1", "a2"]);
    assert_eq!(f64s(&ta, "damage_index"), vec![index[a1], index[a2]]);
}

fn three_short(dir: &Path) -> PathBuf {
    let fx = fixtures();
    let data = dir.join("data");
    for (i, f) in fx.short.iter().enumerate().take(3) {
        copy(f, &data.join(format!("r{i}.csv")));
    }
    data
}

fn mtime(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

#[test]
fn a_rerun_recomputes_only_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let data = three_short(dir.path());
    let out = dir.path().join("out");
    let args = [
        "batch",
        data.to_str().unwrap(),
        "--max-level",
        "4",
        "--no-figures",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    let (code, err) = run_code(&args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(checkpoint_lines(&out), 3);
    let before: Vec<_> = ["r0", "r1", "r2"]
        .iter()
        .map(|d| mtime(&out.join(d).join("summary.json")))
        .collect();
    let first = table(&out);
    // a complete batch run again does nothing
    let (code, err) = run_code(&args);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("3 of 3 recordings already done"), "{err}");
    assert_eq!(checkpoint_lines(&out), 3);
    // one row's outputs deleted: only that one is recomputed
    std::fs::remove_dir_all(out.join("r1")).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    let (code, err) = run_code(&args);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("2 of 3 recordings already done"), "{err}");
    assert_eq!(checkpoint_lines(&out), 4, "one line appended");
    assert_eq!(mtime(&out.join("r0").join("summary.json")), before[0]);
    assert_eq!(mtime(&out.join("r2").join("summary.json")), before[2]);
    assert!(out.join("r1").join("summary.json").is_file());
    let again = table(&out);
    assert_eq!(strings(&again, "recording"), strings(&first, "recording"));
    assert_eq!(f64s(&again, "damage_index"), f64s(&first, "damage_index"));
    // other options: everything again
    let mut other = args.to_vec();
    other[3] = "3";
    let (code, err) = run_code(&other);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("already done"), "{err}");
    assert_eq!(checkpoint_lines(&out), 7);
}

#[test]
fn a_killed_batch_finishes_the_rest_when_started_again() {
    let fx = fixtures();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    for (i, f) in fx.short.iter().enumerate() {
        copy(f, &data.join(format!("r{i}.csv")));
    }
    copy(&fx.healthy, &data.join("r4.csv"));
    let out = dir.path().join("out");
    let args = [
        "batch",
        data.to_str().unwrap(),
        "--no-figures",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    let mut child = bin().args(args).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    while checkpoint_lines(&out) < 1 {
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "no recording finished"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the batch ended before the kill"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let k = checkpoint_lines(&out);
    assert!((1..5).contains(&k), "killed after {k} of 5");
    assert!(
        !out.join("results.parquet").exists(),
        "the table is written at the end only"
    );
    let (code, err) = run_code(&args);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains(&format!("{k} of 5 recordings already done")),
        "{err}"
    );
    assert_eq!(
        checkpoint_lines(&out),
        5,
        "each recording computed exactly once"
    );
    let t = table(&out);
    let mut recs = strings(&t, "recording");
    recs.sort();
    recs.dedup();
    assert_eq!(recs.len(), 5);
    assert!(strings(&t, "error").iter().all(|e| e.is_empty()));
}

#[test]
fn a_second_concurrent_batch_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = three_short(dir.path());
    let out = dir.path().join("out");
    let args = [
        "batch",
        data.to_str().unwrap(),
        "--no-figures",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    let mut child = bin().args(args).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    // the lock holds the first batch's process id once it is taken
    let lock = out.join(".gearscope.lock");
    while std::fs::read_to_string(&lock).map_or(true, |s| s.trim().is_empty()) {
        assert!(t0.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(5));
    }
    let (code, err) = run_code(&args);
    let first = child.wait().unwrap();
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!(
            "another gearscope run (process {}) is writing into",
            child.id()
        )),
        "{err}"
    );
    assert!(first.success());
    assert_eq!(table(&out).num_rows(), 3);
}

#[test]
fn a_recording_over_the_memory_budget_is_a_failed_row() {
    let fx = fixtures();
    let dir = tempfile::tempdir().unwrap();
    let f = copy(&fx.short[3], &dir.path().join("r.csv"));
    let out = dir.path().join("out");
    let (code, err) = run_code(&[
        "batch",
        f.to_str().unwrap(),
        "--memory-budget",
        "64K",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{err}");
    let t = table(&out);
    let e = &strings(&t, "error")[0];
    assert!(e.contains("more than the memory budget of 64.0 KiB"), "{e}");
    assert!(u64s(&t, "memory_estimate_bytes")[0].is_none());
    assert!(!out.join("r").exists(), "nothing was run");
    // bad options are refused before anything is read
    let (code, err) = run_code(&[
        "batch",
        f.to_str().unwrap(),
        "--jobs",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("--jobs must be at least 1"), "{err}");
}
