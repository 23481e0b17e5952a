//! Shared by the CLI tests.

use std::process::Command;

/// Runs the `gearscope` binary: (success, stdout, stderr).
pub fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gearscope"))
        .args(args)
        .output()
        .expect("run gearscope");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
