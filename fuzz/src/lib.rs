//! The AFL++ harness shared by every binary of this crate: it reads AFL's
//! inputs in persistent mode and runs one target of
//! `gearscope::io::fuzz_entry` on each. A panic, or an error message that is
//! not one sentence (`fuzz_entry::check`), aborts the process, which AFL++
//! records as a crash; an execution slower than AFL's `-t` limit is a hang.

/// Fuzzes the target `name` (one of `gearscope::io::fuzz_entry::TARGETS`).
pub fn fuzz_target(name: &str) {
    assert!(
        gearscope::io::fuzz_entry::TARGETS.contains(&name),
        "no fuzz target {name:?}"
    );
    // the readers that take a path write the bytes here
    let scratch = tempfile::tempdir().expect("a scratch directory");
    afl::fuzz!(|data: &[u8]| {
        if let Err(why) = gearscope::io::fuzz_entry::check(name, data, scratch.path()) {
            panic!("fuzz target {name}: {why}");
        }
    });
}
