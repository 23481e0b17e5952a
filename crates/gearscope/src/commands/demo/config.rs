//! The two configurations of `gearscope demo` (paper §4, "Configurations" in
//! the [module docs](super)): the paper's (40201 samples, delay 32000,
//! `L = 11`, `hankel` engine) and the quick one (6000 samples, delay 4800,
//! `L = 7`, dense engine), and the rule that chooses between them.
//!
//! What it may touch: nothing but the engine registry ([`engines::by_name`]);
//! it computes no figure and writes no file.

use crate::engines;

/// The analysis configuration of a demo run.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoConfig {
    /// "paper" or "quick".
    pub mode: &'static str,
    /// Samples analysed by the mrDMD (the first `window` of each signal).
    pub window: usize,
    /// Delay of the time-delay embedding.
    pub delay: usize,
    /// Deepest mrDMD level.
    pub max_level: usize,
    /// The too-shallow level of the figure-18 counter-example; the partial
    /// reconstruction of figure 26 sums the components of levels
    /// `0..=counter_level` (the paper's "first eight levels" at paper scale).
    pub counter_level: usize,
    /// The levels whose first slow mode figure 19 shows (paper: 1, 5, 8).
    pub mode_levels: [usize; 3],
    /// Engine name (see [`engines::by_name`]).
    pub engine: &'static str,
    /// Why this configuration was chosen (shown on the page).
    pub note: String,
}

impl DemoConfig {
    /// The paper's configuration (needs the `hankel` engine).
    pub fn paper() -> DemoConfig {
        DemoConfig {
            mode: "paper",
            window: gearsim::model::PAPER_SAMPLES,
            delay: 32000,
            max_level: 11,
            counter_level: 7,
            mode_levels: [1, 5, 8],
            engine: "hankel",
            note: "Paper configuration: the whole signal (40201 samples), delay 32000, L = 11; counter-example L = 7.".into(),
        }
    }

    /// The reduced configuration (dense engine, a 6000-sample window).
    pub fn quick(reason: &str) -> DemoConfig {
        DemoConfig {
            mode: "quick",
            window: 6000,
            delay: 4800,
            max_level: 7,
            counter_level: 3,
            mode_levels: [1, 3, 5],
            engine: "dense",
            note: format!(
                "Reduced (quick) configuration: {reason} The mrDMD analyses the first 6000 samples of each 40201-sample signal \
                 (0 to 161 degrees of the damaged gear, not resampled), with delay 4800 (the paper's fraction 0.796), \
                 L = 7 and the counter-example L = 3, on the dense engine; r_0 then covers 0 to 129 degrees and contains \
                 one crack hit (67 degrees). The modal analysis shows the first modes of levels 1, 3 and 5 (the paper's \
                 1, 5 and 8 do not all exist in the 8-level tree) and the partial reconstruction sums levels 0 to 3 \
                 (the paper: the first eight levels, 0 to 7). The baselines (FFT, TSA, EMD) use the whole signal as in the paper."
            ),
        }
    }

    /// The configuration for the command-line flags.
    pub fn choose(quick: bool) -> DemoConfig {
        if quick {
            DemoConfig::quick("requested with --quick.")
        } else if engines::by_name("hankel").is_some() {
            DemoConfig::paper()
        } else {
            DemoConfig::quick(
                "the paper scale (a 32001 x 8201 Hankel matrix per signal) needs the structure-exploiting \"hankel\" \
                 engine, which is not registered in this build, so the quick configuration runs instead.",
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::demo::criterion::{CRACK_ANGLES, CRACK_MARGIN, CRACK_WIDTH};

    #[test]
    fn default_mode_follows_the_engine_registry() {
        let c = DemoConfig::choose(false);
        let hankel = engines::by_name("hankel").is_some();
        assert_eq!(c.mode == "paper", hankel, "{c:?}");
        if !hankel {
            assert!(
                c.note.contains("hankel"),
                "the page must say why: {}",
                c.note
            );
        }
        assert_eq!(DemoConfig::choose(true).mode, "quick");
        let p = DemoConfig::paper();
        assert_eq!(
            (p.window, p.delay, p.max_level, p.counter_level),
            (40201, 32000, 11, 7)
        );
    }

    #[test]
    fn quick_configuration_keeps_a_crack_hit_in_r0() {
        let c = DemoConfig::quick("test.");
        let deg_per_sample =
            360.0 / (16.0 * 4.0 * std::f64::consts::PI / gearsim::model::OUTPUT_STEP);
        let r0_end = c.delay as f64 * deg_per_sample;
        assert!(
            r0_end > CRACK_ANGLES[0] + CRACK_WIDTH + CRACK_MARGIN,
            "r_0 ends at {r0_end}°"
        );
        assert!(c.delay < c.window);
    }
}
