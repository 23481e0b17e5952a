//! An output directory written by one run at a time.
//!
//! Every file gearscope writes is written atomically (a temporary name in
//! the same directory, then a rename: [`crate::io::write_atomic`]), so a
//! killed run leaves either the previous complete file or none. Two runs
//! writing into the same `--out` at once would still interleave their
//! files; [`OutLock`] refuses the second one with one sentence. The lock is
//! the file `DIR/.gearscope.lock`, created exclusively, holding the owner's
//! process id; it is removed when the run ends. A lock left by a run that
//! was killed (its process no longer exists) is taken over.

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
    /// Takes the lock of the existing directory `dir`.
    pub fn acquire(dir: &Path) -> anyhow::Result<OutLock> {
        let path = dir.join(LOCK_FILE);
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
                            "another gearscope run (process {pid}) is writing into {}; wait for it to finish or choose another --out",
                            dir.display()
                        ),
                        // a lock whose owner is gone (or unreadable: a run
                        // killed between creating and writing it)
                        _ => {
                            let _ = fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => bail!("cannot lock the output directory {} ({e})", dir.display()),
            }
        }
        bail!(
            "cannot lock the output directory {}: its lock file keeps reappearing",
            dir.display()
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
}
