//! The National Instruments TDMS reader, through the pure-Rust `tdms-rs`
//! crate (little-endian files, every segment, interleaved or not; DAQmx raw
//! data and big-endian files are refused by it with a sentence).
//!
//! Every numeric channel (integers, single and double floats) is a column
//! named `group/channel`, selected with `--column group/channel`. As for
//! MAT variables, the table holds the channels of the greatest length;
//! shorter ones are not columns. The sample interval is the channels'
//! `wf_increment` property (seconds): the rate `1/wf_increment` is
//! reported when every column that has the property agrees on it (to a
//! relative `1e-9`); when they disagree, none is taken (give `--fs`).
//!
//! `tdms-rs` opens files by path, so the bytes (possibly decompressed from
//! gzip) are written to a temporary file first.
//!
//! What it may touch: one temporary file in the system's temporary directory.

use std::io::Write;
use std::path::Path;

use tdms_rs::{DataType, PropertyValue, TdmsFile};

use super::variables::{table_from_variables, Variable};
use super::{shown, shown_max, Format, IoError, Table};

/// Reads a TDMS file (see the module docs).
pub(super) fn read_tdms(path: &Path, bytes: &[u8]) -> Result<Table, IoError> {
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format: Format::Tdms,
        reason,
    };
    let lib = |e: tdms_rs::TdmsError| {
        let e = e.to_string();
        shown_max(e.lines().next().unwrap_or(""), 160)
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".gearscope-tdms-")
        .suffix(".tdms")
        .tempfile()
        .map_err(|e| IoError::Read {
            path: path.to_path_buf(),
            source: e,
        })?;
    tmp.write_all(bytes)
        .and_then(|()| tmp.flush())
        .map_err(|e| IoError::Read {
            path: path.to_path_buf(),
            source: e,
        })?;
    let file = TdmsFile::open(tmp.path())
        .map_err(|e| malformed(format!("its segments cannot be read ({})", lib(e))))?;
    let mut vars = Vec::new();
    let mut increments: Vec<(usize, f64)> = Vec::new();
    for group in file.groups() {
        for ch in group.channels() {
            let name = format!("{}/{}", group.name(), ch.name());
            let n = ch.len();
            // a damaged index can declare more values than the file holds
            if n.saturating_mul(ch.dtype().itemsize().max(1)) > bytes.len() {
                return Err(malformed(format!(
                    "channel \"{}\" declares {n} values, more than the file's {} bytes hold",
                    shown(&name),
                    bytes.len()
                )));
            }
            let read_err = |e: tdms_rs::TdmsError| {
                malformed(format!(
                    "the data of channel \"{}\" cannot be read ({})",
                    shown(&name),
                    lib(e)
                ))
            };
            macro_rules! read_as {
                ($t:ty) => {{
                    let mut buf = vec![<$t>::default(); n];
                    ch.read::<$t>(0..n, &mut buf).map_err(read_err)?;
                    buf.into_iter().map(|v| v as f64).collect::<Vec<f64>>()
                }};
            }
            let data = match ch.dtype() {
                DataType::Double => read_as!(f64),
                DataType::Float => read_as!(f32),
                DataType::I8 => read_as!(i8),
                DataType::I16 => read_as!(i16),
                DataType::I32 => read_as!(i32),
                DataType::I64 => read_as!(i64),
                DataType::U8 => read_as!(u8),
                DataType::U16 => read_as!(u16),
                DataType::U32 => read_as!(u32),
                DataType::U64 => read_as!(u64),
                // strings, booleans, timestamps: not signals
                _ => continue,
            };
            let inc = match ch.property("wf_increment") {
                Some(PropertyValue::Double(d)) => Some(*d),
                Some(PropertyValue::Float(f)) => Some(f64::from(*f)),
                Some(other) => {
                    return Err(malformed(format!(
                        "channel \"{}\" has a wf_increment of {} that is not a number",
                        shown(&name),
                        shown(&other.to_string())
                    )))
                }
                None => None,
            };
            if let Some(d) = inc {
                if !(d > 0.0 && d.is_finite()) {
                    return Err(malformed(format!(
                        "channel \"{}\" has a wf_increment of {d}; a sample interval must be a positive number of seconds",
                        shown(&name)
                    )));
                }
                increments.push((n, d));
            }
            vars.push(Variable {
                name,
                dims: vec![n],
                data,
                col_major: false,
            });
        }
    }
    let mut table = table_from_variables(path, Format::Tdms, vars)?;
    // the increments of the channels that are columns
    let n = table.len();
    let kept: Vec<f64> = increments
        .iter()
        .filter(|(len, _)| *len == n)
        .map(|&(_, d)| d)
        .collect();
    table.sample_rate = match kept.first() {
        Some(&d0) if kept.iter().all(|&d| ((d - d0) / d0).abs() <= 1e-9) => Some(1.0 / d0),
        _ => None,
    };
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lead_in_without_segments_is_one_sentence() {
        let mut b = b"TDSm".to_vec();
        b.extend_from_slice(&[0x0e, 0, 0, 0, 0x69, 0x12, 0, 0]);
        b.extend_from_slice(&[0xff; 7]);
        for cut in [4, 10, b.len()] {
            let r = crate::io::parse_table(Path::new("x.tdms"), b[..cut].to_vec());
            let e = r.unwrap_err().to_string();
            assert!(e.starts_with("x.tdms is not a readable TDMS file: "), "{e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn a_tdms_extension_without_a_lead_in_is_refused() {
        let e = crate::io::parse_table(Path::new("x.tdms"), b"1 2\n".to_vec())
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not start with a TDMS segment"), "{e}");
    }
}
