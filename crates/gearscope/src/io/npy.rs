//! The NumPy `.npy` reader: numeric 1-D and 2-D arrays of either byte order
//! and memory order (the longer axis is time), and 1-D structured arrays
//! with one named column per field (what [`write_npy_columns`](super::write_npy_columns)
//! writes).
//!
//! What it may touch: memory only (the caller has read the file's bytes).

use std::path::Path;

use super::{shown, shown_max, Format, IoError, Table};

/// Reads a NumPy `.npy` file: 1-D, 2-D (the longer axis is time) or a 1-D
/// structured array, dtypes and orders as in the [module docs](super).
pub(super) fn read_npy(path: &Path, bytes: &[u8]) -> Result<Table, IoError> {
    use npyz::{DType, TypeChar};
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format: Format::Npy,
        reason,
    };
    // what npyz's header parsing cannot survive is refused before it
    // runs (the header's size and nesting, a shape beyond u64)
    if let Some(reason) = header_defect(bytes) {
        return Err(malformed(reason));
    }
    // npyz's parse errors span several lines (a caret under the header
    // text): the first one says what is wrong
    let npy = npyz::NpyFile::new(bytes).map_err(|e| malformed(bad_header(&e.to_string())))?;
    let shape: Vec<u64> = npy.shape().to_vec();
    let order = npy.order();
    let ts = match npy.dtype() {
        DType::Plain(ts) => ts,
        DType::Record(fields) => return read_npy_records(path, npy, &fields),
        other => {
            return Err(malformed(format!(
                "dtype {} is not supported; save a plain numeric array",
                shown(&other.descr())
            )))
        }
    };
    let conv = |e: std::io::Error| malformed(format!("data could not be read ({e})"));
    let flat: Vec<f64> = match (ts.type_char(), ts.size_field()) {
        (TypeChar::Float, 8) => npy.into_vec::<f64>().map_err(conv)?,
        (TypeChar::Float, 4) => npy
            .into_vec::<f32>()
            .map_err(conv)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Int, 1) => npy
            .into_vec::<i8>()
            .map_err(conv)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Int, 2) => npy
            .into_vec::<i16>()
            .map_err(conv)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Int, 4) => npy
            .into_vec::<i32>()
            .map_err(conv)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Int, 8) => npy
            .into_vec::<i64>()
            .map_err(conv)?
            .into_iter()
            .map(|v| v as f64)
            .collect(),
        (TypeChar::Uint, 1) => npy
            .into_vec::<u8>()
            .map_err(conv)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Uint, 2) => npy
            .into_vec::<u16>()
            .map_err(conv)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Uint, 4) => npy
            .into_vec::<u32>()
            .map_err(conv)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Uint, 8) => npy
            .into_vec::<u64>()
            .map_err(conv)?
            .into_iter()
            .map(|v| v as f64)
            .collect(),
        _ => {
            return Err(malformed(format!(
                "dtype {ts} is not supported (use float64, float32 or an integer type)"
            )))
        }
    };
    // the shape must describe exactly the values read: a product that
    // overflows (npyz wraps it) would otherwise size the columns below
    let expected = shape
        .iter()
        .try_fold(1u64, |acc, &d| acc.checked_mul(d))
        .and_then(|n| usize::try_from(n).ok());
    if expected != Some(flat.len()) {
        return Err(malformed(format!(
            "its shape {shape:?} does not match the {} values it holds",
            flat.len()
        )));
    }
    // Squeeze axes of length 1.
    let dims: Vec<usize> = shape
        .iter()
        .filter(|&&s| s != 1)
        .map(|&s| s as usize)
        .collect();
    if shape.contains(&0) {
        return Err(IoError::Empty {
            path: path.to_path_buf(),
        });
    }
    let columns: Vec<Vec<f64>> = match dims.len() {
        0 | 1 => vec![flat],
        2 => {
            let (r, c) = (dims[0], dims[1]);
            // Element (i, j) of an r×c array.
            let at = |i: usize, j: usize| match order {
                npyz::Order::C => flat[i * c + j],
                npyz::Order::Fortran => flat[i + j * r],
            };
            if r >= c {
                // Time along axis 0: columns are axis-1 slices.
                (0..c).map(|j| (0..r).map(|i| at(i, j)).collect()).collect()
            } else {
                (0..r).map(|i| (0..c).map(|j| at(i, j)).collect()).collect()
            }
        }
        n => {
            return Err(malformed(format!(
                "it has {n} dimensions of length > 1 (shape {shape:?}); only 1-D and 2-D arrays are signals"
            )))
        }
    };
    let ncols = columns.len();
    Ok(Table {
        path: path.to_path_buf(),
        format: Format::Npy,
        names: (0..ncols).map(|i| i.to_string()).collect(),
        has_header: false,
        columns,
        sample_rate: None,
    })
}

