//! Reading vibration signals and writing results, shared by every subcommand.
//!
//! # Input formats (DESIGN.md section 3)
//!
//! The format is recognised from the file's content first and its extension second:
//!
//! | format | recognised by | columns |
//! |---|---|---|
//! | NPY | magic bytes `\x93NUMPY` | 1-D: one column; 2-D: the **longer axis is time**, the shorter one indexes the columns, so both the `(n, k)` layout of a table and the `(k, n)` layout of `imfs.npy` work; a 1-D *structured* array: one named column per field (a header, see [`write_npy_columns`]); dtypes `f8 f4 i1 i2 i4 i8 u1 u2 u4 u8`, either byte order, C or Fortran order; axes of length 1 are squeezed |
//! | WAV | magic bytes `RIFF…WAVE` | one column per channel; PCM 8/16/24/32-bit is scaled to full scale `[-1, 1)` (divided by `2^(bits-1)`), IEEE float is taken as stored; the sample rate is reported |
//! | CSV | a text file whose first data line holds `,` or `;` (whatever its extension), or any `.csv` | comma or semicolon separated (chosen from the first line; with `;` a decimal comma is accepted); `#` comment lines; quoted fields |
//! | text | any other text file (`.txt`, `.dat`, `.tsv`, no extension, …) | whitespace-separated columns; `#` starts a comment anywhere on a line |
//! | MAT (level 5) | a 128-byte header starting `MATLAB`, ending in `IM`/`MI` | one column per real numeric variable: a vector is `NAME`, a matrix (longer axis is time) `NAME/0`, `NAME/1`, …; the file's `fs` (Hz) or `dt` (s) scalar is the sample rate (`variables.rs`) |
//! | MAT v7.3 / HDF5 | the HDF5 signature at 0, 512, 1024 or 2048 | the numeric datasets of the root group, as for MAT |
//! | TDMS | the lead-in tag `TDSm` | one column per numeric channel, `group/channel`; the channels' `wf_increment` is the sample interval |
//! | Parquet | the magic bytes `PAR1` | one column per flat numeric column, by name (uncompressed or Snappy) |
//!
//! A `.mat`, `.h5`, `.tdms` or `.parquet` file without its magic bytes is
//! refused as that format rather than read as text.
//!
//! **Crates.** Every binary format is read by a maintained crate, none by a
//! hand-written parser: `npyz`, `hound` (WAV), `matfile` (MAT level 5; its
//! compressed variables are inflated by gearscope first, with `flate2` and
//! the gzip size cap, because `matfile` has no cap and prints to the
//! terminal on damaged ones), `hdf5-reader` (MAT v7.3 and HDF5: pure
//! Rust and read-only, with the deflate and shuffle filters MATLAB and h5py
//! use; chosen over the `hdf5` bindings because those need libhdf5 on every
//! machine that builds gearscope, and this one has none), `tdms-rs` (pure
//! Rust; it opens files by path, so the bytes go through a temporary file)
//! and `parquet` (its column readers, without the Arrow layer, with only the
//! Snappy codec enabled).
//!
//! **The sample rate.** Where the file holds one it is taken and reported as
//! [`Table::sample_rate`] (in `summary.json`, `input.sample_rate`): the WAV
//! header's rate, a MAT file's scalar variable `fs` (Hz) or `1/dt` for a
//! scalar `dt` (s) (both present: they must agree to `1e-9`), a TDMS
//! channel's `1/wf_increment` when every column with the property agrees.
//! CSV, text, NPY and Parquet files hold none (a uniform `t` column gives
//! the interval; `--fs`/`--dt` override everything).
//!
//! **Header rule.** The first non-comment row is a header when *every* cell is
//! not a number, data when every cell is a number; a row that mixes both is an
//! error (so a damaged first data row is never silently taken for a header).
//! For whitespace text without a header row, the last comment line just before
//! the data is taken as the header when it has exactly as many words as there
//! are columns and none is a number (what `numpy.savetxt(header=…)` writes).
//! Without a header, columns are named by their 0-based index (`"0"`, `"1"`, …).
//!
//! # Column selection
//!
//! [`ColumnSel`] is a header name (exact, then case-insensitive) or a 0-based
//! index; a string of digits is an index. `--variable V` with `--column C`
//! is the name `V/C` ([`ColumnSel::from_options`]); a name that is the
//! prefix `V/` of several columns is an error naming them. Without a selection the default is:
//! 1. the only column, if there is one;
//! 2. else the column named `acc` (what `gearscope simulate` writes);
//! 3. else, if the columns have names and exactly one of them is not an
//!    auxiliary column (`t`/`time`, `angle_deg`), that one;
//! 4. else an error listing the columns ([`IoError::AmbiguousColumn`]) — we
//!    never guess "the last column".
//!
//! When the file has a `t` (or `time`) and an `angle_deg` column, they are
//! returned beside the selected one ([`Signal::t`], [`Signal::angle_deg`]) so
//! results can also be given in seconds and degrees of the gear. Every sample
//! of the selected and auxiliary columns must be finite.
//!
//! # Atomic writes
//!
//! Every writer goes through [`atomic`]: a temporary file in the destination
//! directory (`.<name>.<random>.gearscope-tmp`), flushed, synced and renamed
//! over the destination, so a reader sees either the old file or the complete
//! new one, never a half-written file. On error the temporary file is removed.
//!
//! # Files
//! `columns.rs` (column selection), `text.rs` (CSV and whitespace text),
//! `npy.rs`, `wav.rs`, `mat.rs` (MAT level 5), `hdf5.rs` (MAT v7.3 and
//! HDF5), `variables.rs` (named arrays to columns, for both MAT readers and
//! TDMS), `tdms.rs`, `parquet.rs`, `phm09.rs` (the PHM 2009 column layout),
//! `gzip.rs` (compressed inputs), `atomic.rs` (the one
//! function that creates output files) and `write.rs` (the NPY/CSV/JSON
//! writers, the output directory). This file holds
//! the types and [`read_signal`] / [`read_table`], which recognise the format
//! and hand the bytes to its reader; every public item of the submodules is
//! re-exported here, so `crate::io::X` paths are unchanged.

