//! Integration tests of `gearscope::io`: round trips of every format and every error message.

use std::path::{Path, PathBuf};

use gearscope::io::{
    ensure_out_dir, read_signal, read_table, write_atomic_with, write_csv, write_json,
    write_npy_1d, write_npy_2d, write_npy_columns, ColumnSel, Format, IoError,
};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temporary directory")
}

fn write(dir: &Path, name: &str, content: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

fn sel(s: &str) -> ColumnSel {
    s.parse().unwrap()
}

fn err_msg(r: Result<gearscope::io::Signal, IoError>) -> String {
    match r {
        Ok(s) => panic!("expected an error, got a signal of {} samples", s.len()),
        Err(e) => e.to_string(),
    }
}

/// Builds an NPY v1.0 file from a dtype (as a Python literal, e.g. `"'<f8'"`),
/// shape, order flag and raw data bytes.
fn npy_bytes(descr: &str, shape: &[usize], fortran: bool, data: &[u8]) -> Vec<u8> {
    let shape_txt = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': {descr}, 'fortran_order': {}, 'shape': {shape_txt}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

fn test_signal(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| (0.1 * i as f64).sin() * 1e3 + 1.0 / 3.0)
        .collect()
}

// ---------------------------------------------------------------- round trips

#[test]
fn csv_round_trip_is_bit_exact_and_picks_acc() {
    let d = tmp();
    let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.015).collect();
    let ang: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
    let acc = test_signal(50);
    let p = d.path().join("sim.csv");
    write_csv(&p, &["t", "angle_deg", "acc"], &[&t, &ang, &acc]).unwrap();
    let s = read_signal(&p, None).unwrap();
    assert_eq!(s.format, Format::Csv);
    assert_eq!(s.name, "acc");
    assert_eq!(s.index, 2);
    assert_eq!(
        s.values, acc,
        "shortest round-trip formatting must be exact"
    );
    assert_eq!(s.t.as_deref(), Some(&t[..]));
    assert_eq!(s.angle_deg.as_deref(), Some(&ang[..]));
    assert_eq!(s.columns, vec!["t", "angle_deg", "acc"]);
    // t is uniform to 1e-6 relative, so the sample interval follows from it.
    assert!((s.sample_interval().unwrap() - 0.015).abs() < 1e-12);
    // Selecting by index and by name (case-insensitive) gives the same column.
    let by_idx = read_signal(&p, Some(&sel("1"))).unwrap();
    assert_eq!(by_idx.values, ang);
    assert_eq!(
        by_idx.angle_deg, None,
        "the selected column is not repeated"
    );
    let by_name = read_signal(&p, Some(&sel("ANGLE_DEG"))).unwrap();
    assert_eq!(by_name.values, ang);
}

#[test]
fn csv_without_header_semicolon_and_decimal_comma() {
    let d = tmp();
    let p = write(d.path(), "a.csv", b"1;2,5\n3;-4,25\n5;6\n");
    let t = read_table(&p).unwrap();
    assert!(!t.has_header);
    assert_eq!(t.columns, vec![vec![1.0, 3.0, 5.0], vec![2.5, -4.25, 6.0]]);
    let s = read_signal(&p, Some(&sel("1"))).unwrap();
    assert_eq!(s.name, "1");
    assert_eq!(s.values, vec![2.5, -4.25, 6.0]);
}

#[test]
fn csv_quoted_header_comments_blank_lines_and_trailing_delimiter() {
    let d = tmp();
    let p = write(
        d.path(),
        "b.csv",
        b"\xef\xbb\xbf# recorded on rig 2\n\"time\",\"x\",\n0.0,1.5,\n\n0.5,2.5,\n1.0,3.5,\n",
    );
    let s = read_signal(&p, None).unwrap();
    // 't'/'time' is auxiliary, so 'x' is the only candidate column.
    assert_eq!(s.name, "x");
    assert_eq!(s.values, vec![1.5, 2.5, 3.5]);
    assert_eq!(s.t, Some(vec![0.0, 0.5, 1.0]));
    assert_eq!(s.sample_interval(), Some(0.5));
}

#[test]
fn comma_separated_txt_and_extensionless_files_are_sniffed() {
    let d = tmp();
    let p = write(d.path(), "export.txt", b"t,acc\n0,1.5\n1,2.5\n");
    let s = read_signal(&p, None).unwrap();
    assert_eq!(s.format, Format::Csv);
    assert_eq!(s.values, vec![1.5, 2.5]);
    let p = write(d.path(), "dump", b"0 1.5  # a, b\n1 2.5\n");
    let s = read_signal(&p, Some(&sel("1"))).unwrap();
    assert_eq!(s.format, Format::Text);
    assert_eq!(s.values, vec![1.5, 2.5]);
}

