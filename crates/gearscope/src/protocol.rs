//! The detection protocol of one run: which window of the recording, which
//! embedding and mrDMD parameters (paper Algorithm 2: delay `d`, levels `L`,
//! `max_cycles`, rank rule), which rotation the index assumes, which engine.
//!
//! `detect` and `calibrate` share these options ([`ProtocolArgs`]). Every
//! setting is resolved in one order, and the summary records where each one
//! came from:
//! 1. the command-line option;
//! 2. the input itself (an `angle_deg` column, a WAV rate, a `t` column);
//! 3. the calibration given with `--calibration` (so calibrating once fixes
//!    the protocol: `detect --calibration FILE` reruns it);
//! 4. the `--preset`;
//! 5. the paper's defaults (`max_level 11`, `max_cycles 1`, optimal hard
//!    threshold, projected modes, `r_0`, a delay of the paper's fraction
//!    `round(0.796 n)` of the window, the whole recording as one window).

use std::collections::BTreeMap;

use anyhow::bail;
use clap::Args;

use crate::detection::configuration::{rank_spelling, Configuration};
use crate::engines;
use crate::io::Signal;
use crate::pipeline::{self, DetectOptions};
use mrdmd::{ModeKind, Rank};

/// The options of a detector run, shared by `detect` and `calibrate`
/// (serialised as `batch`'s record of what was asked).
#[derive(Debug, Args, Clone, Default, serde::Serialize)]
pub struct ProtocolArgs {
    /// A named protocol that sets window, delay, levels and rotation
    /// (`paper`: the paper's simulator configuration; `gfd-30hz`: the NREL
    /// SpectraQuest gearbox recordings at 30 Hz). Options given as well
    /// override it.
    #[arg(long)]
    pub preset: Option<String>,
    /// Column to analyse: a header name or a 0-based index (default: `acc`,
    /// or the only column).
    #[arg(long)]
    pub column: Option<String>,
    /// Column layout of the input: phm09 (the PHM 2009 challenge's
    /// whitespace text: columns acc1, acc2, tach) [default: the preset's].
    #[arg(long)]
    pub layout: Option<String>,
    /// Variable of a MAT file (a vector, or with --column the index of a
    /// matrix's column); in any format the same as --column NAME when given
    /// alone, NAME/COLUMN with --column.
    #[arg(long)]
    pub variable: Option<String>,
    /// Sampling interval (for seconds on the axes and the instantaneous frequency).
    #[arg(long, conflicts_with = "fs")]
    pub dt: Option<f64>,
    /// Sampling rate in Hz (alternative to --dt).
    #[arg(long)]
    pub fs: Option<f64>,
    /// Delay d of the time-delay embedding (default: the paper's fraction of
    /// the window, round(0.796 n); 32000 for 40201 samples).
    #[arg(long)]
    pub delay: Option<usize>,
    /// Deepest mrDMD level (PyDMD's max_level; the paper's L = 11) [default: 11].
    #[arg(long)]
    pub max_level: Option<usize>,
    /// Slow-mode threshold in cycles per bin (PyDMD's max_cycles) [default: 1].
    #[arg(long)]
    pub max_cycles: Option<f64>,
    /// SVD rank rule: 0 (optimal hard threshold), a fraction in (0,1)
    /// (energy), an integer >= 1 (fixed), -1 (none); or oht, energy:F,
    /// fixed:R, full [default: 0].
    #[arg(long, allow_hyphen_values = true)]
    pub svd_rank: Option<String>,
    /// Use exact DMD modes instead of projected ones.
    #[arg(long)]
    pub exact: bool,
    /// Which residual r_i to analyse (the paper's r_0) [default: 0].
    #[arg(long)]
    pub snapshot: Option<usize>,
    /// Degrees of the damaged gear per sample, for angle axes when the input
    /// has no angle_deg column.
    #[arg(long)]
    pub deg_per_sample: Option<f64>,
    /// Samples per revolution of the monitored gear, for the periodicity test
    /// when the input has no angle_deg column (default: --deg-per-sample, the
    /// calibration's or the preset's, else estimated from the envelope).
    #[arg(long)]
    pub samples_per_rev: Option<f64>,
    /// Teeth of the monitored gear (sets the mesh period for the event
    /// widths) [default: 16].
    #[arg(long)]
    pub teeth: Option<usize>,
    /// mrDMD engine (hankel, dense, hankel-fast) [default: hankel].
    #[arg(long)]
    pub engine: Option<String>,
    /// Analyse the recording as consecutive windows of this many samples
    /// (default: the calibration's or the preset's window, else the whole
    /// recording).
    #[arg(long)]
    pub window: Option<usize>,
    /// Samples between the starts of consecutive windows (default: the
    /// window length, i.e. not overlapping).
    #[arg(long)]
    pub hop: Option<usize>,
    /// Refuse the run when the mrDMD's estimated peak memory exceeds this
    /// (bytes, or e.g. 2G, 512M; none: no limit; default
    /// $GEARSCOPE_MEMORY_BUDGET, else the machine's available memory).
    #[arg(long)]
    pub memory_budget: Option<String>,
}

