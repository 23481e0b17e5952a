//! `gearscope simulate` (DESIGN.md section 3).
use clap::Args;

/// Arguments of `gearscope simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {}

/// Runs `gearscope simulate`.
pub fn run(_args: SimulateArgs) -> anyhow::Result<()> {
    anyhow::bail!("gearscope simulate is not built yet")
}
