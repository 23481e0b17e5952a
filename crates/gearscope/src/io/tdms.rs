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
    // the segments tdms-rs reads to the end (see `segments_read`)
    let keep = segments_read(bytes).map_err(malformed)?;
    tmp.write_all(&bytes[..keep])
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

/// A little-endian reader over the file's bytes; `None` at its end.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let b = self.bytes.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(b)
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
}

/// An object of a segment: its path, raw data index, and the layout of its
/// raw data (item size, value count) when the segment gives one.
type SegmentObject<'a> = (&'a [u8], u32, Option<(u64, u64)>);

/// The size in bytes of a TDMS data type (tdms-rs's `itemsize`; 0 for
/// strings), `None` for a type tdms-rs refuses.
fn itemsize(code: u32) -> Option<u64> {
    Some(match code {
        1 | 5 | 33 => 1,
        2 | 6 => 2,
        3 | 7 | 9 => 4,
        4 | 8 | 10 => 8,
        68 => 16,
        32 => 0,
        _ => return None,
    })
}

/// How many of the file's bytes to give tdms-rs, after walking the segments
/// as its `read_segment` reads them; `Err` for a segment whose offsets or
/// value counts go beyond 2^64.
///
/// tdms-rs allocates every length it reads (an object path, a raw data
/// index, a property name or string value, each a u32) before reading
/// that many bytes, so a damaged length was an allocation of up to 4 GiB
/// for a file of a few hundred bytes (AFL++, `tdms`, 11 crashes in 60 s
/// under a 2 GiB limit); it then meets the end of the file and ends the
/// file before that segment, dropping it. The walk finds the first segment
/// with a length beyond the file's end, or that ends early, and cuts the
/// file there: tdms-rs reads the same segments, without the allocation.
/// It also adds and multiplies offsets and value counts unchecked (a
/// panic with overflow checks, as in a debug build; wrapped offsets in a
/// release one), so a segment where they overflow is refused.
/// Where tdms-rs stops with an error (a bad signature, a name that is not
/// UTF-8, an unknown data type) the walk stops, and tdms-rs says why.
fn segments_read(bytes: &[u8]) -> Result<usize, String> {
    use std::collections::HashMap;
    let all = bytes.len();
    let overflow = |at: u64| {
        format!(
            "its segment at byte {at} places data beyond 2^64 bytes (a damaged offset or value count)"
        )
    };
    // the object order and the raw data layout (item size, value count)
    // that later segments without metadata reuse
    let mut order: Vec<&[u8]> = Vec::new();
    let mut active: HashMap<&[u8], (u64, u64)> = HashMap::new();
    // the values over every segment (a channel's length is a sum of them)
    let mut total: u64 = 0;
    let mut start: u64 = 0;
    loop {
        let Ok(at) = usize::try_from(start) else {
            return Ok(all);
        };
        let mut r = Cursor { bytes, at };
        // a segment that ends early is where tdms-rs ends the file
        macro_rules! need {
            ($e:expr) => {
                match $e {
                    Some(v) => v,
                    None => return Ok(at.min(all)),
                }
            };
        }
        if need!(r.take(4)) != b"TDSm" {
            return Ok(all);
        }
        let mask = need!(r.u32());
        let _version = need!(r.u32());
        let next = need!(r.u64());
        let raw_offset = need!(r.u64());
        let mut objects: Vec<SegmentObject> = Vec::new();
        if mask & (1 << 2) != 0 {
            let count = need!(r.u32());
            order.clear();
            for _ in 0..count {
                let len = need!(r.u32()) as usize;
                let path = need!(r.take(len));
                if std::str::from_utf8(path).is_err() {
                    return Ok(all);
                }
                order.push(path);
                let index = need!(r.u32());
                let mut layout = None;
                let properties;
                if index != 0 && index != u32::MAX {
                    let skipped = need!(r.take(index as usize));
                    if index >= 4 {
                        let word =
                            |k: usize| u32::from_le_bytes(skipped[k..k + 4].try_into().unwrap());
                        let code = word(0);
                        let Some(size) = itemsize(code) else {
                            return Ok(all);
                        };
                        let values = if index >= 16 {
                            u64::from_le_bytes(skipped[8..16].try_into().unwrap())
                        } else {
                            0
                        };
                        properties = if code == 32 {
                            need!(r.u32())
                        } else {
                            word(index as usize - 4)
                        };
                        layout = Some((size, values));
                    } else {
                        properties = 0;
                    }
                } else {
                    properties = need!(r.u32());
                }
                for _ in 0..properties {
                    let len = need!(r.u32()) as usize;
                    if std::str::from_utf8(need!(r.take(len))).is_err() {
                        return Ok(all);
                    }
                    match need!(r.u32()) {
                        32 => {
                            let len = need!(r.u32()) as usize;
                            if std::str::from_utf8(need!(r.take(len))).is_err() {
                                return Ok(all);
                            }
                        }
                        code => match itemsize(code) {
                            Some(size) => {
                                need!(r.take(size as usize));
                            }
                            None => return Ok(all),
                        },
                    }
                }
                objects.push((path, index, layout));
            }
        } else {
            objects.extend(order.iter().map(|&p| (p, 0, None)));
        }
        // the data's place, as tdms-rs computes it
        let mut raw = start
            .checked_add(28)
            .and_then(|x| x.checked_add(raw_offset))
            .ok_or_else(|| overflow(start))?;
        for (path, index, layout) in objects {
            let layout = match layout {
                Some(l) => {
                    active.insert(path, l);
                    Some(l)
                }
                None if index == 0 => active.get(path).copied(),
                None => None,
            };
            if let Some((size, values)) = layout.filter(|&(_, v)| v > 0) {
                raw = size
                    .checked_mul(values)
                    .and_then(|b| raw.checked_add(b))
                    .ok_or_else(|| overflow(start))?;
                total = total.checked_add(values).ok_or_else(|| overflow(start))?;
            }
        }
        start = if next != u64::MAX {
            start
                .checked_add(28)
                .and_then(|x| x.checked_add(next))
                .ok_or_else(|| overflow(start))?
        } else {
            raw
        };
    }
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
