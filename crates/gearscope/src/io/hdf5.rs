//! The MATLAB v7.3 `.mat` reader (an HDF5 file behind a 512-byte MATLAB
//! header, what `save -v7.3` writes) and, with it, any plain HDF5 file,
//! through the pure-Rust `hdf5-reader` crate (read-only, no libhdf5, its
//! deflate and shuffle filters cover what MATLAB and h5py write; chosen over
//! the libhdf5 bindings so the test command needs no system library).
//!
//! The variables are the numeric datasets of the root group (integers and
//! floats, chunked or contiguous, compressed or not); their columns follow
//! the rule of [`variables`](super::variables). MATLAB writes an `m x n`
//! variable as an HDF5 dataset of shape `(n, m)` in C order, which is the
//! same element order, so the longer-axis rule gives the same columns as a
//! level 5 file. Datasets whose `MATLAB_class` is `char` or that carry
//! `MATLAB_empty` are not signals; groups (MATLAB structs, `#refs#`) are not
//! read.
//!
//! hdf5-reader multiplies some of a damaged file's sizes unchecked (a
//! contiguous layout's dimensions: AFL++, a 131-byte file), which panics in
//! a build with overflow checks (a debug build) and wraps in release; a
//! panic inside it is therefore caught and reported as the file's damage,
//! without the panic message ([`quiet_panics`]).
//!
//! What it may touch: memory only (the caller has read the file's bytes).

use std::cell::Cell;
use std::panic::{self, AssertUnwindSafe};
use std::path::Path;
use std::sync::Once;

use hdf5_reader::{Datatype, Hdf5File};

use super::variables::{table_from_variables, Variable};
use super::{shown, shown_max, Format, IoError, Table};

const SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";

/// `true` when the HDF5 signature is at offset 0, 512, 1024 or 2048 (the
/// user-block sizes; MATLAB v7.3 files have a 512-byte one).
pub(super) fn is_hdf5(bytes: &[u8]) -> bool {
    [0usize, 512, 1024, 2048]
        .iter()
        .any(|&o| bytes.len() >= o + 8 && &bytes[o..o + 8] == SIGNATURE)
}

/// Deflate's largest ratio of output to input (about 1032 : 1, for runs of
/// one byte value); a dataset whose values need more than this many times
/// the file's bytes holds mostly the fill value of chunks never written, or
/// declares dimensions that its file cannot hold.
const MAX_INFLATE_RATIO: u64 = 1032;

thread_local! {
    /// Set while this thread reads with hdf5-reader ([`quiet_panics`]).
    static READING: Cell<bool> = const { Cell::new(false) };
}

/// Runs `read` with a panic inside it caught: the panic hook (installed once,
/// around whatever hook was there) stays silent for this thread while it
/// reads, so the user sees the one sentence of the error and not the panic.
fn quiet_panics<T>(read: impl FnOnce() -> T) -> Result<T, String> {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if !READING.with(Cell::get) {
                previous(info);
            }
        }));
    });
    let was = READING.with(|r| r.replace(true));
    let out = panic::catch_unwind(AssertUnwindSafe(read));
    READING.with(|r| r.set(was));
    out.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".to_string())
    })
}

/// Reads an HDF5 or MATLAB v7.3 file (see the module docs).
pub(super) fn read_hdf5(path: &Path, bytes: Vec<u8>) -> Result<Table, IoError> {
    let file_len = bytes.len() as u64;
    match quiet_panics(|| read_datasets(path, bytes, file_len)) {
        Ok(table) => table,
        Err(panic) => Err(IoError::Malformed {
            path: path.to_path_buf(),
            format: Format::Hdf5,
            reason: format!(
                "hdf5-reader failed on it ({}; the file is damaged)",
                shown_max(&panic, 120)
            ),
        }),
    }
}

