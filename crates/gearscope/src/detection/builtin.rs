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
//! The paper's own configuration (40201 samples, d = 32000, max_level 11)
//! has no built-in calibration yet (docs/detection.md says why and how to
//! make one); runs in it are `uncalibrated` unless `--calibration` is given.

use anyhow::Context;

use super::calibrate::Calibration;

/// The built-in calibrations, in order of preference.
pub fn builtin_calibrations() -> anyhow::Result<Vec<Calibration>> {
    let files = [(
        "calibration-mrdmd-grid-every4th.json",
        include_str!("../../assets/calibration-mrdmd-grid-every4th.json"),
    )];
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
