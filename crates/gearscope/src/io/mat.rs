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
    let file = matfile::MatFile::parse(bytes).map_err(|e| {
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