#[test]
fn single_column_csv_without_extension_hint() {
    let d = tmp();
    let p = write(d.path(), "one.csv", b"0.5\n-1\n2e-3\n");
    let s = read_signal(&p, None).unwrap();
    assert_eq!(s.values, vec![0.5, -1.0, 0.002]);
    assert_eq!(s.t, None);
    assert_eq!(s.sample_interval(), None);
}

#[test]
fn whitespace_text_with_comment_header_and_inline_comments() {
    let d = tmp();
    // What numpy.savetxt(fname, X, header="t acc") writes, plus an inline comment.
    let p = write(
        d.path(),
        "rig.txt",
        b"# t acc\n0.0 1.0\n0.1\t2.0   # spike\n\n0.2   -3.0\n",
    );
    let s = read_signal(&p, None).unwrap();
    assert_eq!(s.format, Format::Text);
    assert_eq!(s.name, "acc");
    assert_eq!(s.values, vec![1.0, 2.0, -3.0]);
    assert_eq!(s.t, Some(vec![0.0, 0.1, 0.2]));
}

#[test]
fn whitespace_text_with_header_row_and_no_header() {
    let d = tmp();
    let p = write(d.path(), "h.dat", b"a b c\n1 2 3\n4 5 6\n");
    let s = read_signal(&p, Some(&sel("b"))).unwrap();
    assert_eq!(s.values, vec![2.0, 5.0]);
    let p = write(d.path(), "n.dat", b"# free text comment here\n1 2\n3 4\n");
    let t = read_table(&p).unwrap();
    assert!(
        !t.has_header,
        "a comment with a different word count is no header"
    );
    assert_eq!(t.columns, vec![vec![1.0, 3.0], vec![2.0, 4.0]]);
}

#[test]
fn npy_f64_round_trip_1d_and_2d_both_layouts() {
    let d = tmp();
    let x = test_signal(101);
    let p = d.path().join("r.npy");
    write_npy_1d(&p, &x).unwrap();
    let s = read_signal(&p, None).unwrap();
    assert_eq!(s.format, Format::Npy);
    assert_eq!(s.values, x);

    // (n, k) layout: column j is data[:, j].
    let n = 40;
    let data: Vec<f64> = (0..n * 3).map(|k| k as f64).collect();
    let p2 = d.path().join("tall.npy");
    write_npy_2d(&p2, n, 3, &data).unwrap();
    let c1 = read_signal(&p2, Some(&ColumnSel::Index(1))).unwrap();
    assert_eq!(
        c1.values,
        (0..n).map(|i| (i * 3 + 1) as f64).collect::<Vec<_>>()
    );
    // (k, n) layout (imfs.npy): series are rows.
    let p3 = d.path().join("wide.npy");
    write_npy_2d(&p3, 3, n, &data).unwrap();
    let r2 = read_signal(&p3, Some(&ColumnSel::Index(2))).unwrap();
    assert_eq!(r2.values, data[2 * n..3 * n].to_vec());
    // (1, n) is squeezed to one column and needs no selection.
    let p4 = d.path().join("row.npy");
    write_npy_2d(&p4, 1, n, &data[..n]).unwrap();
    assert_eq!(read_signal(&p4, None).unwrap().values, data[..n].to_vec());
}