pub mod atomic;
mod columns;
pub mod fuzz_entry;
mod gzip;
mod hdf5;
mod mat;
mod npy;
mod parquet;
mod phm09;
mod tdms;
mod text;
mod variables;
mod wav;
mod write;

use std::fmt;
use std::fs;
use std::path::{Path, PathBuf};

pub use atomic::{write_atomic, write_atomic_with};
pub(crate) use columns::is_aux_name;
pub use columns::ColumnSel;
pub use gzip::MAX_DECOMPRESSED_BYTES;
pub use phm09::{apply_phm09_layout, PHM09_COLUMNS, PHM09_SAMPLE_RATE};
pub use write::{
    append_json_line, ensure_out_dir, remove_previous, write_csv, write_json, write_npy_1d,
    write_npy_2d, write_npy_columns,
};

/// Runs `f`, turning a panic inside it into `Err` with the panic's message,
/// without the default hook's report on stderr: for third-party parsers
/// that assert on damaged input (see `parquet.rs`). The hook is installed
/// once and hands every panic outside `quietly` to the hook it replaced.
pub(crate) fn quietly<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    use std::cell::Cell;
    thread_local! {
        static QUIET: Cell<bool> = const { Cell::new(false) };
    }
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info);
            }
        }));
    });
    let was = QUIET.with(|q| q.replace(true));
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    QUIET.with(|q| q.set(was));
    outcome.map_err(|p| {
        p.downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".to_string())
    })
}

