//! Integration tests of `gearscope baseline {fft,tsa,emd}`: the output files
//! and their contents, and the one-sentence errors on bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gearscope::io::{read_table, write_csv};

const MESH: f64 = 4.0 * std::f64::consts::PI / 0.015;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temporary directory")
}

fn gearscope(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gearscope"))
        .args(args)
        .output()
        .expect("run gearscope")
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "gearscope failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Fails unless the command failed with one `error:` line containing `needle`.
fn fails_with(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure, got success");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "expected {needle:?} in {err:?}");
}

/// A simulator-like CSV (`t, angle_deg, acc`, Δt = 0.015): mesh tone of
/// period 4π/0.015 samples with 3 harmonics, an impulse every 2000 samples.
fn gear_csv(dir: &Path, n: usize) -> (PathBuf, Vec<f64>) {
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.015).collect();
    let angle: Vec<f64> = t.iter().map(|&t| (0.5 * t / 16.0).to_degrees()).collect();
    let acc: Vec<f64> = (0..n)
        .map(|i| {
            let ph = 2.0 * std::f64::consts::PI * i as f64 / MESH;
            let k = (i % 2000) as f64;
            (ph.sin() + 0.5 * (2.0 * ph).cos() + 0.2 * (3.0 * ph + 1.0).sin())
                + (-k / 15.0).exp() * (0.9 * k).sin()
        })
        .collect();
    let p = dir.join("sim.csv");
    write_csv(&p, &["t", "angle_deg", "acc"], &[&t, &angle, &acc]).unwrap();
    (p, acc)
}

/// Reads a 2-D NPY written by the command as rows (the longer axis is time).
fn rows(path: &Path) -> Vec<Vec<f64>> {
    read_table(path).expect("readable npy").columns
}