/// A named protocol ([`ProtocolArgs::preset`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    /// Name on the command line.
    pub name: &'static str,
    /// What it is for.
    pub description: &'static str,
    /// Window length in samples.
    pub window: usize,
    /// Delay.
    pub delay: usize,
    /// Deepest level.
    pub max_level: usize,
    /// Samples per revolution of the monitored gear, when fixed by the preset.
    pub samples_per_rev: Option<f64>,
    /// Teeth of the monitored gear.
    pub teeth: usize,
    /// Default column.
    pub column: Option<&'static str>,
    /// Sampling interval, when the preset's machine fixes it.
    pub sample_interval: Option<f64>,
    /// The column layout of the machine's files, when it has one (`phm09`).
    pub layout: Option<&'static str>,
}

/// The presets gearscope ships.
pub fn presets() -> Vec<Preset> {
    let mut all = vec![
        Preset {
        name: "paper",
        description: "the paper's simulator configuration: 40201 samples at dt = 0.015, d = 32000, max_level 11, 16-tooth gear",
        window: 40201,
        delay: 32000,
        max_level: 11,
        samples_per_rev: Some(gearsim_samples_per_rev(1)),
        teeth: gearsim::model::TEETH as usize,
        column: None,
        sample_interval: Some(gearsim::model::OUTPUT_STEP),
        layout: None,
    },
    Preset {
        name: "gfd-30hz",
        description: "the NREL/SpectraQuest gearbox recordings at the 30 Hz setting (Gearbox Fault Diagnosis Data): channel a4, the 32-tooth input pinion at 431 samples per revolution, d = 5 revolutions, windows of 40 revolutions, max_level 8 (docs/detection.md, real recordings)",
        window: GFD_REVOLUTION_SAMPLES * 40,
        delay: GFD_REVOLUTION_SAMPLES * 5,
        max_level: 8,
        samples_per_rev: Some(GFD_REVOLUTION_SAMPLES as f64),
        teeth: 32,
        column: Some("a4"),
        sample_interval: None,
        layout: None,
    }];
    all.extend(
        PHM09_PRESETS
            .iter()
            .map(|&(name, input_hz, delay, description)| Preset {
                name,
                description,
                window: delay + PHM09_SNAPSHOTS,
                delay,
                max_level: 8,
                samples_per_rev: Some(
                    crate::io::PHM09_SAMPLE_RATE / (f64::from(input_hz) * PHM09_OUTPUT_RATIO),
                ),
                teeth: 80,
                column: Some("acc2"),
                sample_interval: Some(1.0 / crate::io::PHM09_SAMPLE_RATE),
                layout: Some("phm09"),
            }),
    );
    all
}