#[test]
fn npy_written_bytes_match_numpy_layout() {
    // Our writer must produce what numpy.load reads: magic, v1.0, '<f8', C order, 64-byte aligned.
    let d = tmp();
    let p = d.path().join("x.npy");
    write_npy_2d(&p, 2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
    let b = std::fs::read(&p).unwrap();
    assert_eq!(&b[..6], b"\x93NUMPY");
    let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
    assert_eq!((10 + hlen) % 64, 0);
    let header = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
    assert!(header.contains("'descr': '<f8'"), "{header}");
    assert!(header.contains("'fortran_order': False"), "{header}");
    // npyz writes `(2, 3, )`, which is the same Python tuple as `(2, 3)`.
    let shape_txt = header.split("'shape': (").nth(1).unwrap();
    let shape_txt = &shape_txt[..shape_txt.find(')').unwrap()];
    let shape: Vec<&str> = shape_txt
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    assert_eq!(shape, vec!["2", "3"], "{header}");
    let data = &b[10 + hlen..];
    assert_eq!(data.len(), 48);
    assert_eq!(&data[8..16], &2.0f64.to_le_bytes());
}

#[test]
fn npy_other_dtypes_byte_orders_and_fortran_order() {
    let d = tmp();
    let f32s: Vec<f32> = vec![0.5, -1.25, 3.0];
    let bytes: Vec<u8> = f32s.iter().flat_map(|v| v.to_le_bytes()).collect();
    let p = write(d.path(), "f4.npy", &npy_bytes("'<f4'", &[3], false, &bytes));
    assert_eq!(read_signal(&p, None).unwrap().values, vec![0.5, -1.25, 3.0]);

    let bytes: Vec<u8> = [-3i16, 7, 32767]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let p = write(d.path(), "i2.npy", &npy_bytes("'<i2'", &[3], false, &bytes));
    assert_eq!(
        read_signal(&p, None).unwrap().values,
        vec![-3.0, 7.0, 32767.0]
    );

    let bytes: Vec<u8> = [-3i32, 70000, 5]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let p = write(d.path(), "i4.npy", &npy_bytes("'<i4'", &[3], false, &bytes));
    assert_eq!(
        read_signal(&p, None).unwrap().values,
        vec![-3.0, 70000.0, 5.0]
    );

    let bytes: Vec<u8> = [-3i64, 1 << 40, 5]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let p = write(d.path(), "i8.npy", &npy_bytes("'<i8'", &[3], false, &bytes));
    assert_eq!(
        read_signal(&p, None).unwrap().values,
        vec![-3.0, (1u64 << 40) as f64, 5.0]
    );

    let bytes: Vec<u8> = [1.5f64, 2.5].iter().flat_map(|v| v.to_be_bytes()).collect();
    let p = write(d.path(), "be.npy", &npy_bytes("'>f8'", &[2], false, &bytes));
    assert_eq!(read_signal(&p, None).unwrap().values, vec![1.5, 2.5]);

    // A 4 × 2 array a[i][j] = 10 i + j stored in Fortran order (column-major).
    let (r, c) = (4usize, 2usize);
    let mut fdata = Vec::new();
    for j in 0..c {
        for i in 0..r {
            fdata.extend_from_slice(&((10 * i + j) as f64).to_le_bytes());
        }
    }
    let p = write(
        d.path(),
        "f.npy",
        &npy_bytes("'<f8'", &[r, c], true, &fdata),
    );
    let s = read_signal(&p, Some(&ColumnSel::Index(1))).unwrap();
    assert_eq!(s.values, vec![1.0, 11.0, 21.0, 31.0]);
}

#[test]
fn structured_npy_carries_column_names() {
    let d = tmp();
    let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.015).collect();
    let ang: Vec<f64> = (0..20).map(|i| i as f64 * 2.5).collect();
    let acc = test_signal(20);
    let p = d.path().join("sim.npy");
    write_npy_columns(&p, &["t", "angle_deg", "acc"], &[&t, &ang, &acc]).unwrap();
    let s = read_signal(&p, None).unwrap();
    assert_eq!(s.format, Format::Npy);
    assert_eq!((s.name.as_str(), s.index), ("acc", 2));
    assert_eq!(s.values, acc);
    assert_eq!(s.t.as_deref(), Some(&t[..]));
    assert_eq!(s.angle_deg.as_deref(), Some(&ang[..]));
    let info = serde_json::to_value(s.info()).unwrap();
    assert_eq!(
        info,
        serde_json::json!({
            "path": p.display().to_string(), "format": "npy", "column": "acc",
            "column_index": 2, "samples": 20, "sample_rate": null,
            "has_t": true, "has_angle_deg": true
        })
    );

    // Mixed field types and byte orders, as numpy writes for
    // np.dtype([('a', '>f4'), ('b', '<i2'), ('c', 'u1')]).
    let mut data = Vec::new();
    for (a, b, c) in [(0.5f32, -7i16, 200u8), (-1.5, 300, 1)] {
        data.extend_from_slice(&a.to_be_bytes());
        data.extend_from_slice(&b.to_le_bytes());
        data.push(c);
    }
    let descr = "[('a', '>f4'), ('b', '<i2'), ('c', '|u1')]";
    let bytes = npy_bytes(descr, &[2], false, &data);
    let p = write(d.path(), "rec.npy", &bytes);
    let tbl = read_table(&p).unwrap();
    assert!(tbl.has_header);
    assert_eq!(tbl.names, ["a", "b", "c"]);
    assert_eq!(
        tbl.columns,
        vec![vec![0.5, -1.5], vec![-7.0, 300.0], vec![200.0, 1.0]]
    );

    // Names must be unique and non-empty.
    let e =
        write_npy_columns(d.path().join("dup.npy"), &["x", "x"], &[&[1.0], &[2.0]]).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "cannot write {}: the column name \"x\" is empty or repeated",
            d.path().join("dup.npy").display()
        )
    );
}

fn write_wav(path: &Path, spec: hound::WavSpec, frames: &[Vec<f64>]) {
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    for frame in frames {
        for &v in frame {
            match spec.sample_format {
                hound::SampleFormat::Float => w.write_sample(v as f32).unwrap(),
                hound::SampleFormat::Int => w.write_sample(v as i32).unwrap(),
            }
        }
    }
    w.finalize().unwrap();
}

