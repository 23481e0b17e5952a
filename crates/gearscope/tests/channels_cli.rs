//! `gearscope detect --channels` and `gearscope calibrate --channels`, end to
//! end on multi-column CSV recordings with synthetic healthy and cracked
//! channels: one directory and summary per channel, the per-channel
//! thresholds at α/k (the split-conformal order statistic of each channel's
//! healthy indices, bit for bit as `detect` computed them), the combined
//! Bonferroni verdict, its false-alarm promise on fresh healthy recordings,
//! the refusal of a calibration of other channels (naming the field
//! `channels`) and one sentence for a channel the file does not have.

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

/// One channel of a recording: two tones and noise, plus (when `cracked`)
/// a short decaying impulse once per 120-sample revolution.
fn channel(rng: &mut Rng, n: usize, phase: f64, cracked: bool) -> Vec<f64> {
    use std::f64::consts::PI;
    (0..n)
        .map(|k| {
            let t = k as f64;
            let mut v = (2.0 * PI * t / 37.0 + phase).sin()
                + 0.4 * (2.0 * PI * t / 11.3 + 2.0 * phase).sin()
                + 0.3 * rng.next();
            if cracked {
                let since = (k + 40) % 120;
                if since < 6 {
                    v += 4.0 * (-(since as f64) / 2.0).exp() * (2.0 * PI * t / 3.1).sin();
                }
            }
            v
        })
        .collect()
}

