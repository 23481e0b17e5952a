//! `gearscope inspect INPUT [--column C] [--variable V] [--out FILE.npy]`:
//! what gearscope reads from an input file, through the same reader as
//! `detect`, `baseline` and `calibrate`.
//!
//! Prints one JSON object to standard output: the format, the columns (in
//! order, with their names), the number of samples and the sample rate the
//! file holds (`null` when it holds none). With `--out`, the selected column
//! (the default rule of `detect` when neither `--column` nor `--variable` is
//! given) is written as a 1-D float64 NPY file, exactly as read, and the
//! object also describes it (`selected`). The format tests
//! (`tests/oracle/test_formats.py`) compare this file with what an
//! independent writer wrote.

use std::path::PathBuf;

use clap::Args;

use crate::io::{self, ColumnSel};

/// Arguments of `gearscope inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// Input file, in any format `detect` reads.
    pub input: PathBuf,
    /// Column to write: header name or 0-based index.
    #[arg(long)]
    pub column: Option<String>,
    /// Variable of a MAT file (NAME/COLUMN with --column).
    #[arg(long)]
    pub variable: Option<String>,
    /// Write the selected column as a 1-D float64 NPY file.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs `gearscope inspect`.
pub fn run(args: InspectArgs) -> anyhow::Result<()> {
    let table = io::read_table(&args.input)?;
    let mut obj = serde_json::json!({
        "path": args.input.display().to_string(),
        "format": table.format,
        "columns": table.names,
        "has_header": table.has_header,
        "samples": table.len(),
        "sample_rate": table.sample_rate,
    });
    let sel = ColumnSel::from_options(args.variable.as_deref(), args.column.as_deref());
    if let Some(out) = &args.out {
        let signal = table.into_signal(sel.as_ref())?;
        io::write_npy_1d(out, &signal.values)?;
        obj["selected"] = serde_json::to_value(signal.info())?;
    } else if sel.is_some() {
        anyhow::bail!(
            "--column and --variable choose the column to write: give --out FILE.npy too"
        );
    }
    println!("{}", serde_json::to_string_pretty(&obj)?);
    Ok(())
}
