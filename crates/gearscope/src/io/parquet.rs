//! The Apache Parquet reader, through the `parquet` crate's column readers
//! (no Arrow layer: the reader needs only flat numeric columns).
//!
//! Every top-level column of physical type `DOUBLE`, `FLOAT`, `INT32` or
//! `INT64` is a column of the table, by its name, over all row groups;
//! date, time and timestamp columns, strings, booleans and nested columns
//! are not signals and are left out. A null is read as NaN, so selecting a
//! column with nulls is refused with the index of the first one. Pages may
//! be uncompressed or Snappy-compressed (pyarrow's and pandas' default);
//! another codec is refused with a sentence that names it. Parquet has no
//! sample-rate convention: give `--fs`, or a uniform `t` column.
//!
//! What it may touch: memory only (the caller has read the file's bytes).

use std::path::Path;

use parquet::basic::LogicalType;
use parquet::column::reader::{ColumnReader, ColumnReaderImpl};
use parquet::data_type::DataType;
use parquet::file::reader::{FileReader, SerializedFileReader};

use super::{shown, shown_max, Format, IoError, Table};

/// Records read per call.
const BATCH: usize = 1 << 16;

/// Reads a Parquet file (see the module docs).
///
/// The `parquet` crate asserts on some damaged files instead of returning
/// an error (a column chunk with a negative offset, a dictionary-encoded
/// page without its dictionary: found by `tests/fuzz.rs`). Column chunks
/// are checked against the file's size before they are read, and a panic
/// left inside the crate is caught ([`super::quietly`]) and reported as
/// a damaged file, so a damaged file is one sentence, never a crash.
pub(super) fn read_parquet(path: &Path, bytes: Vec<u8>) -> Result<Table, IoError> {
    match super::quietly(|| read_checked(path, bytes)) {
        Ok(result) => result,
        Err(why) => Err(IoError::Malformed {
            path: path.to_path_buf(),
            format: Format::Parquet,
            reason: format!(
                "the parquet reader stopped on damaged data ({})",
                shown_max(&why, 160)
            ),
        }),
    }
}

fn read_checked(path: &Path, bytes: Vec<u8>) -> Result<Table, IoError> {
    let size = bytes.len() as i64;
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format: Format::Parquet,
        reason,
    };
    let lib = |e: parquet::errors::ParquetError| {
        let e = e.to_string();
        shown_max(e.lines().next().unwrap_or(""), 160)
    };
    let reader = SerializedFileReader::new(bytes::Bytes::from(bytes))
        .map_err(|e| malformed(format!("its footer cannot be read ({})", lib(e))))?;
    let schema = reader.metadata().file_metadata().schema_descr_ptr();
    // the columns that are signals: (index in the schema, name)
    let mut chosen = Vec::new();
    for (i, c) in schema.columns().iter().enumerate() {
        use parquet::basic::Type as P;
        let numeric = matches!(
            c.physical_type(),
            P::DOUBLE | P::FLOAT | P::INT32 | P::INT64
        );
        let temporal = matches!(
            c.logical_type_ref(),
            Some(LogicalType::Date | LogicalType::Time { .. } | LogicalType::Timestamp { .. })
                | Some(LogicalType::Decimal { .. })
        );
        if numeric && !temporal && c.max_rep_level() == 0 && c.path().parts().len() == 1 {
            chosen.push((i, c.name().to_string()));
        }
    }
    if chosen.is_empty() {
        return Err(malformed(format!(
            "it has no numeric column (columns: {})",
            super::shown_list(schema.columns().iter().map(|c| shown(c.name())))
        )));
    }
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); chosen.len()];
    for g in 0..reader.num_row_groups() {
        let rg = reader
            .get_row_group(g)
            .map_err(|e| malformed(format!("row group {g} cannot be read ({})", lib(e))))?;
        for (k, (i, name)) in chosen.iter().enumerate() {
            let read_err = |e: parquet::errors::ParquetError| {
                malformed(format!(
                    "column \"{}\" cannot be read in row group {g} ({})",
                    shown(name),
                    lib(e)
                ))
            };
            let chunk = rg.metadata().column(*i);
            let start = chunk
                .dictionary_page_offset()
                .unwrap_or_else(|| chunk.data_page_offset());
            let len = chunk.compressed_size();
            if start < 0 || len < 0 || start.checked_add(len).is_none_or(|end| end > size) {
                return Err(malformed(format!(
                    "column \"{}\" of row group {g} claims bytes {start} to {} of a {size}-byte file",
                    shown(name),
                    start.saturating_add(len)
                )));
            }
            let pages = rg.get_column_page_reader(*i).map_err(read_err)?;
            let width = match schema.column(*i).physical_type() {
                parquet::basic::Type::INT32 | parquet::basic::Type::FLOAT => 4,
                _ => 8,
            };
            let col = parquet::column::reader::get_column_reader(
                schema.column(*i),
                Box::new(CheckedPages {
                    inner: pages,
                    width,
                }),
            );
            let out = &mut columns[k];
            let max_def = schema.column(*i).max_def_level();
            match col {
                ColumnReader::DoubleColumnReader(r) => {
                    drain(r, out, max_def, |v| v).map_err(read_err)?
                }
                ColumnReader::FloatColumnReader(r) => {
                    drain(r, out, max_def, f64::from).map_err(read_err)?
                }
                ColumnReader::Int32ColumnReader(r) => {
                    drain(r, out, max_def, f64::from).map_err(read_err)?
                }
                ColumnReader::Int64ColumnReader(r) => {
                    drain(r, out, max_def, |v| v as f64).map_err(read_err)?
                }
                _ => {
                    return Err(malformed(format!(
                        "column \"{}\" is not numeric",
                        shown(name)
                    )))
                }
            }
        }
    }
    let n = columns[0].len();
    if let Some((k, c)) = columns.iter().enumerate().find(|(_, c)| c.len() != n) {
        return Err(malformed(format!(
            "column \"{}\" has {} values where \"{}\" has {n}",
            shown(&chosen[k].1),
            c.len(),
            shown(&chosen[0].1)
        )));
    }
    Ok(Table {
        path: path.to_path_buf(),
        format: Format::Parquet,
        names: chosen.into_iter().map(|(_, n)| n).collect(),
        has_header: true,
        columns,
        sample_rate: None,
    })
}