#[test]
fn wav_pcm_all_bit_depths_and_float() {
    let d = tmp();
    for bits in [8u16, 16, 24, 32] {
        let full = 2f64.powi(i32::from(bits) - 1);
        let spec = hound::WavSpec {
            channels: 2,
            sample_rate: 8000,
            bits_per_sample: bits,
            sample_format: hound::SampleFormat::Int,
        };
        let frames = vec![
            vec![0.0, -full],
            vec![full / 2.0, full - 1.0],
            vec![-full / 4.0, 1.0],
        ];
        let p = d.path().join(format!("pcm{bits}.wav"));
        write_wav(&p, spec, &frames);
        let s0 = read_signal(&p, Some(&ColumnSel::Index(0))).unwrap();
        assert_eq!(s0.format, Format::Wav);
        assert_eq!(s0.sample_rate, Some(8000.0));
        assert_eq!(s0.sample_interval(), Some(1.0 / 8000.0));
        assert_eq!(s0.values, vec![0.0, 0.5, -0.25], "{bits}-bit channel 0");
        let s1 = read_signal(&p, Some(&ColumnSel::Index(1))).unwrap();
        assert_eq!(
            s1.values,
            vec![-1.0, (full - 1.0) / full, 1.0 / full],
            "{bits}-bit channel 1"
        );
    }
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 44100,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let p = d.path().join("float.wav");
    write_wav(&p, spec, &[vec![0.25], vec![-2.5], vec![1e-3]]);
    let s = read_signal(&p, None).unwrap();
    assert_eq!(s.values, vec![0.25, -2.5, f64::from(1e-3f32)]);
}

#[test]
fn json_and_atomic_writes() {
    let d = tmp();
    let p = d.path().join("summary.json");
    write_json(
        &p,
        &serde_json::json!({"rank": [3, 2], "verdict": "damaged"}),
    )
    .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    assert_eq!(v["rank"][1], 2);
    assert_eq!(v["verdict"], "damaged");
    // A writer that fails half-way leaves the old file intact and no temporary file behind.
    let err = write_atomic_with(&p, |w| {
        use std::io::Write;
        w.write_all(b"{\"half")?;
        Err(std::io::Error::other("simulated failure"))
    })
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("could not write {}: simulated failure", p.display())
    );
    let v2: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    assert_eq!(v, v2);
    let names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, vec!["summary.json".to_string()]);
}

#[test]
fn ensure_out_dir_creates_nested_and_rejects_files() {
    let d = tmp();
    let nested = d.path().join("a/b/c");
    ensure_out_dir(&nested).unwrap();
    assert!(nested.is_dir());
    ensure_out_dir(&nested).unwrap(); // idempotent
    let f = write(d.path(), "file", b"x");
    let e = ensure_out_dir(&f).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("output path {} exists and is not a directory", f.display())
    );
}

// ---------------------------------------------------------------- errors

#[test]
fn error_missing_file() {
    let d = tmp();
    let p = d.path().join("nope.csv");
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!("input file {} does not exist", p.display())
    );
}

#[test]
fn error_directory_and_unknown_format() {
    let d = tmp();
    let m = err_msg(read_signal(d.path(), None));
    assert_eq!(
        m,
        format!(
            "could not read {}: it is a directory, not a file",
            d.path().display()
        )
    );
    let p = write(d.path(), "blob.bin", &[0u8, 1, 2, 3, 255, 0]);
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{} is not a signal file gearscope can read (it is binary data of an unknown kind); accepted are CSV, NPY, WAV, MAT, HDF5, TDMS, Parquet and whitespace-separated text",
            p.display()
        )
    );
    let p = write(d.path(), "fake.npy", b"1,2,3\n");
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{} is not a readable NPY file: it does not start with the NPY magic bytes",
            p.display()
        )
    );
    let p = write(d.path(), "fake.wav", b"RIFF\x04\x00\x00\x00WAVEjunk");
    let m = err_msg(read_signal(&p, None));
    assert!(
        m.starts_with(&format!("{} is not a readable WAV file: ", p.display())),
        "{m}"
    );
}

#[test]
fn error_npy_unsupported_dtype_and_ndim() {
    let d = tmp();
    let p = write(
        d.path(),
        "c.npy",
        &npy_bytes("'<c16'", &[1], false, &[0u8; 16]),
    );
    let m = err_msg(read_signal(&p, None));
    assert_eq!(
        m,
        format!(
            "{} is not a readable NPY file: dtype <c16 is not supported (use float64, float32 or an integer type)",
            p.display()
        )
    );
    let p = write(
        d.path(),
        "3d.npy",
        &npy_bytes("'<f8'", &[2, 2, 2], false, &[0u8; 64]),
    );
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{} is not a readable NPY file: it has 3 dimensions of length > 1 (shape [2, 2, 2]); only 1-D and 2-D arrays are signals",
            p.display()
        )
    );
    let p = write(
        d.path(),
        "short.npy",
        &npy_bytes("'<f8'", &[4], false, &[0u8; 16]),
    );
    let m = err_msg(read_signal(&p, None));
    assert!(
        m.starts_with(&format!(
            "{} is not a readable NPY file: data could not be read",
            p.display()
        )),
        "{m}"
    );
}

