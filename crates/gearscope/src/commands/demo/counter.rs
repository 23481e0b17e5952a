//! Figure 18 of the report (paper §4.1, figure 18): the too-shallow
//! counter-example, the mrDMD stopped at `L = cfg.counter_level`, with a
//! caption measured from this run's localisation ratios, and the
//! counter-example column of the summary table.
//!
//! What it may touch: the figure files `fig18_shallow.{png,svg}` in the
//! output directory; it reads the fitted detections and fits nothing.

use std::path::Path;

use super::criterion::STANDS_OUT_RATIO;
use super::criterion::{crack_lines, fmt_ratio, localisation, stands_out, Localisation};
use super::{fsec, DemoConfig, Scenario, MODAL_LOAD};
use crate::pipeline;
use crate::plot::{Figure, Panel, Rgb, XUnit};
use crate::report::FigureSection;

/// The root mean square of `v` (0 when empty).
fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    }
}

/// The paper's figure-18 claim (§4.1): with `L = 7` instead of 11 the 13 m/s
/// crack cannot be detected in `r_0`. It is about this load only.
const PAPER_COUNTER_LOAD: &str = MODAL_LOAD;

/// One cracked scenario of the too-shallow counter-example (figure 18).
struct CounterRow<'a> {
    name: &'a str,
    load: &'a str,
    /// Localisation of `|H(r_0)|` at `L = cfg.counter_level`.
    shallow: Option<Localisation>,
    /// The same at `L = cfg.max_level`.
    deep: Option<Localisation>,
    /// RMS of `r_0` at the counter level over that at `max_level`.
    rms_ratio: f64,
}

/// The caption of figure 18, from the measured localisation ratios of this
/// run: whether the crack stands out at the counter level, and whether that
/// agrees with the paper's figure 18 (13 m/s, `L = 7`: not detectable).
fn fig18_caption(cfg: &DemoConfig, rows: &[CounterRow]) -> String {
    let (c, big_l) = (cfg.counter_level, cfg.max_level);
    let which = if cfg.mode == "paper" {
        format!("L = {c}, as the paper's figure 18")
    } else {
        format!("L = {c}, the quick tree's analogue of the paper's L = 7 with L = 11")
    };
    let r = |l: Option<Localisation>| l.map_or("n/a".into(), |l| format!("{:.2}", l.ratio));
    let measured = rows
        .iter()
        .map(|w| format!("{} {} ({})", w.name, r(w.shallow), r(w.deep)))
        .collect::<Vec<_>>()
        .join(", ");
    let rms = rows
        .iter()
        .map(|w| format!("{:.2}× ({})", w.rms_ratio, w.name))
        .collect::<Vec<_>>()
        .join(", ");
    let paper = match rows.iter().find(|w| w.load == PAPER_COUNTER_LOAD) {
        None => format!("No {PAPER_COUNTER_LOAD} cracked run was fitted, so the paper's claim is not tested here."),
        Some(w) => match w.shallow {
            None => format!(
                "At {PAPER_COUNTER_LOAD}, the paper's case, ρ cannot be measured (no crack angle inside r_0), so the paper's claim is not tested here."
            ),
            Some(l) if l.ratio > STANDS_OUT_RATIO => format!(
                "At {PAPER_COUNTER_LOAD}, the paper's case, the crack still stands out at L = {c} (ρ = {:.2} > {STANDS_OUT_RATIO}, peak at {:.1}°): this run does not reproduce the paper, which finds the damage undetectable with L = 7.",
                l.ratio, l.peak_angle
            ),
            Some(l) => format!(
                "At {PAPER_COUNTER_LOAD}, the paper's case, the crack does not stand out at L = {c} (ρ = {:.2} ≤ {STANDS_OUT_RATIO}), as the paper finds with L = 7.",
                l.ratio
            ),
        },
    };
    let others: Vec<&CounterRow> = rows
        .iter()
        .filter(|w| w.load != PAPER_COUNTER_LOAD)
        .collect();
    let names = |v: Vec<&str>| v.join(", ");
    let out: Vec<&str> = others
        .iter()
        .filter(|w| stands_out(w.shallow))
        .map(|w| w.name)
        .collect();
    let quiet: Vec<&str> = others
        .iter()
        .filter(|w| !stands_out(w.shallow))
        .map(|w| w.name)
        .collect();
    let rest = match (out.is_empty(), quiet.is_empty()) {
        (true, true) => String::new(),
        (false, true) => format!(
            " Under the other loads, which the paper does not show at L = 7, it stands out too ({}).",
            names(out)
        ),
        (true, false) => format!(
            " Under the other loads, which the paper does not show at L = 7, it does not stand out either ({}).",
            names(quiet)
        ),
        (false, false) => format!(
            " Under the other loads, which the paper does not show at L = 7, it stands out in {} and not in {}.",
            names(out),
            names(quiet)
        ),
    };
    format!(
        "The envelope of r_0 for the cracked signals when the mrDMD stops at level {c} instead of {big_l} ({which}): the components of levels {} … {big_l} are not subtracted, so r_0 also keeps the slow modes of those levels (measured RMS of r_0 relative to L = {big_l}: {rms}); only the cracked runs are fitted at L = {c}, so unlike the paper's figure there is no healthy residual to compare with, and the summary criterion's ρ is the test. \
         Measured ρ at L = {c} (at L = {big_l}): {measured}. {paper}{rest}",
        c + 1
    )
}