/// A column chunk's pages, each dictionary page checked before the column
/// reader decodes it: the `parquet` crate sizes the dictionary by the
/// page header's value count (`DictDecoder::set_dict`) before decoding it,
/// so a damaged count was an allocation of gigabytes for a file of a few
/// hundred bytes (AFL++, `parquet`: 3.8 GB, an abort under a 2 GiB
/// limit). A PLAIN dictionary of the fixed-width types read here
/// (`width` bytes a value) cannot hold more values than its bytes.
struct CheckedPages {
    inner: Box<dyn parquet::column::page::PageReader>,
    width: usize,
}

impl CheckedPages {
    fn check(
        &self,
        page: Option<parquet::column::page::Page>,
    ) -> parquet::errors::Result<Option<parquet::column::page::Page>> {
        use parquet::basic::Encoding;
        use parquet::column::page::Page;
        if let Some(Page::DictionaryPage {
            buf,
            num_values,
            encoding: Encoding::PLAIN | Encoding::PLAIN_DICTIONARY,
            ..
        }) = &page
        {
            let n = *num_values as usize;
            if n.checked_mul(self.width).is_none_or(|b| b > buf.len()) {
                return Err(parquet::errors::ParquetError::General(format!(
                    "its dictionary page declares {n} values of {} bytes in {} bytes",
                    self.width,
                    buf.len()
                )));
            }
        }
        Ok(page)
    }
}

impl Iterator for CheckedPages {
    type Item = parquet::errors::Result<parquet::column::page::Page>;

    fn next(&mut self) -> Option<Self::Item> {
        use parquet::column::page::PageReader as _;
        self.get_next_page().transpose()
    }
}

impl parquet::column::page::PageReader for CheckedPages {
    fn get_next_page(&mut self) -> parquet::errors::Result<Option<parquet::column::page::Page>> {
        let page = self.inner.get_next_page()?;
        self.check(page)
    }

    fn peek_next_page(
        &mut self,
    ) -> parquet::errors::Result<Option<parquet::column::page::PageMetadata>> {
        self.inner.peek_next_page()
    }

    fn skip_next_page(&mut self) -> parquet::errors::Result<()> {
        self.inner.skip_next_page()
    }

    fn supports_deferred_dictionary(&self) -> bool {
        self.inner.supports_deferred_dictionary()
    }

    fn take_deferred_dictionary(
        &mut self,
    ) -> parquet::errors::Result<Option<parquet::column::page::Page>> {
        let page = self.inner.take_deferred_dictionary()?;
        self.check(page)
    }

    fn at_record_boundary(&mut self) -> parquet::errors::Result<bool> {
        self.inner.at_record_boundary()
    }
}

/// Reads every record of one column chunk into `out`, a null as NaN.
fn drain<T: DataType>(
    mut r: ColumnReaderImpl<T>,
    out: &mut Vec<f64>,
    max_def: i16,
    conv: impl Fn(T::T) -> f64,
) -> parquet::errors::Result<()>
where
    T::T: Copy,
{
    let mut defs: Vec<i16> = Vec::new();
    let mut vals: Vec<T::T> = Vec::new();
    loop {
        defs.clear();
        vals.clear();
        let (records, _, _) = r.read_records(BATCH, Some(&mut defs), None, &mut vals)?;
        if records == 0 {
            return Ok(());
        }
        if max_def == 0 {
            out.extend(vals.iter().map(|&v| conv(v)));
        } else {
            let mut it = vals.iter();
            for &d in &defs {
                out.push(if d == max_def {
                    it.next().map_or(f64::NAN, |&v| conv(v))
                } else {
                    f64::NAN
                });
            }
        }
    }
}