/// The error of every fallible function of this crate's I/O and figure code.
///
/// Each variant displays as one sentence that names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The input file does not exist.
    #[error("input file {path} does not exist")]
    NotFound {
        /// The file asked for.
        path: PathBuf,
    },
    /// The operating system refused to read the file.
    #[error("could not read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is none of the accepted formats.
    #[error("{path} is not a signal file gearscope can read ({reason}); accepted are CSV, NPY, WAV, MAT, HDF5, TDMS, Parquet and whitespace-separated text")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// Why it was not recognised.
        reason: String,
    },
    /// The file has a recognised format but its content is broken or unsupported.
    #[error("{path} is not a readable {format} file: {reason}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The format it was read as.
        format: Format,
        /// What is wrong.
        reason: String,
    },
    /// The selected column does not exist.
    #[error("{path} has no column {column}; available columns are {available}")]
    UnknownColumn {
        /// The file.
        path: PathBuf,
        /// The selection as the user wrote it.
        column: String,
        /// The available columns, listed with their indices.
        available: String,
    },
    /// No column was selected and the default rule found none.
    #[error("{path} has {count} columns ({available}) and none is called \"acc\"; choose one with --column NAME|INDEX")]
    AmbiguousColumn {
        /// The file.
        path: PathBuf,
        /// Number of columns.
        count: usize,
        /// The available columns, listed with their indices.
        available: String,
    },
    /// A cell of a text file is not a number.
    #[error("{path}, line {line}, column {column}: \"{cell}\" is not a number")]
    NonNumeric {
        /// The file.
        path: PathBuf,
        /// 1-based line number in the file.
        line: usize,
        /// The column, by name and 0-based index.
        column: String,
        /// The offending cell.
        cell: String,
    },
    /// The first row mixes names and numbers, so it is neither header nor data.
    #[error("{path}, line {line}: the first row mixes names and numbers (\"{cell}\" in column {index}); a header must contain only names and a data row only numbers")]
    MixedHeader {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// 0-based index of the first cell of the minority kind.
        index: usize,
        /// That cell.
        cell: String,
    },
    /// A selection names a matrix variable of several columns without its column.
    #[error("{path}: \"{variable}\" is not one column but {count} (\"{first}\" to \"{last}\"); choose one with --column")]
    MatrixVariable {
        /// The file.
        path: PathBuf,
        /// The variable (or TDMS group) as selected.
        variable: String,
        /// Its number of columns.
        count: usize,
        /// The name of its first column.
        first: String,
        /// The name of its last column.
        last: String,
    },
    /// The file does not have the column layout asked for (`--layout`, a preset's).
    #[error("{path} is not in the {layout} layout: {reason}")]
    Layout {
        /// The file.
        path: PathBuf,
        /// The layout.
        layout: &'static str,
        /// How it differs.
        reason: String,
    },
    /// A sample is NaN or infinite.
    #[error("{path}: sample {index} of column {column} is {value}; every sample must be a finite number")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The column, by name and 0-based index.
        column: String,
        /// 0-based sample index.
        index: usize,
        /// The value (NaN, inf or -inf).
        value: f64,
    },
    /// The file holds no samples.
    #[error("{path} contains no samples")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A row of a text file has a different number of fields than the first row.
    #[error("{path}, line {line}: {found} fields where the first row has {expected}")]
    Ragged {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Fields found on that line.
        found: usize,
        /// Fields of the first row.
        expected: usize,
    },
    /// Writing an output file failed.
    #[error("could not write {path}: {source}")]
    Write {
        /// The destination.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An output directory path exists and is not a directory.
    #[error("output path {path} exists and is not a directory")]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
    /// The data handed to a writer is inconsistent (e.g. a length mismatch).
    #[error("cannot write {path}: {reason}")]
    InvalidData {
        /// The destination.
        path: PathBuf,
        /// What is inconsistent.
        reason: String,
    },
    /// Drawing a figure failed.
    #[error("could not draw figure {path}: {reason}")]
    Figure {
        /// The destination.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
}

/// How a piece of an input file (a cell, a name, a unit) appears in an
/// error message: control characters escaped and at most 40 characters
/// (then `…`), so that the message stays one readable line whatever the
/// file holds (found by the fuzz targets, issue 27).
pub fn shown(s: &str) -> String {
    shown_max(s, 40)
}

/// [`shown`] with at most `max` characters.
pub fn shown_max(s: &str, max: usize) -> String {
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i == max {
            out.push('…');
            break;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// A list for an error message: the first 8 items joined with `, `, then
/// `and N more`.
pub fn shown_list<I: IntoIterator<Item = String>>(items: I) -> String {
    let items: Vec<String> = items.into_iter().collect();
    let mut s = items.iter().take(8).cloned().collect::<Vec<_>>().join(", ");
    if items.len() > 8 {
        s.push_str(&format!(" and {} more", items.len() - 8));
    }
    s
}

/// A file format accepted by [`read_signal`] / [`read_table`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum Format {
    /// Comma- or semicolon-separated values.
    Csv,
    /// NumPy `.npy`.
    Npy,
    /// RIFF WAVE audio.
    Wav,
    /// Whitespace-separated text columns.
    Text,
    /// MATLAB `.mat`, level 5 (MATLAB 5 to 7.2).
    Mat,
    /// MATLAB `.mat` v7.3, an HDF5 file (also any plain HDF5 file).
    Hdf5,
    /// National Instruments TDMS.
    Tdms,
    /// Apache Parquet.
    Parquet,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Csv => "CSV",
            Format::Npy => "NPY",
            Format::Wav => "WAV",
            Format::Text => "text",
            Format::Mat => "MAT",
            Format::Hdf5 => "MAT v7.3/HDF5",
            Format::Tdms => "TDMS",
            Format::Parquet => "Parquet",
        })
    }
}

