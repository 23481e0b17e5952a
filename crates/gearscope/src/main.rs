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
    /// Run detect on many recordings (files, directories, globs) in parallel into one results table.
    Batch(commands::batch::BatchArgs),
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let done = |r: anyhow::Result<()>| r.map(|()| ExitCode::SUCCESS);
    match cli.command {
        Command::Simulate(args) => done(commands::simulate::run(args)),
        Command::Detect(args) => done(commands::detect::run(args)),
        Command::Calibrate(args) => done(commands::calibrate::run(args)),
        Command::Baseline(args) => done(commands::baseline::run(args)),
        Command::Bench(args) => done(commands::bench::run(args)),
        Command::Demo(args) => done(commands::demo::run(args)),
        Command::Evaluate(args) => done(commands::evaluate::run(args)),
        Command::Inspect(args) => done(commands::inspect::run(args)),
        // 0 when every recording is fine, BATCH_ROWS_FAILED when some failed
        Command::Batch(args) => commands::batch::run(args),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {}", commands::message(&err));
            ExitCode::FAILURE
        }
    }
}
