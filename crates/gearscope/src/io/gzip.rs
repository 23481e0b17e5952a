//! Gzip-compressed inputs: any input that starts with the gzip magic bytes
//! is decompressed (all members, as `gzip -d`) before its format is
//! recognised, with a cap on the decompressed size.
//!
//! What it may touch: memory only (the caller has read the file's bytes).

use std::path::Path;

use super::IoError;

/// Largest decompressed size of a gzip input (a corrupt or hostile file
/// must not exhaust memory).
pub const MAX_DECOMPRESSED_BYTES: u64 = 8 << 30;

/// Decompresses a gzip file (all members, as `gzip -d` does).
pub(super) fn gunzip(path: &Path, bytes: &[u8]) -> Result<Vec<u8>, IoError> {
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
