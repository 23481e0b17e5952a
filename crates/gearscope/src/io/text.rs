//! The text formats: CSV (comma or semicolon separated, decimal comma with
//! `;`, `#` comments, quoted fields) and whitespace-separated text columns,
//! with the header rule of the [module docs](super) (a first row of
//! non-numbers is a header; `numpy.savetxt(header=…)` comment headers).
//!
//! What it may touch: memory only (the caller has read the file's bytes).

use std::path::Path;

use super::{shown, Format, IoError, Table};

/// The bytes as UTF-8 text (a leading byte-order mark dropped); binary data is an error.
pub(super) fn decode_text<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str, IoError> {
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
pub(super) fn sniff_delimiter(text: &str) -> Option<u8> {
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
pub(super) fn parse_cell(cell: &str, decimal_comma: bool) -> Option<f64> {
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
pub(super) fn table_from_rows(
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
            cell: shown(&first[index]),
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
                    format!("\"{}\" (index {j})", shown(&names[j]))
                } else {
                    format!("{j}")
                },
                cell: shown(cell.trim()),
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

pub(super) fn read_csv_text(path: &Path, text: &str, delim: u8) -> Result<Table, IoError> {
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

pub(super) fn read_whitespace_text(path: &Path, text: &str) -> Result<Table, IoError> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
