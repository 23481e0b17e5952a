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
//! index; a string of digits is an index. Without a selection the default is:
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
//! Every writer writes a temporary file in the destination directory
//! (`.<name>.tmp-<pid>-<n>`), flushes and syncs it, and renames it over the
//! destination, so a reader sees either the old file or the complete new one,
//! never a half-written file. On error the temporary file is removed.

use std::fmt;
use std::fs;
use std::io::{BufWriter, Cursor, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};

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
    #[error("{path} is not a signal file gearscope can read ({reason}); accepted are CSV, NPY, WAV and whitespace-separated text")]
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
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Csv => "CSV",
            Format::Npy => "NPY",
            Format::Wav => "WAV",
            Format::Text => "text",
        })
    }
}

/// A column selection: a header name or a 0-based index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColumnSel {
    /// Column by header name (exact match first, then case-insensitive).
    Name(String),
    /// Column by 0-based index (for WAV the channel, for 2-D NPY the index
    /// along the shorter axis).
    Index(usize),
}

impl FromStr for ColumnSel {
    type Err = std::convert::Infallible;

    /// A string of ASCII digits is an index, anything else a name.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        if !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) {
            if let Ok(i) = s.parse::<usize>() {
                return Ok(ColumnSel::Index(i));
            }
        }
        Ok(ColumnSel::Name(s.to_string()))
    }
}

impl fmt::Display for ColumnSel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ColumnSel::Name(n) => write!(f, "\"{n}\""),
            ColumnSel::Index(i) => write!(f, "{i}"),
        }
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
    /// The WAV sample rate in Hz, if the file is a WAV file.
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

impl Table {
    /// Number of samples per column.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// `true` if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The available columns, listed as `0 "t", 1 "acc"` (or `0, 1` without a header).
    pub fn describe_columns(&self) -> String {
        if self.has_header {
            self.names
                .iter()
                .enumerate()
                .map(|(i, n)| format!("{i} \"{n}\""))
                .collect::<Vec<_>>()
                .join(", ")
        } else if self.names.len() <= 1 {
            "0 (the only column)".to_string()
        } else {
            format!("indices 0 to {}", self.names.len() - 1)
        }
    }

    /// Index of a column by name: exact match first, then case-insensitive.
    pub fn find(&self, name: &str) -> Option<usize> {
        if !self.has_header {
            return None;
        }
        self.names
            .iter()
            .position(|n| n == name)
            .or_else(|| self.names.iter().position(|n| n.eq_ignore_ascii_case(name)))
    }

    /// Resolves a selection, or the default rule of the module docs for `None`.
    pub fn resolve(&self, sel: Option<&ColumnSel>) -> Result<usize, IoError> {
        let unknown = |column: String| IoError::UnknownColumn {
            path: self.path.clone(),
            column,
            available: self.describe_columns(),
        };
        match sel {
            Some(ColumnSel::Index(i)) => {
                if *i < self.columns.len() {
                    Ok(*i)
                } else {
                    Err(unknown(format!("index {i}")))
                }
            }
            Some(ColumnSel::Name(n)) => self.find(n).ok_or_else(|| unknown(format!("\"{n}\""))),
            None => {
                if self.columns.len() == 1 {
                    return Ok(0);
                }
                if let Some(i) = self.find("acc") {
                    return Ok(i);
                }
                if self.has_header {
                    let candidates: Vec<usize> = (0..self.names.len())
                        .filter(|&i| !is_aux_name(&self.names[i]))
                        .collect();
                    if candidates.len() == 1 {
                        return Ok(candidates[0]);
                    }
                }
                Err(IoError::AmbiguousColumn {
                    path: self.path.clone(),
                    count: self.columns.len(),
                    available: self.describe_columns(),
                })
            }
        }
    }

    /// A column by selection (checked finite), as a slice.
    pub fn column(&self, sel: &ColumnSel) -> Result<&[f64], IoError> {
        let i = self.resolve(Some(sel))?;
        self.check_finite(i)?;
        Ok(&self.columns[i])
    }

