//! `gearscope calibrate` and configuration-bound verdicts of `detect`, end
//! to end: the order-statistic threshold from healthy windows, the refusal
//! of too few windows, `uncalibrated` for another configuration (with the
//! field named), the built-in calibration found by configuration, and
//! `unavailable` with the outputs kept when the index cannot be computed.

use std::path::{Path, PathBuf};
mod common;
use common::run;

/// xorshift64* in (-0.5, 0.5): deterministic noise without a dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        (v >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// A healthy-like recording: two tones and noise, one `acc` column.
fn write_recording(dir: &Path, name: &str, n: usize, seed: u64) -> PathBuf {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let mut text = String::from("acc\n");
    for k in 0..n {
        let t = k as f64;
        let v = (2.0 * std::f64::consts::PI * t / 37.0).sin()
            + 0.4 * (2.0 * std::f64::consts::PI * t / 11.3).sin()
            + 0.3 * rng.next();
        text.push_str(&format!("{v:.17e}\n"));
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

const PROTOCOL: [&str; 8] = [
    "--window",
    "500",
    "--delay",
    "300",
    "--max-level",
    "4",
    "--samples-per-rev",
    "120",
];

#[test]
fn calibrate_reproduces_the_order_statistic_of_detects_indices() {
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<PathBuf> = (0..5)
        .map(|i| write_recording(dir.path(), &format!("h{i}.csv"), 2100, i + 1))
        .collect();
    // every window's index as detect reports it
    let mut indices = Vec::new();
    let mut summaries = Vec::new();
    for (i, f) in files.iter().enumerate() {
        let out = dir.path().join(format!("det{i}"));
        let mut args = vec!["detect", f.to_str().unwrap()];
        args.extend(PROTOCOL);
        args.extend(["--no-figures", "--out", out.to_str().unwrap()]);
        let (ok, _, err) = run(&args);
        assert!(ok, "{err}");
        assert!(err.contains("the last 100 samples"), "{err}");
        let s = json(&out.join("summary.json"));
        assert_eq!(s["recording"]["windows"], 4);
        assert_eq!(s["recording"]["unanalysed_tail_samples"], 100);
        assert_eq!(s["verdict"], "uncalibrated");
        for w in s["windows"].as_array().unwrap() {
            indices.push(w["damage_index"].as_f64().unwrap());
            assert!(out
                .join(w["directory"].as_str().unwrap())
                .join("residual.npy")
                .exists());
        }
        summaries.push(out.join("summary.json"));
    }
    assert_eq!(indices.len(), 20);
    indices.sort_by(f64::total_cmp);

    for (far, k) in [("0.05", 20usize), ("0.2", 17)] {
        let cal = dir.path().join(format!("cal-{far}.json"));
        let mut args = vec!["calibrate"];
        args.extend(files.iter().map(|f| f.to_str().unwrap()));
        args.extend(PROTOCOL);
        args.extend(["--far", far, "--jobs", "2", "--out", cal.to_str().unwrap()]);
        let (ok, _, err) = run(&args);
        assert!(ok, "{err}");
        let c = json(&cal);
        assert_eq!(c["n_healthy"], 20);
        assert_eq!(c["order_statistic"].as_u64().unwrap() as usize, k);
        // k = ceil((n + 1)(1 - α)): the same number detect computed, bit for bit
        assert_eq!(
            c["threshold"].as_f64().unwrap(),
            indices[k - 1],
            "far {far}"
        );
        assert_eq!(c["configuration"]["delay"], 300);
        assert_eq!(c["configuration"]["samples"], 500);
        assert_eq!(c["healthy_windows"].as_array().unwrap().len(), 20);
    }

    // detect's summaries give the same calibration without recomputing
    let from_summaries = dir.path().join("cal-summaries.json");
    let mut args = vec!["calibrate"];
    args.extend(summaries.iter().map(|f| f.to_str().unwrap()));
    args.extend(["--out", from_summaries.to_str().unwrap()]);
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let a = json(&dir.path().join("cal-0.05.json"));
    let b = json(&from_summaries);
    assert_eq!(a["threshold"], b["threshold"]);
    assert_eq!(a["configuration"], b["configuration"]);

    // a glob and a directory name the same recordings
    let pattern = format!("{}/h*.csv", dir.path().display());
    let cal = dir.path().join("cal-glob.json");
    let mut args = vec!["calibrate", pattern.as_str()];
    args.extend(PROTOCOL);
    args.extend(["--out", cal.to_str().unwrap()]);
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    assert_eq!(json(&cal)["threshold"], a["threshold"]);

    // the calibration fixes the protocol: detect adopts its settings
    let cal = dir.path().join("cal-0.05.json");
    let out = dir.path().join("adopted");
    let (ok, _, err) = run(&[
        "detect",
        files[0].to_str().unwrap(),
        "--calibration",
        cal.to_str().unwrap(),
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["parameters"]["delay"], 300);
    assert_eq!(s["parameters"]["sources"]["delay"], "calibration");
    assert_eq!(s["parameters"]["sources"]["window"], "calibration");
    for w in s["windows"].as_array().unwrap() {
        assert!(
            w["verdict"] == "healthy" || w["verdict"] == "damaged",
            "{w}"
        );
        assert_eq!(w["threshold"], a["threshold"]);
    }
    // healthy windows of a calibration recording are at or below its maximum
    assert_eq!(s["verdict"], "healthy", "{}", s["verdict_reason"]);

    // an option that changes the configuration: uncalibrated, the field named
    let out = dir.path().join("changed");
    let (ok, _, err) = run(&[
        "detect",
        files[0].to_str().unwrap(),
        "--calibration",
        cal.to_str().unwrap(),
        "--delay",
        "250",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "uncalibrated is not an error: {err}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["verdict"], "uncalibrated");
    let reason = s["verdict_reason"].as_str().unwrap();
    assert!(
        reason.contains("delay is 300 in the calibration but 250 here"),
        "{reason}"
    );
    assert!(reason.contains("gearscope calibrate"), "{reason}");
    assert!(err.contains("verdict: uncalibrated"), "{err}");
    // the index and residuals are still there
    assert!(s["windows"][0]["damage_index"].as_f64().is_some());
    assert!(out.join("window-000/residual.npy").exists());
}

#[test]
fn calibrate_refuses_too_few_windows_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<PathBuf> = (0..3)
        .map(|i| write_recording(dir.path(), &format!("h{i}.csv"), 2000, i + 7))
        .collect();
    let cal = dir.path().join("cal.json");
    let mut args = vec!["calibrate"];
    args.extend(files.iter().map(|f| f.to_str().unwrap()));
    args.extend(PROTOCOL);
    args.extend(["--out", cal.to_str().unwrap()]);
    let (ok, _, err) = run(&args);
    assert!(!ok);
    assert!(
        err.contains("needs at least 19 healthy windows, but the 3 inputs give 12"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!cal.exists());
    // recordings of different lengths without --window: refused, not mixed
    let other = write_recording(dir.path(), "long.csv", 3000, 99);
    let (ok, _, err) = run(&[
        "calibrate",
        files[0].to_str().unwrap(),
        other.to_str().unwrap(),
        "--far",
        "0.5",
        "--out",
        cal.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("give --window"), "{err}");
    // missing inputs
    let (ok, _, err) = run(&["calibrate", "/nonexistent/*.csv", "--out", "x.json"]);
    assert!(!ok);
    assert!(err.contains("no file matches"), "{err}");
}

#[test]
fn an_index_that_cannot_be_computed_keeps_the_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let f = write_recording(dir.path(), "r.csv", 3000, 3);
    let out = dir.path().join("det");
    // a revolution far longer than r_0: no angular window is covered
    let (ok, _, err) = run(&[
        "detect",
        f.to_str().unwrap(),
        "--delay",
        "600",
        "--max-level",
        "3",
        "--samples-per-rev",
        "100000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["verdict"], "unavailable");
    assert!(s["damage_index"].is_null());
    assert!(
        s["verdict_reason"]
            .as_str()
            .unwrap()
            .contains("cannot compute the damage index"),
        "{s}"
    );
    for f in [
        "residual.npy",
        "amplitude.npy",
        "amplitude.png",
        "residual.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
}

#[test]
fn the_builtin_grid_calibration_is_found_by_configuration() {
    // the evaluation grid's configuration: the simulator's 40201 samples
    // taken every 4th (t, angle_deg, acc), with a seed no calibration uses
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full.csv");
    let (ok, _, err) = run(&[
        "simulate",
        "--wind",
        "13",
        "--seed",
        "4242",
        "--out",
        full.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&full).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let mut decimated = format!("{header}\n");
    for l in lines.step_by(4) {
        decimated.push_str(l);
        decimated.push('\n');
    }
    let every4 = dir.path().join("every4.csv");
    std::fs::write(&every4, decimated).unwrap();
    let out = dir.path().join("det");
    let (ok, _, err) = run(&[
        "detect",
        every4.to_str().unwrap(),
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["samples"], 10051);
    assert_eq!(s["detection"]["calibration"]["builtin"], true, "{s}");
    assert!(s["verdict"] == "healthy" || s["verdict"] == "damaged");
    assert!(s["threshold"].as_f64().unwrap() > 0.0);
}

#[test]
fn two_runs_into_one_output_directory_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = write_recording(dir.path(), "r.csv", 1500, 5);
    let out = dir.path().join("det");
    std::fs::create_dir_all(&out).unwrap();
    // a live process (pid 1) holds the directory
    std::fs::write(out.join(".gearscope.lock"), "1\n").unwrap();
    let args = [
        "detect",
        f.to_str().unwrap(),
        "--delay",
        "300",
        "--max-level",
        "3",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ];
    let (ok, _, err) = run(&args);
    assert!(!ok);
    assert!(
        err.contains("another gearscope run (process 1) is writing into"),
        "{err}"
    );
    assert!(!out.join("summary.json").exists());
    // a lock left by a killed run is taken over, and removed at the end
    std::fs::write(out.join(".gearscope.lock"), "4000000000\n").unwrap();
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    assert!(out.join("summary.json").exists());
    assert!(!out.join(".gearscope.lock").exists());
}

#[test]
fn gzip_recordings_are_read_directly() {
    use std::io::Write as _;
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(77);
    let mut text = String::from("a1,a2,a3,a4\n");
    for k in 0..1500 {
        let t = k as f64;
        let v = (t / 9.0).sin() + 0.2 * rng.next();
        text.push_str(&format!(
            "{},{},{},{v:.17e}\n",
            rng.next(),
            rng.next(),
            rng.next()
        ));
    }
    let plain = dir.path().join("rec.csv");
    std::fs::write(&plain, &text).unwrap();
    let gz = dir.path().join("rec.csv.gz");
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(text.as_bytes()).unwrap();
    let bytes = enc.finish().unwrap();
    std::fs::write(&gz, &bytes).unwrap();
    let mut outs = Vec::new();
    for (name, input) in [("plain", &plain), ("gz", &gz)] {
        let out = dir.path().join(name);
        let (ok, _, err) = run(&[
            "detect",
            input.to_str().unwrap(),
            "--column",
            "a4",
            "--delay",
            "300",
            "--max-level",
            "3",
            "--no-figures",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        outs.push(std::fs::read(out.join("residual.npy")).unwrap());
    }
    assert_eq!(outs[0], outs[1]);
    // a truncated and a corrupt gzip file (the whole length, bytes of the
    // compressed stream changed): one sentence, non-zero exit
    let mut corrupt = bytes.clone();
    let mid = corrupt.len() / 2;
    for b in &mut corrupt[mid..mid + 64] {
        *b ^= 0x5a;
    }
    for (name, content) in [
        ("truncated", &bytes[..bytes.len() / 2]),
        ("corrupt", &corrupt[..]),
    ] {
        let bad = dir.path().join(format!("{name}.csv.gz"));
        std::fs::write(&bad, content).unwrap();
        let (ok, _, err) = run(&[
            "detect",
            bad.to_str().unwrap(),
            "--column",
            "a4",
            "--out",
            dir.path().join(name).to_str().unwrap(),
        ]);
        assert!(!ok, "{name}");
        assert!(err.contains("cannot be decompressed"), "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
    }
}