/// All columns of an input file, as read.
#[derive(Debug, Clone)]
pub struct Table {
    /// The file read.
    pub path: PathBuf,
    /// Its format.
    pub format: Format,
    /// Column names: the header, or `"0"`, `"1"`, … when there is none.
    pub names: Vec<String>,
    /// `true` when [`Table::names`] came from the file (a header).
    pub has_header: bool,
    /// The columns, all of the same length.
    pub columns: Vec<Vec<f64>>,
    /// The sample rate in Hz the file holds (WAV, MAT `fs`/`dt`, TDMS
    /// `wf_increment`), if any.
    pub sample_rate: Option<f64>,
}

/// One selected signal column of an input file, with its time and angle axes
/// when the file has them.
#[derive(Debug, Clone)]
pub struct Signal {
    /// The file read.
    pub path: PathBuf,
    /// Its format.
    pub format: Format,
    /// The samples of the selected column (all finite, at least one).
    pub values: Vec<f64>,
    /// Name of the selected column (header name, or its index as a string).
    pub name: String,
    /// 0-based index of the selected column.
    pub index: usize,
    /// All column names of the file, for reports.
    pub columns: Vec<String>,
    /// The `t` (or `time`) column, if the file has one and it is not the selected column.
    pub t: Option<Vec<f64>>,
    /// The `angle_deg` column (angle of the damaged gear in degrees), if present.
    pub angle_deg: Option<Vec<f64>>,
    /// The WAV sample rate in Hz, if the file is a WAV file.
    pub sample_rate: Option<f64>,
}

/// What [`read_signal`] read, in a form ready for `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct InputInfo {
    /// The file, as given.
    pub path: String,
    /// Its format.
    pub format: Format,
    /// Name of the selected column.
    pub column: String,
    /// 0-based index of the selected column.
    pub column_index: usize,
    /// Number of samples.
    pub samples: usize,
    /// WAV sample rate in Hz, if any.
    pub sample_rate: Option<f64>,
    /// Whether a `t` column came along.
    pub has_t: bool,
    /// Whether an `angle_deg` column came along.
    pub has_angle_deg: bool,
}

impl Signal {
    /// A serialisable description of what was read (for `summary.json`).
    pub fn info(&self) -> InputInfo {
        InputInfo {
            path: self.path.display().to_string(),
            format: self.format,
            column: self.name.clone(),
            column_index: self.index,
            samples: self.values.len(),
            sample_rate: self.sample_rate,
            has_t: self.t.is_some(),
            has_angle_deg: self.angle_deg.is_some(),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// `true` if there are no samples (never the case for a signal returned by [`read_signal`]).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The sample interval implied by the file: `1/fs` for WAV, else the step
    /// of the `t` column when it is uniform (every step within `1e-6` of the
    /// mean step, relative — text files print `t` with limited digits), else `None`.
    pub fn sample_interval(&self) -> Option<f64> {
        if let Some(fs) = self.sample_rate {
            return Some(1.0 / fs);
        }
        let t = self.t.as_ref()?;
        uniform_step(t)
    }
}

/// The mean step of `t` if it is strictly increasing and uniform to a relative `1e-6`.
fn uniform_step(t: &[f64]) -> Option<f64> {
    if t.len() < 2 {
        return None;
    }
    let mean = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    if !mean.is_finite() || mean <= 0.0 {
        return None;
    }
    let tol = 1e-6 * mean;
    t.windows(2)
        .all(|w| ((w[1] - w[0]) - mean).abs() <= tol)
        .then_some(mean)
}

/// Reads one signal column of a file in any format of the module docs.
///
/// `column` is the user's `--column`; `None` applies the default rule of the
/// module docs. Errors are [`IoError`] variants, one sentence each.
pub fn read_signal(path: impl AsRef<Path>, column: Option<&ColumnSel>) -> Result<Signal, IoError> {
    read_table(path)?.into_signal(column)
}

/// Reads every column of a file in any format of the module docs (format from content and extension).
///
/// The columns are not checked for finiteness here (only the ones selected
/// later are); an empty file is an error.
pub fn read_table(path: impl AsRef<Path>) -> Result<Table, IoError> {
    let path = path.as_ref();
    let bytes = match fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(IoError::NotFound {
                path: path.to_path_buf(),
            })
        }
        Err(e) => {
            let e = if path.is_dir() {
                std::io::Error::other("it is a directory, not a file")
            } else {
                e
            };
            return Err(IoError::Read {
                path: path.to_path_buf(),
                source: e,
            });
        }
    };
    parse_table(path, bytes)
}