#[test]
fn fft_writes_spectrum_and_marks_harmonics() {
    let d = tmp();
    let n = 8000;
    let (csv, acc) = gear_csv(d.path(), n);
    let out = d.path().join("fft");
    ok(&gearscope(&[
        "baseline",
        "fft",
        csv.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    for f in [
        "spectrum.npy",
        "spectrum.png",
        "spectrum.svg",
        "summary.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let spec = rows(&out.join("spectrum.npy"));
    assert_eq!(spec.len(), 2);
    assert_eq!(spec[0].len(), n / 2 + 1);
    // Frequency in cycles per time unit (the t column's step 0.015).
    assert!((spec[0][10] - 10.0 / (n as f64 * 0.015)).abs() < 1e-12);
    // DC not doubled: |mean|.
    let mean = acc.iter().sum::<f64>() / n as f64;
    assert!((spec[1][0] - mean.abs()).abs() < 1e-12);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let h = summary["harmonics"].as_array().unwrap();
    assert_eq!(h.len(), 5);
    // The mesh tone (amplitude 1) is marked within one bin of 1/(P·Δt).
    let f1 = h[0]["frequency"].as_f64().unwrap();
    assert!((f1 - 1.0 / (MESH * 0.015)).abs() <= 1.0 / (n as f64 * 0.015));
    assert!(h[0]["amplitude"].as_f64().unwrap() > 0.6);
}

#[test]
fn tsa_writes_average_amplitude_phase() {
    let d = tmp();
    let n = 8000;
    let (csv, _) = gear_csv(d.path(), n);
    let out = d.path().join("tsa");
    ok(&gearscope(&[
        "baseline",
        "tsa",
        csv.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let avg = rows(&out.join("tsa.npy")).remove(0);
    let amp = rows(&out.join("amplitude.npy")).remove(0);
    let phase = rows(&out.join("phase.npy")).remove(0);
    // Default period = mesh period 837.758 → N = 838 points, 9 whole segments.
    assert_eq!(avg.len(), 838);
    assert_eq!(amp.len(), 838);
    assert_eq!(phase.len(), 838);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["segments"], 9);
    // Amplitude is |analytic| ≥ |average|; phase is unwrapped (increasing here).
    assert!(amp.iter().zip(&avg).all(|(a, v)| *a + 1e-12 >= v.abs()));
    assert!(phase[837] > phase[0] + 3.0);
    for f in ["tsa.png", "tsa.svg", "residual.npy"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
}

#[test]
fn tsa_with_tachometer_column() {
    let d = tmp();
    let n = 3000;
    let period = 250.0;
    let acc: Vec<f64> = (0..n)
        .map(|i| (2.0 * std::f64::consts::PI * i as f64 / period).sin())
        .collect();
    let tach: Vec<f64> = (0..n)
        .map(|i| if i % 250 < 5 { 5.0 } else { 0.0 })
        .collect();
    let csv = d.path().join("tach.csv");
    write_csv(&csv, &["acc", "tach"], &[&acc, &tach]).unwrap();
    let out = d.path().join("tsa");
    ok(&gearscope(&[
        "baseline",
        "tsa",
        csv.to_str().unwrap(),
        "--column",
        "acc",
        "--tach",
        "tach",
        "--out",
        out.to_str().unwrap(),
    ]));
    let avg = rows(&out.join("tsa.npy")).remove(0);
    assert_eq!(avg.len(), 250);
    // Pulses at k·250 − 0.5: the average is the sine delayed by half a sample.
    for (j, v) in avg.iter().enumerate() {
        let e = (2.0 * std::f64::consts::PI * (j as f64 - 0.5) / period).sin();
        assert!((v - e).abs() < 1e-3, "{j}: {v} vs {e}");
    }
}

#[test]
fn emd_writes_imfs_summing_to_the_signal() {
    let d = tmp();
    let n = 4000;
    let (csv, acc) = gear_csv(d.path(), n);
    let out = d.path().join("emd");
    ok(&gearscope(&[
        "baseline",
        "emd",
        csv.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let imfs = rows(&out.join("imfs.npy"));
    assert!(imfs.len() >= 3);
    for i in 0..n {
        let s: f64 = imfs.iter().map(|r| r[i]).sum();
        assert!((s - acc[i]).abs() < 1e-9);
    }
    let amp = rows(&out.join("imf_amplitude.npy"));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let n_imfs = summary["imfs"].as_u64().unwrap() as usize;
    assert_eq!(amp.len(), n_imfs);
    assert_eq!(
        imfs.len(),
        n_imfs + usize::from(summary["residue_row"] == true)
    );
    for f in [
        "imfs.png",
        "imfs.svg",
        "imf1_amplitude.png",
        "imf1_amplitude.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // --max-imf limits the count; the residue row follows.
    let out2 = d.path().join("emd2");
    ok(&gearscope(&[
        "baseline",
        "emd",
        csv.to_str().unwrap(),
        "--max-imf",
        "2",
        "--out",
        out2.to_str().unwrap(),
    ]));
    assert_eq!(rows(&out2.join("imfs.npy")).len(), 3);
}

#[test]
fn bad_input_gives_one_clear_sentence() {
    let d = tmp();
    let (csv, _) = gear_csv(d.path(), 3000);
    let csv = csv.to_str().unwrap();
    let out = d.path().join("o");
    let out = out.to_str().unwrap();
    // Period longer than the signal.
    fails_with(
        &gearscope(&["baseline", "tsa", csv, "--period", "5000", "--out", out]),
        "longer than the signal",
    );
    // Fewer than two whole segments.
    fails_with(
        &gearscope(&["baseline", "tsa", csv, "--period", "2000", "--out", out]),
        "at least 2",
    );
    // Constant signal to EMD.
    let c = d.path().join("const.csv");
    write_csv(&c, &["acc"], &[&vec![1.5; 500]]).unwrap();
    fails_with(
        &gearscope(&["baseline", "emd", c.to_str().unwrap(), "--out", out]),
        "constant",
    );
    // NaN in the signal.
    let nan = d.path().join("nan.csv");
    std::fs::write(&nan, "acc\n1\n2\nNaN\n4\n").unwrap();
    for m in ["fft", "tsa", "emd"] {
        fails_with(
            &gearscope(&["baseline", m, nan.to_str().unwrap(), "--out", out]),
            "finite",
        );
    }
    // Non-positive period and mesh period.
    fails_with(
        &gearscope(&["baseline", "tsa", csv, "--period", "-3", "--out", out]),
        "positive",
    );
    fails_with(
        &gearscope(&["baseline", "fft", csv, "--mesh-period", "0", "--out", out]),
        "positive",
    );
}

#[test]
fn every_baseline_reports_its_damage_index() {
    // the index in summary.json is the library's indicator of the same signal
    use gearscope::detection::{baselines, GearContext};
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("s.csv");
    let o = gearscope(&[
        "simulate",
        "--preset",
        "steady-cracked",
        "--samples",
        "27000",
        "--out",
        sim.to_str().unwrap(),
    ]);
    ok(&o);
    let sig = gearscope::io::read_signal(&sim, None).unwrap();
    let ctx = GearContext {
        angle_deg: sig.angle_deg.clone(),
        samples_per_rev: None,
        teeth: Some(16),
        dt: sig.sample_interval(),
    };
    for method in ["fft", "tsa", "emd"] {
        let out = dir.path().join(method);
        let o = gearscope(&[
            "baseline",
            method,
            sim.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        ok(&o);
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let want = match method {
            "fft" => baselines::fft_indicator(&sig.values, &ctx),
            "tsa" => baselines::tsa_indicator(&sig.values, &ctx),
            _ => baselines::emd_indicator(&sig.values, &ctx),
        }
        .unwrap();
        assert_eq!(
            s["damage_index"].as_f64().unwrap(),
            want.damage_index,
            "{method}"
        );
        assert!(s["index"].is_string());
    }
    // too short for the spectrum's sidebands: the outputs and a sentence, not an error
    let short = dir.path().join("short.csv");
    let text = std::fs::read_to_string(&sim).unwrap();
    std::fs::write(
        &short,
        text.lines().take(6001).collect::<Vec<_>>().join("\n") + "\n",
    )
    .unwrap();
    let out = dir.path().join("short");
    let o = gearscope(&[
        "baseline",
        "fft",
        short.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    ok(&o);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(s["damage_index"].is_null());
    assert!(
        s["index_error"]
            .as_str()
            .unwrap()
            .contains("two revolutions"),
        "{s}"
    );
    assert!(out.join("spectrum.npy").exists());
}