    fn column_label(&self, i: usize) -> String {
        if self.has_header {
            format!("\"{}\" (index {i})", self.names[i])
        } else {
            format!("{i}")
        }
    }

    fn check_finite(&self, i: usize) -> Result<(), IoError> {
        if let Some((index, &value)) = self.columns[i]
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(IoError::NonFinite {
                path: self.path.clone(),
                column: self.column_label(i),
                index,
                value,
            });
        }
        Ok(())
    }

    /// Selects one column (see the module docs for the default rule) and
    /// attaches the `t`/`angle_deg` columns when present.
    pub fn into_signal(mut self, sel: Option<&ColumnSel>) -> Result<Signal, IoError> {
        if self.is_empty() {
            return Err(IoError::Empty { path: self.path });
        }
        let index = self.resolve(sel)?;
        self.check_finite(index)?;
        let t_idx = if self.has_header {
            self.names
                .iter()
                .position(|n| n.eq_ignore_ascii_case("t") || n.eq_ignore_ascii_case("time"))
                .filter(|&i| i != index)
        } else {
            None
        };
        let a_idx = if self.has_header {
            self.find("angle_deg").filter(|&i| i != index)
        } else {
            None
        };
        for i in [t_idx, a_idx].into_iter().flatten() {
            self.check_finite(i)?;
        }
        let t = t_idx.map(|i| std::mem::take(&mut self.columns[i]));
        let angle_deg = a_idx.map(|i| std::mem::take(&mut self.columns[i]));
        let values = std::mem::take(&mut self.columns[index]);
        Ok(Signal {
            name: self.names[index].clone(),
            path: self.path,
            format: self.format,
            values,
            index,
            columns: self.names,
            t,
            angle_deg,
            sample_rate: self.sample_rate,
        })
    }
}

fn is_aux_name(n: &str) -> bool {
    n.eq_ignore_ascii_case("t")
        || n.eq_ignore_ascii_case("time")
        || n.eq_ignore_ascii_case("angle_deg")
}

/// Reads one signal column of a CSV, NPY, WAV or text file.
///
/// `column` is the user's `--column`; `None` applies the default rule of the
/// module docs. Errors are [`IoError`] variants, one sentence each.
pub fn read_signal(path: impl AsRef<Path>, column: Option<&ColumnSel>) -> Result<Signal, IoError> {
    read_table(path)?.into_signal(column)
}

