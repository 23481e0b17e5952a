//! `gearscope bench --population` at the tiny `small` scale: the JSONL lines,
//! the summary, resuming into the same `--out`, and bad input.

mod common;
use common::run;

fn pop_args<'a>(out: &'a str, work: &'a str, seeds: &'a str) -> Vec<&'a str> {
    vec![
        "bench",
        "--population",
        "--scale",
        "small",
        "--scenarios",
        "e1-w5",
        "--cases",
        "healthy,trend",
        "--references",
        "none",
        "--seeds",
        seeds,
        "--out",
        out,
        "--work-dir",
        work,
    ]
}

#[test]
fn small_population_writes_lines_and_a_summary_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pop.jsonl");
    let work = dir.path().join("work");
    let (out_s, work_s) = (out.to_str().unwrap(), work.to_str().unwrap());

    let (ok, stdout, stderr) = run(&pop_args(out_s, work_s, "1"));
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("2 signals to measure, 0 already"),
        "{stderr}"
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2, "{text}");
    for (l, case) in lines.iter().zip(["healthy", "trend"]) {
        assert_eq!(l["scale"], "small");
        assert_eq!(l["scenario"], "e1-w5");
        assert_eq!(l["case"], case);
        assert_eq!(l["seed"], 30001);
        assert_eq!(l["engine"], "hankel");
        assert_eq!(
            (l["samples"].clone(), l["delay"].clone()),
            (3000.into(), 2000.into())
        );
        assert!(l["wall_seconds"].as_f64().unwrap() > 0.0);
        assert!(l["peak_rss_bytes"].as_u64().unwrap() > 1 << 20);
        assert_eq!(l["ranks"].as_array().unwrap().len(), 7, "levels 0-6");
        assert!(l["references"].as_object().unwrap().is_empty());
    }
    assert!(stdout.contains("| healthy, 5 m/s | 1 |"), "{stdout}");
    assert!(
        stdout.contains("| healthy + trend 0→5 × RMS | 1 |"),
        "{stdout}"
    );
    assert!(stdout.contains("| all | 2 |"), "{stdout}");
    assert!(stdout.contains("none run"), "{stdout}");
    // the signals and residuals are not left behind
    let left: Vec<_> = std::fs::read_dir(work.join("population"))
        .unwrap()
        .collect();
    assert!(left.is_empty(), "{left:?}");

    // a second seed: only the new signals are measured, the old lines stay
    let (ok, stdout, stderr) = run(&pop_args(out_s, work_s, "2"));
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("2 signals to measure, 2 already"),
        "{stderr}"
    );
    let text2 = std::fs::read_to_string(&out).unwrap();
    assert!(text2.starts_with(&text), "earlier lines rewritten");
    assert_eq!(text2.lines().count(), 4);
    assert!(text2.contains("\"seed\":30002"));
    assert!(stdout.contains("| all | 4 |"), "{stdout}");

    // the same again: nothing to measure, the file unchanged
    let (ok, stdout, stderr) = run(&pop_args(out_s, work_s, "2"));
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("0 signals to measure, 4 already"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), text2);
    assert!(stdout.contains("| all | 4 |"), "{stdout}");

    // a line cut off by a kill is dropped and its signal measured again
    let last = text2.lines().last().unwrap();
    let cut = &text2[..text2.len() - last.len() / 2 - 1];
    std::fs::write(&out, cut).unwrap();
    let (ok, stdout, stderr) = run(&pop_args(out_s, work_s, "2"));
    assert!(ok, "{stderr}");
    assert!(stderr.contains("last line was cut off"), "{stderr}");
    assert!(
        stderr.contains("1 signals to measure, 3 already"),
        "{stderr}"
    );
    let text3 = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text3.lines().count(), 4, "{text3}");
    for l in text3.lines() {
        serde_json::from_str::<serde_json::Value>(l).unwrap();
    }
    assert!(stdout.contains("| all | 4 |"), "{stdout}");
}

#[test]
fn bad_population_input_gives_one_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pop.jsonl");
    let work = dir.path().join("work");
    let (out_s, work_s) = (out.to_str().unwrap(), work.to_str().unwrap());
    let dir_s = dir.path().to_str().unwrap();
    for (swap, says) in [
        (("--scenarios", "e4-w5"), "unknown scenario \"e4-w5\""),
        (("--seeds", "0"), "--seeds must be at least 1"),
        (("--cases", "healthy,rusty"), "unknown case \"rusty\""),
        (("--references", "none,dense"), "cannot be combined"),
        (("--out", dir_s), "cannot read --out"),
    ] {
        let mut args = pop_args(out_s, work_s, "1");
        let i = args.iter().position(|a| *a == swap.0).unwrap();
        args[i + 1] = swap.1;
        let (ok, stdout, stderr) = run(&args);
        assert!(!ok, "{swap:?} succeeded");
        assert!(stderr.contains(says), "{swap:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{swap:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(stdout.is_empty(), "{swap:?} printed {stdout}");
        assert!(!out.exists(), "{swap:?} wrote {out_s}");
    }
    // a file that is not this bench's records is refused, not appended to
    std::fs::write(&out, "not json\n{}\n").unwrap();
    let (ok, _, stderr) = run(&pop_args(out_s, work_s, "1"));
    assert!(!ok);
    assert!(
        stderr.contains("line 1 is not a population-bench record"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "not json\n{}\n");
}