/// The summary-table cell of the counter-example column for a cracked
/// scenario, with the paper's figure-18 verdict on its own load.
pub(super) fn counter_cell(load: &str, l: Option<Localisation>) -> String {
    let cell = fmt_ratio(l, true);
    match l {
        Some(_) if load == PAPER_COUNTER_LOAD => {
            if stands_out(l) {
                format!("{cell}, unlike the paper's figure 18 (not detectable at L = 7)")
            } else {
                format!("{cell}, as in the paper's figure 18 (L = 7)")
            }
        }
        _ => cell,
    }
}

/// Figure 18 from the counter-example runs `counter` (cracked scenarios,
/// `L = cfg.counter_level`) beside the full-depth detections `dets`.
pub(super) fn figures(
    out: &Path,
    cfg: &DemoConfig,
    scen: &[Scenario],
    dets: &[pipeline::Detection],
    counter: &[(&str, pipeline::Detection)],
) -> anyhow::Result<Vec<FigureSection>> {
    let mut figs: Vec<FigureSection> = Vec::new();
    let res_angle = |k: usize, len: usize| scen[k].angle[..len].to_vec();
    // Fig 18: counter-example.
    {
        let mut fig = Figure::new()
            .title(format!(
                "Too shallow: mrDMD with L = {} (counter-example)",
                cfg.counter_level
            ))
            .size(1200, 220);
        for (name, d) in counter {
            let k = scen.iter().position(|s| s.name == *name).unwrap_or(0);
            let x = res_angle(k, d.residual.len());
            let (lo, hi) = (x[0], x[x.len() - 1]);
            fig = fig.panel(crack_lines(
                Panel::new(format!("{name}: |H(r_0)|, L = {}", cfg.counter_level))
                    .x_unit(XUnit::Degrees)
                    .y_label("|H(r_0)|")
                    .line_color(x, d.amplitude.clone(), "", Rgb::PURPLE),
                lo,
                hi,
            ));
        }
        fig.save(out, "fig18_shallow")?;
        let rows: Vec<CounterRow> = counter
            .iter()
            .map(|(name, d)| {
                let k = scen.iter().position(|s| s.name == *name).unwrap_or(0);
                CounterRow {
                    name,
                    load: scen[k].load,
                    shallow: localisation(&scen[k].angle[..d.amplitude.len()], &d.amplitude),
                    deep: localisation(
                        &scen[k].angle[..dets[k].amplitude.len()],
                        &dets[k].amplitude,
                    ),
                    rms_ratio: rms(&d.residual) / rms(&dets[k].residual),
                }
            })
            .collect();
        figs.push(fsec(
            "fig18",
            "Figure 18: too few levels",
            fig18_caption(&cfg, &rows),
            "fig18_shallow",
        ));
    }
    Ok(figs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fig18_says_from_the_data_whether_the_crack_stands_out() {
        let loc = |ratio: f64| {
            Some(Localisation {
                max_in: ratio,
                max_out: 1.0,
                peak_angle: 68.0,
                ratio,
                cracks: 3,
            })
        };
        let rows = |r13: f64| {
            vec![
                CounterRow {
                    name: "steady-cracked",
                    load: "steady load",
                    shallow: loc(6.55),
                    deep: loc(17.8),
                    rms_ratio: 3.0,
                },
                CounterRow {
                    name: "wind5-cracked",
                    load: "wind 5 m/s",
                    shallow: loc(1.35),
                    deep: loc(5.13),
                    rms_ratio: 2.0,
                },
                CounterRow {
                    name: "wind13-cracked",
                    load: MODAL_LOAD,
                    shallow: loc(r13),
                    deep: loc(9.38),
                    rms_ratio: 4.0,
                },
            ]
        };
        let paper = DemoConfig::paper();
        // the paper-scale values of this project's run: still visible at L = 7
        let t = fig18_caption(&paper, &rows(3.50));
        assert!(
            t.contains("the crack still stands out at L = 7 (ρ = 3.50 > 2")
                && t.contains("does not reproduce the paper")
                && t.contains("stands out in steady-cracked and not in wind5-cracked")
                && t.contains("wind13-cracked 3.50 (9.38)"),
            "{t}"
        );
        let t = fig18_caption(&paper, &rows(1.92));
        assert!(
            t.contains("does not stand out at L = 7 (ρ = 1.92 ≤ 2), as the paper finds")
                && !t.contains("does not reproduce"),
            "{t}"
        );
        let quick = DemoConfig::quick("test.");
        let t = fig18_caption(&quick, &rows(1.92));
        assert!(
            t.contains("L = 3, the quick tree's analogue of the paper's L = 7")
                && t.contains("does not stand out at L = 3"),
            "{t}"
        );
        assert!(
            counter_cell(MODAL_LOAD, loc(3.5)).contains("stands out, unlike the paper's figure 18")
        );
        assert!(counter_cell(MODAL_LOAD, loc(1.5))
            .contains("does not stand out, as in the paper's figure 18"));
        assert!(!counter_cell("steady load", loc(6.5)).contains("paper"));
        assert!(counter_cell(MODAL_LOAD, None).starts_with("n/a"));
    }
}
