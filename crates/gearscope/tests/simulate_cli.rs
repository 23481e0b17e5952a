//! `gearscope simulate`: outputs, determinism, bad-input messages.
use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gearscope"))
}

fn run_ok(args: &[&str]) -> String {
    let o = bin().args(args).output().unwrap();
    assert!(
        o.status.success(),
        "gearscope {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn run_err(args: &[&str]) -> String {
    let o = bin().args(args).output().unwrap();
    assert!(!o.status.success(), "gearscope {args:?} should fail");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn read_csv(p: &Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn csv_and_npy_outputs() {
    let d = tempfile::tempdir().unwrap();
    let csv = d.path().join("s.csv");
    run_ok(&[
        "simulate",
        "--crack",
        "--samples",
        "3000",
        "--out",
        csv.to_str().unwrap(),
    ]);
    let (header, rows) = read_csv(&csv);
    assert_eq!(header, "t,angle_deg,acc,x,v");
    assert_eq!(rows.len(), 3000);
    assert_eq!(rows[0][0], 0.0);
    assert!((rows[2999][0] - 2999.0 * 0.015).abs() < 1e-9);
    // The crack hit at 67° lies inside this record (3000 samples ≈ 80°).
    assert!(rows[2999][1] > 72.0);

    let npy = d.path().join("s.npy");
    run_ok(&[
        "simulate",
        "--crack",
        "--samples",
        "3000",
        "--out",
        npy.to_str().unwrap(),
    ]);
    let bytes = std::fs::read(&npy).unwrap();
    let header = String::from_utf8_lossy(&bytes[..128]);
    assert!(header.contains("(3000, 5"), "{header}");
    assert!(header.contains("<f8"));
    // Same numbers as the CSV (acc column of the last row).
    let last = f64::from_le_bytes(
        bytes[bytes.len() - 24..bytes.len() - 16]
            .try_into()
            .unwrap(),
    );
    assert_eq!(last, rows[2999][2]);
}

#[test]
fn same_seed_same_output_bit_for_bit() {
    let d = tempfile::tempdir().unwrap();
    let a = d.path().join("a.csv");
    let b = d.path().join("b.csv");
    let c = d.path().join("c.csv");
    for p in [&a, &b] {
        run_ok(&[
            "simulate",
            "--wind",
            "13",
            "--seed",
            "5",
            "--samples",
            "2000",
            "--out",
            p.to_str().unwrap(),
        ]);
    }
    run_ok(&[
        "simulate",
        "--wind",
        "13",
        "--seed",
        "6",
        "--samples",
        "2000",
        "--out",
        c.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
}

#[test]
fn presets_list_and_run() {
    let list = run_ok(&["simulate", "--list-presets"]);
    for name in [
        "steady-healthy",
        "wind5-cracked",
        "wind13-healthy",
        "grid-e3-s16-w13",
    ] {
        assert!(list.contains(name), "{list}");
    }
    assert_eq!(list.lines().count(), 24);
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("p.csv");
    run_ok(&[
        "simulate",
        "--preset",
        "wind5-cracked",
        "--samples",
        "500",
        "--out",
        p.to_str().unwrap(),
    ]);
    assert_eq!(read_csv(&p).1.len(), 500);
}

#[test]
fn torque_file_input() {
    let d = tempfile::tempdir().unwrap();
    let tq = d.path().join("tq.csv");
    let mut s = String::from("time,HSShftTq (kN-m)\n");
    for i in 0..1200 {
        let t = i as f64 * 0.015;
        s.push_str(&format!("{t},{}\n", 43.0 + 2.0 * (0.3 * t).sin()));
    }
    std::fs::write(&tq, s).unwrap();
    let out = d.path().join("o.csv");
    run_ok(&[
        "simulate",
        "--torque",
        tq.to_str().unwrap(),
        "--samples",
        "1000",
        "--out",
        out.to_str().unwrap(),
    ]);
    let steady = d.path().join("st.csv");
    run_ok(&[
        "simulate",
        "--samples",
        "1000",
        "--out",
        steady.to_str().unwrap(),
    ]);
    // The torque load changes the signal.
    assert_ne!(
        std::fs::read(&out).unwrap(),
        std::fs::read(&steady).unwrap()
    );
    // Too short for the request.
    let e = run_err(&[
        "simulate",
        "--torque",
        tq.to_str().unwrap(),
        "--samples",
        "5000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("needs 5000"), "{e}");
}

#[test]
fn bad_input_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("x.csv");
    let o = out.to_str().unwrap();
    let e = run_err(&["simulate", "--preset", "nosuch", "--out", o]);
    assert!(e.contains("unknown preset 'nosuch'"), "{e}");
    let e = run_err(&["simulate", "--severity", "-0.1", "--out", o]);
    assert!(e.contains("severity"), "{e}");
    let e = run_err(&["simulate", "--excitation", "4", "--out", o]);
    assert!(e.contains("1, 2 or 3"), "{e}");
    let e = run_err(&["simulate", "--wind", "fast", "--out", o]);
    assert!(e.contains("--wind"), "{e}");
    let e = run_err(&["simulate", "--wind", "40", "--samples", "100", "--out", o]);
    assert!(e.contains("operating range"), "{e}");
    let e = run_err(&[
        "simulate",
        "--out",
        d.path().join("x.txt").to_str().unwrap(),
    ]);
    assert!(e.contains(".csv or .npy"), "{e}");
    let e = run_err(&["simulate"]);
    assert!(e.contains("--out"), "{e}");
    let bad = d.path().join("bad.outb");
    std::fs::write(&bad, [7u8, 0, 1, 2]).unwrap();
    let e = run_err(&["simulate", "--torque", bad.to_str().unwrap(), "--out", o]);
    assert!(e.contains("bad.outb") && e.contains("format id 7"), "{e}");
    let e = run_err(&["simulate", "--seed", "3", "--out", o]);
    assert!(e.contains("synthetic wind"), "{e}");
}
