//! The WAV reader: one column per channel, PCM 8/16/24/32-bit scaled to full
//! scale `[-1, 1)`, IEEE float as stored, the sample rate reported (so
//! `Δt = 1/fs`).
//!
//! What it may touch: memory only (the caller has read the file's bytes).

use std::io::Cursor;
use std::path::Path;

use super::{Format, IoError, Table};

/// Reads a RIFF WAVE file: one column per channel, PCM scaled to `[-1, 1)`,
/// IEEE float as stored, the sample rate kept.
pub(super) fn read_wav(path: &Path, bytes: &[u8]) -> Result<Table, IoError> {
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