/// A CSV recording with the columns `a1, a2, a3` (header), `n` rows;
/// `cracked` names the channels that carry the impulses.
fn write_recording(dir: &Path, name: &str, n: usize, seed: u64, cracked: &[usize]) -> PathBuf {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let cols: Vec<Vec<f64>> = (0..3)
        .map(|c| channel(&mut rng, n, 0.7 * c as f64, cracked.contains(&c)))
        .collect();
    let mut text = String::from("a1,a2,a3\n");
    for k in 0..n {
        text.push_str(&format!(
            "{:.17e},{:.17e},{:.17e}\n",
            cols[0][k], cols[1][k], cols[2][k]
        ));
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

/// `k = ⌈(n + 1)(1 − α)⌉`, as the calibration documents it.
fn order_statistic(n: usize, alpha: f64) -> usize {
    let x = (n as f64 + 1.0) * (1.0 - alpha);
    if (x - x.round()).abs() < 1e-9 {
        x.round() as usize
    } else {
        x.ceil() as usize
    }
}

fn detect(input: &Path, out: &Path, extra: &[&str]) -> (bool, String) {
    let mut args = vec!["detect", input.to_str().unwrap()];
    args.extend(PROTOCOL);
    args.extend(extra);
    args.extend(["--no-figures", "--out", out.to_str().unwrap()]);
    let (ok, _, err) = run(&args);
    (ok, err)
}

#[test]
fn calibrate_then_detect_many_channels() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let healthy: Vec<PathBuf> = (0..5)
        .map(|i| write_recording(d, &format!("h{i}.csv"), 2000, i + 1, &[]))
        .collect();

    // every channel's window indices as detect --channels reports them
    let mut indices: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut summaries = Vec::new();
    for (i, f) in healthy.iter().enumerate() {
        let out = d.join(format!("det{i}"));
        let (ok, err) = detect(f, &out, &["--channels", "a1,a2"]);
        assert!(ok, "{err}");
        let s = json(&out.join("summary.json"));
        assert_eq!(s["command"], "detect");
        assert_eq!(s["verdict"], "uncalibrated");
        let reason = s["verdict_reason"].as_str().unwrap();
        assert!(reason.contains("calibrate --channels"), "{reason}");
        let rows = s["channels"].as_array().unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(
            s["outputs"],
            serde_json::json!(["a1", "a2", "summary.json"])
        );
        for (c, row) in rows.iter().enumerate() {
            assert_eq!(row["channel"], format!("a{}", c + 1));
            assert_eq!(row["column_index"], c);
            let cs = json(
                &out.join(row["directory"].as_str().unwrap())
                    .join("summary.json"),
            );
            assert_eq!(cs["input"]["column"], format!("a{}", c + 1));
            assert_eq!(cs["recording"]["windows"], 4);
            assert_eq!(cs["verdict"], "uncalibrated");
            for w in cs["windows"].as_array().unwrap() {
                indices[c].push(w["damage_index"].as_f64().unwrap());
                assert!(out
                    .join(row["directory"].as_str().unwrap())
                    .join(w["directory"].as_str().unwrap())
                    .join("residual.npy")
                    .exists());
            }
        }
        summaries.push(out.join("summary.json"));
    }
    for v in &mut indices {
        assert_eq!(v.len(), 20);
        v.sort_by(f64::total_cmp);
    }
    // the two channels are different signals
    assert_ne!(indices[0], indices[1]);

    // too few windows for the split rate: one sentence before any work
    let cal = d.join("cal.json");
    let mut args = vec!["calibrate"];
    args.extend(healthy.iter().map(|f| f.to_str().unwrap()));
    args.extend(PROTOCOL);
    args.extend(["--channels", "a1,a2", "--far", "0.05"]);
    args.extend(["--out", cal.to_str().unwrap()]);
    let (ok, _, err) = run(&args);
    assert!(!ok);
    assert!(
        err.contains("split over 2 channels is 0.025 per channel, which needs at least 39 healthy windows per channel"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!cal.exists());

    // α = 0.2 over k = 2 channels: each channel at 0.1, k_c = ⌈21 · 0.9⌉ = 19
    let mut args = vec!["calibrate"];
    args.extend(healthy.iter().map(|f| f.to_str().unwrap()));
    args.extend(PROTOCOL);
    args.extend(["--channels", "a1,a2", "--far", "0.2", "--jobs", "2"]);
    args.extend(["--out", cal.to_str().unwrap()]);
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let c = json(&cal);
    let k = order_statistic(20, 0.1);
    assert_eq!(k, 19);
    assert_eq!(c["false_alarm_rate"], 0.2);
    let bound = c["false_alarm_bound"].as_f64().unwrap();
    assert!((bound - 2.0 * 2.0 / 21.0).abs() < 1e-12, "{bound}");
    assert!(bound <= 0.2);
    assert!(c["rule"].as_str().unwrap().starts_with("bonferroni"));
    let chans = c["channels"].as_array().unwrap();
    assert_eq!(chans.len(), 2);
    let mut thresholds = Vec::new();
    for (i, ch) in chans.iter().enumerate() {
        assert_eq!(ch["channel"], format!("a{}", i + 1));
        let cc = &ch["calibration"];
        assert_eq!(cc["false_alarm_rate"], 0.1);
        assert_eq!(cc["n_healthy"], 20);
        assert_eq!(cc["order_statistic"].as_u64().unwrap() as usize, k);
        // bit for bit the order statistic of what detect computed
        assert_eq!(cc["threshold"].as_f64().unwrap(), indices[i][k - 1]);
        assert_eq!(cc["configuration"]["delay"], 300);
        assert_eq!(cc["configuration"]["samples"], 500);
        thresholds.push(cc["threshold"].as_f64().unwrap());
    }

    // detect's channel summaries give the same calibration without the mrDMD
    let reused = d.join("cal-reused.json");
    let mut args = vec!["calibrate"];
    args.extend(summaries.iter().map(|f| f.to_str().unwrap()));
    args.extend(["--channels", "a1,a2", "--far", "0.2"]);
    args.extend(["--out", reused.to_str().unwrap()]);
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let r = json(&reused);
    for i in 0..2 {
        assert_eq!(
            r["channels"][i]["calibration"]["threshold"],
            c["channels"][i]["calibration"]["threshold"]
        );
        assert_eq!(
            r["channels"][i]["calibration"]["configuration"],
            c["channels"][i]["calibration"]["configuration"]
        );
    }

    // a recording whose second channel is cracked: that channel is damaged,
    // and with it the recording
    let cracked = write_recording(d, "cracked.csv", 2000, 99, &[1]);
    let out = d.join("cracked");
    let (ok, err) = detect(
        &cracked,
        &out,
        &[
            "--channels",
            "a1,a2",
            "--calibration",
            cal.to_str().unwrap(),
        ],
    );
    assert!(ok, "{err}");
    assert!(err.contains("verdict: damaged"), "{err}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["verdict"], "damaged", "{}", s["verdict_reason"]);
    assert_eq!(s["channels"][1]["verdict"], "damaged");
    assert_eq!(s["channels"][0]["verdict"], "healthy");
    assert_eq!(s["channels"][1]["threshold"], thresholds[1]);
    assert_eq!(s["channels"][1]["false_alarm_rate"], 0.1);
    assert_eq!(s["false_alarm_bound"], bound);
    let reason = s["verdict_reason"].as_str().unwrap();
    assert!(reason.contains("1 of 2 channels damaged (a2)"), "{reason}");
    let a2 = json(&out.join("a2/summary.json"));
    assert_eq!(a2["verdict"], "damaged");
    assert_eq!(
        a2["windows"][0]["detection"]["calibration"]["false_alarm_rate"],
        0.1
    );

    // a calibration of other channels: every channel uncalibrated, the field named
    let out = d.join("other");
    let (ok, err) = detect(
        &cracked,
        &out,
        &[
            "--channels",
            "a2,a3",
            "--calibration",
            cal.to_str().unwrap(),
        ],
    );
    assert!(ok, "uncalibrated is not an error: {err}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["verdict"], "uncalibrated");
    let reason = s["verdict_reason"].as_str().unwrap();
    assert!(
        reason.contains("channels is a1, a2 in the calibration but a2, a3 here"),
        "{reason}"
    );
    for ch in ["a2", "a3"] {
        let cs = json(&out.join(ch).join("summary.json"));
        assert_eq!(cs["verdict"], "uncalibrated");
        assert_eq!(
            cs["windows"][0]["detection"]["calibration"]["mismatches"][0]["field"],
            "channels"
        );
        assert!(cs["windows"][0]["damage_index"].as_f64().is_some());
    }

    // the channels' calibration is not a single-channel one
    let out = d.join("single");
    let (ok, err) = detect(
        &cracked,
        &out,
        &["--column", "a1", "--calibration", cal.to_str().unwrap()],
    );
    assert!(!ok);
    assert!(
        err.contains("is a calibration of the channels a1, a2 (gearscope calibrate --channels); give detect the same --channels"),
        "{err}"
    );
}

#[test]
fn the_combined_rule_keeps_its_false_alarm_promise_on_fresh_healthy_recordings() {
    // three channels at α = 0.3: each at 0.1 from 20 healthy windows
    // (k_c = 19, bound 2/21 each, 0.286 in all). A fresh healthy window
    // raises an alarm in some channel with probability at most 0.286; over
    // 40 fresh windows (10 recordings) more than 22 alarms has probability
    // below 1e-4 under the promise.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let healthy: Vec<PathBuf> = (0..5)
        .map(|i| write_recording(d, &format!("h{i}.csv"), 2000, 100 + i, &[]))
        .collect();
    let cal = d.join("cal.json");
    let mut args = vec!["calibrate"];
    args.extend(healthy.iter().map(|f| f.to_str().unwrap()));
    args.extend(PROTOCOL);
    args.extend(["--channels", "all", "--far", "0.3", "--jobs", "2"]);
    args.extend(["--out", cal.to_str().unwrap()]);
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let c = json(&cal);
    assert_eq!(c["channels"].as_array().unwrap().len(), 3);
    let bound = c["false_alarm_bound"].as_f64().unwrap();
    assert!((bound - 3.0 * 2.0 / 21.0).abs() < 1e-12 && bound <= 0.3);
    let thresholds: Vec<f64> = (0..3)
        .map(|i| {
            c["channels"][i]["calibration"]["threshold"]
                .as_f64()
                .unwrap()
        })
        .collect();

    let (mut alarms, mut trials) = (0usize, 0usize);
    for i in 0..10u64 {
        let f = write_recording(d, &format!("fresh{i}.csv"), 2000, 1000 + i, &[]);
        let out = d.join(format!("fresh{i}"));
        let (ok, err) = detect(
            &f,
            &out,
            &["--channels", "all", "--calibration", cal.to_str().unwrap()],
        );
        assert!(ok, "{err}");
        let s = json(&out.join("summary.json"));
        let v = s["verdict"].as_str().unwrap();
        assert!(v == "healthy" || v == "damaged", "{}", s["verdict_reason"]);
        // every window: damaged when any channel's index is above its threshold
        let per_channel: Vec<Vec<f64>> = ["a1", "a2", "a3"]
            .iter()
            .map(|ch| {
                json(&out.join(ch).join("summary.json"))["windows"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|w| w["damage_index"].as_f64().unwrap())
                    .collect()
            })
            .collect();
        for w in 0..per_channel[0].len() {
            trials += 1;
            if (0..3).any(|c| per_channel[c][w] > thresholds[c]) {
                alarms += 1;
            }
        }
    }
    assert_eq!(trials, 40);
    assert!(
        alarms <= 22,
        "{alarms} of {trials} fresh healthy windows raised an alarm"
    );
}

#[test]
fn a_channel_the_file_does_not_have_is_one_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let f = write_recording(dir.path(), "r.csv", 600, 5, &[]);
    for (channels, needle) in [
        ("a1,zz", "\"zz\""),
        ("7", "index 7"),
        ("a1,a1", "twice"),
        ("all,a1", "cannot be combined"),
    ] {
        let out = dir.path().join("out");
        let (ok, err) = detect(&f, &out, &["--channels", channels]);
        assert!(!ok, "{channels}");
        assert!(err.contains(needle), "{channels}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{channels}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.join("summary.json").exists());
    }
    // the calibrate side says the same
    let (ok, _, err) = run(&[
        "calibrate",
        f.to_str().unwrap(),
        "--channels",
        "a1,zz",
        "--out",
        dir.path().join("c.json").to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("\"zz\"") && err.contains("\"a1\""), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