/// Reads every column of a CSV, NPY, WAV or text file (format from content and extension).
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
    let (bytes, ext_path) = if bytes.starts_with(&[0x1f, 0x8b]) {
        (gunzip(path, &bytes)?, path.with_extension(""))
    } else {
        (bytes, path.to_path_buf())
    };
    let table = if bytes.starts_with(b"\x93NUMPY") {
        read_npy(path, &bytes)?
    } else if bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WAVE" {
        read_wav(path, &bytes)?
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
            _ => {}
        }
        let text = decode_text(path, &bytes)?;
        // The first data line decides; a `.csv` without `,`/`;` is a one-column CSV.
        let delim = sniff_delimiter(text).or((ext.as_deref() == Some("csv")).then_some(b','));
        match delim {
            Some(d) => read_csv_text(path, text, d)?,
            None => read_whitespace_text(path, text)?,
        }
    };
    if table.is_empty() {
        return Err(IoError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(table)
}

/// Largest decompressed size of a gzip input (a corrupt or hostile file
/// must not exhaust memory).
pub const MAX_DECOMPRESSED_BYTES: u64 = 8 << 30;

/// Decompresses a gzip file (all members, as `gzip -d` does).
fn gunzip(path: &Path, bytes: &[u8]) -> Result<Vec<u8>, IoError> {
    use std::io::Read;
    let mut out = Vec::new();
    let mut reader = flate2::read::MultiGzDecoder::new(bytes).take(MAX_DECOMPRESSED_BYTES + 1);
    reader
        .read_to_end(&mut out)
        .map_err(|e| IoError::UnknownFormat {
            path: path.to_path_buf(),
            reason: format!("it starts like a gzip file but cannot be decompressed ({e})"),
        })?;
    if out.len() as u64 > MAX_DECOMPRESSED_BYTES {
        return Err(IoError::UnknownFormat {
            path: path.to_path_buf(),
            reason: format!(
                "it decompresses to more than {} GiB",
                MAX_DECOMPRESSED_BYTES >> 30
            ),
        });
    }
    Ok(out)
}

fn decode_text<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str, IoError> {
    let unknown = |reason: &str| IoError::UnknownFormat {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    };
    if bytes.contains(&0) {
        return Err(unknown("it is binary data of an unknown kind"));
    }
    let text = std::str::from_utf8(bytes)
        .map_err(|_| unknown("it is neither UTF-8 text nor a known binary format"))?;
    Ok(text.strip_prefix('\u{feff}').unwrap_or(text))
}

/// The delimiter of the first data line (comments cut off): `;` if it has a
/// `;`, `,` if it has a `,`, else none (whitespace-separated).
fn sniff_delimiter(text: &str) -> Option<u8> {
    let line = text
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .find(|l| !l.is_empty())?;
    if line.contains(';') {
        Some(b';')
    } else if line.contains(',') {
        Some(b',')
    } else {
        None
    }
}

/// Parses a cell as a number; with a `;` delimiter a decimal comma is accepted.
fn parse_cell(cell: &str, decimal_comma: bool) -> Option<f64> {
    let c = cell.trim();
    if c.is_empty() {
        return None;
    }
    c.parse::<f64>().ok().or_else(|| {
        if decimal_comma && c.contains(',') && !c.contains('.') {
            c.replace(',', ".").parse::<f64>().ok()
        } else {
            None
        }
    })
}

/// Builds a table from rows of cells with their 1-based line numbers, applying the header rule.
fn table_from_rows(
    path: &Path,
    format: Format,
    rows: Vec<(usize, Vec<String>)>,
    comment_header: Option<Vec<String>>,
    decimal_comma: bool,
) -> Result<Table, IoError> {
    let Some((first_line, first)) = rows.first() else {
        return Err(IoError::Empty {
            path: path.to_path_buf(),
        });
    };
    let numeric: Vec<bool> = first
        .iter()
        .map(|c| parse_cell(c, decimal_comma).is_some())
        .collect();
    let all_num = numeric.iter().all(|&b| b);
    let none_num = numeric.iter().all(|&b| !b);
    if !all_num && !none_num {
        // Report the first cell of the minority kind.
        let n_num = numeric.iter().filter(|&&b| b).count();
        let minority_is_num = n_num * 2 < numeric.len();
        let index = numeric
            .iter()
            .position(|&b| b == minority_is_num)
            .unwrap_or(0);
        return Err(IoError::MixedHeader {
            path: path.to_path_buf(),
            line: *first_line,
            index,
            cell: first[index].clone(),
        });
    }
    let ncols = first.len();
    let (names, has_header, data_rows) = if none_num {
        (
            first
                .iter()
                .map(|c| c.trim().to_string())
                .collect::<Vec<_>>(),
            true,
            &rows[1..],
        )
    } else if let Some(h) = comment_header.filter(|h| h.len() == ncols) {
        (h, true, &rows[..])
    } else {
        (
            (0..ncols).map(|i| i.to_string()).collect(),
            false,
            &rows[..],
        )
    };
    let mut columns: Vec<Vec<f64>> = (0..ncols)
        .map(|_| Vec::with_capacity(data_rows.len()))
        .collect();
    for (line, cells) in data_rows {
        if cells.len() != ncols {
            return Err(IoError::Ragged {
                path: path.to_path_buf(),
                line: *line,
                found: cells.len(),
                expected: ncols,
            });
        }
        for (j, cell) in cells.iter().enumerate() {
            let v = parse_cell(cell, decimal_comma).ok_or_else(|| IoError::NonNumeric {
                path: path.to_path_buf(),
                line: *line,
                column: if has_header {
                    format!("\"{}\" (index {j})", names[j])
                } else {
                    format!("{j}")
                },
                cell: cell.trim().to_string(),
            })?;
            columns[j].push(v);
        }
    }
    Ok(Table {
        path: path.to_path_buf(),
        format,
        names,
        has_header,
        columns,
        sample_rate: None,
    })
}

fn read_csv_text(path: &Path, text: &str, delim: u8) -> Result<Table, IoError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .delimiter(delim)
        .comment(Some(b'#'))
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| IoError::Malformed {
            path: path.to_path_buf(),
            format: Format::Csv,
            reason: e.to_string(),
        })?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        // Skip blank lines (the csv crate yields them as one empty field).
        if rec.len() == 1 && rec[0].is_empty() {
            continue;
        }
        rows.push((line, rec.iter().map(str::to_string).collect::<Vec<_>>()));
    }
    // A trailing delimiter on every line makes an empty last column: drop it.
    if !rows.is_empty()
        && rows
            .iter()
            .all(|(_, r)| r.len() > 1 && r.last().is_some_and(|c| c.is_empty()))
    {
        for (_, r) in &mut rows {
            r.pop();
        }
    }
    table_from_rows(path, Format::Csv, rows, None, delim == b';')
}