/// Decodes one numeric NPY element (`f4 f8 i1 i2 i4 i8 u1 u2 u4 u8`) of either byte order.
fn decode_npy_scalar(ts: &npyz::TypeStr, b: &[u8]) -> Option<f64> {
    use npyz::{Endianness, TypeChar};
    let mut buf = [0u8; 8];
    let n = b.len();
    if n > 8 {
        return None;
    }
    buf[..n].copy_from_slice(b);
    if ts.endianness() == Endianness::Big {
        buf[..n].reverse();
    }
    // buf[..n] is now little-endian.
    Some(match (ts.type_char(), n) {
        (TypeChar::Float, 8) => f64::from_le_bytes(buf),
        (TypeChar::Float, 4) => f64::from(f32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]])),
        (TypeChar::Int, 1) => f64::from(buf[0] as i8),
        (TypeChar::Int, 2) => f64::from(i16::from_le_bytes([buf[0], buf[1]])),
        (TypeChar::Int, 4) => f64::from(i32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]])),
        (TypeChar::Int, 8) => i64::from_le_bytes(buf) as f64,
        (TypeChar::Uint, 1) => f64::from(buf[0]),
        (TypeChar::Uint, 2) => f64::from(u16::from_le_bytes([buf[0], buf[1]])),
        (TypeChar::Uint, 4) => f64::from(u32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]])),
        (TypeChar::Uint, 8) => u64::from_le_bytes(buf) as f64,
        _ => return None,
    })
}

/// The reason for a header npyz (or `py_literal` for it) could not parse:
/// its error's first line (the rest is a caret diagram of the header).
fn bad_header(error: &str) -> String {
    let first = error.lines().next().unwrap_or("").trim();
    format!("bad header ({})", shown_max(first, 120))
}

/// The longest header read, in bytes: NumPy's own limit (`np.load`'s
/// `max_header_size`, 10 000 since NumPy 1.24; a longer one needs
/// `allow_pickle=True`). `np.save` writes a few hundred bytes.
const MAX_HEADER: usize = 10_000;

/// The most work a header's brackets may imply for npyz's parser
/// (`py_literal`, a PEG grammar without memoisation): when a nested value
/// fails to parse, a `{` parses it again as each of its three alternatives
/// (the dict's repeated and optional element, the set), a `[` twice (the
/// list's repeated and optional element), a `(` once, so a failure k levels
/// deep costs the product of those factors. Fourteen `{` took 36 s and
/// sixteen 424 s (release build), a hang found by AFL++. A failing header
/// of 10 000 bytes takes about 8 ms per unit of cost (`{{[[[`, 72: 0.55 s).
/// The header of `np.save` is a dict holding a list of tuples with shape
/// tuples, `{[((`, 3·2·1·1 = 6; a nested structured dtype (which the reader
/// refuses with its own message) `{[([((`, 12.
const MAX_NESTING_COST: u64 = 12;

