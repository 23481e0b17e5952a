//! The subcommands of the `gearscope` command-line tool, one module each.
//! Each module owns its clap `Args` struct and a `run` function.

pub mod baseline;
pub mod bench;
pub mod calibrate;
pub mod demo;
pub mod detect;
pub mod evaluate;
pub mod inspect;
pub mod simulate;
