//! The MATLAB level 5 `.mat` reader (MATLAB 5 to 7.2, what
//! `scipy.io.savemat` and `save -v7` write, compressed or not), through the
//! `matfile` crate: every real numeric variable becomes columns by the rule
//! of [`variables`](super::variables); character, cell, struct, sparse and
//! complex variables are not signals and are left out. v7.3 files are HDF5
//! and read by [`hdf5`](super::hdf5).
//!
//! What it may touch: memory only (the caller has read the file's bytes).

use std::path::Path;

use super::variables::{table_from_variables, Variable};
use super::{Format, IoError, Table};

/// `true` for a level 5 MAT file: a 128-byte header whose text starts with
/// `MATLAB` and whose last two bytes are the endian indicator `IM` or `MI`.
pub(super) fn is_mat5(bytes: &[u8]) -> bool {
    bytes.len() >= 128 && bytes.starts_with(b"MATLAB") && matches!(&bytes[126..128], b"IM" | b"MI")
}

/// Reads a level 5 MAT file (see the module docs).
pub(super) fn read_mat5(path: &Path, bytes: &[u8]) -> Result<Table, IoError> {
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format: Format::Mat,
        reason,
    };
    let bytes = inflate_elements(path, bytes)?;
    let file = matfile::MatFile::parse(bytes.as_slice()).map_err(|e| {
        malformed(match e {
            matfile::Error::ParseError(_) => {
                "its data elements cannot be parsed (the file is truncated or corrupt)".to_string()
            }
            other => format!("it cannot be decoded ({other})"),
        })
    })?;
    let mut vars = Vec::new();
    for a in file.arrays() {
        use matfile::NumericData as D;
        fn real<T: Copy + Into<f64>>(re: &[T], im: &Option<Vec<T>>) -> Option<Vec<f64>> {
            im.is_none().then(|| re.iter().map(|&v| v.into()).collect())
        }
        let data = match a.data() {
            D::Int8 { real: r, imag: i } => real(r, i),
            D::UInt8 { real: r, imag: i } => real(r, i),
            D::Int16 { real: r, imag: i } => real(r, i),
            D::UInt16 { real: r, imag: i } => real(r, i),
            D::Int32 { real: r, imag: i } => real(r, i),
            D::UInt32 { real: r, imag: i } => real(r, i),
            D::Int64 { real: r, imag: i } => {
                i.is_none().then(|| r.iter().map(|&v| v as f64).collect())
            }
            D::UInt64 { real: r, imag: i } => {
                i.is_none().then(|| r.iter().map(|&v| v as f64).collect())
            }
            D::Single { real: r, imag: i } => real(r, i),
            D::Double { real: r, imag: i } => real(r, i),
        };
        // complex variables are not signals
        let Some(data) = data else { continue };
        vars.push(Variable {
            name: a.name().to_string(),
            dims: a.size().clone(),
            data,
            col_major: true,
        });
    }
    table_from_variables(path, Format::Mat, vars)
}