#[test]
fn error_unknown_column_lists_available() {
    let d = tmp();
    let p = write(d.path(), "h.csv", b"t,acc\n0,1\n1,2\n");
    assert_eq!(
        err_msg(read_signal(&p, Some(&sel("vel")))),
        format!(
            "{} has no column \"vel\"; available columns are 0 \"t\", 1 \"acc\"",
            p.display()
        )
    );
    assert_eq!(
        err_msg(read_signal(&p, Some(&sel("5")))),
        format!(
            "{} has no column index 5; available columns are 0 \"t\", 1 \"acc\"",
            p.display()
        )
    );
    let p = write(d.path(), "n.csv", b"0,1,2\n1,2,3\n");
    assert_eq!(
        err_msg(read_signal(&p, Some(&sel("3")))),
        format!(
            "{} has no column index 3; available columns are indices 0 to 2",
            p.display()
        )
    );
}

#[test]
fn error_ambiguous_default_column() {
    let d = tmp();
    let p = write(d.path(), "two.csv", b"t,x,y\n0,1,2\n1,2,3\n");
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{} has 3 columns (0 \"t\", 1 \"x\", 2 \"y\") and none is called \"acc\"; choose one with --column NAME|INDEX",
            p.display()
        )
    );
    let p = d.path().join("stereo.wav");
    let spec = hound::WavSpec {
        channels: 2,
        sample_rate: 100,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    write_wav(&p, spec, &[vec![1.0, 2.0]]);
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{} has 2 columns (indices 0 to 1) and none is called \"acc\"; choose one with --column NAME|INDEX",
            p.display()
        )
    );
}

#[test]
fn error_non_numeric_cell_names_line_and_column() {
    let d = tmp();
    let p = write(d.path(), "bad.csv", b"t,acc\n0,1\n1,oops\n");
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{}, line 3, column \"acc\" (index 1): \"oops\" is not a number",
            p.display()
        )
    );
    let p = write(d.path(), "bad.txt", b"# comment\n1 2\n3 x\n");
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!("{}, line 3, column 1: \"x\" is not a number", p.display())
    );
    let p = write(d.path(), "empty_cell.csv", b"a,b\n1,\n");
    assert_eq!(
        err_msg(read_signal(&p, Some(&sel("a")))),
        format!(
            "{}, line 2, column \"b\" (index 1): \"\" is not a number",
            p.display()
        )
    );
}

#[test]
fn error_mixed_first_row() {
    let d = tmp();
    let p = write(d.path(), "mixed.csv", b"0.1,0.2,abc\n1,2,3\n");
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{}, line 1: the first row mixes names and numbers (\"abc\" in column 2); a header must contain only names and a data row only numbers",
            p.display()
        )
    );
}

#[test]
fn error_non_finite_sample_index() {
    let d = tmp();
    let p = write(d.path(), "nan.csv", b"t,acc\n0,1\n1,2\n2,NaN\n3,inf\n");
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{}: sample 2 of column \"acc\" (index 1) is NaN; every sample must be a finite number",
            p.display()
        )
    );
    let p = d.path().join("inf.npy");
    write_npy_1d(&p, &[0.0, 1.0, f64::NEG_INFINITY]).unwrap();
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{}: sample 2 of column 0 is -inf; every sample must be a finite number",
            p.display()
        )
    );
    // A NaN in a column that is not used is no error.
    let p = write(d.path(), "other.csv", b"a,b\n1,nan\n2,3\n");
    assert_eq!(
        read_signal(&p, Some(&sel("a"))).unwrap().values,
        vec![1.0, 2.0]
    );
    // But a NaN in the t column that comes along is.
    let p = write(d.path(), "tnan.csv", b"t,acc\nnan,1\n2,3\n");
    assert!(err_msg(read_signal(&p, None)).contains("sample 0 of column \"t\" (index 0) is NaN"));
}

#[test]
fn error_empty_signal() {
    let d = tmp();
    for (name, content) in [
        ("e.csv", &b""[..]),
        ("h.csv", &b"t,acc\n"[..]),
        ("c.txt", &b"# only a comment\n\n"[..]),
    ] {
        let p = write(d.path(), name, content);
        assert_eq!(
            err_msg(read_signal(&p, None)),
            format!("{} contains no samples", p.display())
        );
    }
    let p = d.path().join("e.npy");
    write_npy_1d(&p, &[]).unwrap();
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!("{} contains no samples", p.display())
    );
    let p = d.path().join("e.wav");
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 100,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    write_wav(&p, spec, &[]);
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!("{} contains no samples", p.display())
    );
}