fn read_whitespace_text(path: &Path, text: &str) -> Result<Table, IoError> {
    let mut rows = Vec::new();
    let mut last_comment: Option<Vec<String>> = None;
    let mut header_comment: Option<Vec<String>> = None;
    for (i, raw) in text.lines().enumerate() {
        let (content, comment) = match raw.find('#') {
            Some(p) => (&raw[..p], Some(&raw[p + 1..])),
            None => (raw, None),
        };
        let cells: Vec<String> = content.split_whitespace().map(str::to_string).collect();
        if cells.is_empty() {
            if rows.is_empty() {
                if let Some(c) = comment {
                    let words: Vec<String> = c.split_whitespace().map(str::to_string).collect();
                    last_comment = (!words.is_empty()).then_some(words);
                }
            }
            continue;
        }
        if rows.is_empty() {
            header_comment = last_comment
                .take()
                .filter(|w| w.iter().all(|x| parse_cell(x, false).is_none()));
        }
        rows.push((i + 1, cells));
    }
    table_from_rows(path, Format::Text, rows, header_comment, false)
}

fn read_npy(path: &Path, bytes: &[u8]) -> Result<Table, IoError> {
    use npyz::{DType, TypeChar};
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format: Format::Npy,
        reason,
    };
    let npy = npyz::NpyFile::new(bytes).map_err(|e| malformed(format!("bad header ({e})")))?;
    let shape: Vec<u64> = npy.shape().to_vec();
    let order = npy.order();
    let ts = match npy.dtype() {
        DType::Plain(ts) => ts,
        DType::Record(fields) => return read_npy_records(path, npy, &fields),
        other => {
            return Err(malformed(format!(
                "dtype {} is not supported; save a plain numeric array",
                other.descr()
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
    let n: usize = shape.iter().product::<u64>() as usize;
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
                f.name,
                f.dtype.descr()
            )));
        };
        layout.push((ts, offset, size));
        offset += size;
    }
    let itemsize = offset;
    let data = npy.into_inner();
    if data.len() < n * itemsize {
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

fn read_wav(path: &Path, bytes: &[u8]) -> Result<Table, IoError> {
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format: Format::Wav,
        reason,
    };
    let mut rdr =
        hound::WavReader::new(Cursor::new(bytes)).map_err(|e| malformed(e.to_string()))?;
    let spec = rdr.spec();
    let nch = spec.channels as usize;
    if nch == 0 {
        return Err(malformed("it declares zero channels".into()));
    }
    let interleaved: Vec<f64> = match spec.sample_format {
        hound::SampleFormat::Float => {
            if spec.bits_per_sample != 32 {
                return Err(malformed(format!(
                    "{}-bit float samples are not supported (only 32-bit)",
                    spec.bits_per_sample
                )));
            }
            rdr.samples::<f32>()
                .map(|s| s.map(f64::from))
                .collect::<Result<_, _>>()
                .map_err(|e| malformed(e.to_string()))?
        }
        hound::SampleFormat::Int => {
            let bits = spec.bits_per_sample;
            if !(1..=32).contains(&bits) {
                return Err(malformed(format!("{bits}-bit PCM is not supported")));
            }
            let scale = 1.0 / 2f64.powi(i32::from(bits) - 1);
            rdr.samples::<i32>()
                .map(|s| s.map(|v| f64::from(v) * scale))
                .collect::<Result<_, _>>()
                .map_err(|e| malformed(e.to_string()))?
        }
    };
    let n = interleaved.len() / nch;
    let columns: Vec<Vec<f64>> = (0..nch)
        .map(|c| (0..n).map(|i| interleaved[i * nch + c]).collect())
        .collect();
    Ok(Table {
        path: path.to_path_buf(),
        format: Format::Wav,
        names: (0..nch).map(|i| i.to_string()).collect(),
        has_header: false,
        columns,
        sample_rate: Some(f64::from(spec.sample_rate)),
    })
}