fn read_datasets(path: &Path, bytes: Vec<u8>, file_len: u64) -> Result<Table, IoError> {
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format: Format::Hdf5,
        reason,
    };
    let lib = |e: hdf5_reader::error::Error| {
        let e = e.to_string();
        shown_max(e.lines().next().unwrap_or(""), 160)
    };
    let file = Hdf5File::from_vec(bytes)
        .map_err(|e| malformed(format!("it cannot be opened ({})", lib(e))))?;
    let root = file
        .root_group()
        .map_err(|e| malformed(format!("its root group cannot be read ({})", lib(e))))?;
    let datasets = root
        .datasets()
        .map_err(|e| malformed(format!("its root group cannot be listed ({})", lib(e))))?;
    let mut vars = Vec::new();
    for ds in datasets {
        let name = ds.name().rsplit('/').next().unwrap_or("").to_string();
        let attrs = ds.attributes();
        let class = attrs
            .iter()
            .find(|a| a.name == "MATLAB_class")
            .and_then(|a| a.read_string().ok());
        if class.as_deref() == Some("char") || attrs.iter().any(|a| a.name == "MATLAB_empty") {
            continue;
        }
        // the dataspace before the data: hdf5-reader reads a chunked
        // dataset's missing chunks as the fill value, so a damaged
        // dimension (a 4-kB file whose 24 became 402653208: AFL++, `hdf5`,
        // a 3.2 GB allocation and reads of a minute) is a read of gigabytes
        let read = matches!(
            ds.dtype(),
            Datatype::FloatingPoint { size: 4 | 8, .. }
                | Datatype::FixedPoint {
                    size: 1 | 2 | 4 | 8,
                    ..
                }
        );
        if let Some(max) = ds.max_dims().filter(|_| read) {
            if ds
                .shape()
                .iter()
                .zip(max)
                .any(|(&d, &m)| m != u64::MAX && d > m)
            {
                return Err(malformed(format!(
                    "dataset \"{}\" has the dimensions {} beyond its maximum dimensions {} (the file is damaged)",
                    shown(&name),
                    super::variables::shown_dims(ds.shape()),
                    super::variables::shown_dims(max)
                )));
            }
        }
        let element_size = match ds.dtype() {
            Datatype::FloatingPoint { size, .. } | Datatype::FixedPoint { size, .. } => {
                u64::from(*size)
            }
            _ => 1,
        };
        let stored = ds
            .shape()
            .iter()
            .try_fold(element_size, |acc, &d| acc.checked_mul(d));
        if read && stored.is_none_or(|b| b > MAX_INFLATE_RATIO.saturating_mul(file_len)) {
            return Err(malformed(format!(
                "dataset \"{}\" has the dimensions {} ({} bytes), more than a file of {} bytes holds even compressed (the file is damaged, or the dataset's chunks were never written)",
                shown(&name),
                super::variables::shown_dims(ds.shape()),
                stored.map_or_else(|| "beyond 2^64".to_string(), |b| b.to_string()),
                file_len
            )));
        }
        let bytes_as_numbers = ds
            .shape()
            .iter()
            .try_fold(8u64, |acc, &d| acc.checked_mul(d));
        if read && bytes_as_numbers.is_none_or(|b| b > super::MAX_DECOMPRESSED_BYTES) {
            return Err(malformed(format!(
                "dataset \"{}\" has the dimensions {}, more than the {} GiB of values gearscope reads",
                shown(&name),
                super::variables::shown_dims(ds.shape()),
                super::MAX_DECOMPRESSED_BYTES >> 30
            )));
        }
        let read_err = |e: hdf5_reader::error::Error| {
            malformed(format!(
                "dataset \"{}\" cannot be read ({})",
                shown(&name),
                lib(e)
            ))
        };
        let data: Vec<f64> = match ds.dtype().clone() {
            Datatype::FloatingPoint { size: 8, .. } => ds
                .read_array::<f64>()
                .map_err(read_err)?
                .iter()
                .copied()
                .collect(),
            Datatype::FloatingPoint { size: 4, .. } => ds
                .read_array::<f32>()
                .map_err(read_err)?
                .iter()
                .map(|&v| f64::from(v))
                .collect(),
            Datatype::FixedPoint { size, signed, .. } => match (size, signed) {
                (1, true) => conv(ds.read_array::<i8>().map_err(read_err)?.iter()),
                (2, true) => conv(ds.read_array::<i16>().map_err(read_err)?.iter()),
                (4, true) => conv(ds.read_array::<i32>().map_err(read_err)?.iter()),
                (8, true) => ds
                    .read_array::<i64>()
                    .map_err(read_err)?
                    .iter()
                    .map(|&v| v as f64)
                    .collect(),
                (1, false) => conv(ds.read_array::<u8>().map_err(read_err)?.iter()),
                (2, false) => conv(ds.read_array::<u16>().map_err(read_err)?.iter()),
                (4, false) => conv(ds.read_array::<u32>().map_err(read_err)?.iter()),
                (8, false) => ds
                    .read_array::<u64>()
                    .map_err(read_err)?
                    .iter()
                    .map(|&v| v as f64)
                    .collect(),
                _ => continue,
            },
            // strings, compounds (MATLAB complex), references: not signals
            _ => continue,
        };
        let dims = ds.shape().iter().map(|&d| d as usize).collect();
        vars.push(Variable {
            name,
            dims,
            data,
            col_major: false,
        });
    }
    table_from_variables(path, Format::Hdf5, vars)
}

fn conv<'a, T: Copy + Into<f64> + 'a>(it: impl Iterator<Item = &'a T>) -> Vec<f64> {
    it.map(|&v| v.into()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_signature_without_a_file_is_one_sentence() {
        let mut b = vec![0u8; 512];
        b[..7].copy_from_slice(b"MATLAB ");
        b.extend_from_slice(SIGNATURE);
        b.extend_from_slice(&[0u8; 40]);
        assert!(is_hdf5(&b));
        let e = crate::io::parse_table(Path::new("x.mat"), b)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("x.mat is not a readable MAT v7.3/HDF5 file: it cannot be opened ("),
            "{e}"
        );
        assert!(!e.contains('\n'), "{e}");
    }

    #[test]
    fn an_h5_extension_without_a_signature_is_refused() {
        let e = crate::io::parse_table(Path::new("x.h5"), b"1 2\n".to_vec())
            .unwrap_err()
            .to_string();
        assert!(e.contains("no HDF5 signature"), "{e}");
    }
}
