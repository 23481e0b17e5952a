//! Figures 14–17 of the report (paper §4.1, figures 14–17, Algorithm 2):
//! the mrDMD residual `r_0` and its Hilbert amplitude `|H(r_0)|` for every
//! load, healthy and cracked, and the squared amplitude of the cracked runs.
//!
//! What it may touch: the figure files `fig14_…`–`fig17_…` in the output
//! directory; it reads the fitted detections and fits nothing.

use std::path::Path;

use super::criterion::crack_lines;
use super::{fsec, DemoConfig, Scenario};
use crate::pipeline;
use crate::plot::{Figure, Panel, Rgb, XUnit};
use crate::report::FigureSection;

/// Figures 14–17 from the detections `dets` of the scenarios (same order).
pub(super) fn figures(
    out: &Path,
    cfg: &DemoConfig,
    scen: &[Scenario],
    dets: &[pipeline::Detection],
) -> anyhow::Result<Vec<FigureSection>> {
    let mut figs: Vec<FigureSection> = Vec::new();
    // Figs 14-17: mrDMD residuals and envelopes.
    let res_angle = |k: usize, len: usize| scen[k].angle[..len].to_vec();
    for (stem, id, k) in [
        ("fig14_residual_steady", "fig14", 0usize),
        ("fig15_residual_wind5", "fig15", 2),
        ("fig16_residual_wind13", "fig16", 4),
    ] {
        let mut fig = Figure::new()
            .title(format!(
                "mrDMD residual r_0 and its envelope, {} (delay {}, L = {})",
                scen[k].load, cfg.delay, cfg.max_level
            ))
            .size(1200, 220);
        for j in [k, k + 1] {
            let d = &dets[j];
            let x = res_angle(j, d.residual.len());
            let (lo, hi) = (x[0], x[x.len() - 1]);
            fig = fig.panel(crack_lines(
                Panel::new(format!("{}: r_0", scen[j].name))
                    .x_unit(XUnit::Degrees)
                    .y_label("r_0")
                    .line_color(x.clone(), d.residual.clone(), "", Rgb::BLUE),
                lo,
                hi,
            ));
            fig = fig.panel(crack_lines(
                Panel::new(format!("{}: |H(r_0)|", scen[j].name))
                    .x_unit(XUnit::Degrees)
                    .y_label("|H(r_0)|")
                    .line_color(x, d.amplitude.clone(), "", Rgb::ORANGE),
                lo,
                hi,
            ));
        }
        fig.save(out, stem)?;
        figs.push(fsec(id, &format!("Figure {}: mrDMD residual, {}", &id[3..], scen[k].load), format!("The residual r_0 (the first delay snapshot minus the mrDMD reconstruction of its slow modes) and its Hilbert amplitude for the healthy and the cracked gear under {}, crack angles inside r_0 marked. The damage shows as a localised burst of the envelope at the crack angle when it stands out; the summary table gives the measured ratio.", scen[k].load), stem));
    }
    {
        let mut fig = Figure::new()
            .title("Squared instantaneous amplitude |H(r_0)|² of the cracked signals")
            .size(1200, 220);
        for k in [1usize, 3, 5] {
            let d = &dets[k];
            let x = res_angle(k, d.residual.len());
            let (lo, hi) = (x[0], x[x.len() - 1]);
            fig = fig.panel(crack_lines(
                Panel::new(scen[k].name)
                    .x_unit(XUnit::Degrees)
                    .y_label("|H(r_0)|²")
                    .line_color(x, d.squared_amplitude.clone(), "", Rgb::RED),
                lo,
                hi,
            ));
        }
        fig.save(out, "fig17_squared_amplitude")?;
        figs.push(fsec("fig17", "Figure 17: squared envelope", "The squared Hilbert amplitude of r_0 for the three cracked scenarios. Squaring emphasises the largest bursts against the background, which makes a crack hit easier to pick out.".into(), "fig17_squared_amplitude"));
    }
    Ok(figs)
}
