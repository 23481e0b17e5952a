//! `gearscope evaluate` end to end on a tiny protocol, and its bad-input cases.

mod common;
use common::run;

#[test]
fn a_tiny_evaluation_writes_every_output_and_reuses_its_outcomes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    let out_s = out.to_str().unwrap();
    // 1 calibration + 1 healthy + 1 cracked recording, every 8th sample (≈1 s each)
    let common = [
        "evaluate",
        "--seeds",
        "1",
        "--calibration-seeds",
        "1",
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
    ];
    let mut args: Vec<&str> = common.to_vec();
    args.extend(["--methods", "mrdmd,fft", "--out", out_s]);
    let (ok, stdout, stderr) = run(&args);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("| 13 m/s | mrdmd |") && stdout.contains("| 13 m/s | fft |"),
        "{stdout}"
    );
    for f in [
        "evaluation.json",
        "table.md",
        "indices.csv",
        "outcomes.json",
        "roc-w13.png",
        "roc-w13.svg",
        "calibration-mrdmd.json",
        "calibration-fft.json",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("evaluation.json")).unwrap())
            .unwrap();
    let ev = &json["evaluation"];
    assert!(ev["scenarios"]["grid-e1-s13-w13"].is_array());
    assert_eq!(ev["thresholds"]["e1-w13"].as_array().unwrap().len(), 2);
    let csv = std::fs::read_to_string(out.join("indices.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 2);
    // several recordings at once (default threads, on a machine with more
    // than one core): no per-recording CPU time or peak memory
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("## Cost per recording"), "{table}");

    // a calibration written by evaluate is accepted by detect --calibration
    let cal = out.join("calibration-mrdmd.json");
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    assert_eq!(c["method"], "mrdmd");

    // reusing the outcomes computes only the new method (tsa) and keeps the old numbers
    let out2 = dir.path().join("ev2");
    let mut args: Vec<&str> = common.to_vec();
    args.extend([
        "--methods",
        "mrdmd,fft,tsa",
        "--reuse",
        out_s,
        "--out",
        out2.to_str().unwrap(),
    ]);
    let (ok, _, stderr) = run(&args);
    assert!(ok, "{stderr}");
    let csv2 = std::fs::read_to_string(out2.join("indices.csv")).unwrap();
    assert_eq!(csv2.lines().count(), 1 + 3 * 3);
    let pick = |text: &str, method: &str| -> Vec<String> {
        text.lines()
            .filter(|l| l.split(',').nth(5) == Some(method))
            .map(|l| l.split(',').nth(6).unwrap().to_string())
            .collect()
    };
    assert_eq!(pick(&csv, "mrdmd"), pick(&csv2, "mrdmd"));
    assert_eq!(pick(&csv2, "tsa").len(), 3);
    // a finished run leaves no checkpoint
    assert!(!out.join("outcomes.partial.jsonl").exists());
    assert!(!out2.join("outcomes.partial.jsonl").exists());

    // a run killed halfway left a checkpoint: the same command resumes from
    // it (the checkpointed outcome is taken as it is, not recomputed), and
    // lines of another configuration or a torn last line are not reused
    let outcomes: Vec<gearscope::evaluate::Outcome> =
        serde_json::from_str(&std::fs::read_to_string(out.join("outcomes.json")).unwrap()).unwrap();
    let mut marked = outcomes[0].clone();
    marked
        .indicators
        .retain(|i| i.method == gearscope::detection::Method::Mrdmd);
    marked.indicators[0].damage_index = 12345.5;
    let cfg = gearscope::evaluate::EvalConfig {
        decimate: 8,
        ..Default::default()
    };
    let line = |fingerprint: String, o: &gearscope::evaluate::Outcome| {
        serde_json::to_string(&gearscope::evaluate::CheckpointLine {
            fingerprint,
            outcome: o.clone(),
        })
        .unwrap()
    };
    let mut other = marked.clone();
    other.recording = outcomes[1].recording.clone();
    other.indicators[0].damage_index = 999.0;
    let other_cfg = gearscope::evaluate::EvalConfig {
        decimate: 4,
        ..Default::default()
    };
    let out3 = dir.path().join("ev3");
    std::fs::create_dir_all(&out3).unwrap();
    std::fs::write(
        out3.join("outcomes.partial.jsonl"),
        format!(
            "{}\n{}\n{{\"fingerprint\": \"torn",
            line(cfg.fingerprint(), &marked),
            line(other_cfg.fingerprint(), &other)
        ),
    )
    .unwrap();
    let mut args: Vec<&str> = common.to_vec();
    args.extend(["--methods", "mrdmd", "--out", out3.to_str().unwrap()]);
    args.extend(["--threads", "1"]);
    let (ok, _, stderr) = run(&args);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("resuming from"), "{stderr}");
    // one recording at a time: the recomputed ones have their CPU time and
    // peak memory (the resumed one keeps what its checkpoint line had: none)
    let costs: Vec<(String, String)> = std::fs::read_to_string(out3.join("indices.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[10].to_string(), f[11].to_string())
        })
        .collect();
    assert_eq!(
        costs
            .iter()
            .filter(|(c, m)| c.is_empty() && m.is_empty())
            .count(),
        1,
        "{costs:?}"
    );
    for (cpu, peak) in costs.iter().filter(|(c, _)| !c.is_empty()) {
        assert!(cpu.parse::<f64>().unwrap() >= 0.0, "{cpu}");
        assert!(peak.parse::<u64>().unwrap() > 1_000_000, "{peak}");
    }
    assert!(stderr.contains("1 outcomes (2 lines"), "{stderr}");
    let csv3 = std::fs::read_to_string(out3.join("indices.csv")).unwrap();
    let mrdmd3 = pick(&csv3, "mrdmd");
    assert!(mrdmd3.contains(&"12345.5".to_string()), "{csv3}");
    assert!(!mrdmd3.contains(&"999".to_string()), "{csv3}");
    // the other recordings were computed afresh, with the same numbers as
    // before to 1e-12 (this run has one thread, the first had all cores:
    // docs/reliability.md, "Determinism")
    let fresh: Vec<f64> = pick(&csv, "mrdmd")
        .iter()
        .skip(1)
        .map(|v| v.parse().unwrap())
        .collect();
    let again: Vec<f64> = mrdmd3.iter().skip(1).map(|v| v.parse().unwrap()).collect();
    assert_eq!(again.len(), fresh.len());
    for (a, b) in again.iter().zip(&fresh) {
        assert!(
            (a - b).abs() <= 1e-12 * b.abs(),
            "{again:?} against {fresh:?}"
        );
    }
    assert!(!out3.join("outcomes.partial.jsonl").exists());
}

