//! The writers: NPY (1-D, 2-D and structured columns), CSV and JSON, each
//! written atomically through [`super::atomic`] ("Atomic writes" in the
//! [module docs](super)); and the output directory.
//!
//! What it may touch: the destination files and their temporary siblings
//! (named by [`super::atomic`]), and the output directory it creates.

use std::fs;
use std::io::Write;
use std::path::Path;

use super::atomic::{write_atomic, write_atomic_with};
use super::IoError;

/// Writes a 1-D float64 NPY file (little-endian `<f8`, as `numpy.save` does), atomically.
pub fn write_npy_1d(path: impl AsRef<Path>, data: &[f64]) -> Result<(), IoError> {
    write_npy_nd(path.as_ref(), &[data.len() as u64], data)
}

/// Writes a 2-D float64 NPY file of shape `(rows, cols)` from row-major
/// (C-order) `data`, atomically. `data.len()` must equal `rows * cols`.
pub fn write_npy_2d(
    path: impl AsRef<Path>,
    rows: usize,
    cols: usize,
    data: &[f64],
) -> Result<(), IoError> {
    let path = path.as_ref();
    if rows.checked_mul(cols) != Some(data.len()) {
        return Err(IoError::InvalidData {
            path: path.to_path_buf(),
            reason: format!(
                "a {rows} × {cols} array needs {} values but {} were given",
                rows.saturating_mul(cols),
                data.len()
            ),
        });
    }
    write_npy_nd(path, &[rows as u64, cols as u64], data)
}

fn write_npy_nd(path: &Path, shape: &[u64], data: &[f64]) -> Result<(), IoError> {
    use npyz::WriterBuilder;
    write_atomic_with(path, |w| {
        let mut npy = npyz::WriteOptions::<f64>::new()
            .dtype(npyz::DType::Plain(
                "<f8".parse().expect("<f8 is a valid type string"),
            ))
            .shape(shape)
            .writer(w)
            .begin_nd()?;
        npy.extend(data.iter().copied())?;
        npy.finish()
    })
}

/// Writes named float64 columns as a 1-D *structured* NPY array (one field
/// per column, little-endian `<f8`), atomically.
///
/// numpy reads it with `a = numpy.load(path)`; `a["acc"]` is a column and
/// `a.dtype.names` the header. [`read_signal`] reads the names like a CSV
/// header, so `t`/`angle_deg` columns survive the NPY format.
pub fn write_npy_columns(
    path: impl AsRef<Path>,
    names: &[&str],
    columns: &[&[f64]],
) -> Result<(), IoError> {
    use npyz::WriterBuilder;
    let path = path.as_ref();
    check_columns(path, names, columns)?;
    if let Some(dup) = names
        .iter()
        .enumerate()
        .find(|(i, n)| names[..*i].contains(n) || n.is_empty())
    {
        return Err(IoError::InvalidData {
            path: path.to_path_buf(),
            reason: format!("the column name \"{}\" is empty or repeated", dup.1),
        });
    }
    let f8: npyz::TypeStr = "<f8".parse().expect("<f8 is a valid type string");
    let dtype = npyz::DType::Record(
        names
            .iter()
            .map(|n| npyz::Field {
                name: (*n).to_string(),
                dtype: npyz::DType::Plain(f8.clone()),
            })
            .collect(),
    );
    let n = columns.first().map_or(0, |c| c.len());
    write_atomic_with(path, |w| {
        npyz::WriteOptions::new_header_only()
            .dtype(dtype)
            .shape(&[n as u64])
            .writer(&mut *w)
            .write_header_only()?;
        for i in 0..n {
            for c in columns {
                w.write_all(&c[i].to_le_bytes())?;
            }
        }
        Ok(())
    })
}

/// Checks that a header matches the columns and that all columns have one length.
fn check_columns(path: &Path, header: &[&str], columns: &[&[f64]]) -> Result<(), IoError> {
    let invalid = |reason: String| IoError::InvalidData {
        path: path.to_path_buf(),
        reason,
    };
    if header.len() != columns.len() {
        return Err(invalid(format!(
            "{} header names for {} columns",
            header.len(),
            columns.len()
        )));
    }
    let n = columns.first().map_or(0, |c| c.len());
    if let Some((j, c)) = columns.iter().enumerate().find(|(_, c)| c.len() != n) {
        return Err(invalid(format!(
            "column \"{}\" has {} values where column \"{}\" has {n}",
            header[j],
            c.len(),
            header[0]
        )));
    }
    Ok(())
}

/// Writes a CSV file with a header row and one column per slice, atomically.
///
/// All columns must have the same length and `header.len() == columns.len()`.
/// Numbers are written in Rust's shortest round-trip form, so reading the file
/// back gives the same `f64` values bit for bit.
pub fn write_csv(
    path: impl AsRef<Path>,
    header: &[&str],
    columns: &[&[f64]],
) -> Result<(), IoError> {
    let path = path.as_ref();
    check_columns(path, header, columns)?;
    let n = columns.first().map_or(0, |c| c.len());
    write_atomic_with(path, |w| {
        let mut cw = csv::Writer::from_writer(w);
        cw.write_record(header).map_err(std::io::Error::other)?;
        let mut buf: Vec<String> = vec![String::new(); columns.len()];
        for i in 0..n {
            for (j, c) in columns.iter().enumerate() {
                buf[j].clear();
                use std::fmt::Write as _;
                let _ = write!(buf[j], "{}", c[i]);
            }
            cw.write_record(&buf).map_err(std::io::Error::other)?;
        }
        cw.flush()
    })
}

/// Writes a value as pretty-printed JSON (with a final newline), atomically.
pub fn write_json<T: serde::Serialize + ?Sized>(
    path: impl AsRef<Path>,
    value: &T,
) -> Result<(), IoError> {
    let path = path.as_ref();
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|e| IoError::InvalidData {
        path: path.to_path_buf(),
        reason: format!("the value cannot be serialised as JSON ({e})"),
    })?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}

/// Creates the output directory (and its parents) if needed.
///
/// Errors with [`IoError::NotADirectory`] if the path exists and is a file.
pub fn ensure_out_dir(path: impl AsRef<Path>) -> Result<(), IoError> {
    let path = path.as_ref();
    if path.exists() && !path.is_dir() {
        return Err(IoError::NotADirectory {
            path: path.to_path_buf(),
        });
    }
    fs::create_dir_all(path).map_err(|source| IoError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Removes `path` if it exists (a previous run's file that this run will
/// write again last, so that it never describes a mixture of old and new
/// files); a missing file is not an error.
pub fn remove_previous(path: &Path) -> Result<(), IoError> {
    match fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(IoError::Write {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// Appends `value` as one JSON line to a checkpoint file (`evaluate`'s
/// `outcomes.partial.jsonl`, `batch`'s `.batch.partial.jsonl`) in a single
/// write, so a killed run leaves at most one torn last line; a failure is
/// a warning on stderr naming `path` (the run goes on without that line).
pub fn append_json_line<T: serde::Serialize>(
    file: &std::sync::Mutex<std::fs::File>,
    value: &T,
    path: &Path,
) {
    use std::io::Write as _;
    if let (Ok(mut text), Ok(mut f)) = (serde_json::to_string(value), file.lock()) {
        text.push('\n');
        if f.write_all(text.as_bytes())
            .and_then(|_| f.flush())
            .is_err()
        {
            eprintln!(
                "warning: cannot append to the checkpoint {}",
                path.display()
            );
        }
    }
}
