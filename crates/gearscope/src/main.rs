use std::process::ExitCode;

use clap::{Parser, Subcommand};
use gearscope::commands;

/// Damage detection in wind-turbine gearboxes with the multi-resolution DMD.
#[derive(Parser)]
#[command(name = "gearscope", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate the spur-gear pair (healthy or cracked, steady or turbulent wind).
    Simulate(commands::simulate::SimulateArgs),
    /// Run the mrDMD residual damage-detection pipeline on a vibration signal.
    Detect(commands::detect::DetectArgs),
    /// Calibrate the damage-index threshold on healthy recordings of a machine.
    Calibrate(commands::calibrate::CalibrateArgs),
    /// Run a classical baseline method (FFT, TSA or EMD) on a vibration signal.
    Baseline(commands::baseline::BaselineArgs),
    /// Time the mrDMD engines (and PyDMD) at three sizes and print a table.
    Bench(commands::bench::BenchArgs),
    /// Run the paper's study end to end and write an HTML report.
    Demo(commands::demo::DemoArgs),
    /// Compare the four methods' calibrated detectors on the simulator's scenario grid.
    Evaluate(commands::evaluate::EvaluateArgs),
    /// Show what gearscope reads from an input file (format, columns, rate) and optionally write one column as NPY.
    Inspect(commands::inspect::InspectArgs),
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate(args) => commands::simulate::run(args),
        Command::Detect(args) => commands::detect::run(args),
        Command::Calibrate(args) => commands::calibrate::run(args),
        Command::Baseline(args) => commands::baseline::run(args),
        Command::Bench(args) => commands::bench::run(args),
        Command::Demo(args) => commands::demo::run(args),
        Command::Evaluate(args) => commands::evaluate::run(args),
        Command::Inspect(args) => commands::inspect::run(args),
    }
}

/// The error and its causes as one sentence, `a: b: c`, each cause left out
/// when the message already ends with it (an I/O error both shown by its
/// wrapper and returned as its source would otherwise appear twice, as in
/// "could not read DIR: it is a directory, not a file: it is a directory,
/// not a file").
fn message(err: &anyhow::Error) -> String {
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", message(&err));
            ExitCode::FAILURE
        }
    }
}
