//! `gearscope bench`'s bad-input cases: one sentence, a non-zero exit, and no
//! table started.

mod common;
use common::run;

#[test]
fn bad_sizes_engines_and_runs_fail_before_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let work = dir.path().join("bench");
    let work_s = work.to_str().unwrap();
    for (args, says) in [
        (vec!["--sizes", "small,huge"], "unknown size \"huge\""),
        (vec!["--engines", "hankel,magic"], "magic"),
        (vec!["--runs", "0"], "at least 1"),
    ] {
        let mut full = vec!["bench", "--python", "none", "--work-dir", work_s];
        full.extend(args.iter().copied());
        let (ok, stdout, stderr) = run(&full);
        assert!(!ok, "{args:?} succeeded");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(stdout.is_empty(), "{args:?} printed {stdout}");
        assert!(!work.join("small.f64").exists(), "{args:?} wrote a signal");
    }
}

#[test]
fn child_with_a_missing_signal_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r0.f64");
    let missing = dir.path().join("missing.f64");
    let (ok, stdout, stderr) = run(&[
        "bench",
        "--child",
        "hankel",
        missing.to_str().unwrap(),
        "10",
        "2",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && stdout.is_empty(), "{stdout}");
    assert!(stderr.contains("cannot read"), "{stderr}");
    assert!(!out.exists());
}