/// The PHM 2009 spur presets: name, input-shaft speed (Hz) and the delay
/// of the paper's Appendix B, Table B ("three rotations of the healthy
/// output shaft"). Table B lists one load per speed (30, 35, 45 Hz high;
/// 40, 50 Hz low); the delay depends on the speed only, so the other load
/// takes the same. Table B's delays differ from the geometry's
/// `3 fs / f_out` (33333.3, 28571.4, 25000, 22222.2, 20000) by -2 to +1
/// samples; the presets follow Table B, the paper's protocol.
pub const PHM09_PRESETS: [(&str, u32, usize, &str); 10] = [
        ("phm09-spur-30hz-high", 30, 33333, "the PHM 2009 spur gearbox at 30 Hz input speed, high load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 6 Hz, d = 33333 (three output-shaft rotations, Table B's row), 48333 samples (d + 15000), max_level 8"),
        ("phm09-spur-30hz-low", 30, 33333, "the PHM 2009 spur gearbox at 30 Hz input speed, low load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 6 Hz, d = 33333 (three output-shaft rotations, Table B's high-load row (the delay depends on the speed only)), 48333 samples (d + 15000), max_level 8"),
        ("phm09-spur-35hz-high", 35, 28572, "the PHM 2009 spur gearbox at 35 Hz input speed, high load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 7 Hz, d = 28572 (three output-shaft rotations, Table B's row), 43572 samples (d + 15000), max_level 8"),
        ("phm09-spur-35hz-low", 35, 28572, "the PHM 2009 spur gearbox at 35 Hz input speed, low load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 7 Hz, d = 28572 (three output-shaft rotations, Table B's high-load row (the delay depends on the speed only)), 43572 samples (d + 15000), max_level 8"),
        ("phm09-spur-40hz-high", 40, 24999, "the PHM 2009 spur gearbox at 40 Hz input speed, high load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 8 Hz, d = 24999 (three output-shaft rotations, Table B's low-load row (the delay depends on the speed only)), 39999 samples (d + 15000), max_level 8"),
        ("phm09-spur-40hz-low", 40, 24999, "the PHM 2009 spur gearbox at 40 Hz input speed, low load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 8 Hz, d = 24999 (three output-shaft rotations, Table B's row), 39999 samples (d + 15000), max_level 8"),
        ("phm09-spur-45hz-high", 45, 22221, "the PHM 2009 spur gearbox at 45 Hz input speed, high load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 9 Hz, d = 22221 (three output-shaft rotations, Table B's row), 37221 samples (d + 15000), max_level 8"),
        ("phm09-spur-45hz-low", 45, 22221, "the PHM 2009 spur gearbox at 45 Hz input speed, low load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 9 Hz, d = 22221 (three output-shaft rotations, Table B's high-load row (the delay depends on the speed only)), 37221 samples (d + 15000), max_level 8"),
        ("phm09-spur-50hz-high", 50, 19998, "the PHM 2009 spur gearbox at 50 Hz input speed, high load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 10 Hz, d = 19998 (three output-shaft rotations, Table B's low-load row (the delay depends on the speed only)), 34998 samples (d + 15000), max_level 8"),
        ("phm09-spur-50hz-low", 50, 19998, "the PHM 2009 spur gearbox at 50 Hz input speed, low load (PHM09 layout, 66666.67 Hz): channel acc2 (output-shaft plate), the 80-tooth output gear at 10 Hz, d = 19998 (three output-shaft rotations, Table B's row), 34998 samples (d + 15000), max_level 8"),
];

/// Time-delay snapshots after the delay in the PHM 2009 protocol (the
/// window is `d + 15000`, paper section 5).
pub const PHM09_SNAPSHOTS: usize = 15000;

/// Output-shaft speed over input-shaft speed of the PHM 2009 spur gearbox,
/// `32/96 x 48/80 = 0.2` (the paper's geometry table: 32-tooth input pinion,
/// 96- and 48-tooth idler gears, 80-tooth output gear).
pub const PHM09_OUTPUT_RATIO: f64 = (32.0 / 96.0) * (48.0 / 80.0);

/// The delay of three output-shaft rotations from the geometry alone,
/// `3 fs / (0.2 f_in)` samples (Table B rounds it differently, see
/// [`PHM09_PRESETS`]).
pub fn phm09_delay_from_geometry(input_hz: f64) -> f64 {
    3.0 * crate::io::PHM09_SAMPLE_RATE / (input_hz * PHM09_OUTPUT_RATIO)
}