// ---------------------------------------------------------------------------
// Writers
// ---------------------------------------------------------------------------

static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `path` atomically: `write` fills a temporary file in the same
/// directory, which is then synced and renamed over `path`. On any error the
/// temporary file is removed and `path` is left as it was.
pub fn write_atomic_with<F>(path: impl AsRef<Path>, write: F) -> Result<(), IoError>
where
    F: FnOnce(&mut BufWriter<fs::File>) -> std::io::Result<()>,
{
    let path = path.as_ref();
    let werr = |source: std::io::Error| IoError::Write {
        path: path.to_path_buf(),
        source,
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| werr(std::io::Error::other("the path has no file name")))?;
    if path.is_dir() {
        return Err(werr(std::io::Error::other("it is a directory")));
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(werr(std::io::Error::other(format!(
            "the directory {} does not exist",
            dir.display()
        ))));
    }
    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{n}",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let file = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(werr(e));
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (see [`write_atomic_with`]).
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_sel_parses_digits_as_index() {
        assert_eq!("3".parse::<ColumnSel>().unwrap(), ColumnSel::Index(3));
        assert_eq!(
            "acc".parse::<ColumnSel>().unwrap(),
            ColumnSel::Name("acc".into())
        );
        assert_eq!(
            "x1".parse::<ColumnSel>().unwrap(),
            ColumnSel::Name("x1".into())
        );
    }

    #[test]
    fn sniff_and_parse_cells() {
        assert_eq!(sniff_delimiter("# c\n1;2\n"), Some(b';'));
        assert_eq!(sniff_delimiter("1,2\n"), Some(b','));
        assert_eq!(sniff_delimiter("1 2\n"), None);
        assert_eq!(sniff_delimiter("1 2 # a, b\n"), None);
        assert_eq!(parse_cell("1,5", true), Some(1.5));
        assert_eq!(parse_cell("1,5", false), None);
        assert_eq!(parse_cell(" -2e3 ", false), Some(-2000.0));
        assert_eq!(parse_cell("", false), None);
    }

    #[test]
    fn uniform_step_detects_nonuniform() {
        assert_eq!(uniform_step(&[0.0, 0.5, 1.0, 1.5]), Some(0.5));
        assert_eq!(uniform_step(&[0.0, 0.5, 1.2]), None);
        assert_eq!(uniform_step(&[1.0, 0.0]), None);
        assert_eq!(uniform_step(&[0.0]), None);
    }
}