#[test]
fn error_ragged_rows() {
    let d = tmp();
    let p = write(d.path(), "r.csv", b"a,b\n1,2\n3\n");
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{}, line 3: 1 fields where the first row has 2",
            p.display()
        )
    );
    let p = write(d.path(), "r.txt", b"1 2\n\n3 4 5\n");
    assert_eq!(
        err_msg(read_signal(&p, None)),
        format!(
            "{}, line 3: 3 fields where the first row has 2",
            p.display()
        )
    );
}

#[test]
fn error_writer_inconsistent_data() {
    let d = tmp();
    let p = d.path().join("x.npy");
    assert_eq!(
        write_npy_2d(&p, 2, 3, &[1.0; 5]).unwrap_err().to_string(),
        format!(
            "cannot write {}: a 2 × 3 array needs 6 values but 5 were given",
            p.display()
        )
    );
    let p = d.path().join("x.csv");
    assert_eq!(
        write_csv(&p, &["a", "b"], &[&[1.0, 2.0], &[1.0]])
            .unwrap_err()
            .to_string(),
        format!(
            "cannot write {}: column \"b\" has 1 values where column \"a\" has 2",
            p.display()
        )
    );
    assert_eq!(
        write_csv(&p, &["a"], &[&[1.0], &[1.0]])
            .unwrap_err()
            .to_string(),
        format!("cannot write {}: 1 header names for 2 columns", p.display())
    );
    let missing = d.path().join("no/such/dir/x.npy");
    assert_eq!(
        write_npy_1d(&missing, &[1.0]).unwrap_err().to_string(),
        format!(
            "could not write {}: the directory {} does not exist",
            missing.display(),
            d.path().join("no/such/dir").display()
        )
    );
    assert!(!p.exists() && !d.path().join("x.npy").exists());
}

// ---------------------------------------------------------------- figures

mod figures {
    use super::tmp;
    use gearscope::plot::{tiling_figure, Figure, Panel, Rect, Rgb, XUnit};

    /// The number of points in each `<polyline>` of an SVG document.
    fn polyline_lengths(svg: &str) -> Vec<usize> {
        svg.split("<polyline")
            .skip(1)
            .map(|el| {
                let pts = el.split("points=\"").nth(1).unwrap_or("");
                let pts = &pts[..pts.find('"').unwrap_or(0)];
                pts.split_whitespace().count()
            })
            .collect()
    }