/// The file with its compressed data elements (`miCOMPRESSED`, what
/// MATLAB's `-v7` and `savemat(do_compression=True)` write) inflated, and
/// every top-level element checked to be a matrix (`miMATRIX`).
///
/// `matfile` would inflate them itself, but without a size limit, and it
/// prints to stdout/stderr on damaged elements; this walk over the 8-byte
/// element tags (type, size, in the header's byte order) keeps the output
/// to one sentence and the memory to [`MAX_DECOMPRESSED_BYTES`](super::MAX_DECOMPRESSED_BYTES).
fn inflate_elements(path: &Path, bytes: &[u8]) -> Result<Vec<u8>, IoError> {
    use std::io::Read;
    const MI_MATRIX: u32 = 14;
    const MI_COMPRESSED: u32 = 15;
    const MI_INT32: u32 = 5;
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format: Format::Mat,
        reason,
    };
    let big = &bytes[126..128] == b"MI";
    let word = |b: &[u8]| {
        let a = [b[0], b[1], b[2], b[3]];
        if big {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        }
    };
    let mut out = bytes[..128].to_vec();
    let mut at = 128usize;
    while at < bytes.len() {
        let Some(tag) = bytes.get(at..at + 8) else {
            return Err(malformed(format!(
                "the data element at byte {at} is cut off in its tag (the file is truncated)"
            )));
        };
        let (ty, size) = (word(&tag[..4]), word(&tag[4..]) as usize);
        let body = at + 8;
        let Some(data) = bytes.get(body..body.saturating_add(size)) else {
            return Err(malformed(format!(
                "the data element at byte {at} declares {size} bytes but the file ends {} bytes later (it is truncated)",
                bytes.len() - body
            )));
        };
        // every sub-element must fit in its matrix: matfile sizes its
        // vectors by the declared sizes before reading them. And a numeric
        // matrix's dimensions (its second sub-element, after the array
        // flags whose first byte is the class) must not be negative nor
        // multiply beyond i32: matfile multiplies them as i32 in this order,
        // a panic with overflow checks (a debug build, the AFL++ build) and
        // in a release build a wrapped count that the element count can
        // match
        let check = |m: &[u8]| -> Result<(), IoError> {
            let mut p = 0usize;
            let mut index = 0;
            let mut numeric = false;
            while p + 8 <= m.len() {
                if word(&m[p..p + 4]) >> 16 != 0 {
                    p += 8; // a small data element: 4 bytes of data in the tag
                    index += 1;
                    continue;
                }
                let sz = word(&m[p + 4..p + 8]) as usize;
                if sz > m.len() - p - 8 {
                    return Err(malformed(format!(
                        "the data element at byte {at} holds a sub-element that declares {sz} bytes, more than the {} bytes left in the element",
                        m.len() - p - 8
                    )));
                }
                let body = &m[p + 8..p + 8 + sz];
                if index == 0 && sz >= 4 {
                    // mxDOUBLE_CLASS (6) to mxUINT64_CLASS (15)
                    numeric = (6..=15).contains(&(word(body) & 0xff));
                }
                if index == 1 && numeric && word(&m[p..p + 4]) == MI_INT32 {
                    let dims: Vec<i32> = body.chunks_exact(4).map(|c| word(c) as i32).collect();
                    if dims.iter().any(|&d| d < 0) {
                        return Err(malformed(format!(
                            "the data element at byte {at} declares a negative dimension ({})",
                            super::variables::shown_dims(&dims)
                        )));
                    }
                    if dims
                        .iter()
                        .try_fold(1i32, |a, &d| a.checked_mul(d))
                        .is_none()
                    {
                        return Err(malformed(format!(
                            "the data element at byte {at} declares the dimensions {}, which multiply beyond 2^31 - 1 (the most a level 5 MAT matrix holds)",
                            super::variables::shown_dims(&dims)
                        )));
                    }
                }
                p += 8 + sz.div_ceil(8) * 8;
                index += 1;
            }
            Ok(())
        };
        match ty {
            MI_MATRIX => {
                check(data)?;
                out.extend_from_slice(&bytes[at..body + size]);
                // uncompressed elements are 8-byte aligned
                let padded = (size + 7) / 8 * 8;
                let end = (body + padded).min(bytes.len());
                out.extend_from_slice(&bytes[body + size..end]);
                out.resize(out.len() + (body + padded - end), 0);
                at = body + padded;
            }
            MI_COMPRESSED => {
                let mut inner = Vec::new();
                flate2::read::ZlibDecoder::new(data)
                    .take(super::MAX_DECOMPRESSED_BYTES + 1)
                    .read_to_end(&mut inner)
                    .map_err(|e| {
                        malformed(format!(
                            "the compressed data element at byte {at} cannot be inflated ({})",
                            super::shown_max(&e.to_string(), 120)
                        ))
                    })?;
                if inner.len() as u64 > super::MAX_DECOMPRESSED_BYTES {
                    return Err(malformed(format!(
                        "the compressed data element at byte {at} inflates to more than {} GiB",
                        super::MAX_DECOMPRESSED_BYTES >> 30
                    )));
                }
                if inner.len() < 8 || word(&inner[..4]) != MI_MATRIX {
                    return Err(malformed(format!(
                        "the compressed data element at byte {at} does not hold a matrix"
                    )));
                }
                let inner_size = word(&inner[4..8]) as usize;
                if inner_size > inner.len() - 8 {
                    return Err(malformed(format!(
                        "the compressed data element at byte {at} declares a matrix of {inner_size} bytes but inflates to {}",
                        inner.len() - 8
                    )));
                }
                check(&inner[8..8 + inner_size])?;
                let padded = (inner_size + 7) / 8 * 8;
                inner.resize(padded + 8, 0);
                out.extend_from_slice(&inner);
                at = body + size;
            }
            other => {
                return Err(malformed(format!(
                    "the data element at byte {at} has type {other}, and a MAT file's variables are matrices (14) or compressed (15)"
                )))
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A level 5 file (little-endian) with one uncompressed double matrix
    /// `name` of `rows x cols`, written by hand from the format's layout.
    pub(crate) fn mat5(name: &str, rows: u32, cols: u32, data: &[f64]) -> Vec<u8> {
        let mut h = b"MATLAB 5.0 MAT-file, written by the gearscope tests".to_vec();
        h.resize(116, b' ');
        h.extend_from_slice(&[0u8; 8]);
        h.extend_from_slice(&0x0100u16.to_le_bytes());
        h.extend_from_slice(b"IM");
        let mut body = Vec::new();
        let tag = |b: &mut Vec<u8>, ty: u32, n: u32| {
            b.extend_from_slice(&ty.to_le_bytes());
            b.extend_from_slice(&n.to_le_bytes());
        };
        let pad = |b: &mut Vec<u8>| {
            while b.len() % 8 != 0 {
                b.push(0)
            }
        };
        tag(&mut body, 6, 8); // miUINT32 array flags: mxDOUBLE_CLASS
        body.extend_from_slice(&6u32.to_le_bytes());
        body.extend_from_slice(&0u32.to_le_bytes());
        tag(&mut body, 5, 8); // miINT32 dimensions
        body.extend_from_slice(&rows.to_le_bytes());
        body.extend_from_slice(&cols.to_le_bytes());
        tag(&mut body, 1, name.len() as u32); // miINT8 name
        body.extend_from_slice(name.as_bytes());
        pad(&mut body);
        tag(&mut body, 9, 8 * data.len() as u32); // miDOUBLE
        for v in data {
            body.extend_from_slice(&v.to_le_bytes());
        }
        let mut out = h;
        tag(&mut out, 14, body.len() as u32); // miMATRIX
        out.extend_from_slice(&body);
        out
    }

    #[test]
    fn a_hand_written_level5_file_reads() {
        let b = mat5("acc", 4, 1, &[1.0, -2.0, 3.5, 4.0]);
        assert!(is_mat5(&b));
        let t = read_mat5(Path::new("x.mat"), &b).unwrap();
        assert_eq!(t.names, ["acc"]);
        assert_eq!(t.columns[0], [1.0, -2.0, 3.5, 4.0]);
        assert_eq!(t.sample_rate, None);
    }

    #[test]
    fn a_truncated_level5_file_is_one_sentence() {
        let b = mat5("acc", 4, 1, &[1.0, -2.0, 3.5, 4.0]);
        for cut in [130, 150, b.len() - 5] {
            let e = read_mat5(Path::new("x.mat"), &b[..cut])
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("x.mat is not a readable MAT file: "), "{e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn damaged_elements_are_one_sentence() {
        let good = mat5("acc", 4, 1, &[1.0, -2.0, 3.5, 4.0]);
        let e = |b: Vec<u8>| read_mat5(Path::new("x.mat"), &b).unwrap_err().to_string();
        // a top-level element of the wrong type
        let mut b = good.clone();
        b[128] = 9;
        assert!(e(b).contains("has type 9, and a MAT file's variables are matrices"));
        // a compressed element that does not inflate
        let mut b = good[..128].to_vec();
        b.extend_from_slice(&15u32.to_le_bytes());
        b.extend_from_slice(&8u32.to_le_bytes());
        b.extend_from_slice(&[0x78, 0x9c, 0xff, 0xff, 0xff, 0xff, 0, 0]);
        let msg = e(b);
        assert!(msg.contains("cannot be inflated"), "{msg}");
        assert!(!msg.contains('\n'), "{msg}");
        // a compressed element that inflates to a non-matrix
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        std::io::Write::write_all(&mut z, &[9, 0, 0, 0, 8, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8])
            .unwrap();
        let z = z.finish().unwrap();
        let mut b = good[..128].to_vec();
        b.extend_from_slice(&15u32.to_le_bytes());
        b.extend_from_slice(&(z.len() as u32).to_le_bytes());
        b.extend_from_slice(&z);
        assert!(e(b).contains("does not hold a matrix"));
        // a size beyond the end of the file
        let mut b = good.clone();
        b[132..136].copy_from_slice(&10_000u32.to_le_bytes());
        assert!(e(b).contains("declares 10000 bytes but the file ends"));
    }

    #[test]
    fn a_missing_variable_names_the_ones_there() {
        let b = mat5("acc", 4, 1, &[1.0, -2.0, 3.5, 4.0]);
        let t = crate::io::parse_table(Path::new("x.mat"), b).unwrap();
        let e = t
            .into_signal(Some(&crate::io::ColumnSel::Name("vib".into())))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "x.mat has no column \"vib\"; available columns are 0 \"acc\""
        );
    }

    #[test]
    fn a_mat_extension_without_a_header_is_refused() {
        let e = crate::io::parse_table(Path::new("x.mat"), b"1 2 3\n".to_vec())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("neither a MATLAB level 5 header nor an HDF5"),
            "{e}"
        );
    }
}
