//! The calibrations gearscope ships, each bound to the configuration it was
//! made for ([`super::configuration`]); `detect` picks the one whose
//! configuration matches the run and otherwise reports `uncalibrated`.
//!
//! - `calibration-mrdmd-grid-every4th.json`: the evaluation grid's
//!   configuration (`gearscope evaluate` defaults: the simulator's 40201
//!   samples taken every 4th, 10051 samples at Δt = 0.06, d = 8001,
//!   max_level 10 after PyDMD's cap, optimal hard threshold), pooled over
//!   the 114 healthy calibration recordings of the 6 operating conditions
//!   (turbulence seeds 10000–10018, disjoint from the evaluation's test
//!   seeds 0–19 and from every test).
//!
//! - `calibration-mrdmd-paper.json`: the paper's own configuration (the
//!   simulator's 40201 samples at Δt = 0.015, d = 32000, max_level 11,
//!   optimal hard threshold), pooled over the 38 healthy calibration
//!   recordings of the full-rate evaluation (excitation 1, 5 and 13 m/s,
//!   turbulence seeds 10000–10018), made by `gearscope evaluate --decimate 1
//!   --excitations 1 --winds 5,13 --calibration-only`.

use anyhow::Context;

use super::calibrate::Calibration;

/// The built-in calibrations, in order of preference.
pub fn builtin_calibrations() -> anyhow::Result<Vec<Calibration>> {
    let files = [
        (
            "calibration-mrdmd-grid-every4th.json",
            include_str!("../../assets/calibration-mrdmd-grid-every4th.json"),
        ),
        (
            "calibration-mrdmd-paper.json",
            include_str!("../../assets/calibration-mrdmd-paper.json"),
        ),
    ];
    files
        .iter()
        .map(|(name, text)| {
            serde_json::from_str::<Calibration>(text)
                .with_context(|| format!("the built-in calibration {name} is corrupt"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::EvalConfig;

    #[test]
    fn every_builtin_calibration_records_its_configuration() {
        let all = builtin_calibrations().unwrap();
        assert!(!all.is_empty());
        for c in &all {
            let cfg = c.configuration.as_ref().expect("configuration");
            assert_eq!(cfg.detector, super::super::configuration::DETECTOR_VERSION);
            assert!(c.n_healthy >= 19);
        }
    }

    /// The paper-scale calibration is the full-rate evaluation's
    /// configuration, which is `detect`'s default on the simulator's output
    /// (40201 samples at Δt = 0.015: d = round(0.796 n) = 32000, max_level
    /// 11), and comes from 19 recordings of each wind speed.
    #[test]
    fn the_paper_calibration_is_the_full_rate_evaluations_configuration() {
        let paper = &builtin_calibrations().unwrap()[1];
        let produced = EvalConfig {
            decimate: 1,
            ..EvalConfig::default()
        }
        .mrdmd_configuration();
        let cc = paper.configuration.as_ref().unwrap();
        assert_eq!(produced.mismatches(cc), vec![], "{produced:?}");
        assert_eq!((cc.samples, cc.delay, cc.max_level), (40201, 32000, 11));
        assert_eq!(paper.n_healthy, 38);
        assert!(paper
            .source
            .contains("winds [5.0, 13.0] m/s), at the full rate"));
    }

    #[test]
    fn the_grid_calibration_is_the_evaluation_defaults_configuration() {
        let grid = &builtin_calibrations().unwrap()[0];
        let produced = EvalConfig::default().mrdmd_configuration();
        assert_eq!(
            produced.mismatches(grid.configuration.as_ref().unwrap()),
            vec![],
            "{produced:?}"
        );
    }
}