/// Reads every column of a file's content `bytes`, as [`read_table`] does
/// after reading the file: `path` names the file in errors and its extension
/// takes part in recognising the format. Never panics on any input (the
/// fuzz targets in `crates/gearscope/tests/fuzz.rs` check it).
pub fn parse_table(path: &Path, bytes: Vec<u8>) -> Result<Table, IoError> {
    let (bytes, ext_path) = if bytes.starts_with(&[0x1f, 0x8b]) {
        (gzip::gunzip(path, &bytes)?, path.with_extension(""))
    } else {
        (bytes, path.to_path_buf())
    };
    let table = if bytes.starts_with(b"\x93NUMPY") {
        npy::read_npy(path, &bytes)?
    } else if bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WAVE" {
        wav::read_wav(path, &bytes)?
    } else if hdf5::is_hdf5(&bytes) {
        hdf5::read_hdf5(path, bytes)?
    } else if mat::is_mat5(&bytes) {
        mat::read_mat5(path, &bytes)?
    } else if bytes.starts_with(b"TDSm") {
        tdms::read_tdms(path, &bytes)?
    } else if bytes.starts_with(b"PAR1") {
        parquet::read_parquet(path, bytes)?
    } else {
        let ext = ext_path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("npy") => {
                return Err(IoError::Malformed {
                    path: path.to_path_buf(),
                    format: Format::Npy,
                    reason: "it does not start with the NPY magic bytes".into(),
                })
            }
            Some("wav") | Some("wave") => {
                return Err(IoError::Malformed {
                    path: path.to_path_buf(),
                    format: Format::Wav,
                    reason: "it does not start with a RIFF/WAVE header".into(),
                })
            }
            Some("mat") => {
                return Err(IoError::Malformed {
                    path: path.to_path_buf(),
                    format: Format::Mat,
                    reason: "it has neither a MATLAB level 5 header nor an HDF5 (v7.3) signature"
                        .into(),
                })
            }
            Some("h5") | Some("hdf5") => {
                return Err(IoError::Malformed {
                    path: path.to_path_buf(),
                    format: Format::Hdf5,
                    reason: "it has no HDF5 signature at offset 0, 512, 1024 or 2048".into(),
                })
            }
            Some("tdms") => {
                return Err(IoError::Malformed {
                    path: path.to_path_buf(),
                    format: Format::Tdms,
                    reason: "it does not start with a TDMS segment (\"TDSm\")".into(),
                })
            }
            Some("parquet") | Some("pq") => {
                return Err(IoError::Malformed {
                    path: path.to_path_buf(),
                    format: Format::Parquet,
                    reason: "it does not start with the Parquet magic bytes \"PAR1\"".into(),
                })
            }
            _ => {}
        }
        let text = text::decode_text(path, &bytes)?;
        // The first data line decides; a `.csv` without `,`/`;` is a one-column CSV.
        let delim = text::sniff_delimiter(text).or((ext.as_deref() == Some("csv")).then_some(b','));
        match delim {
            Some(d) => text::read_csv_text(path, text, d)?,
            None => text::read_whitespace_text(path, text)?,
        }
    };
    if table.is_empty() {
        return Err(IoError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_step_detects_nonuniform() {
        assert_eq!(uniform_step(&[0.0, 0.5, 1.0, 1.5]), Some(0.5));
        assert_eq!(uniform_step(&[0.0, 0.5, 1.2]), None);
        assert_eq!(uniform_step(&[1.0, 0.0]), None);
        assert_eq!(uniform_step(&[0.0]), None);
    }
}
