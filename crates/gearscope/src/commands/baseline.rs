//! `gearscope baseline` (DESIGN.md section 3).
use clap::Args;

/// Arguments of `gearscope baseline`.
#[derive(Debug, Args)]
pub struct BaselineArgs {}

/// Runs `gearscope baseline`.
pub fn run(_args: BaselineArgs) -> anyhow::Result<()> {
    anyhow::bail!("gearscope baseline is not built yet")
}