/// Samples per revolution of the input pinion of the SpectraQuest gearbox
/// at the 30 Hz setting, estimated from the recordings without their labels:
/// the strongest line is the 32-tooth mesh at 13.44–13.50 samples, so a
/// revolution is 430.2 (0 % load) to 432.1 (80 %) samples; 431 is the
/// middle (within 0.25 % of every load, inside the index's tolerance), and
/// the envelope's autocorrelation peaks at 5 revolutions on every recording
/// (the slowest periodicity: the delay spans it once, so every tooth of
/// every gear meshes within `r_0`). The deepest bin at max_level 8 has 58
/// columns, so slow modes reach order 7.4, below the second mesh (order 16).
pub const GFD_REVOLUTION_SAMPLES: usize = 431;

/// Samples per revolution of the simulator's damaged gear, every `step`-th sample.
pub fn gearsim_samples_per_rev(step: usize) -> f64 {
    let rev_time =
        2.0 * std::f64::consts::PI * gearsim::model::TEETH as f64 / gearsim::model::MESH_FREQUENCY;
    rev_time / (gearsim::model::OUTPUT_STEP * step as f64)
}

/// Looks a preset up by name.
pub fn preset(name: &str) -> anyhow::Result<Preset> {
    let all = presets();
    match all.iter().find(|p| p.name == name) {
        Some(p) => Ok(p.clone()),
        None => bail!(
            "unknown preset {name:?}; known presets: {}",
            all.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// A resolved protocol.
#[derive(Debug, Clone)]
pub struct Protocol {
    /// The pipeline's options (delay resolved).
    pub options: DetectOptions,
    /// The requested `max_level` (before PyDMD's cap).
    pub max_level_requested: usize,
    /// The rank rule as the user spelled it (or the calibration/default).
    pub svd_rank: String,
    /// Window length and hop.
    pub window: usize,
    /// Hop between window starts.
    pub hop: usize,
    /// Engine name.
    pub engine: String,
    /// Sampling interval, when known, and where it came from.
    pub dt: Option<f64>,
    /// Source of `dt`.
    pub dt_source: String,
    /// Samples per revolution given by option, calibration or preset (an
    /// angle column takes precedence per window).
    pub samples_per_rev: Option<f64>,
    /// Degrees per sample (`--deg-per-sample`), for angle axes.
    pub deg_per_sample: Option<f64>,
    /// Teeth of the monitored gear.
    pub teeth: usize,
    /// Where each setting came from (`option`, `input`, `calibration`,
    /// `preset`, `default`).
    pub sources: BTreeMap<&'static str, &'static str>,
}

fn positive(name: &str, v: Option<f64>) -> anyhow::Result<()> {
    if let Some(x) = v {
        if !(x > 0.0 && x.is_finite()) {
            bail!("{name} must be a positive number, got {x}");
        }
    }
    Ok(())
}

impl ProtocolArgs {
    /// The column option, parsed.
    pub fn column_sel(&self, preset: Option<&Preset>) -> Option<crate::io::ColumnSel> {
        let column = self.column.as_deref();
        let column = if self.variable.is_some() {
            column
        } else {
            column.or(preset.and_then(|p| p.column))
        };
        crate::io::ColumnSel::from_options(self.variable.as_deref(), column)
    }

    /// Reads the input as this protocol says: the layout (option, else the
    /// preset's) names the columns, then the column is selected.
    pub fn read_signal(
        &self,
        path: &std::path::Path,
        preset: Option<&Preset>,
    ) -> anyhow::Result<Signal> {
        let table = self.read_table(path, preset)?;
        Ok(table.into_signal(self.column_sel(preset).as_ref())?)
    }

    /// Reads every column of the input, named by the layout (option, else
    /// the preset's) when there is one.
    pub fn read_table(
        &self,
        path: &std::path::Path,
        preset: Option<&Preset>,
    ) -> anyhow::Result<crate::io::Table> {
        let table = crate::io::read_table(path)?;
        Ok(
            match self.layout.as_deref().or(preset.and_then(|p| p.layout)) {
                None => table,
                Some("phm09") => crate::io::apply_phm09_layout(table)?,
                Some(other) => bail!("unknown layout {other:?}; the known layout is phm09"),
            },
        )
    }

    /// The preset, when one is named.
    pub fn preset(&self) -> anyhow::Result<Option<Preset>> {
        self.preset.as_deref().map(preset).transpose()
    }

    /// Checks the options that need no input.
    pub fn validate(&self) -> anyhow::Result<()> {
        positive("the sampling rate --fs", self.fs)?;
        positive("the sampling interval --dt", self.dt)?;
        positive("--deg-per-sample", self.deg_per_sample)?;
        if let Some(s) = self.samples_per_rev {
            if !(s > 1.0 && s.is_finite()) {
                bail!("--samples-per-rev must be a number above 1, got {s}");
            }
        }
        if let Some(c) = self.max_cycles {
            if !(c > 0.0 && c.is_finite()) {
                bail!("--max-cycles must be a positive number, got {c}");
            }
        }
        if self.teeth == Some(0) {
            bail!("--teeth must be at least 1");
        }
        if self.window.is_some_and(|w| w < 3) {
            bail!("--window must be at least 3 samples");
        }
        if self.hop == Some(0) {
            bail!("--hop must be at least 1 sample");
        }
        if let Some(e) = &self.engine {
            if engines::by_name(e).is_none() {
                bail!(
                    "unknown engine {e:?}; known engines: {}",
                    engines::NAMES.join(", ")
                );
            }
        }
        if let Some(r) = &self.svd_rank {
            Rank::parse(r)?;
        }
        if let Some(l) = self.layout.as_deref() {
            if l != "phm09" {
                bail!("unknown layout {l:?}; the known layout is phm09");
            }
        }
        self.preset()?;
        Ok(())
    }

    /// Resolves every setting for `signal` (see the module docs for the
    /// order), with the calibration's configuration `cal` when one is given.
    pub fn resolve(
        &self,
        signal: &Signal,
        cal: Option<&Configuration>,
    ) -> anyhow::Result<Protocol> {
        self.validate()?;
        let preset = self.preset()?;
        let mut sources = BTreeMap::new();
        let n = signal.len();

        let (window, src) = match (self.window, cal, &preset) {
            (Some(w), _, _) => (w, "option"),
            (None, Some(c), _) => (c.samples, "calibration"),
            (None, None, Some(p)) => (p.window, "preset"),
            _ => (n, "default"),
        };
        let (window, src) = if window > n {
            if self.window.is_some() {
                bail!(
                    "--window {window} is longer than the recording {} ({n} samples)",
                    signal.path.display()
                );
            }
            // a calibration or preset window longer than the recording: the
            // whole recording is one window (and the configuration says so)
            (n, "input")
        } else {
            (window, src)
        };
        sources.insert("window", src);
        let (hop, src) = match self.hop {
            Some(h) => (h, "option"),
            None => (window, "default"),
        };
        sources.insert("hop", src);

        let (delay, src) = match (self.delay, cal, &preset) {
            (Some(d), _, _) => (d, "option"),
            (None, Some(c), _) if c.delay + 2 <= window => (c.delay, "calibration"),
            (None, None, Some(p)) if p.delay + 2 <= window => (p.delay, "preset"),
            _ => (pipeline::default_delay(window), "default"),
        };
        sources.insert("delay", src);
        if delay + 2 > window {
            bail!(
                "the delay {delay} needs a window of at least {} samples, but {} ({} samples{}) is shorter",
                delay + 2,
                signal.path.display(),
                n,
                if window < n { format!(", window {window}") } else { String::new() }
            );
        }
        let (max_level, src) = match (self.max_level, cal, &preset) {
            (Some(l), _, _) => (l, "option"),
            (None, Some(c), _) => (c.max_level, "calibration"),
            (None, None, Some(p)) => (p.max_level, "preset"),
            _ => (11, "default"),
        };
        sources.insert("max_level", src);
        let (max_cycles, src) = match (self.max_cycles, cal) {
            (Some(c), _) => (c, "option"),
            (None, Some(c)) => (c.max_cycles, "calibration"),
            _ => (1.0, "default"),
        };
        sources.insert("max_cycles", src);
        let (svd_rank, src) = match (&self.svd_rank, cal) {
            (Some(r), _) => (r.clone(), "option"),
            (None, Some(c)) => (c.rank_rule.clone(), "calibration"),
            _ => ("0".to_string(), "default"),
        };
        sources.insert("svd_rank", src);
        let rank = Rank::parse(&svd_rank)?;
        let (modes, src) = match (self.exact, cal) {
            (true, _) => (ModeKind::Exact, "option"),
            (false, Some(c)) if c.modes == "exact" => (ModeKind::Exact, "calibration"),
            (false, Some(_)) => (ModeKind::Projected, "calibration"),
            _ => (ModeKind::Projected, "default"),
        };
        sources.insert("modes", src);
        let (snapshot, src) = match (self.snapshot, cal) {
            (Some(s), _) => (s, "option"),
            (None, Some(c)) => (c.snapshot, "calibration"),
            _ => (0, "default"),
        };
        sources.insert("snapshot", src);
        if snapshot >= window - delay {
            bail!(
                "--snapshot {snapshot} is out of range: the embedding has {} snapshots (0 to {})",
                window - delay,
                window - delay - 1
            );
        }
        let (teeth, src) = match (self.teeth, cal, &preset) {
            (Some(t), _, _) => (t, "option"),
            (None, Some(c), _) => (c.teeth, "calibration"),
            (None, None, Some(p)) => (p.teeth, "preset"),
            _ => (16, "default"),
        };
        sources.insert("teeth", src);
        let (engine, src) = match (&self.engine, cal) {
            (Some(e), _) => (e.clone(), "option"),
            (None, Some(c)) if engines::by_name(&c.engine).is_some() => {
                (c.engine.clone(), "calibration")
            }
            _ => (engines::DEFAULT.to_string(), "default"),
        };
        sources.insert("engine", src);
        let (dt, dt_source) = match (self.dt, self.fs, signal.sample_interval()) {
            (Some(dt), _, _) => (Some(dt), "--dt".to_string()),
            (None, Some(fs), _) => (Some(1.0 / fs), "--fs".to_string()),
            (None, None, Some(dt)) => (
                Some(dt),
                if signal.sample_rate.is_some() {
                    "file's sample rate".to_string()
                } else {
                    "t column".to_string()
                },
            ),
            _ => match (cal.and_then(|c| c.sample_interval), &preset) {
                (Some(dt), _) => (Some(dt), "calibration".to_string()),
                (None, Some(p)) if p.sample_interval.is_some() => {
                    (p.sample_interval, format!("preset {}", p.name))
                }
                _ => (None, "none (per sample)".to_string()),
            },
        };
        let (samples_per_rev, src) = match (self.samples_per_rev, self.deg_per_sample) {
            (Some(s), _) => (Some(s), "option"),
            (None, Some(r)) => (Some(360.0 / r), "option"),
            _ if signal.angle_deg.is_some() => (None, "input"),
            _ => match (cal.and_then(|c| c.samples_per_rev), &preset) {
                (Some(s), _) => (Some(s), "calibration"),
                (None, Some(p)) if p.samples_per_rev.is_some() => (p.samples_per_rev, "preset"),
                _ => (None, "estimated"),
            },
        };
        sources.insert("samples_per_rev", src);
        Ok(Protocol {
            options: DetectOptions {
                delay: Some(delay),
                max_level,
                max_cycles,
                rank,
                modes,
                snapshot,
                dt: dt.unwrap_or(1.0),
                components: false,
            },
            max_level_requested: max_level,
            svd_rank,
            window,
            hop,
            engine,
            dt,
            dt_source,
            samples_per_rev,
            deg_per_sample: self.deg_per_sample,
            teeth,
            sources,
        })
    }
}

impl Protocol {
    /// The delay.
    pub fn delay(&self) -> usize {
        self.options.delay.unwrap_or(0)
    }

    /// The configuration of one window's run: `samples_per_rev` is the one
    /// the index used when it was known (given, or from the angle column),
    /// `effective_max_level` the level after PyDMD's cap.
    pub fn configuration(
        &self,
        samples: usize,
        effective_max_level: usize,
        samples_per_rev: Option<f64>,
    ) -> Configuration {
        Configuration {
            sample_interval: self.dt,
            samples,
            delay: self.delay(),
            max_level: effective_max_level,
            max_cycles: self.options.max_cycles,
            rank_rule: rank_spelling(self.options.rank),
            modes: format!("{:?}", self.options.modes).to_lowercase(),
            snapshot: self.options.snapshot,
            samples_per_rev,
            teeth: self.teeth,
            engine: self.engine.clone(),
            detector: crate::detection::configuration::DETECTOR_VERSION.to_string(),
        }
    }

    /// The deepest level the mrDMD will use for a window of `samples`.
    pub fn effective_max_level(&self, samples: usize) -> usize {
        mrdmd::mrdmd::effective_max_level(samples - self.delay(), self.max_level_requested)
            .map(|(l, _)| l)
            .unwrap_or(self.max_level_requested)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal(n: usize, columns: &[&str]) -> Signal {
        Signal {
            path: "test.csv".into(),
            format: crate::io::Format::Csv,
            values: vec![0.0; n],
            name: columns[0].into(),
            index: 0,
            columns: columns.iter().map(|c| c.to_string()).collect(),
            t: None,
            angle_deg: None,
            sample_rate: None,
        }
    }

    #[test]
    fn the_gfd_preset_sets_the_real_data_protocol() {
        let args = ProtocolArgs {
            preset: Some("gfd-30hz".into()),
            ..Default::default()
        };
        let p = preset("gfd-30hz").unwrap();
        assert_eq!(p.column, Some("a4"));
        let prot = args.resolve(&signal(88_000, &["a4"]), None).unwrap();
        assert_eq!((prot.window, prot.hop, prot.delay()), (17240, 17240, 2155));
        assert_eq!(prot.max_level_requested, 8);
        assert_eq!(prot.samples_per_rev, Some(431.0));
        assert_eq!(prot.teeth, 32);
        assert_eq!(prot.sources["window"], "preset");
        // an option overrides the preset
        let args = ProtocolArgs {
            preset: Some("gfd-30hz".into()),
            delay: Some(1293),
            ..Default::default()
        };
        let prot = args.resolve(&signal(88_000, &["a4"]), None).unwrap();
        assert_eq!((prot.delay(), prot.sources["delay"]), (1293, "option"));
    }

    #[test]
    fn settings_come_from_option_then_calibration_then_preset_then_default() {
        let cal = Configuration {
            sample_interval: Some(0.5),
            samples: 1000,
            delay: 700,
            max_level: 5,
            max_cycles: 2.0,
            rank_rule: "fixed:12".into(),
            modes: "exact".into(),
            snapshot: 1,
            samples_per_rev: Some(300.0),
            teeth: 20,
            engine: "dense".into(),
            detector: crate::detection::configuration::DETECTOR_VERSION.into(),
        };
        let args = ProtocolArgs {
            max_level: Some(4),
            ..Default::default()
        };
        let p = args.resolve(&signal(5000, &["acc"]), Some(&cal)).unwrap();
        assert_eq!((p.window, p.delay(), p.max_level_requested), (1000, 700, 4));
        assert_eq!(p.options.max_cycles, 2.0);
        assert_eq!(p.options.rank, Rank::Fixed(12));
        assert_eq!(p.options.modes, ModeKind::Exact);
        assert_eq!(
            (p.options.snapshot, p.teeth, p.engine.as_str()),
            (1, 20, "dense")
        );
        assert_eq!((p.samples_per_rev, p.dt), (Some(300.0), Some(0.5)));
        assert_eq!(p.sources["max_level"], "option");
        assert_eq!(p.sources["delay"], "calibration");
        let d = ProtocolArgs::default()
            .resolve(&signal(40201, &["acc"]), None)
            .unwrap();
        assert_eq!(
            (d.window, d.delay(), d.max_level_requested),
            (40201, 32000, 11)
        );
        assert_eq!(d.sources["delay"], "default");
        // a window longer than the recording is refused when asked for
        let long = ProtocolArgs {
            window: Some(6000),
            ..Default::default()
        };
        let e = long.resolve(&signal(5000, &["acc"]), None).unwrap_err();
        assert!(e
            .to_string()
            .contains("--window 6000 is longer than the recording"));
        assert!(preset("nope")
            .unwrap_err()
            .to_string()
            .contains("known presets: paper, gfd-30hz, phm09-spur-30hz-high"));
    }
}