/// Why npyz cannot be given this NPY header, or `None` when it can (or
/// when the header is not one npyz reads: npyz then says why). The header is
/// located as npyz locates it (the magic, versions 1.0 to 3.0, the length
/// field, UTF-8 text); it is refused when it is longer than [`MAX_HEADER`],
/// when its nesting costs more than [`MAX_NESTING_COST`], when it is not a
/// Python literal (npyz's message), or when the non-zero
/// dimensions of its shape multiply beyond u64: npyz multiplies them
/// unchecked (the element count and the strides), which panics in a build
/// with overflow checks (a debug build, the AFL++ fuzz build) and wraps in a
/// release one. Any partial product npyz forms is 0 or a product of some
/// non-zero dimensions, so this product bounds them all.
fn header_defect(bytes: &[u8]) -> Option<String> {
    use py_literal::Value;
    let rest = bytes.strip_prefix(b"\x93NUMPY")?;
    let (len, rest) = match rest {
        [1, 0, rest @ ..] => {
            let (n, rest) = rest.split_first_chunk::<2>()?;
            (usize::from(u16::from_le_bytes(*n)), rest)
        }
        [2 | 3, 0, rest @ ..] => {
            let (n, rest) = rest.split_first_chunk::<4>()?;
            (usize::try_from(u32::from_le_bytes(*n)).ok()?, rest)
        }
        _ => return None,
    };
    if len > MAX_HEADER {
        return Some(format!(
            "its header is {len} bytes long, more than the {MAX_HEADER} NumPy itself reads"
        ));
    }
    let text = rest.get(..len)?;
    let text = text.strip_suffix(b"\n").unwrap_or(text);
    let text = std::str::from_utf8(text).ok()?;
    let cost = nesting_cost(text);
    if cost > MAX_NESTING_COST {
        return Some(format!(
            "its header nests brackets too deeply to be an array description (nesting cost {cost}, at most {MAX_NESTING_COST})"
        ));
    }
    // parsed here once, npyz parsing it again only when it parses: a
    // failing parse is the slow one, and its message is npyz's
    let value = match text.parse::<Value>() {
        Ok(value) => value,
        Err(e) => {
            return Some(bad_header(&format!(
                "could not parse Python expression: {e}"
            )))
        }
    };
    let Value::Dict(dict) = value else {
        return None;
    };
    // npyz collects the keys into a map: a repeated key's last value counts
    let (_, dims) = dict
        .iter()
        .rev()
        .find(|(k, _)| matches!(k, Value::String(k) if k == "shape"))?;
    let (Value::Tuple(dims) | Value::List(dims)) = dims else {
        return None;
    };
    let shape = dims
        .iter()
        .map(|d| match d {
            Value::Integer(i) => u64::try_from(i).ok(),
            _ => None,
        })
        .collect::<Option<Vec<u64>>>()?;
    let fits = shape
        .iter()
        .filter(|&&d| d != 0)
        .try_fold(1u64, |acc, &d| acc.checked_mul(d))
        .is_some();
    (!fits).then(|| {
        format!("its shape {shape:?} is too large (its non-zero dimensions multiply beyond 2^64)")
    })
}