    fn paper_like_figure() -> Figure {
        let n = 40_201;
        let x: Vec<f64> = (0..n).map(|i| i as f64 * 1080.0 / (n - 1) as f64).collect();
        let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.0075).sin()).collect();
        let amp: Vec<f64> = y.iter().map(|v| v.abs() + 1e-3).collect();
        let mut p = Panel::new("residual r0")
            .x_unit(XUnit::Degrees)
            .y_label("residual amplitude")
            .line(x.clone(), y, "r0")
            .points(vec![67.0, 427.0], vec![0.5, 0.5], "events", Rgb::RED);
        for a in [67.0, 427.0, 787.0] {
            p = p.vline(a, format!("{a}°"), Rgb::RED);
        }
        let q = Panel::new("envelope")
            .x_unit(XUnit::Degrees)
            .y_label("|H(r0)|")
            .log_y(true)
            .line(x, amp, "");
        Figure::new()
            .title("cracked gear")
            .size(900, 300)
            .panel(p)
            .panel(q)
    }

    #[test]
    fn save_writes_png_of_the_right_size_and_svg_with_labels() {
        let d = tmp();
        let fig = paper_like_figure();
        let t0 = std::time::Instant::now();
        let paths = fig.save(d.path(), "residual").unwrap();
        eprintln!("two-panel 40 201-point figure saved in {:?}", t0.elapsed());
        assert_eq!(
            paths,
            vec![d.path().join("residual.png"), d.path().join("residual.svg")]
        );
        let png = std::fs::read(&paths[0]).unwrap();
        let img = image::load_from_memory(&png).unwrap();
        assert_eq!((img.width(), img.height()), (900, 40 + 2 * 300));
        assert_eq!(fig.dimensions(), (900, 640));
        let svg = std::fs::read_to_string(&paths[1]).unwrap();
        for label in [
            "angle of the damaged gear [°]",
            "residual amplitude",
            "|H(r0)|",
            "cracked gear",
            "residual r0",
            "787°",
            "events",
        ] {
            assert!(svg.contains(label), "SVG lacks {label:?}");
        }
        // Decimation: no drawn line has more than 2 points per pixel column (+2 end points).
        let lens = polyline_lengths(&svg);
        let longest = lens.iter().copied().max().unwrap();
        assert!(
            longest > 1000,
            "the series should still be drawn in detail ({longest})"
        );
        assert!(
            longest <= 2 * 900 + 2,
            "{longest} points drawn for a 900 px figure"
        );
        // No temporary files are left.
        let mut names: Vec<_> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, ["residual.png", "residual.svg"]);
    }

    #[test]
    fn a_single_sample_spike_is_drawn_in_the_png() {
        let n = 40_001;
        let mut y = vec![0.0; n];
        y[20_017] = 1.0; // not at a bucket boundary
        let fig = Figure::new().size(800, 400).panel(
            Panel::new("spike")
                .x_label("sample")
                .y_label("y")
                .line_y(y, "")
                .y_range(-1.0, 1.0),
        );
        let img = image::load_from_memory(&fig.render_png().unwrap())
            .unwrap()
            .to_rgb8();
        let blue = image::Rgb([Rgb::BLUE.0, Rgb::BLUE.1, Rgb::BLUE.2]);
        let top = img
            .enumerate_pixels()
            .filter(|(_, _, p)| **p == blue)
            .map(|(_, y, _)| y)
            .min()
            .unwrap();
        // y = 1 is the top of the plot area; y = 0 its middle (≈ 200 px). The
        // spike must reach well above the middle.
        assert!(top < 100, "highest drawn pixel of the series is row {top}");
    }

    #[test]
    fn tiling_figure_draws_labelled_rectangles() {
        let d = tmp();
        let mut rects = Vec::new();
        for level in 0..3usize {
            let k = 1 << level;
            for b in 0..k {
                rects.push(Rect {
                    x0: b as f64 / k as f64,
                    x1: (b + 1) as f64 / k as f64,
                    y0: level as f64,
                    y1: level as f64 + 1.0,
                    label: Some(format!("L{level}B{b}")),
                    fill: Rgb::palette(level),
                });
            }
        }
        let paths = tiling_figure("tiling", "time [s]", "frequency [Hz]", rects)
            .save(d.path(), "tiling")
            .unwrap();
        let svg = std::fs::read_to_string(&paths[1]).unwrap();
        for l in ["L0B0", "L1B1", "L2B3", "time [s]", "frequency [Hz]"] {
            assert!(svg.contains(l), "SVG lacks {l:?}");
        }
        let img = image::load_from_memory(&std::fs::read(&paths[0]).unwrap()).unwrap();
        assert_eq!((img.width(), img.height()), (1200, 600));
    }

    #[test]
    fn figure_errors_are_one_sentence() {
        let d = tmp();
        let e = Figure::new().save(d.path(), "x").unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "could not draw figure {}: the figure has no panels",
                d.path().join("x.png").display()
            )
        );
        let bad = Figure::new().panel(Panel::new("p").line(vec![0.0, 1.0], vec![1.0], "a"));
        assert_eq!(
            bad.save(d.path(), "bad").unwrap_err().to_string(),
            format!(
                "could not draw figure {}: series \"a\" of panel \"p\" has 2 x values and 1 y values",
                d.path().join("bad.png").display()
            )
        );
        let ok = Figure::new().panel(Panel::new("p").line_y(vec![1.0, 2.0], "a"));
        let missing = d.path().join("missing");
        let e = ok.save(&missing, "f").unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "could not write {}: the directory {} does not exist",
                missing.join("f.png").display(),
                missing.display()
            )
        );
    }

    #[test]
    fn log_panel_tolerates_non_positive_values_and_empty_panels() {
        let fig = Figure::new()
            .panel(
                Panel::new("log")
                    .log_y(true)
                    .line_y(vec![1.0, 0.0, -1.0, 100.0, 1e-4], "x"),
            )
            .panel(Panel::new("empty"));
        let svg = fig.render_svg().unwrap();
        assert!(
            svg.contains("1e-4") || svg.contains("1e-3"),
            "decade ticks expected"
        );
        assert!(fig.render_png().is_ok());
    }
}

/// The PHM 2009 layout and the `phm09-*` presets on format-faithful
/// recordings: the real files are not reachable from this machine, so the
/// generator below writes what the challenge's files look like (whitespace
/// text, no header, accelerometer 1, accelerometer 2, tachometer; 4 s at
/// 66666.67 Hz = 266667 lines) from the simulator's cracked-gear signal
/// (cyclically repeated to the length; the simulator's time scale is not the
/// rig's, so only the layout and the protocol are checked here).
mod phm09 {
    use super::*;
    use gearscope::protocol::{
        phm09_delay_from_geometry, preset, ProtocolArgs, PHM09_PRESETS, PHM09_SNAPSHOTS,
    };
    use std::fmt::Write as _;
    use std::sync::OnceLock;

