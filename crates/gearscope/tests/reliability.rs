//! What is left on disk when a run is killed, what two runs into one `--out`
//! do, and whether the answers are reproducible (issue 27).
//!
//! - A `detect` run is killed with `SIGKILL` at seeded random moments: every
//!   visible file it leaves is complete (byte-identical to the same file of
//!   an undisturbed run, or a `summary.json` that parses), temporary files
//!   are hidden and recognisable, and a rerun completes and leaves none.
//! - Two runs into one `--out` at once: the second is refused with one
//!   sentence naming the first's process and exits non-zero; the first
//!   completes.
//! - Determinism: the same `detect` twice gives byte-identical arrays and
//!   figures; `RAYON_NUM_THREADS=1` and `2` give residuals within `1e-12`
//!   (relative L2) of each other. Likewise `evaluate` on a tiny grid
//!   (indices, calibration, ROC figures; damage indices within `1e-12`) and
//!   `calibrate` on three small recordings (the calibration file; healthy
//!   indices and threshold within `1e-12`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use gearscope::io::atomic::is_temporary;

mod common;
use common::run;

/// Samples of the test signal: three windows.
const SAMPLES: usize = 3000;

/// A gear-like signal: mesh tone, a slow modulation, a once-per-revolution
/// impulse and deterministic noise, with `t` and `angle_deg` columns.
fn write_signal(dir: &Path, n: usize) -> PathBuf {
    let mut text = String::from("t,angle_deg,acc\n");
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    for k in 0..n {
        // xorshift64*: reproducible noise without a dependency
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        let u = (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        let x = k as f64;
        let mut v = (2.0 * std::f64::consts::PI * x / 25.0).sin()
            * (1.0 + 0.2 * (2.0 * std::f64::consts::PI * x / 400.0).sin())
            + 1e-2 * (u - 0.5);
        if k % 400 < 3 {
            v += 0.3;
        }
        text.push_str(&format!("{},{},{v:.17e}\n", x * 0.5, x * 0.9));
    }
    let p = dir.join("signal.csv");
    std::fs::write(&p, text).unwrap();
    p
}

/// `detect` arguments: windows of 1000 samples (3 of them in the signal of
/// [`SAMPLES`]), figures on.
fn detect_args(input: &Path, out: &Path) -> Vec<String> {
    [
        "detect",
        input.to_str().unwrap(),
        "--window",
        "1000",
        "--delay",
        "200",
        "--max-level",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn gearscope() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gearscope"))
}

/// Every regular file under `dir`, by path relative to it, with its bytes.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else if let Ok(bytes) = std::fs::read(&p) {
                out.insert(p.strip_prefix(root).unwrap().to_path_buf(), bytes);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The NPY header's shape, checked against the file's size (float64 data).
fn npy_complete(bytes: &[u8]) -> Result<(), String> {
    let npy = npyz::NpyFile::new(bytes).map_err(|e| format!("bad NPY header: {e}"))?;
    let n: u64 = npy.shape().iter().product();
    let header = bytes.len() - npy.into_inner().len();
    let expected = header as u64 + 8 * n;
    if bytes.len() as u64 != expected {
        return Err(format!(
            "{} bytes where the header implies {expected}",
            bytes.len()
        ));
    }
    Ok(())
}

/// Whether a file left in an output directory is complete: `Err` says why not.
fn complete(
    name: &Path,
    bytes: &[u8],
    reference: &BTreeMap<PathBuf, Vec<u8>>,
) -> Result<(), String> {
    let file = name.file_name().unwrap().to_string_lossy().into_owned();
    if file == ".gearscope.lock" {
        return Ok(()); // a killed run's lock, taken over by the next run
    }
    if file.starts_with('.') {
        return if is_temporary(&file) {
            Ok(()) // hidden, and removed by the next run into the directory
        } else {
            Err("a hidden file that is not a gearscope temporary file".into())
        };
    }
    if file == "summary.json" {
        return serde_json::from_slice::<serde_json::Value>(bytes)
            .map(|_| ())
            .map_err(|e| format!("does not parse: {e}"));
    }
    if file.ends_with(".npy") {
        npy_complete(bytes)?;
    }
    // the same command writes the same bytes (checked by the determinism
    // test below), so any other visible file must equal the undisturbed run's
    match reference.get(name) {
        Some(r) if r == bytes => Ok(()),
        Some(r) => Err(format!(
            "{} bytes that differ from the complete run's {}",
            bytes.len(),
            r.len()
        )),
        None => Err("a file the complete run does not write".into()),
    }
}

fn hidden(p: &Path) -> bool {
    p.file_name().unwrap().to_string_lossy().starts_with('.')
}

fn is_lock(p: &Path) -> bool {
    p.file_name().unwrap() == ".gearscope.lock"
}

/// Size and modification time of every file under `dir`.
fn stamps(dir: &Path) -> BTreeMap<PathBuf, (u64, std::time::SystemTime)> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, (u64, std::time::SystemTime)>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else if let Ok(m) = e.metadata() {
                let t = m.modified().unwrap_or(std::time::UNIX_EPOCH);
                out.insert(p.strip_prefix(root).unwrap().to_path_buf(), (m.len(), t));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Runs `detect` undisturbed into `out`: its duration and the moment its
/// first output file (or temporary file) appeared.
fn timed_run(input: &Path, out: &Path) -> (Duration, Duration) {
    let t0 = Instant::now();
    let mut child = gearscope()
        .args(detect_args(input, out))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut writing = None;
    loop {
        if writing.is_none() && stamps(out).keys().any(|p| !is_lock(p)) {
            writing = Some(t0.elapsed());
        }
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success());
            break;
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    let full = t0.elapsed();
    (full, writing.unwrap_or(full))
}

/// A small seeded generator (splitmix64) for the kill delays.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[test]
fn a_run_killed_at_random_moments_leaves_only_complete_files() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_signal(dir.path(), SAMPLES);
    // the undisturbed run: the reference bytes, how long a run takes and
    // when it starts writing
    let reference_dir = dir.path().join("reference");
    let (full, writing) = timed_run(&input, &reference_dir);
    let reference = files(&reference_dir);
    let npys = reference
        .keys()
        .filter(|p| p.extension().is_some_and(|e| e == "npy"));
    assert_eq!(npys.count(), 6, "{:?}", reference.keys()); // 3 windows
    assert!(reference.len() >= 19, "{:?}", reference.keys());
    let write_phase = full.saturating_sub(writing);

    // the checker itself rejects what it must (a test that cannot fail is none)
    let (name, bytes) = reference
        .iter()
        .find(|(p, _)| p.extension().is_some_and(|e| e == "npy"))
        .unwrap();
    assert!(complete(name, &bytes[..bytes.len() - 8], &reference).is_err());
    let summary = Path::new("summary.json");
    assert!(complete(summary, &reference[summary][..100], &reference).is_err());
    let png = reference
        .keys()
        .find(|p| p.extension().is_some_and(|e| e == "png"))
        .unwrap();
    assert!(complete(png, &reference[png][..reference[png].len() / 2], &reference).is_err());
    assert!(complete(Path::new(".residual.npy.tmp"), b"", &reference).is_err());

    let out = dir.path().join("out");
    let mut seed: u64 = 27;
    let mut uniform = || (splitmix(&mut seed) >> 11) as f64 / (1u64 << 53) as f64;
    let (mut interrupted, mut partial) = (0, 0);
    for k in 0..8 {
        let before = stamps(&out);
        let mut child = gearscope()
            .args(detect_args(&input, &out))
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        let delay = if k % 2 == 0 {
            // a moment uniformly in the run, the startup included
            let d = full.mul_f64(uniform());
            std::thread::sleep(d);
            d
        } else {
            // a moment of the writing phase: once this run changes a file
            while stamps(&out)
                .iter()
                .all(|(p, s)| before.get(p) == Some(s) || is_lock(p))
                && stamps(&out).len() <= before.len() + 1
                && t0.elapsed() < 2 * full
            {
                std::thread::sleep(Duration::from_micros(500));
            }
            std::thread::sleep(write_phase.mul_f64(uniform()));
            t0.elapsed()
        };
        let _ = child.kill(); // SIGKILL on Unix
        let status = child.wait().unwrap();
        interrupted += usize::from(!status.success());
        let left = files(&out);
        let visible = left.keys().filter(|p| !hidden(p)).count();
        partial += usize::from(!status.success() && visible > 0 && left != reference);
        eprintln!(
            "killed at {:.3} s (run {:.3} s, writing from {:.3} s): {visible} visible files, {} hidden",
            delay.as_secs_f64(),
            full.as_secs_f64(),
            writing.as_secs_f64(),
            left.len() - visible,
        );
        for (name, bytes) in left {
            if let Err(why) = complete(&name, &bytes, &reference) {
                panic!(
                    "after a kill at {:.3} s of {:.3} s, {} is incomplete: {why}",
                    delay.as_secs_f64(),
                    full.as_secs_f64(),
                    name.display()
                );
            }
        }
    }
    // the kills did interrupt runs, and some of them while writing
    assert!(
        interrupted >= 4,
        "only {interrupted} of 8 runs were killed before they ended"
    );
    assert!(
        partial >= 1,
        "no kill left a partly written output directory"
    );
    // a rerun completes, takes over the lock, and leaves no temporary file
    let args = detect_args(&input, &out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let left = files(&out);
    for (name, bytes) in &left {
        let file = name.file_name().unwrap().to_string_lossy();
        assert!(!file.starts_with('.'), "{} left behind", name.display());
        complete(name, bytes, &reference).unwrap();
    }
    assert_eq!(
        left.keys().collect::<Vec<_>>(),
        reference.keys().collect::<Vec<_>>()
    );
}

#[test]
fn a_second_run_into_the_same_out_is_refused_while_the_first_completes() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_signal(dir.path(), SAMPLES);
    let out = dir.path().join("out");
    let first = gearscope()
        .args(detect_args(&input, &out))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = first.id();
    // the first run holds the lock once it has read its input
    let lock = out.join(".gearscope.lock");
    let t0 = Instant::now();
    while !lock.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the first run never took the lock"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    let second = gearscope()
        .args(detect_args(&input, &out))
        .output()
        .unwrap();
    let first = first.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(!second.status.success());
    assert_eq!(second.status.code(), Some(1));
    let expected = format!(
        "error: another gearscope run (process {pid}) is writing into {}; wait for it to finish or choose another --out\n",
        out.display()
    );
    assert_eq!(err, expected);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    // the refused run wrote nothing: the directory holds the first run's files
    let left = files(&out);
    assert!(left.contains_key(Path::new("summary.json")));
    assert!(!left
        .keys()
        .any(|p| p.to_string_lossy().contains(".gearscope")));
    let summary: serde_json::Value =
        serde_json::from_slice(&left[Path::new("summary.json")]).unwrap();
    assert_eq!(summary["windows"].as_array().map(Vec::len), Some(3));
}

#[test]
fn single_file_outputs_are_locked_per_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim.csv");
    // a live process (pid 1) holds sim.csv
    std::fs::write(dir.path().join(".sim.csv.gearscope.lock"), "1\n").unwrap();
    let sim = [
        "simulate",
        "--preset",
        "steady-healthy",
        "--samples",
        "50",
        "--out",
        out.to_str().unwrap(),
    ];
    let (ok, _, err) = run(&sim);
    assert!(!ok);
    assert_eq!(
        err,
        format!(
            "error: another gearscope run (process 1) is writing {}; wait for it to finish or choose another --out\n",
            out.display()
        )
    );
    assert!(!out.exists());
    // another file of the same directory is not blocked
    let other = dir.path().join("other.csv");
    let (ok, _, err) = run(&[
        "simulate",
        "--preset",
        "steady-healthy",
        "--samples",
        "50",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(!dir.path().join(".other.csv.gearscope.lock").exists());
    // a killed run's lock and temporary file are cleaned up by the next run
    std::fs::write(dir.path().join(".sim.csv.gearscope.lock"), "4000000000\n").unwrap();
    std::fs::write(dir.path().join(".sim.csv.Ab12Cd.gearscope-tmp"), "t,angle").unwrap();
    let (ok, _, err) = run(&sim);
    assert!(ok, "{err}");
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(names.is_empty(), "{names:?}");
}

/// The residual of window 0 as f64 values.
fn residual(out: &Path) -> Vec<f64> {
    let bytes = std::fs::read(out.join("window-000/residual.npy")).unwrap();
    npyz::NpyFile::new(&bytes[..])
        .unwrap()
        .into_vec::<f64>()
        .unwrap()
}

#[test]
fn detect_is_reproducible_and_nearly_independent_of_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_signal(dir.path(), SAMPLES);
    let run_with = |threads: &str, name: &str| {
        let out = dir.path().join(name);
        let o = gearscope()
            .args(detect_args(&input, &out))
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let a = run_with("2", "a");
    let b = run_with("2", "b");
    let one = run_with("1", "one");
    // the same thread count: every array and figure byte-identical
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    let mut compared = 0;
    for (name, bytes) in &fa {
        if name.file_name().unwrap() == "summary.json" {
            continue; // holds run times
        }
        assert!(
            bytes == &fb[name],
            "{} differs between two runs",
            name.display()
        );
        compared += 1;
    }
    assert!(compared >= 18, "{compared}");
    // one thread against two: within 1e-12 relative L2
    let (r2, r1) = (residual(&a), residual(&one));
    assert_eq!(r1.len(), r2.len());
    let norm: f64 = r2.iter().map(|v| v * v).sum::<f64>().sqrt();
    let diff: f64 = r1
        .iter()
        .zip(&r2)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt();
    assert!(norm > 1e-3, "the residual is {norm}: nothing to compare");
    assert!(diff <= 1e-12 * norm, "relative L2 {:e}", diff / norm);
    eprintln!("RAYON_NUM_THREADS 1 vs 2: relative L2 {:e}", diff / norm);
}

/// Relative L2 distance of `b` from `a` (`a` must not be zero).
fn relative_l2(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let norm: f64 = a.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(norm > 0.0, "nothing to compare: all zero");
    let diff: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt();
    diff / norm
}

/// `value` with every key named in `drop` removed, at any depth.
fn without(mut value: serde_json::Value, drop: &[&str]) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value, drop: &[&str]) {
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| !drop.contains(&k.as_str()));
                m.values_mut().for_each(|c| strip(c, drop));
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(|c| strip(c, drop)),
            _ => {}
        }
    }
    strip(&mut value, drop);
    value
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `evaluate` on a tiny grid (one excitation and wind, one calibration, one
/// healthy and one cracked recording, every 8th sample): the same thread
/// count twice gives byte-identical indices, calibration and ROC figures
/// and the same outcomes (bar their run times); one worker thread against
/// two gives damage indices within `1e-12` relative L2.
#[test]
fn evaluate_is_reproducible_and_nearly_independent_of_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let run_with = |threads: &str, name: &str| {
        let out = dir.path().join(name);
        let o = gearscope()
            .args([
                "evaluate",
                "--seeds",
                "1",
                "--calibration-seeds",
                "2",
                "--far",
                "0.5",
                "--excitations",
                "1",
                "--winds",
                "13",
                "--severities",
                "0.13",
                "--decimate",
                "8",
                "--methods",
                "mrdmd",
                "--out",
                out.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let a = run_with("2", "a");
    let b = run_with("2", "b");
    let one = run_with("1", "one");
    // the run times: the only fields allowed to differ
    let timing = ["seconds", "cpu_seconds", "peak_rss_bytes"];
    // indices.csv without its last three columns (the run times)
    let indices = |out: &Path| -> Vec<String> {
        std::fs::read_to_string(out.join("indices.csv"))
            .unwrap()
            .lines()
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                assert_eq!(f.len(), 12, "{l}");
                f[..9].join(",")
            })
            .collect()
    };
    assert_eq!(indices(&a), indices(&b));
    assert_eq!(indices(&a).len(), 1 + 4);
    for f in ["calibration-mrdmd.json", "roc-w13.png", "roc-w13.svg"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs between two runs with 2 threads"
        );
    }
    assert_eq!(
        without(read_json(&a.join("outcomes.json")), &timing),
        without(read_json(&b.join("outcomes.json")), &timing)
    );
    // one thread against two
    let damage = |out: &Path| -> Vec<f64> {
        indices(out)[1..]
            .iter()
            .map(|l| l.split(',').nth(6).unwrap().parse::<f64>().unwrap())
            .collect()
    };
    let (d2, d1) = (damage(&a), damage(&one));
    assert!(d2.iter().all(|v| v.is_finite() && *v > 0.0), "{d2:?}");
    let rel = relative_l2(&d2, &d1);
    assert!(rel <= 1e-12, "damage indices, relative L2 {rel:e}");
    let threshold = |out: &Path| {
        read_json(&out.join("calibration-mrdmd.json"))["threshold"]
            .as_f64()
            .unwrap()
    };
    let rel_t = relative_l2(&[threshold(&a)], &[threshold(&one)]);
    assert!(rel_t <= 1e-12, "threshold, relative {rel_t:e}");
    eprintln!("evaluate, RAYON_NUM_THREADS 1 vs 2: damage indices relative L2 {rel:e}, threshold {rel_t:e}");
}

