//! OpenFAST and CSV torque readers against files written by the test itself.
use gearsim::load::{torque_to_force, ForceScaling, TimeMapping, NATURAL_FREQUENCY};
use gearsim::torque::{
    read_channels, read_torque, write_openfast_binary, write_openfast_text, OutbFormat,
};
use std::path::PathBuf;

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gearsim-test-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn record() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let time: Vec<f64> = (0..500).map(|i| i as f64 * 0.0125).collect();
    let tq: Vec<f64> = time
        .iter()
        .map(|t| 40.0 + 3.0 * (0.7 * t).sin() + 0.5 * (5.1 * t).cos())
        .collect();
    let rpm: Vec<f64> = time.iter().map(|t| 1170.0 + 2.0 * t).collect();
    (time, tq, rpm)
}

#[test]
fn openfast_binary_all_formats_roundtrip() {
    let d = tmpdir("outb");
    let (time, tq, rpm) = record();
    for fmt in [
        OutbFormat::WithTime,
        OutbFormat::WithoutTime,
        OutbFormat::NoCompressWithoutTime,
        OutbFormat::ChanLenIn,
    ] {
        let p = d.join(format!("{fmt:?}.outb"));
        write_openfast_binary(
            &p,
            fmt,
            &time,
            &["GenSpeed", "HSShftTq"],
            &["rpm", "kN-m"],
            &[rpm.clone(), tq.clone()],
        )
        .unwrap();
        let table = read_channels(&p).unwrap();
        assert_eq!(table.names, vec!["GenSpeed", "HSShftTq"]);
        assert_eq!(table.units, vec!["(rpm)", "(kN-m)"]);
        let t = table.time.as_ref().unwrap();
        // int16 packing: error ≤ range/65535 (half a quantum plus f32 rounding of the scale).
        let q = if fmt == OutbFormat::NoCompressWithoutTime {
            1e-12
        } else {
            (43.5 - 36.5) / 65535.0
        };
        for i in 0..time.len() {
            assert!(
                (t[i] - time[i]).abs() < 1e-6,
                "{fmt:?} time {} vs {}",
                t[i],
                time[i]
            );
            assert!(
                (table.columns[1][i] - tq[i]).abs() <= q,
                "{fmt:?} {} vs {}",
                table.columns[1][i],
                tq[i]
            );
        }
        // Default channel HSShftTq, converted kN m → N m, uniform sample time recovered.
        let s = read_torque(&p, None).unwrap();
        assert!((s.values[10] - 1e3 * tq[10]).abs() <= 1e3 * q);
        assert!((s.dt - 0.0125).abs() < 1e-9, "{}", s.dt);
        // Channel by name and by index.
        assert!(read_torque(&p, Some("hsshfttq")).is_ok());
        let e = read_torque(&p, Some("0")).unwrap_err().to_string();
        assert!(e.contains("not a torque unit"), "{e}");
    }
}

#[test]
fn openfast_text_roundtrip_and_csv() {
    let d = tmpdir("out");
    let (time, tq, rpm) = record();
    let p = d.join("run.out");
    write_openfast_text(
        &p,
        &time,
        &["GenSpeed", "GenTq"],
        &["rpm", "kN-m"],
        &[rpm.clone(), tq.clone()],
    )
    .unwrap();
    let s = read_torque(&p, None).unwrap();
    assert_eq!(s.values.len(), 500);
    assert!((s.values[7] - 1e3 * tq[7]).abs() < 1e-5);
    assert!((s.dt - 0.0125).abs() < 1e-12);

    let c = d.join("torque.csv");
    let mut text = String::from("# a comment\ntime,torque [kN-m]\n");
    for (t, q) in time.iter().zip(&tq) {
        text.push_str(&format!("{t},{q}\n"));
    }
    std::fs::write(&c, text).unwrap();
    let s = read_torque(&c, None).unwrap();
    assert!((s.values[3] - 1e3 * tq[3]).abs() < 1e-9);
    // Headerless single column: N m.
    let c2 = d.join("plain.csv");
    std::fs::write(&c2, "1.5\n2.5\n3.5\n").unwrap();
    let s2 = read_torque(&c2, None).unwrap();
    assert_eq!(s2.values, vec![1.5, 2.5, 3.5]);
    assert!(s2.dt.is_nan());
    // Physical time mapping from the file's own time step.
    let f = torque_to_force(
        &s,
        TimeMapping::Scaled {
            units_per_second: NATURAL_FREQUENCY,
        },
        &ForceScaling::default(),
        2,
        0.015,
    )
    .unwrap();
    assert!((f.spacing - 0.0125 * NATURAL_FREQUENCY).abs() < 1e-6);
}

#[test]
fn malformed_torque_files_are_clear_errors() {
    let d = tmpdir("bad");
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "ragged.csv",
            b"time,torque\n0,1\n1\n".to_vec(),
            "line 3 has 1 values",
        ),
        (
            "word.csv",
            b"time,torque\n0,1\n1,abc\n".to_vec(),
            "not a number",
        ),
        ("empty.csv", b"".to_vec(), "no data rows"),
        ("nohdr.out", b"hello\n1 2 3\n".to_vec(), "no channel header"),
        ("badid.outb", vec![9, 0, 1, 0, 0, 0], "format id 9"),
        (
            "short.outb",
            vec![2, 0, 1, 0, 0, 0, 5, 0, 0, 0],
            "truncated",
        ),
        ("notorque.csv", b"a,b\n1,2\n".to_vec(), "no torque channel"),
        ("file.xyz", b"1\n".to_vec(), "extension"),
    ];
    for (name, bytes, msg) in cases {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        let e = read_torque(&p, None).unwrap_err().to_string();
        assert!(e.contains(msg), "{name}: {e}");
        assert!(e.contains(name), "{name}: {e}");
    }
    // A binary file whose size disagrees with its header.
    let (time, tq, _) = record();
    let p = d.join("cut.outb");
    write_openfast_binary(
        &p,
        OutbFormat::WithoutTime,
        &time,
        &["HSShftTq"],
        &["kN-m"],
        &[tq],
    )
    .unwrap();
    let mut b = std::fs::read(&p).unwrap();
    b.truncate(b.len() - 3);
    std::fs::write(&p, b).unwrap();
    let e = read_torque(&p, None).unwrap_err().to_string();
    assert!(e.contains("header announces"), "{e}");
    assert!(read_torque(&d.join("missing.csv"), None)
        .unwrap_err()
        .to_string()
        .contains("cannot be read"));
}
