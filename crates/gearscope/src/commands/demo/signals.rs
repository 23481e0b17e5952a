//! Figures 4–8 of the report (paper §4, figures 4–8): the simulated
//! signals under steady load and turbulent wind, the wind and the force
//! `F_var` it produces, and the cracked-minus-healthy difference.
//!
//! What it may touch: the figure files `fig04_…`–`fig08_…` in the output
//! directory; it reads the simulated scenarios only.

use std::path::Path;

use super::criterion::crack_lines;
use super::{fsec, Scenario};
use crate::plot::{Figure, Panel, Rgb, XUnit};
use crate::report::FigureSection;

/// Figures 4–8 from the six simulated scenarios (in [`SCENARIOS`](super::SCENARIOS) order).
pub(super) fn figures(out: &Path, scen: &[Scenario]) -> anyhow::Result<Vec<FigureSection>> {
    let mut figs: Vec<FigureSection> = Vec::new();
    // Figs 4-8: signals.
    let sig_panel = |s: &Scenario, title: String| {
        let (lo, hi) = (s.angle[0], s.angle[s.angle.len() - 1]);
        crack_lines(
            Panel::new(title)
                .x_unit(XUnit::Degrees)
                .y_label("ẍ")
                .line_color(
                    s.angle.clone(),
                    s.acc.clone(),
                    "",
                    if s.cracked { Rgb::RED } else { Rgb::BLUE },
                ),
            if s.cracked { lo } else { f64::INFINITY },
            hi,
        )
    };
    Figure::new()
        .title("Steady load: acceleration of the gear pair")
        .panel(sig_panel(&scen[0], "healthy".into()))
        .panel(sig_panel(&scen[1], "cracked (severity 0.13)".into()))
        .save(out, "fig04_steady")?;
    figs.push(fsec("fig4", "Figure 4: steady-load signals", "The simulated acceleration under steady load for the healthy and the cracked gear over the three revolutions (40201 samples), with the crack angles marked. The crack's short stiffness drop is hard to see by eye in the raw signal.".into(), "fig04_steady"));
    {
        let mut fig = Figure::new().title("Turbulent wind and the force F_var it produces");
        for s in [&scen[2], &scen[4]] {
            if let (Some(w), Some(f)) = (&s.wind, &s.force) {
                let n = s.t.len().min(w.len());
                fig = fig.panel(
                    Panel::new(format!("{}: hub wind", s.load))
                        .x_label("time [s]")
                        .y_label("wind [m/s]")
                        .line_color(s.t[..n].to_vec(), w[..n].to_vec(), "", Rgb::GREEN),
                );
                let m = s.t.len().min(f.len());
                fig = fig.panel(
                    Panel::new(format!("{}: F_var", s.load))
                        .x_label("time [s]")
                        .y_label("F_var")
                        .line_color(s.t[..m].to_vec(), f[..m].to_vec(), "", Rgb::PURPLE),
                );
            }
        }
        fig.save(out, "fig05_wind")?;
        figs.push(fsec("fig5", "Figure 5: wind and external force", "Kaimal turbulent hub wind (class A, seed 0) at 5 and 13 m/s and the force F_var derived from the NREL 5-MW high-speed-shaft torque. F_var is of the order of, or larger than, the mean force F_m = 0.1, so it dominates the signals of figures 6 and 7.".into(), "fig05_wind"));
    }
    for (stem, id, k, load) in [
        ("fig06_wind5", "fig6", 2usize, "5 m/s"),
        ("fig07_wind13", "fig7", 4usize, "13 m/s"),
    ] {
        Figure::new()
            .title(format!("Wind {load}: acceleration of the gear pair"))
            .panel(sig_panel(&scen[k], "healthy".into()))
            .panel(sig_panel(&scen[k + 1], "cracked (severity 0.13)".into()))
            .save(out, stem)?;
        figs.push(fsec(id, &format!("Figure {}: signals at {load}", &id[3..]), format!("The acceleration at a mean wind of {load} for the healthy and the cracked gear, crack angles marked. The turbulent load modulates the signal and the gears rattle through the backlash, which masks the crack."), stem));
    }
    {
        let mut fig = Figure::new().title("Cracked minus healthy acceleration");
        for k in [0usize, 2, 4] {
            let (h, c) = (&scen[k], &scen[k + 1]);
            let diff: Vec<f64> = c.acc.iter().zip(&h.acc).map(|(a, b)| a - b).collect();
            let hi = c.angle[c.angle.len() - 1];
            fig = fig.panel(crack_lines(
                Panel::new(c.load)
                    .x_unit(XUnit::Degrees)
                    .y_label("Δẍ")
                    .line_color(c.angle.clone(), diff, "", Rgb::BLACK),
                c.angle[0],
                hi,
            ));
        }
        fig.save(out, "fig08_difference")?;
        figs.push(fsec("fig8", "Figure 8: effect of the crack", "The difference between the cracked and the healthy acceleration for each load (same wind seed). Under steady load it is an impulse response at every crack hit; with wind the backlash makes the difference spread over the whole record, so the crack is not a simple additive signature.".into(), "fig08_difference"));
    }
    Ok(figs)
}