/// A healthy-like recording of two tones and noise (one `acc` column).
fn write_healthy(dir: &Path, name: &str, n: usize, seed: u64) -> PathBuf {
    let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let mut text = String::from("acc\n");
    for k in 0..n {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        let u = (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        let t = k as f64;
        let v = (2.0 * std::f64::consts::PI * t / 37.0).sin()
            + 0.4 * (2.0 * std::f64::consts::PI * t / 11.3).sin()
            + 0.3 * (u - 0.5);
        text.push_str(&format!("{v:.17e}\n"));
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `calibrate` on three small healthy recordings (12 windows): with
/// `RAYON_NUM_THREADS=2` and `--jobs 2` twice, byte-identical calibration
/// files; against `RAYON_NUM_THREADS=1` and `--jobs 1`, healthy indices and
/// threshold within `1e-12` relative L2.
#[test]
fn calibrate_is_reproducible_and_nearly_independent_of_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<PathBuf> = (0..3)
        .map(|i| write_healthy(dir.path(), &format!("h{i}.csv"), 2000, i + 1))
        .collect();
    let run_with = |threads: &str, jobs: &str, name: &str| {
        let out = dir.path().join(name);
        let o = gearscope()
            .arg("calibrate")
            .args(&files)
            .args([
                "--window",
                "500",
                "--delay",
                "300",
                "--max-level",
                "4",
                "--samples-per-rev",
                "120",
                "--far",
                "0.2",
                "--jobs",
                jobs,
                "--out",
                out.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let a = run_with("2", "2", "a.json");
    let b = run_with("2", "2", "b.json");
    let one = run_with("1", "1", "one.json");
    assert!(
        std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
        "two calibrations with 2 threads differ"
    );
    let (ca, c1) = (read_json(&a), read_json(&one));
    assert_eq!(ca["n_healthy"], 12);
    let indices = |c: &serde_json::Value| -> Vec<f64> {
        c["healthy_indices"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let rel = relative_l2(&indices(&ca), &indices(&c1));
    assert!(rel <= 1e-12, "healthy indices, relative L2 {rel:e}");
    let rel_t = relative_l2(
        &[ca["threshold"].as_f64().unwrap()],
        &[c1["threshold"].as_f64().unwrap()],
    );
    assert!(rel_t <= 1e-12, "threshold, relative {rel_t:e}");
    // everything else is the same
    assert_eq!(
        without(ca, &["healthy_indices", "threshold", "damage_index"]),
        without(c1, &["healthy_indices", "threshold", "damage_index"])
    );
    eprintln!("calibrate, RAYON_NUM_THREADS 1 vs 2: healthy indices relative L2 {rel:e}, threshold {rel_t:e}");
}

/// An I/O error was printed twice (`{:#}` showed the wrapper, which already
/// names the cause, and then the cause): found while collecting the bad
/// inputs of docs/reliability.md.
#[test]
fn an_io_error_is_one_sentence_without_repetition() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let out = dir.path().join("out");
    let (ok, _, err) = run(&["detect", d, "--out", out.to_str().unwrap()]);
    assert!(!ok);
    assert_eq!(
        err,
        format!("error: could not read {d}: it is a directory, not a file\n")
    );
    // a context and its cause are both kept
    let (ok, _, err) = run(&[
        "detect",
        "x.csv",
        "--calibration",
        d,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        err.starts_with(&format!("error: cannot read the calibration file {d}: "))
            && err.lines().count() == 1
            && err.len() > format!("error: cannot read the calibration file {d}: ").len() + 3,
        "{err}"
    );
}

/// `--max-level 18446744073709551615` panicked (capacity overflow in the
/// memory estimate: the level went unclamped through PyDMD's cap, compared
/// as a negative i64); found by the calibration fuzz target. It is lowered
/// like any too-deep level.
#[test]
fn a_huge_max_level_is_lowered_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_signal(dir.path(), 1000);
    let out = dir.path().join("out");
    let (ok, _, err) = run(&[
        "detect",
        input.to_str().unwrap(),
        "--delay",
        "200",
        "--max-level",
        "18446744073709551615",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains(
            "warning: max_level 18446744073709551615 is too deep for 800 snapshots; lowered to 8"
        ),
        "{err}"
    );
}
