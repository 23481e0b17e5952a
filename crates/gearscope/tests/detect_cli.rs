//! `gearscope detect` end to end: outputs, summary and every bad-input case.

use std::path::{Path, PathBuf};
mod common;
use common::run;

/// `file` in `dir` with columns `t, angle_deg, acc` (`acc` from `cell`).
fn write_csv(dir: &Path, file: &str, n: usize, cell: impl Fn(usize) -> String) -> PathBuf {
    let mut text = String::from("t,angle_deg,acc\n");
    for k in 0..n {
        text.push_str(&format!(
            "{},{},{}\n",
            k as f64 * 0.5,
            k as f64 * 0.1,
            cell(k)
        ));
    }
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    p
}

/// A slow tone plus short impulses every 300 samples, with an angle column.
fn write_signal(dir: &Path, n: usize, bad: Option<(usize, &str)>) -> PathBuf {
    write_csv(dir, "signal.csv", n, |k| {
        let mut v = (2.0 * std::f64::consts::PI * k as f64 / 250.0).sin();
        if k % 300 < 4 && k > 10 {
            v += 0.4;
        }
        match bad {
            Some((i, s)) if i == k => s.to_string(),
            _ => format!("{v:.17e}"),
        }
    })
}

#[test]
fn writes_residual_amplitude_summary_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_signal(dir.path(), 1000, None);
    let out = dir.path().join("out");
    let (ok, _, err) = run(&[
        "detect",
        input.to_str().unwrap(),
        "--delay",
        "700",
        "--max-level",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    for f in [
        "residual.npy",
        "amplitude.npy",
        "summary.json",
        "residual.png",
        "residual.svg",
        "amplitude.png",
        "amplitude.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let residual = gearscope::io::read_signal(out.join("residual.npy"), None).unwrap();
    assert_eq!(residual.values.len(), 701);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["snapshots"], 300);
    assert_eq!(summary["snapshot_length"], 701);
    assert_eq!(summary["parameters"]["delay"], 700);
    assert_eq!(summary["parameters"]["max_level"], 4);
    assert_eq!(summary["levels"].as_array().unwrap().len(), 5);
    assert!(summary["levels"][0]["rank"].as_u64().unwrap() >= 2);
    assert!(summary["run_time_seconds"]["mrdmd"].as_f64().unwrap() >= 0.0);
    assert_eq!(summary["residual"]["x_axis"], "degrees (angle_deg column)");
    assert_eq!(summary["input"]["column"], "acc");
    let svg = std::fs::read_to_string(out.join("amplitude.svg")).unwrap();
    assert!(
        svg.contains("angle of the damaged gear"),
        "degree axis label missing"
    );
}

#[test]
fn clamped_max_level_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_signal(dir.path(), 400, None);
    let out = dir.path().join("out");
    let (ok, _, err) = run(&[
        "detect",
        input.to_str().unwrap(),
        "--delay",
        "360",
        "--max-level",
        "11",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains("warning: max_level 11 is too deep for 40 snapshots; lowered to 4"),
        "{err}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["parameters"]["max_level"], 4);
    assert_eq!(summary["warnings"].as_array().unwrap().len(), 1);
}

/// Runs a failing case and returns the single error line.
fn fails(args: &[&str]) -> String {
    let (ok, _, err) = run(args);
    assert!(!ok, "expected failure for {args:?}");
    assert!(!err.contains("panicked"), "panic for {args:?}: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected for {args:?}: {err}");
    lines[0].to_string()
}

#[test]
fn bad_input_gets_one_clear_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out");
    let out = out.to_str().unwrap();

    let e = fails(&["detect", d.join("nope.csv").to_str().unwrap(), "--out", out]);
    assert!(
        e.starts_with("error: ") && e.contains("nope.csv") && e.contains("not"),
        "{e}"
    );

    let good = write_signal(d, 500, None);
    let g = good.to_str().unwrap();
    let e = fails(&["detect", g, "--column", "speed", "--out", out]);
    assert!(e.contains("speed") && e.contains("acc"), "{e}");

    let e = fails(&["detect", g, "--delay", "500", "--out", out]);
    assert!(e.contains("delay 500"), "{e}");
    let e = fails(&["detect", g, "--delay", "499", "--out", out]);
    assert!(e.contains("delay 499"), "{e}");

    // 3 snapshots cannot be split into 2 bins of >= 2
    let e = fails(&[
        "detect",
        g,
        "--delay",
        "497",
        "--max-level",
        "1",
        "--out",
        out,
    ]);
    assert!(e.contains("too few"), "{e}");

    let e = fails(&["detect", g, "--svd-rank", "1.5", "--out", out]);
    assert!(e.contains("invalid SVD rank 1.5"), "{e}");

    let e = fails(&["detect", g, "--engine", "gpu", "--out", out]);
    assert!(e.contains("unknown engine \"gpu\""), "{e}");

    let e = fails(&["detect", g, "--dt=-1", "--out", out]);
    assert!(e.contains("--dt"), "{e}");

    let sub = tempfile::tempdir().unwrap();
    let nan = write_signal(sub.path(), 500, Some((123, "NaN")));
    let e = fails(&["detect", nan.to_str().unwrap(), "--out", out]);
    assert!(e.contains("123") && e.to_lowercase().contains("nan"), "{e}");
    let sub2 = tempfile::tempdir().unwrap();
    let inf = write_signal(sub2.path(), 500, Some((7, "inf")));
    let e = fails(&["detect", inf.to_str().unwrap(), "--out", out]);
    assert!(e.contains('7') && e.to_lowercase().contains("inf"), "{e}");

    let junk = d.join("junk.bin");
    std::fs::write(&junk, [0u8, 159, 146, 150, 0, 1, 2, 255]).unwrap();
    let e = fails(&["detect", junk.to_str().unwrap(), "--out", out]);
    assert!(e.contains("junk.bin"), "{e}");

    // output path is a file
    let file_out = d.join("file");
    std::fs::write(&file_out, "x").unwrap();
    let e = fails(&[
        "detect",
        g,
        "--delay",
        "400",
        "--max-level",
        "2",
        "--out",
        file_out.to_str().unwrap(),
    ]);
    assert!(e.contains("file"), "{e}");
}

/// A noise-free tone (Hankel rank 2), with the columns of [`write_signal`].
fn write_tone(dir: &Path, n: usize) -> PathBuf {
    write_csv(dir, "tone.csv", n, |k| {
        format!("{:.17e}", (0.05 * k as f64).cos())
    })
}

#[test]
fn rounding_limited_fits_are_noted() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_tone(dir.path(), 1000);
    for (rank, noted) in [("fixed:6", true), ("fixed:2", false)] {
        let out = dir.path().join(format!("out-{rank}").replace(':', "-"));
        let (ok, _, err) = run(&[
            "detect",
            input.to_str().unwrap(),
            "--delay",
            "700",
            "--max-level",
            "3",
            "--svd-rank",
            rank,
            "--no-figures",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        let line = err
            .lines()
            .find(|l| l.contains("of the largest (rank 6), so rounding errors alone"));
        assert_eq!(line.is_some(), noted, "{rank}: {err}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let warnings = summary["warnings"].as_array().unwrap();
        assert_eq!(
            warnings
                .iter()
                .any(|w| w.as_str().unwrap().contains("rounding errors alone")),
            noted,
            "{rank}"
        );
        let ratio = summary["levels"][0]["bins"][0]["sigma_ratio"]
            .as_f64()
            .unwrap();
        assert_eq!(
            ratio < mrdmd::ROUNDING_LIMITED_RATIO,
            noted,
            "{rank}: {ratio}"
        );
    }
}

/// `gearscope detect` with `env` set: (success, stderr).
fn run_with_env(args: &[&str], env: &[(&str, &str)]) -> (bool, String) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_gearscope"));
    cmd.args(args).env_remove("GEARSCOPE_MEMORY_BUDGET");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("run gearscope");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_memory_budget_below_the_estimate_refuses_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    // 16001 rows × 4000 snapshots: a 128 MB Gram, ranks up to 2000
    let big = write_csv(dir.path(), "big.csv", 20000, |k| {
        format!("{:.17e}", (k as f64 * 0.05).sin())
    });
    let out = dir.path().join("out");
    let line = fails(&[
        "detect",
        big.to_str().unwrap(),
        "--delay",
        "16000",
        "--memory-budget",
        "100M",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        line.starts_with("error: the mrDMD is estimated to need "),
        "{line}"
    );
    assert!(
        line.contains(
            "more than the memory budget of 100.0 MiB (--memory-budget; the machine has "
        ),
        "{line}"
    );
    assert!(line.contains("lower the estimate with --"), "{line}");
    assert!(line.contains("--svd-rank fixed:100 ("), "{line}");
    assert!(line.contains("raise the budget with --memory-budget or GEARSCOPE_MEMORY_BUDGET"));
    assert!(!out.exists(), "the output directory was created");
    // the environment variable, and the flag over it
    let input = write_signal(dir.path(), 1000, None);
    let args = [
        "detect",
        input.to_str().unwrap(),
        "--delay",
        "700",
        "--max-level",
        "4",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ];
    let (ok, err) = run_with_env(&args, &[("GEARSCOPE_MEMORY_BUDGET", "1M")]);
    assert!(
        !ok && err.contains("(GEARSCOPE_MEMORY_BUDGET; the machine has "),
        "{err}"
    );
    assert!(!out.exists(), "the output directory was created");
    let mut generous = args.to_vec();
    generous.extend(["--memory-budget", "64G"]);
    let (ok, err) = run_with_env(&generous, &[("GEARSCOPE_MEMORY_BUDGET", "1M")]);
    assert!(ok, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // 701 rows against 300 columns: the snapshot side (the Gram, maybe
    // refined or refitted), never the row side
    for level in summary["levels"].as_array().unwrap() {
        let fit = level["bins"][0]["fit"].as_str().unwrap();
        assert!(
            [
                "gram",
                "deflated",
                "refined",
                "deflated-refined",
                "explicit"
            ]
            .contains(&fit),
            "{fit}"
        );
    }
    // a budget that is not a size
    let mut bad = args.to_vec();
    bad.extend(["--memory-budget", "lots"]);
    let line = fails(&bad);
    assert!(
        line.contains("cannot read the memory size \"lots\""),
        "{line}"
    );
}
