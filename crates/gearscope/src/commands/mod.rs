//! The subcommands of the `gearscope` command-line tool, one module each.
//! Each module owns its clap `Args` struct and a `run` function.

pub mod baseline;
pub mod batch;
pub mod bench;
pub mod calibrate;
pub mod demo;
pub mod detect;
pub mod evaluate;
pub mod inspect;
pub mod simulate;

/// The error and its causes as one sentence, `a: b: c`, each cause left out
/// when the message already ends with it (an I/O error both shown by its
/// wrapper and returned as its source would otherwise appear twice, as in
/// "could not read DIR: it is a directory, not a file: it is a directory,
/// not a file").
pub fn message(err: &anyhow::Error) -> String {
    let mut msg = err.to_string();
    for cause in err.chain().skip(1) {
        let cause = cause.to_string();
        if !msg.ends_with(&cause) {
            msg.push_str(": ");
            msg.push_str(&cause);
        }
    }
    msg
}
