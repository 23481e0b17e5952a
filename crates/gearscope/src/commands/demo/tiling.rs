//! Figure 1 of the report (paper figure 1, §3.2): the mrDMD's
//! time-frequency tiling of the steady-cracked run, one rectangle per fitted
//! bin (its snapshots, its level, its DMD rank and slow-mode count).
//!
//! What it may touch: the figure files `fig01_tiling.{png,svg}` in the
//! output directory; it reads the fitted decompositions and fits nothing.

use std::path::Path;

use super::{fsec, DemoConfig, Scenario};
use crate::pipeline;
use crate::plot::{self, Rect, Rgb};
use crate::report::FigureSection;

/// Figure 1 from the full tree of steady-cracked (`full_tree`, quick
/// configuration) or, at paper scale, from the bins fitted for `r_0` (`dets[1]`).
pub(super) fn figures(
    out: &Path,
    cfg: &DemoConfig,
    scen: &[Scenario],
    dets: &[pipeline::Detection],
    full_tree: &Option<mrdmd::Decomposition>,
) -> anyhow::Result<Vec<FigureSection>> {
    let mut figs: Vec<FigureSection> = Vec::new();
    // Fig 1: tiling of the steady-cracked run.
    {
        let tree = full_tree.as_ref().unwrap_or(&dets[1].decomposition);
        let ang = &scen[1].angle;
        let mut rects = Vec::new();
        for (l, level) in tree.levels.iter().enumerate() {
            for b in level {
                let x0 = ang[b.start];
                let x1 = ang[(b.start + b.len).min(ang.len() - 1)];
                let fill = if b.slow.is_empty() {
                    Rgb(255, 255, 255)
                } else {
                    // skip the palette's grey (index 7)
                    Rgb::palette(if l >= 7 { l + 1 } else { l })
                };
                let label = if level.len() <= 16 {
                    Some(format!("r{} s{}", b.rank, b.slow.len()))
                } else {
                    None
                };
                rects.push(Rect {
                    x0,
                    x1,
                    y0: l as f64,
                    y1: l as f64 + 1.0,
                    label,
                    fill,
                });
            }
        }
        let nbins: usize = tree.levels.iter().map(|l| l.len()).sum();
        let which = if full_tree.is_some() {
            "every bin of every level was fitted for this figure"
        } else {
            "only the bins that r_0 depends on are fitted at paper scale (pruned fit), so each row shows one bin"
        };
        plot::tiling_figure(
            format!(
                "mrDMD tiling of steady-cracked: {} levels, {} bins (r = DMD rank, s = slow modes)",
                tree.levels.len(),
                nbins
            ),
            "snapshot start angle of the damaged gear [°]",
            "level ℓ (higher = shorter bins, faster slow modes)",
            rects,
        )
        .save(out, "fig01_tiling")?;
        figs.push(fsec(
            "fig1",
            "Figure 1: mrDMD time-frequency tiling",
            format!(
                "Each rectangle is one bin of the mrDMD fitted in this run on the steady-cracked signal (delay {}, L = {}; {which}): its horizontal extent is the bin's snapshots (by the angle of their first sample), its row the level, its label the DMD rank and the number of slow modes kept; white bins kept no slow mode. \
                 Level ℓ halves the bins of level ℓ − 1, so deeper rows resolve faster dynamics over shorter windows, as in the paper's figure 1.",
                cfg.delay, cfg.max_level
            ),
            "fig01_tiling",
        ));
    }
    Ok(figs)
}
