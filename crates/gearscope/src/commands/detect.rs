//! `gearscope detect` (DESIGN.md section 3).
use clap::Args;

/// Arguments of `gearscope detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {}

/// Runs `gearscope detect`.
pub fn run(_args: DetectArgs) -> anyhow::Result<()> {
    anyhow::bail!("gearscope detect is not built yet")
}