#[test]
fn bad_arguments_get_one_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let o = out.to_str().unwrap();
    for (args, want) in [
        (
            vec!["evaluate", "--calibration-seeds", "5", "--out", o],
            "needs at least 19 calibration seeds",
        ),
        (
            vec!["evaluate", "--methods", "svm", "--out", o],
            "unknown method",
        ),
        (vec!["evaluate", "--winds", "40", "--out", o], "3 to 25 m/s"),
        (
            vec!["evaluate", "--excitations", "4", "--out", o],
            "excitation",
        ),
        (
            vec!["evaluate", "--far", "1.5", "--out", o],
            "--far must be in (0, 1)",
        ),
        (
            vec!["evaluate", "--decimate", "0", "--out", o],
            "--decimate",
        ),
        (
            vec!["evaluate", "--reuse", "/nonexistent", "--out", o],
            "cannot read",
        ),
    ] {
        let (ok, _, stderr) = run(&args);
        assert!(!ok, "{args:?} succeeded");
        assert!(stderr.contains(want), "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
    }
    assert!(
        !out.exists(),
        "a failed evaluation left an output directory"
    );
}

#[test]
fn an_evaluation_that_will_not_fit_in_memory_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    let out_s = out.to_str().unwrap();
    // the tiny protocol above at full rate, the mrDMD only
    let base = [
        "evaluate",
        "--seeds=1",
        "--calibration-seeds=1",
        "--far=0.5",
        "--excitations=1",
        "--winds=13",
        "--severities=0.13",
        "--methods=mrdmd",
        "--decimate=1",
        "--out",
        out_s,
    ];
    // one thread: the whole budget for the one recording at a time
    let mut args = base.to_vec();
    args.extend(["--threads", "1", "--memory-budget", "100M"]);
    let (ok, _, stderr) = run(&args);
    assert!(!ok);
    let line = stderr.trim();
    assert_eq!(line.lines().count(), 1, "{stderr}");
    assert!(
        line.contains("more than the memory budget of 100.0 MiB (--memory-budget;"),
        "{line}"
    );
    assert!(!out.exists(), "nothing may be written: {}", out.display());
    // two threads share it: the sentence says so
    let mut args = base.to_vec();
    args.extend(["--threads", "2", "--memory-budget", "200M"]);
    let (ok, _, stderr) = run(&args);
    assert!(!ok);
    assert!(
        stderr.contains("with 2 worker threads the budget is shared by 2 recordings")
            && stderr.contains("more than the memory budget of 100.0 MiB"),
        "{stderr}"
    );
    assert!(!out.exists());
}

