//! An output (a directory or one file) written by one run at a time.
//!
//! Every file gearscope writes is written atomically (a temporary name in
//! the same directory, then a rename: [`crate::io::atomic`]), so a killed
//! run leaves either the previous complete file or none. Two runs writing
//! into the same `--out` at once would still interleave their files;
//! [`OutLock`] refuses the second one with one sentence.
//!
//! - An output directory (`detect`, `evaluate`, `baseline`, `demo`) is
//!   locked by the file `DIR/.gearscope.lock` ([`OutLock::acquire`]).
//! - A single output file (`calibrate --out FILE`, `simulate --out FILE`) is
//!   locked by `.FILE.gearscope.lock` beside it
//!   ([`OutLock::acquire_file`]), so runs writing other files of the same
//!   directory do not block each other.
//!
//! The lock file is created exclusively and holds the owner's process id;
//! it is removed when the run ends. A lock left by a run that was killed
//! (its process no longer exists) is taken over, and the temporary files
//! that run left ([`crate::io::atomic::remove_leftovers`]) are removed.

use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::bail;

/// Name of the lock file inside an output directory.
pub const LOCK_FILE: &str = ".gearscope.lock";

/// Holds an output directory for this process until dropped.
#[derive(Debug)]
pub struct OutLock {
    path: PathBuf,
}

fn process_alive(pid: u32) -> bool {
    // Linux and most Unixes: /proc/PID exists while the process does; where
    // /proc is missing, assume it is alive (refusing is the safe side)
    let proc_root = Path::new("/proc");
    if !proc_root.join("self").exists() {
        return true;
    }
    proc_root.join(pid.to_string()).exists()
}

impl OutLock {
    /// Takes the lock of the existing directory `dir`, then removes the
    /// temporary files a killed run left in it.
    pub fn acquire(dir: &Path) -> anyhow::Result<OutLock> {
        let what = format!("into {}", dir.display());
        let lock = OutLock::take(dir.join(LOCK_FILE), &what)?;
        crate::io::atomic::remove_leftovers(dir);
        Ok(lock)
    }

    /// Takes the lock of the single output file `file` (which need not
    /// exist; its directory must), then removes the temporary files of it
    /// that a killed run left.
    pub fn acquire_file(file: &Path) -> anyhow::Result<OutLock> {
        let Some(name) = file.file_name() else {
            bail!("the output path {} has no file name", file.display());
        };
        let name = name.to_string_lossy();
        let dir = match file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !dir.is_dir() {
            bail!(
                "could not write {}: the directory {} does not exist",
                file.display(),
                dir.display()
            );
        }
        let lock = OutLock::take(
            dir.join(format!(".{name}{LOCK_FILE}")),
            &format!("{}", file.display()),
        )?;
        if let Ok(entries) = fs::read_dir(dir) {
            let prefix = format!(".{name}.");
            for e in entries.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if n.starts_with(&prefix) && crate::io::atomic::is_temporary(&n) {
                    let _ = fs::remove_file(e.path());
                }
            }
        }
        Ok(lock)
    }

    /// Creates the lock file `path`; `what` completes "is writing …".
    fn take(path: PathBuf, what: &str) -> anyhow::Result<OutLock> {
        for _ in 0..2 {
            match fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    let _ = writeln!(f, "{}", std::process::id());
                    return Ok(OutLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let owner = fs::read_to_string(&path)
                        .ok()
                        .and_then(|t| t.trim().parse::<u32>().ok());
                    match owner {
                        Some(pid) if process_alive(pid) && pid != std::process::id() => bail!(
                            "another gearscope run (process {pid}) is writing {what}; wait for it to finish or choose another --out"
                        ),
                        // a lock whose owner is gone (or unreadable: a run
                        // killed between creating and writing it)
                        _ => {
                            let _ = fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => bail!("cannot create the lock file {} ({e})", path.display()),
            }
        }
        bail!(
            "cannot create the lock file {}: it keeps reappearing",
            path.display()
        )
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        let _ = fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_and_a_stale_one_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let lock = OutLock::acquire(dir.path()).unwrap();
        assert!(dir.path().join(LOCK_FILE).exists());
        // the same process holding it: a stale-looking lock of ourselves is
        // not a conflict, but a live other process is (pid 1 always exists)
        fs::write(dir.path().join(LOCK_FILE), "1\n").unwrap();
        let err = OutLock::acquire(dir.path()).unwrap_err().to_string();
        assert!(err.contains("another gearscope run (process 1)"), "{err}");
        // a dead owner's lock is taken over
        fs::write(dir.path().join(LOCK_FILE), "4000000000\n").unwrap();
        let again = OutLock::acquire(dir.path()).unwrap();
        drop(lock);
        drop(again);
        assert!(!dir.path().join(LOCK_FILE).exists());
    }

    #[test]
    fn taking_a_lock_removes_leftover_temporary_files_only() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("window-000");
        fs::create_dir(&sub).unwrap();
        let left = dir.path().join(".summary.json.AbC123.gearscope-tmp");
        let left_sub = sub.join(".residual.npy.xYz789.gearscope-tmp");
        let keep = dir.path().join(".hidden-but-mine");
        for p in [&left, &left_sub, &keep] {
            fs::write(p, b"x").unwrap();
        }
        let lock = OutLock::acquire(dir.path()).unwrap();
        assert!(!left.exists() && !left_sub.exists());
        assert!(keep.exists());
        drop(lock);
    }

    #[test]
    fn a_file_lock_is_per_file() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.json");
        let b = dir.path().join("b.json");
        let left_a = dir.path().join(".a.json.q1w2e3.gearscope-tmp");
        let left_b = dir.path().join(".b.json.q1w2e3.gearscope-tmp");
        fs::write(&left_a, b"x").unwrap();
        fs::write(&left_b, b"x").unwrap();
        let la = OutLock::acquire_file(&a).unwrap();
        assert!(dir.path().join(".a.json.gearscope.lock").exists());
        assert!(!left_a.exists() && left_b.exists());
        // another file of the same directory is not blocked
        let lb = OutLock::acquire_file(&b).unwrap();
        // a live other owner of a.json's lock is a conflict (pid 1 always exists)
        fs::write(dir.path().join(".a.json.gearscope.lock"), "1\n").unwrap();
        let err = OutLock::acquire_file(&a).unwrap_err().to_string();
        assert!(
            err.starts_with("another gearscope run (process 1) is writing ")
                && err.contains("a.json; wait for it"),
            "{err}"
        );
        drop((la, lb));
    }
}
