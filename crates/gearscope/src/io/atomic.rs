//! Atomic file writes: the one place where gearscope creates an output file.
//!
//! [`write_atomic_with`] fills a temporary file in the destination's own
//! directory, flushes and `fsync`s it, and renames it over the destination
//! (`rename(2)` within one directory is atomic), so a reader, a crash or a
//! `SIGKILL` sees either the previous complete file or the complete new one,
//! never half a file. On an error the temporary file is removed and the
//! destination is left as it was.
//!
//! The temporary file comes from the `tempfile` crate
//! (`Builder::tempfile_in`, then `TempPath::persist`) rather than from code
//! of our own, because it already gets the parts that are easy to get wrong:
//! the file is created with `O_EXCL` under a random name (retrying on a
//! collision, so two processes or threads never share one), it is deleted
//! when dropped on every early return, error or panic unwinding, and
//! `persist` is the rename with the platform's replace-existing semantics.
//!
//! **Temporary names** are `.<name>.<random>.gearscope-tmp`: hidden (a
//! leading `.`), beside the file they become, and recognisable by
//! [`is_temporary`]. Only a process killed between creating and renaming one
//! leaves it behind; the next run that locks the directory
//! ([`crate::out_lock::OutLock`]) removes such leftovers
//! ([`remove_leftovers`]).
//!
//! The file's permissions are the usual ones for a new file (`0o666` less the
//! umask), not `tempfile`'s private `0o600`.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::IoError;

/// The suffix of every temporary file gearscope writes.
pub const TMP_SUFFIX: &str = ".gearscope-tmp";

/// `true` for a file name that [`write_atomic_with`] uses for its temporary files.
pub fn is_temporary(file_name: &str) -> bool {
    file_name.starts_with('.') && file_name.ends_with(TMP_SUFFIX)
}

/// Writes `path` atomically: `write` fills a temporary file in the same
/// directory, which is then flushed, synced and renamed over `path`. On any
/// error the temporary file is removed and `path` is left as it was.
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
    let prefix = format!(".{}.", file_name.to_string_lossy());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(TMP_SUFFIX).rand_bytes(6);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        // open(2) applies the umask to this mode, as for any new file
        builder.permissions(fs::Permissions::from_mode(0o666));
    }
    // the file and the path that deletes it when dropped (on every error below)
    let (file, tmp) = builder.tempfile_in(&dir).map_err(werr)?.into_parts();
    let mut w = BufWriter::new(file);
    write(&mut w).map_err(werr)?;
    let file = w.into_inner().map_err(|e| werr(e.into_error()))?;
    file.sync_all().map_err(werr)?;
    drop(file);
    tmp.persist(path).map_err(|e| werr(e.error))?;
    Ok(())
}

/// Writes `bytes` to `path` atomically (see [`write_atomic_with`]).
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Removes the temporary files that a killed run left in `dir` and in its
/// direct subdirectories (`window-NNN/`); returns how many it removed.
///
/// Call it only while holding the directory's lock: another live run's
/// temporary files look the same.
pub fn remove_leftovers(dir: &Path) -> usize {
    fn sweep(dir: &Path, depth: usize) -> usize {
        let Ok(entries) = fs::read_dir(dir) else {
            return 0;
        };
        let mut removed = 0;
        for entry in entries.flatten() {
            let Ok(kind) = entry.file_type() else {
                continue;
            };
            let name = entry.file_name();
            if kind.is_file() && is_temporary(&name.to_string_lossy()) {
                removed += usize::from(fs::remove_file(entry.path()).is_ok());
            } else if kind.is_dir() && depth > 0 {
                removed += sweep(&entry.path(), depth - 1);
            }
        }
        removed
    }
    sweep(dir, 1)
}