/// The largest product of the bracket factors ([`MAX_NESTING_COST`]) over
/// the open brackets at any point of a header, outside its string literals
/// as `py_literal` reads them: a quote opens a string the same quote closes
/// (a triple quote is an empty string and a quote: `py_literal` tries the
/// short string first), a backslash escapes the next character, a line
/// break after it too, and `\N{…}` up to its brace. The scan stops where
/// the parser cannot go on: a line break inside a string, a closing bracket
/// with none open. Saturates at `u64::MAX`.
fn nesting_cost(text: &str) -> u64 {
    let b = text.as_bytes();
    // where `\N{` may still find its brace (a linear scan however many)
    let last_brace = text.rfind('}');
    let mut stack: Vec<u64> = Vec::new();
    let mut cost = 1u64;
    let mut worst = 1u64;
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            c @ (b'{' | b'[' | b'(') => {
                let factor = match c {
                    b'{' => 3,
                    b'[' => 2,
                    _ => 1,
                };
                stack.push(cost);
                cost = cost.saturating_mul(factor);
                worst = worst.max(cost);
            }
            b'}' | b']' | b')' => match stack.pop() {
                Some(outer) => cost = outer,
                None => break,
            },
            q @ (b'\'' | b'"') => {
                // the string's body, up to its closing quote
                i += 1;
                loop {
                    match b.get(i) {
                        None | Some(b'\n' | b'\r') => return worst,
                        Some(&c) if c == q => break,
                        Some(b'\\') => {
                            i += 1;
                            match b.get(i) {
                                None => return worst,
                                Some(b'\r') if b.get(i + 1) == Some(&b'\n') => i += 1,
                                // `\N{name}` up to the next brace (the
                                // name may hold quotes), `\N` alone
                                // when no brace follows
                                Some(b'N')
                                    if b.get(i + 1) == Some(&b'{')
                                        && last_brace.is_some_and(|l| l > i) =>
                                {
                                    i += text[i..].find('}').unwrap_or(0);
                                }
                                Some(_) => {}
                            }
                        }
                        Some(_) => {}
                    }
                    i += 1;
                }
            }
            _ => {}
        }
        i += 1;
    }
    worst
}

/// A 1-D structured NPY array of numeric fields: one named column per field
/// (what [`write_npy_columns`] writes, or `numpy.rec.fromarrays(..., names=...)`).
fn read_npy_records(
    path: &Path,
    npy: npyz::NpyFile<&[u8]>,
    fields: &[npyz::Field],
) -> Result<Table, IoError> {
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format: Format::Npy,
        reason,
    };
    let shape = npy.shape().to_vec();
    if shape.contains(&0) {
        return Err(IoError::Empty {
            path: path.to_path_buf(),
        });
    }
    if shape.iter().filter(|&&s| s != 1).count() > 1 {
        return Err(malformed(format!(
            "a structured array must be 1-D to be read as named columns, but its shape is {shape:?}"
        )));
    }
    let n = shape
        .iter()
        .try_fold(1u64, |acc, &d| acc.checked_mul(d))
        .and_then(|n| usize::try_from(n).ok());
    let mut layout = Vec::with_capacity(fields.len());
    let mut offset = 0usize;
    for f in fields {
        let ok = match &f.dtype {
            npyz::DType::Plain(ts) => {
                let size = ts.size_field() as usize;
                let numeric = matches!(
                    (ts.type_char(), size),
                    (npyz::TypeChar::Float, 4 | 8)
                        | (npyz::TypeChar::Int | npyz::TypeChar::Uint, 1 | 2 | 4 | 8)
                );
                numeric.then(|| (ts.clone(), size))
            }
            _ => None,
        };
        let Some((ts, size)) = ok else {
            return Err(malformed(format!(
                "field \"{}\" has dtype {}, but every field must be a float or integer scalar",
                shown(&f.name),
                shown(&f.dtype.descr())
            )));
        };
        layout.push((ts, offset, size));
        offset += size;
    }
    let itemsize = offset;
    let data = npy.into_inner();
    let needed = n.and_then(|n| n.checked_mul(itemsize));
    let (Some(n), Some(needed)) = (n, needed) else {
        return Err(malformed(format!(
            "its shape {shape:?} describes more records than any file holds"
        )));
    };
    if data.len() < needed {
        return Err(malformed(format!(
            "data could not be read ({} bytes for {n} records of {itemsize} bytes)",
            data.len()
        )));
    }
    let columns: Vec<Vec<f64>> = layout
        .iter()
        .map(|(ts, off, size)| {
            (0..n)
                .map(|i| {
                    let s = i * itemsize + off;
                    decode_npy_scalar(ts, &data[s..s + size]).unwrap_or(f64::NAN)
                })
                .collect()
        })
        .collect();
    Ok(Table {
        path: path.to_path_buf(),
        format: Format::Npy,
        names: fields.iter().map(|f| f.name.clone()).collect(),
        has_header: true,
        columns,
        sample_rate: None,
    })
}