/// `--calibration-only`: the calibration recordings alone, their pooled
/// calibration as the full run writes it (the same threshold from the same
/// indices), the checkpoint kept; the full run into the same directory then
/// computes only the test recordings.
#[test]
fn a_calibration_only_run_writes_the_full_runs_calibration_and_keeps_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cal");
    let out_s = out.to_str().unwrap();
    let common = [
        "evaluate",
        "--calibration-seeds",
        "2",
        "--far",
        "0.34",
        "--excitations",
        "1",
        "--winds",
        "5,13",
        "--severities",
        "0.13",
        "--decimate",
        "8",
        "--methods",
        "mrdmd",
        "--threads",
        "1",
        "--out",
        out_s,
    ];
    let mut args: Vec<&str> = common.to_vec();
    args.extend(["--calibration-only", "--seeds", "0"]);
    let (ok, stdout, stderr) = run(&args);
    assert!(ok, "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    assert!(stderr.contains("from 4 healthy recordings"), "{stderr}");
    assert!(!out.join("evaluation.json").exists());
    let checkpoint = std::fs::read_to_string(out.join("outcomes.partial.jsonl")).unwrap();
    assert_eq!(checkpoint.lines().count(), 4);
    let read = |p: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let only = read(&out.join("calibration-mrdmd.json"));
    assert_eq!(only["n_healthy"], 4);
    assert!(
        only["source"]
            .as_str()
            .unwrap()
            .contains("all 4 healthy calibration recordings (excitations [1], winds [5.0, 13.0] m/s), every 8th sample"),
        "{only}"
    );
    // in two parts (--shard), their checkpoints concatenated (with a
    // recording repeated): the same calibration, nothing recomputed
    let merged = dir.path().join("merged");
    std::fs::create_dir_all(&merged).unwrap();
    let mut lines = String::new();
    for k in ["1/2", "2/2"] {
        let part = dir.path().join(format!("part{}", &k[..1]));
        let mut args: Vec<&str> = common[..common.len() - 1].to_vec();
        args.extend([part.to_str().unwrap(), "--calibration-only", "--shard", k]);
        let (ok, _, stderr) = run(&args);
        assert!(ok, "{stderr}");
        assert!(
            stderr.contains(&format!("part {k}: its 2 recordings are in")),
            "{stderr}"
        );
        assert!(!part.join("calibration-mrdmd.json").exists());
        lines += &std::fs::read_to_string(part.join("outcomes.partial.jsonl")).unwrap();
    }
    lines += checkpoint.lines().next().unwrap();
    lines += "\n";
    std::fs::write(merged.join("outcomes.partial.jsonl"), &lines).unwrap();
    let mut args: Vec<&str> = common[..common.len() - 1].to_vec();
    args.extend([merged.to_str().unwrap(), "--calibration-only"]);
    let (ok, _, stderr) = run(&args);
    assert!(ok, "{stderr}");
    assert!(stderr.contains(": 5 outcomes"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(merged.join("outcomes.partial.jsonl")).unwrap(),
        lines,
        "nothing is recomputed"
    );
    let sharded = read(&merged.join("calibration-mrdmd.json"));
    assert_eq!(sharded["threshold"], only["threshold"]);
    assert_eq!(sharded["healthy_indices"], only["healthy_indices"]);
    let (ok, _, stderr) = run(&["evaluate", "--shard", "3/2", "--out", out_s]);
    assert!(
        !ok && stderr.contains("--shard takes K/N with 1 <= K <= N"),
        "{stderr}"
    );

    // the full run resumes from the checkpoint: 4 test recordings computed
    let mut args: Vec<&str> = common.to_vec();
    args.extend(["--seeds", "1"]);
    let (ok, _, stderr) = run(&args);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("resuming from"), "{stderr}");
    assert!(stderr.contains(": 4 outcomes"), "{stderr}");
    let full = read(&out.join("calibration-mrdmd.json"));
    assert_eq!(full["threshold"], only["threshold"]);
    assert_eq!(full["healthy_indices"], only["healthy_indices"]);
    assert_eq!(full["configuration"], only["configuration"]);
}
