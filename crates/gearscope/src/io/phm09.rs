//! The PHM 2009 challenge layout (the gearbox data of the PHM Society's
//! 2009 data challenge, paper section 5): whitespace-separated text without
//! a header, three columns per line — accelerometer 1 (input-shaft
//! retaining plate), accelerometer 2 (output-shaft retaining plate, the
//! one the paper analyses) and the tachometer — sampled at 66666.67 Hz for
//! 4 s. [`apply_phm09_layout`] names the columns `acc1`, `acc2`, `tach`;
//! the rate is set by the `phm09-*` presets (`--fs` overrides it), since
//! the files do not hold it.
//!
//! The recordings are not reachable from this machine: the tests read
//! format-faithful files written by a generator from the simulator's
//! signal (`crates/gearscope/tests/phm09.rs`), so the layout, not the
//! physics of the rig, is what they check.
//!
//! What it may touch: memory only.

use super::{shown_list, Format, IoError, Table};

/// The PHM 2009 sampling rate in Hz.
pub const PHM09_SAMPLE_RATE: f64 = 66666.67;

/// The column names of the PHM 2009 layout, in file order.
pub const PHM09_COLUMNS: [&str; 3] = ["acc1", "acc2", "tach"];

/// Names the columns of a PHM 2009 file (see the module docs): the table
/// must be whitespace text of three columns, without a header or with
/// exactly these names.
pub fn apply_phm09_layout(mut table: Table) -> Result<Table, IoError> {
    let wrong = |reason: String| IoError::Layout {
        path: table.path.clone(),
        layout: "PHM 2009 (phm09)",
        reason,
    };
    if table.format != Format::Text {
        return Err(wrong(format!(
            "it is a {} file, and the layout is whitespace-separated text",
            table.format
        )));
    }
    if table.columns.len() != 3 {
        return Err(wrong(format!(
            "it has {} columns, and the layout has 3 (accelerometer 1, accelerometer 2, tachometer)",
            table.columns.len()
        )));
    }
    if table.has_header
        && !table
            .names
            .iter()
            .zip(PHM09_COLUMNS)
            .all(|(n, l)| n.eq_ignore_ascii_case(l))
    {
        return Err(wrong(format!(
            "its header names the columns {}, not acc1, acc2, tach",
            shown_list(
                table
                    .names
                    .iter()
                    .map(|n| format!("\"{}\"", super::shown(n)))
            )
        )));
    }
    table.names = PHM09_COLUMNS.iter().map(|s| s.to_string()).collect();
    table.has_header = true;
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn parse(text: &str, name: &str) -> Result<Table, IoError> {
        apply_phm09_layout(crate::io::parse_table(
            Path::new(name),
            text.as_bytes().to_vec(),
        )?)
    }

    #[test]
    fn three_whitespace_columns_get_their_names() {
        let t = parse("0.1 -0.2 0\n0.3 0.4 5\n", "Spur 1 30hz High 1.txt").unwrap();
        assert_eq!(t.names, PHM09_COLUMNS);
        assert_eq!(t.columns[2], [0.0, 5.0]);
    }

    #[test]
    fn other_layouts_are_one_sentence() {
        let e = parse("0.1 -0.2\n0.3 0.4\n", "x.txt")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "x.txt is not in the PHM 2009 (phm09) layout: it has 2 columns, and the layout has 3 (accelerometer 1, accelerometer 2, tachometer)"
        );
        let e = parse("0.1,0.2,0\n", "x.csv").unwrap_err().to_string();
        assert!(e.contains("it is a CSV file"), "{e}");
        let e = parse("a b c\n1 2 3\n", "x.txt").unwrap_err().to_string();
        assert!(
            e.contains("its header names the columns \"a\", \"b\", \"c\""),
            "{e}"
        );
    }
}