    const LINES: usize = 266_667;

    /// The simulator's cracked-gear acceleration (shared by the tests).
    fn simulated() -> &'static [f64] {
        static ACC: OnceLock<Vec<f64>> = OnceLock::new();
        ACC.get_or_init(|| {
            let scenario = gearsim::scenario::Scenario {
                severity: Some(0.13),
                samples: 4001,
                ..Default::default()
            };
            scenario.run().expect("simulation").signal.acc
        })
    }

    /// A PHM 2009 file for an input-shaft speed: the tachometer is a 5 V
    /// pulse of 10 samples once per input-shaft revolution.
    fn write_phm09(dir: &Path, name: &str, input_hz: f64) -> PathBuf {
        let acc = simulated();
        let per_rev = gearscope::io::PHM09_SAMPLE_RATE / input_hz;
        let mut text = String::with_capacity(LINES * 40);
        for i in 0..LINES {
            let a = acc[i % acc.len()];
            let b = 0.5 * acc[(i + 7) % acc.len()];
            let tach = if (i as f64 % per_rev) < 10.0 {
                5.0
            } else {
                0.0
            };
            writeln!(text, "{a:.6e}\t{b:.6e}\t{tach:.1}").unwrap();
        }
        write(dir, name, text.as_bytes())
    }

    #[test]
    fn the_table_b_presets_set_delay_and_length_on_phm_layout_recordings() {
        let d = tmp();
        let table_b = [
            (30, 33333, 48333),
            (35, 28572, 43572),
            (40, 24999, 39999),
            (45, 22221, 37221),
            (50, 19998, 34998),
        ];
        for (hz, delay, length) in table_b {
            let file = write_phm09(d.path(), &format!("Spur 1 {hz}hz.txt"), f64::from(hz));
            for load in ["high", "low"] {
                let name = format!("phm09-spur-{hz}hz-{load}");
                let args = ProtocolArgs {
                    preset: Some(name.clone()),
                    ..Default::default()
                };
                let p = preset(&name).unwrap();
                let signal = args.read_signal(&file, Some(&p)).unwrap();
                assert_eq!(signal.name, "acc2", "{name}");
                assert_eq!(signal.len(), LINES);
                assert_eq!(signal.columns, ["acc1", "acc2", "tach"]);
                let prot = args.resolve(&signal, None).unwrap();
                assert_eq!((prot.delay(), prot.window), (delay, length), "{name}");
                assert_eq!(prot.max_level_requested, 8);
                assert_eq!(prot.teeth, 80);
                assert_eq!(prot.dt, Some(1.0 / 66666.67));
                assert_eq!(prot.sources["delay"], "preset");
                // three output-shaft rotations: Table B within 2.5 samples of the geometry's
                let geometric = phm09_delay_from_geometry(f64::from(hz));
                assert!(
                    (delay as f64 - geometric).abs() < 2.5,
                    "{name}: {geometric}"
                );
                let spr = prot.samples_per_rev.unwrap();
                assert!((3.0 * spr - geometric).abs() < 1e-6, "{name}: {spr}");
            }
        }
        assert_eq!(PHM09_PRESETS.len(), 10);
        assert_eq!(PHM09_SNAPSHOTS, 15000);
    }

    #[test]
    fn the_tachometer_and_the_first_accelerometer_are_columns_too() {
        let d = tmp();
        let file = write_phm09(d.path(), "Spur 4 30hz.txt", 30.0);
        let p = preset("phm09-spur-30hz-high").unwrap();
        let args = ProtocolArgs {
            column: Some("tach".into()),
            ..Default::default()
        };
        let tach = args.read_signal(&file, Some(&p)).unwrap();
        let pulses = tach
            .values
            .windows(2)
            .filter(|w| w[0] < 2.5 && w[1] >= 2.5)
            .count();
        // 4 s at 30 Hz: 120 revolutions, the first pulse starts at sample 0
        assert_eq!(pulses, 119);
        let args = ProtocolArgs {
            layout: Some("phm09".into()),
            column: Some("acc1".into()),
            ..Default::default()
        };
        let acc1 = args.read_signal(&file, None).unwrap();
        assert_eq!(
            acc1.values[..3],
            simulated()[..3]
                .iter()
                .map(|v| format!("{v:.6e}").parse::<f64>().unwrap())
                .collect::<Vec<_>>()[..]
        );
        // a file of another layout is one sentence
        let other = write(d.path(), "two.txt", b"1 2\n3 4\n");
        let e = ProtocolArgs::default()
            .read_signal(&other, Some(&p))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(&format!(
                "{} is not in the PHM 2009 (phm09) layout: it has 2 columns",
                other.display()
            )),
            "{e}"
        );
    }
}
