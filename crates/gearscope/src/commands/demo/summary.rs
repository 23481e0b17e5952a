//! The report's tables of results (paper §4.1, the comparison of the
//! methods): the summary table "does the damage stand out?" with one row
//! per scenario (FFT sideband ratio, TSA, EMD and mrDMD localisation
//! ratios, the counter-example), its JSON for `summary.json`, and the
//! parameters table.
//!
//! What it may touch: nothing; it formats results already computed.

use serde_json::json;

use super::baselines::Baselines;
use super::counter::counter_cell;
use super::criterion::{fmt_ratio, localisation, STANDS_OUT_RATIO};
use super::{DemoConfig, Scenario};
use crate::commands::baseline::DEFAULT_MESH_PERIOD;
use crate::pipeline;
use crate::report::Table;

/// The summary table and its `summary.json` rows, one per scenario.
pub(super) fn summary(
    cfg: &DemoConfig,
    scen: &[Scenario],
    base: &[Baselines],
    dets: &[pipeline::Detection],
    counter: &[(&str, pipeline::Detection)],
) -> (Table, Vec<serde_json::Value>) {
    let mut rows = Vec::new();
    let mut summary_json = Vec::new();
    for (k, s) in scen.iter().enumerate() {
        let b = &base[k];
        let d = &dets[k];
        let l_mrdmd = localisation(&scen[k].angle[..d.amplitude.len()], &d.amplitude);
        let l_counter = counter
            .iter()
            .find(|(n, _)| *n == s.name)
            .and_then(|(_, c)| localisation(&scen[k].angle[..c.amplitude.len()], &c.amplitude));
        let l_emd = localisation(&s.angle, &b.imf1_env);
        let l_tsa = localisation(&b.tsa_res_angle, &b.tsa_res_env);
        let fft = if s.cracked {
            let href = base[k - 1].ser;
            let r = b.ser / href;
            format!(
                "SER {:.3} = {:.2} × healthy: {}",
                b.ser,
                r,
                if r > STANDS_OUT_RATIO {
                    "stands out"
                } else {
                    "does not stand out"
                }
            )
        } else {
            format!("SER {:.3} (reference)", b.ser)
        };
        rows.push(vec![
            s.name.to_string(),
            fft,
            fmt_ratio(l_tsa, s.cracked),
            fmt_ratio(l_emd, s.cracked),
            fmt_ratio(l_mrdmd, s.cracked),
            if s.cracked {
                counter_cell(s.load, l_counter)
            } else {
                "—".into()
            },
        ]);
        summary_json.push(json!({
            "scenario": s.name,
            "cracked": s.cracked,
            "fft_sideband_ratio": b.ser,
            "tsa_residual_ratio": l_tsa.map(|l| l.ratio),
            "emd_imf1_ratio": l_emd.map(|l| l.ratio),
            "mrdmd_ratio": l_mrdmd.map(|l| l.ratio),
            "mrdmd_peak_angle": l_mrdmd.map(|l| l.peak_angle),
            "mrdmd_counter_ratio": l_counter.map(|l| l.ratio),
            "mrdmd_seconds": d.mrdmd_time.as_secs_f64(),
        }));
    }
    let table = Table {
        caption: "Summary: does the damage stand out? (measured in this run)".into(),
        header: [
            "scenario",
            "FFT (sidebands)",
            "TSA residual envelope",
            "EMD IMF-1 envelope",
            &format!("mrDMD |H(r_0)|, L = {}", cfg.max_level),
            &if cfg.mode == "paper" {
                format!("mrDMD, L = {} (figure 18)", cfg.counter_level)
            } else {
                format!(
                    "mrDMD, L = {} (figure 18; the paper's L = 7)",
                    cfg.counter_level
                )
            },
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows,
    };
    (table, summary_json)
}

/// The parameters table of the run.
pub(super) fn parameters(cfg: &DemoConfig, scen: &[Scenario]) -> Table {
    let p = |a: &str, b: String| vec![a.to_string(), b];
    Table {
        caption: "Parameters".into(),
        header: vec!["parameter".into(), "value".into()],
        rows: vec![
            p("configuration", cfg.mode.to_string()),
            p("mrDMD engine", cfg.engine.to_string()),
            p(
                "samples simulated",
                format!(
                    "{} (Δt = {})",
                    scen[0].acc.len(),
                    gearsim::model::OUTPUT_STEP
                ),
            ),
            p("samples analysed by the mrDMD", cfg.window.to_string()),
            p("delay d", cfg.delay.to_string()),
            p("snapshots n − d", (cfg.window - cfg.delay).to_string()),
            p("max level L", cfg.max_level.to_string()),
            p("counter-example level", cfg.counter_level.to_string()),
            p(
                "max cycles, SVD rank, modes",
                "1, optimal hard threshold, projected".into(),
            ),
            p("residual analysed", "r_0".into()),
            p(
                "TSA period",
                format!("mesh period {:.3} samples", DEFAULT_MESH_PERIOD),
            ),
            p("EMD", "PyEMD defaults".into()),
        ],
    }
}
