//! The measured comparison of the four methods (issue 7): every method's
//! damage index on the simulator's 18-scenario grid (paper appendix A), with
//! many seeds of the wind turbulence, calibrated on held-out healthy seeds.
//!
//! # Protocol
//! For each operating condition (excitation setting e ∈ {1,2,3}, mean wind
//! w ∈ {5, 13} m/s):
//! - `calibration_seeds` healthy recordings (turbulence seeds 10000 + i) set
//!   each method's threshold for the false-alarm rate α
//!   ([`crate::detection::calibrate`], one threshold per condition and method:
//!   a monitoring system calibrates per operating bin);
//! - `seeds` healthy test recordings (seeds 0..) measure the false-alarm
//!   rate actually obtained;
//! - for each severity s ∈ {0.10, 0.13, 0.16} (one grid scenario each),
//!   `seeds` cracked recordings with the same seeds 0.. (so a cracked
//!   recording and its healthy twin see the same wind) give the detection
//!   rate, the ROC AUC against the healthy test recordings of the condition,
//!   and the error of the located crack angle (true 67°, i.e. 67°, 427°, 787°
//!   of the cumulative angle).
//!
//! The healthy recordings of a condition are shared by its three severities
//! (they do not depend on the severity). Each recording is the simulator's
//! 40201-sample signal (Δt = 0.015) taken every `decimate`-th sample
//! (default 4: 10051 samples at Δt = 0.06, the same 3 revolutions, 837.8/4 ≈
//! 209 samples per mesh period, the 5° crack window ≈ 47 samples; the mrDMD
//! delay keeps the paper's fraction, d = 8000, so r_0 still covers 860°);
//! every method sees the same samples. Measured: at `decimate` 8 the mrDMD
//! AUC on 8 + 8 recordings of grid-e1-s13-w13 drops from 0.98 to 0.69, so 4
//! is the coarsest step that keeps the crack. The paper's own scale
//! (`decimate` 1)
//! costs about 300 s of mrDMD per recording on a 2-core machine.

use std::collections::BTreeMap;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::detection::baselines;
use crate::detection::calibrate::Calibration;
use crate::detection::mrdmd_index::{self, angular_distance, IndexOptions};
use crate::detection::roc;
use crate::detection::{GearContext, Indicator, Method};
use crate::pipeline::{self, DetectOptions};
use gearsim::load::WindLoad;
use gearsim::model::Excitation;
use gearsim::scenario::{Load, Scenario};
use mrdmd::TimeDelayMrdmd;

/// The true crack angle on the gear (start of the cracked-tooth window).
pub const CRACK_ANGLE_DEG: f64 = 67.0;
/// Seeds of the calibration recordings start here.
pub const CALIBRATION_SEED_BASE: u64 = 10_000;

/// Parameters of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalConfig {
    /// Healthy test and cracked seeds per scenario.
    pub seeds: usize,
    /// Healthy calibration seeds per condition.
    pub calibration_seeds: usize,
    /// Take every `decimate`-th simulator sample.
    pub decimate: usize,
    /// Target false-alarm rate α.
    pub false_alarm_rate: f64,
    /// Excitation settings (1, 2, 3).
    pub excitations: Vec<u32>,
    /// Mean wind speeds (m/s).
    pub winds: Vec<f64>,
    /// Crack severities.
    pub severities: Vec<f64>,
    /// Methods to evaluate.
    pub methods: Vec<Method>,
    /// mrDMD parameters (delay: paper fraction of the decimated length).
    #[serde(skip)]
    pub detect: DetectOptions,
    /// The mrDMD engine's name.
    pub engine: String,
    /// Event and index options of the mrDMD detector.
    #[serde(skip)]
    pub index: IndexOptions,
}

impl EvalConfig {
    /// The detector configuration of every mrDMD run of this evaluation
    /// (the simulator's 40201 samples taken every `decimate`-th, the
    /// simulator gear's revolution, the evaluation's engine).
    pub fn mrdmd_configuration(&self) -> crate::detection::configuration::Configuration {
        let step = self.decimate.max(1);
        let samples = gearsim::model::PAPER_SAMPLES.div_ceil(step);
        let delay = self
            .detect
            .delay
            .unwrap_or_else(|| pipeline::default_delay(samples));
        let max_level = mrdmd::mrdmd::effective_max_level(samples - delay, self.detect.max_level)
            .map(|(l, _)| l)
            .unwrap_or(self.detect.max_level);
        crate::detection::configuration::Configuration {
            sample_interval: Some(gearsim::model::OUTPUT_STEP * step as f64),
            samples,
            delay,
            max_level,
            max_cycles: self.detect.max_cycles,
            rank_rule: crate::detection::configuration::rank_spelling(self.detect.rank),
            modes: format!("{:?}", self.detect.modes).to_lowercase(),
            snapshot: self.detect.snapshot,
            samples_per_rev: Some(crate::protocol::gearsim_samples_per_rev(step)),
            teeth: gearsim::model::TEETH as usize,
            engine: self.engine.clone(),
            detector: crate::detection::configuration::DETECTOR_VERSION.to_string(),
        }
    }

    /// `cal` recorded as valid for this evaluation's configuration (the
    /// mrDMD calibrations; the baselines' have no detector configuration).
    fn bind(&self, cal: Calibration) -> Calibration {
        if cal.method == Method::Mrdmd {
            cal.for_configuration(self.mrdmd_configuration())
        } else {
            cal
        }
    }
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            seeds: 20,
            calibration_seeds: 19,
            decimate: 4,
            false_alarm_rate: 0.05,
            excitations: vec![1, 2, 3],
            winds: vec![5.0, 13.0],
            severities: gearsim::model::Crack::SEVERITIES.to_vec(),
            methods: Method::ALL.to_vec(),
            detect: DetectOptions::default(),
            engine: crate::engines::DEFAULT.to_string(),
            index: IndexOptions::default(),
        }
    }
}

/// The role of a recording in the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Healthy, sets the threshold.
    Calibration,
    /// Healthy, measures the false-alarm rate.
    Healthy,
    /// Cracked.
    Cracked,
}

/// One simulated recording of the protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    /// Excitation setting.
    pub excitation: u32,
    /// Mean wind (m/s).
    pub wind: f64,
    /// Severity (cracked only).
    pub severity: Option<f64>,
    /// Turbulence seed.
    pub seed: u64,
    /// Role.
    pub role: Role,
}

impl Recording {
    /// The simulator scenario of this recording.
    pub fn scenario(&self) -> Result<Scenario, gearsim::GearsimError> {
        Ok(Scenario {
            excitation: Excitation::from_number(self.excitation)?,
            severity: self.severity,
            load: Load::Wind(WindLoad {
                seed: self.seed,
                ..WindLoad::new(self.wind)
            }),
            ..Scenario::default()
        })
    }
}

/// A method's outcome on one recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The recording.
    pub recording: Recording,
    /// Its indicators, one per evaluated method.
    pub indicators: Vec<Indicator>,
    /// Wall time of the analysis (simulation included), seconds.
    pub seconds: f64,
    /// CPU time of the analysis (simulation included, all threads),
    /// seconds; recorded only when the evaluation runs one recording at a
    /// time (`--threads 1`), where the process's CPU time is this
    /// recording's ([`crate::resources`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_seconds: Option<f64>,
    /// Peak resident memory of the analysis, bytes; recorded, like
    /// [`cpu_seconds`](Self::cpu_seconds), only one recording at a time
    /// (the process's peak is reset before each recording).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_rss_bytes: Option<u64>,
}

/// All recordings of `cfg`, calibration first.
pub fn recordings(cfg: &EvalConfig) -> Vec<Recording> {
    let mut out = Vec::new();
    for &e in &cfg.excitations {
        for &w in &cfg.winds {
            for i in 0..cfg.calibration_seeds {
                out.push(Recording {
                    excitation: e,
                    wind: w,
                    severity: None,
                    seed: CALIBRATION_SEED_BASE + i as u64,
                    role: Role::Calibration,
                });
            }
            for i in 0..cfg.seeds {
                out.push(Recording {
                    excitation: e,
                    wind: w,
                    severity: None,
                    seed: i as u64,
                    role: Role::Healthy,
                });
            }
            for &s in &cfg.severities {
                for i in 0..cfg.seeds {
                    out.push(Recording {
                        excitation: e,
                        wind: w,
                        severity: Some(s),
                        seed: i as u64,
                        role: Role::Cracked,
                    });
                }
            }
        }
    }
    out
}

/// Simulates `rec` and computes the indicators of `cfg.methods`.
pub fn analyse(
    rec: &Recording,
    cfg: &EvalConfig,
    engine: &dyn TimeDelayMrdmd,
) -> anyhow::Result<Outcome> {
    analyse_methods(rec, cfg, &cfg.methods, engine)
}

/// [`analyse`] for the given subset of methods.
pub fn analyse_methods(
    rec: &Recording,
    cfg: &EvalConfig,
    methods: &[Method],
    engine: &dyn TimeDelayMrdmd,
) -> anyhow::Result<Outcome> {
    // one recording at a time: the process's CPU time and peak memory are
    // this recording's
    let alone = rayon::current_num_threads() == 1;
    let peak_reset = alone && crate::resources::reset_peak_rss();
    let cpu0 = crate::resources::cpu_seconds().filter(|_| alone);
    let t0 = Instant::now();
    let out = rec.scenario()?.run()?;
    let step = cfg.decimate.max(1);
    let acc: Vec<f64> = out.signal.acc.iter().step_by(step).copied().collect();
    let angle: Vec<f64> = out.signal.angle_deg.iter().step_by(step).copied().collect();
    let ctx = GearContext::simulator(step, Some(angle.clone()));
    let mut indicators = Vec::new();
    for &m in methods {
        let ind = match m {
            Method::Mrdmd => {
                let det = pipeline::detect(&acc, &cfg.detect, engine)?;
                let len = det.amplitude.len();
                let r_ctx = GearContext {
                    angle_deg: Some(angle[det.snapshot..det.snapshot + len].to_vec()),
                    ..ctx.clone()
                };
                mrdmd_index::mrdmd_indicator(&det.amplitude, &r_ctx, &cfg.index)?.indicator
            }
            Method::Fft => baselines::fft_indicator(&acc, &ctx)?,
            Method::Tsa => baselines::tsa_indicator(&acc, &ctx)?,
            Method::Emd => baselines::emd_indicator(&acc, &ctx)?,
        };
        indicators.push(ind);
    }
    let seconds = t0.elapsed().as_secs_f64();
    Ok(Outcome {
        recording: rec.clone(),
        indicators,
        seconds,
        cpu_seconds: cpu0.and_then(|c0| Some(crate::resources::cpu_seconds()? - c0)),
        peak_rss_bytes: crate::resources::peak_rss().filter(|_| peak_reset),
    })
}

/// Metrics of one method on one set of recordings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Method.
    pub method: Method,
    /// Cracked recordings.
    pub n_cracked: usize,
    /// Healthy test recordings.
    pub n_healthy: usize,
    /// Fraction of cracked recordings above their condition's threshold.
    pub detection_rate: f64,
    /// Fraction of healthy test recordings above it.
    pub false_alarm_rate: f64,
    /// ROC AUC, healthy test vs cracked (mean over scenarios for pooled rows).
    pub auc: f64,
    /// Smallest per-scenario AUC (pooled rows).
    pub auc_min: f64,
    /// Median |located − 67°| over cracked recordings (degrees), if the
    /// method locates.
    pub angle_error_median: Option<f64>,
    /// Fraction of cracked recordings located within ±5°.
    pub located_within_5deg: Option<f64>,
}

impl Metrics {
    /// The healthy test recordings above the threshold, recovered from the
    /// rate (`k/n` exactly), and the exact (Clopper–Pearson) 95 % interval
    /// of the false-alarm rate they measure; `None` without healthy test
    /// recordings.
    pub fn false_alarm_interval(&self) -> Option<(usize, (f64, f64))> {
        if self.n_healthy == 0 || self.false_alarm_rate.is_nan() {
            return None;
        }
        let k = (self.false_alarm_rate * self.n_healthy as f64).round() as usize;
        Some((k, clopper_pearson(k, self.n_healthy, 0.95)))
    }
}

/// `P(X ≤ k)` for `X ~ Binomial(n, p)`, summed in log space term by term
/// (`n` up to a few thousand recordings).
fn binomial_cdf(k: usize, n: usize, p: f64) -> f64 {
    if p <= 0.0 {
        return 1.0;
    }
    if p >= 1.0 {
        return if k >= n { 1.0 } else { 0.0 };
    }
    let (lp, lq) = (p.ln(), (-p).ln_1p());
    let mut ln_choose = 0.0;
    let mut sum = 0.0;
    for i in 0..=k.min(n) {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64 / i as f64).ln();
        }
        sum += (ln_choose + i as f64 * lp + (n - i) as f64 * lq).exp();
    }
    sum.min(1.0)
}

/// The exact (Clopper–Pearson) two-sided interval of a binomial
/// proportion at confidence `level`, for `k` successes in `n` trials: the
/// `p` with `P(X ≥ k; p) = (1 − level)/2` and `P(X ≤ k; p) = (1 −
/// level)/2` (`0` for `k = 0`, `1` for `k = n`), by bisection on the
/// binomial tail (monotone in `p`); scipy's `binomtest(k, n)
/// .proportion_ci(method="exact")`. Hand-written: a beta quantile is the
/// only thing it needs, not worth a statistics crate.
pub fn clopper_pearson(k: usize, n: usize, level: f64) -> (f64, f64) {
    assert!(n > 0 && k <= n, "{k} of {n}");
    let tail = 0.5 * (1.0 - level);
    // the root of a function of p that decreases from + to −
    let root = |f: &dyn Fn(f64) -> f64| {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if f(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    // P(X ≥ k; p) = 1 − P(X ≤ k − 1; p) grows with p
    let lower = if k == 0 {
        0.0
    } else {
        root(&|p| tail - (1.0 - binomial_cdf(k - 1, n, p)))
    };
    // P(X ≤ k; p) falls with p
    let upper = if k == n {
        1.0
    } else {
        root(&|p| binomial_cdf(k, n, p) - tail)
    };
    (lower, upper)
}

/// Per-scenario and pooled results of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Configuration.
    pub config: EvalConfig,
    /// Per grid scenario (name `grid-e{e}-s{s}-w{w}`) and method.
    pub scenarios: BTreeMap<String, Vec<Metrics>>,
    /// Per wind speed and method, pooled over excitations and severities.
    pub by_wind: BTreeMap<String, Vec<Metrics>>,
    /// Thresholds per condition `e{e}-w{w}` and method.
    pub thresholds: BTreeMap<String, Vec<Calibration>>,
    /// Pooled calibration per method over all conditions (for `detect
    /// --calibration`).
    pub pooled_calibration: Vec<Calibration>,
    /// Total wall time (s) and per-recording median (s).
    pub wall_seconds: f64,
    /// Median per-recording time.
    pub median_recording_seconds: f64,
}

fn condition_key(e: u32, w: f64) -> String {
    format!("e{e}-w{}", w as u32)
}

/// `grid-e1-s13-w5` style names, as [`gearsim::scenario::scenario_grid`].
pub fn scenario_name(e: u32, s: f64, w: f64) -> String {
    format!("grid-e{e}-s{:02}-w{}", (s * 100.0).round() as u32, w as u32)
}

fn index_of(o: &Outcome, m: Method) -> Option<&Indicator> {
    o.indicators.iter().find(|i| i.method == m)
}

/// Median of `v` (`None` when empty): [`sigproc::stats::median`].
fn median(v: Vec<f64>) -> Option<f64> {
    sigproc::stats::median(&v).ok()
}

/// Summarises `outcomes` (all recordings of `cfg`) into an [`Evaluation`].
pub fn summarise(
    cfg: &EvalConfig,
    outcomes: &[Outcome],
    wall_seconds: f64,
) -> anyhow::Result<Evaluation> {
    let alpha = cfg.false_alarm_rate;
    let mut thresholds: BTreeMap<String, Vec<Calibration>> = BTreeMap::new();
    let mut scenarios = BTreeMap::new();
    let mut by_wind = BTreeMap::new();
    let select = |e: u32, w: f64, role: Role, s: Option<f64>| -> Vec<&Outcome> {
        outcomes
            .iter()
            .filter(|o| {
                let r = &o.recording;
                r.excitation == e
                    && r.wind == w
                    && r.role == role
                    && (s.is_none() || r.severity == s)
            })
            .collect()
    };
    let values = |set: &[&Outcome], m: Method| -> Vec<f64> {
        set.iter()
            .filter_map(|o| index_of(o, m).map(|i| i.damage_index))
            .collect()
    };
    for &e in &cfg.excitations {
        for &w in &cfg.winds {
            let cal = select(e, w, Role::Calibration, None);
            let mut cals = Vec::new();
            for &m in &cfg.methods {
                cals.push(cfg.bind(Calibration::from_healthy(
                    m,
                    &values(&cal, m),
                    alpha,
                    format!(
                        "simulator: excitation {e}, wind {w} m/s, {} healthy seeds from {CALIBRATION_SEED_BASE}, every {}th sample",
                        cal.len(),
                        cfg.decimate
                    ),
                )?));
            }
            thresholds.insert(condition_key(e, w), cals);
        }
    }
    // per scenario
    struct Acc {
        cracked_above: usize,
        cracked: usize,
        healthy_above: usize,
        healthy: usize,
        aucs: Vec<f64>,
        errors: Vec<f64>,
    }
    let mut pooled: BTreeMap<(u64, Method), Acc> = BTreeMap::new();
    for &e in &cfg.excitations {
        for &w in &cfg.winds {
            let healthy = select(e, w, Role::Healthy, None);
            let cals = &thresholds[&condition_key(e, w)];
            for &s in &cfg.severities {
                let cracked = select(e, w, Role::Cracked, Some(s));
                let mut rows = Vec::new();
                for (mi, &m) in cfg.methods.iter().enumerate() {
                    let cal = &cals[mi];
                    let h = values(&healthy, m);
                    let c = values(&cracked, m);
                    let auc = if h.is_empty() || c.is_empty() {
                        f64::NAN
                    } else {
                        roc::auc(&h, &c)?
                    };
                    let above = |v: &[f64]| v.iter().filter(|&&x| x > cal.threshold).count();
                    let errors: Vec<f64> = cracked
                        .iter()
                        .filter_map(|o| index_of(o, m)?.location_deg)
                        .map(|a| angular_distance(a, CRACK_ANGLE_DEG))
                        .collect();
                    let rate = |k: usize, n: usize| {
                        if n == 0 {
                            f64::NAN
                        } else {
                            k as f64 / n as f64
                        }
                    };
                    rows.push(Metrics {
                        method: m,
                        n_cracked: c.len(),
                        n_healthy: h.len(),
                        detection_rate: rate(above(&c), c.len()),
                        false_alarm_rate: rate(above(&h), h.len()),
                        auc,
                        auc_min: auc,
                        angle_error_median: median(errors.clone()),
                        located_within_5deg: (!errors.is_empty()).then(|| {
                            errors.iter().filter(|&&d| d <= 5.0).count() as f64
                                / errors.len() as f64
                        }),
                    });
                    let acc = pooled.entry(((w * 1000.0) as u64, m)).or_insert(Acc {
                        cracked_above: 0,
                        cracked: 0,
                        healthy_above: 0,
                        healthy: 0,
                        aucs: Vec::new(),
                        errors: Vec::new(),
                    });
                    acc.cracked_above += above(&c);
                    acc.cracked += c.len();
                    // each condition's healthy set counts once, not per severity
                    if s == cfg.severities[0] {
                        acc.healthy_above += above(&h);
                        acc.healthy += h.len();
                    }
                    acc.aucs.push(auc);
                    acc.errors.extend(errors);
                }
                scenarios.insert(scenario_name(e, s, w), rows);
            }
        }
    }
    for &w in &cfg.winds {
        let mut rows = Vec::new();
        for &m in &cfg.methods {
            let a = &pooled[&((w * 1000.0) as u64, m)];
            let n_auc = a.aucs.len().max(1) as f64;
            rows.push(Metrics {
                method: m,
                n_cracked: a.cracked,
                n_healthy: a.healthy,
                detection_rate: a.cracked_above as f64 / a.cracked.max(1) as f64,
                false_alarm_rate: a.healthy_above as f64 / a.healthy.max(1) as f64,
                auc: a.aucs.iter().sum::<f64>() / n_auc,
                auc_min: a.aucs.iter().cloned().fold(f64::INFINITY, f64::min),
                angle_error_median: median(a.errors.clone()),
                located_within_5deg: (!a.errors.is_empty()).then(|| {
                    a.errors.iter().filter(|&&d| d <= 5.0).count() as f64 / a.errors.len() as f64
                }),
            });
        }
        by_wind.insert(format!("{} m/s", w), rows);
    }
    let pooled_calibration = pooled_calibrations(cfg, outcomes);
    Ok(Evaluation {
        config: cfg.clone(),
        scenarios,
        by_wind,
        thresholds,
        pooled_calibration,
        wall_seconds,
        median_recording_seconds: median(outcomes.iter().map(|o| o.seconds).collect())
            .unwrap_or(0.0),
    })
}

/// Each method's calibration from every healthy calibration recording of
/// `outcomes`, pooled over the operating conditions and bound to `cfg`'s
/// configuration (`calibration-<method>.json`); a method whose recordings
/// are too few for `cfg`'s false-alarm rate has none.
pub fn pooled_calibrations(cfg: &EvalConfig, outcomes: &[Outcome]) -> Vec<Calibration> {
    let sampling = if cfg.decimate <= 1 {
        "at the full rate".to_string()
    } else {
        format!("every {}th sample", cfg.decimate)
    };
    let mut pooled = Vec::new();
    for &m in &cfg.methods {
        let all: Vec<f64> = outcomes
            .iter()
            .filter(|o| o.recording.role == Role::Calibration)
            .filter_map(|o| index_of(o, m).map(|i| i.damage_index))
            .collect();
        if let Ok(c) = Calibration::from_healthy(
            m,
            &all,
            cfg.false_alarm_rate,
            format!(
                "simulator: all {} healthy calibration recordings (excitations {:?}, winds {:?} m/s), {sampling}",
                all.len(),
                cfg.excitations,
                cfg.winds,
            ),
        ) {
            pooled.push(cfg.bind(c));
        }
    }
    pooled
}

/// Runs every recording of `cfg` on the rayon pool, calling `tick` after
/// each; the outcomes come back in [`recordings`] order. Indicators already
/// in `reuse` (same recording, same method — from an earlier run with the
/// same detector settings) are taken from there instead of recomputed.
///
/// `finished` is called with every outcome computed here (not the reused
/// ones) as soon as it exists, so that the caller can keep it (the
/// command's checkpoint file). A recording that fails does not stop the
/// others: every recording is attempted, and the first error is returned
/// after all of them.
pub fn run(
    cfg: &EvalConfig,
    engine: &dyn TimeDelayMrdmd,
    reuse: &[Outcome],
    tick: &(dyn Fn() + Sync),
    finished: &(dyn Fn(&Outcome) + Sync),
) -> anyhow::Result<Vec<Outcome>> {
    run_recordings(cfg, &recordings(cfg), engine, reuse, tick, finished)
}

/// [`run`] on some of `cfg`'s recordings (`evaluate --shard`), in their
/// order.
pub fn run_recordings(
    cfg: &EvalConfig,
    recs: &[Recording],
    engine: &dyn TimeDelayMrdmd,
    reuse: &[Outcome],
    tick: &(dyn Fn() + Sync),
    finished: &(dyn Fn(&Outcome) + Sync),
) -> anyhow::Result<Vec<Outcome>> {
    let all: Vec<anyhow::Result<Outcome>> = recs
        .par_iter()
        .map(|r| {
            // each method's indicator from the first earlier outcome that
            // has it: a recording may be in both `--reuse` and the
            // checkpoint, or twice in a checkpoint merged from two runs
            let mut earlier: Vec<&Outcome> = Vec::new();
            let mut known: Vec<Indicator> = Vec::new();
            for o in reuse.iter().filter(|o| &o.recording == r) {
                let new: Vec<Indicator> = o
                    .indicators
                    .iter()
                    .filter(|i| {
                        cfg.methods.contains(&i.method)
                            && !known.iter().any(|k| k.method == i.method)
                    })
                    .cloned()
                    .collect();
                if !new.is_empty() {
                    earlier.push(o);
                    known.extend(new);
                }
            }
            let missing: Vec<Method> = cfg
                .methods
                .iter()
                .copied()
                .filter(|m| !known.iter().any(|i| i.method == *m))
                .collect();
            let o = if missing.is_empty() {
                // every method's indicator is from earlier runs: so is the
                // cost (summed over them; the peak is the largest)
                Ok(Outcome {
                    recording: r.clone(),
                    indicators: Vec::new(),
                    seconds: earlier.iter().map(|o| o.seconds).sum(),
                    cpu_seconds: earlier.iter().map(|o| o.cpu_seconds).sum(),
                    peak_rss_bytes: earlier.iter().map(|o| o.peak_rss_bytes).max().flatten(),
                })
            } else {
                let o = analyse_methods(r, cfg, &missing, engine);
                if let Ok(o) = &o {
                    finished(o);
                }
                o
            };
            tick();
            let mut o = o.map_err(|e| {
                e.context(format!(
                    "recording excitation {}, wind {} m/s, severity {:?}, seed {}",
                    r.excitation, r.wind, r.severity, r.seed
                ))
            })?;
            o.indicators.extend(known);
            o.indicators
                .sort_by_key(|i| cfg.methods.iter().position(|m| *m == i.method));
            Ok(o)
        })
        .collect();
    let failed = all.iter().filter(|o| o.is_err()).count();
    let mut out = Vec::with_capacity(all.len());
    for o in all {
        match o {
            Ok(o) => out.push(o),
            Err(e) => {
                return Err(e.context(format!(
                    "{failed} of {} recordings failed; the others are kept in the checkpoint",
                    recs.len()
                )))
            }
        }
    }
    Ok(out)
}

/// One line of an evaluation's checkpoint (`outcomes.partial.jsonl`): an
/// outcome and the configuration it was computed under (outcomes of
/// another configuration are not reused).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointLine {
    /// [`EvalConfig::fingerprint`] of the run that computed it.
    pub fingerprint: String,
    /// The outcome.
    pub outcome: Outcome,
}

impl EvalConfig {
    /// What an outcome depends on besides its recording: the mrDMD
    /// configuration (sample step, delay, levels, rank rule, engine, index
    /// version) — the baselines depend on the sample step only, which it
    /// contains.
    pub fn fingerprint(&self) -> String {
        serde_json::to_string(&self.mrdmd_configuration()).unwrap_or_default()
    }
}

/// The outcomes of a checkpoint file's lines whose fingerprint is `fp`
/// (an unreadable last line, from a run killed while writing it, is
/// skipped), and how many lines were skipped.
pub fn read_checkpoint(text: &str, fp: &str) -> (Vec<Outcome>, usize) {
    let mut out = Vec::new();
    let mut skipped = 0;
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        match serde_json::from_str::<CheckpointLine>(line) {
            Ok(c) if c.fingerprint == fp => out.push(c.outcome),
            _ => skipped += 1,
        }
    }
    (out, skipped)
}

/// `0.42` as `42 %` (`–` for NaN).
fn pct(v: f64) -> String {
    if v.is_nan() {
        "–".to_string()
    } else {
        format!("{:.0} %", 100.0 * v)
    }
}

/// The cells of one headline row: wind, method, AUC mean / min, detection
/// rate, measured false alarms, median angle error, located within ±5°.
fn metrics_cells(wind: &str, m: &Metrics) -> Vec<String> {
    vec![
        wind.to_string(),
        m.method.name().to_string(),
        format!("{:.3} / {:.3}", m.auc, m.auc_min),
        pct(m.detection_rate),
        match m.false_alarm_interval() {
            Some((k, (lo, hi))) => format!(
                "{} ({k}/{}; 95 % interval {:.1}–{:.1} %)",
                pct(m.false_alarm_rate),
                m.n_healthy,
                100.0 * lo,
                100.0 * hi
            ),
            None => pct(m.false_alarm_rate),
        },
        m.angle_error_median
            .map(|v| format!("{v:.1}°"))
            .unwrap_or_else(|| "–".into()),
        m.located_within_5deg.map(pct).unwrap_or_else(|| "–".into()),
    ]
}

/// The headline table (per wind speed and method) as Markdown.
pub fn markdown_table(ev: &Evaluation) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "| wind | method | AUC (mean / min over scenarios) | detection rate at α = {} | false alarms (measured) | median angle error | located within ±5° |\n|---|---|---|---|---|---|---|\n",
        ev.config.false_alarm_rate
    ));
    for (w, rows) in &ev.by_wind {
        for m in rows {
            s.push_str(&format!("| {} |\n", metrics_cells(w, m).join(" | ")));
        }
    }
    s
}

/// The per-scenario table as Markdown (AUC and detection rate per method).
pub fn markdown_scenarios(ev: &Evaluation) -> String {
    let methods = &ev.config.methods;
    let mut s = String::from("| scenario |");
    for m in methods {
        s.push_str(&format!(" {} AUC | {} det. |", m.name(), m.name()));
    }
    s.push('\n');
    s.push_str("|---|");
    for _ in methods {
        s.push_str("---|---|");
    }
    s.push('\n');
    for (name, rows) in &ev.scenarios {
        s.push_str(&format!("| {name} |"));
        for m in rows {
            s.push_str(&format!(
                " {:.3} | {:.0} % |",
                m.auc,
                100.0 * m.detection_rate
            ));
        }
        s.push('\n');
    }
    s
}

/// The `q`-quantile (`0 ≤ q ≤ 1`) of `v` by the nearest rank
/// (`⌈q n⌉`-th smallest; the largest for `q = 1`); `None` when empty.
fn nearest_rank(v: &mut [f64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    Some(v[k - 1])
}

/// What the recordings cost, per wind speed and role, as Markdown: wall
/// time, CPU time and peak resident memory, each as median / 90th
/// percentile (nearest rank) / worst over the recordings that have it
/// (CPU and memory are recorded only one recording at a time,
/// [`Outcome::cpu_seconds`]). The population benchmark of the engine at the
/// evaluation's scale.
pub fn markdown_cost(outcomes: &[Outcome]) -> String {
    let mut groups: BTreeMap<(u64, u8), Vec<&Outcome>> = BTreeMap::new();
    for o in outcomes {
        let role = match o.recording.role {
            Role::Calibration => 0,
            Role::Healthy => 1,
            Role::Cracked => 2,
        };
        groups
            .entry(((o.recording.wind * 1000.0).round() as u64, role))
            .or_default()
            .push(o);
    }
    let three = |mut v: Vec<f64>, unit: &dyn Fn(f64) -> String| -> String {
        let n = v.len();
        match (
            nearest_rank(&mut v, 0.5),
            nearest_rank(&mut v, 0.9),
            nearest_rank(&mut v, 1.0),
        ) {
            (Some(a), Some(b), Some(c)) => format!("{} / {} / {} ({n})", unit(a), unit(b), unit(c)),
            _ => "–".to_string(),
        }
    };
    let secs = |x: f64| format!("{x:.0} s");
    let gb = |x: f64| format!("{:.2} GB", x / 1e9);
    let mut s = String::from(
        "| wind | role | recordings | wall time (median / p90 / worst) | CPU time | peak memory |\n|---|---|---|---|---|---|\n",
    );
    for ((w, role), os) in &groups {
        let role = ["calibration (healthy)", "healthy", "cracked"][*role as usize];
        s.push_str(&format!(
            "| {} m/s | {role} | {} | {} | {} | {} |\n",
            *w as f64 / 1000.0,
            os.len(),
            three(os.iter().map(|o| o.seconds).collect(), &secs),
            three(os.iter().filter_map(|o| o.cpu_seconds).collect(), &secs),
            three(
                os.iter()
                    .filter_map(|o| o.peak_rss_bytes)
                    .map(|b| b as f64)
                    .collect(),
                &gb
            ),
        ));
    }
    s
}

/// The headline of the evaluation recorded in the repository
/// (`assets/evaluation-headline.json`, cut from the `evaluation.json` of the
/// run the README cites), for the demo report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedHeadline {
    /// The command that produced it.
    pub command: String,
    /// Machine and date.
    pub machine: String,
    /// Recordings and wall time.
    pub recordings: usize,
    /// Wall time of the run (s).
    pub wall_seconds: f64,
    /// False-alarm rate of the thresholds.
    pub false_alarm_rate: f64,
    /// Per wind speed, the rows of [`Evaluation::by_wind`].
    pub by_wind: BTreeMap<String, Vec<Metrics>>,
}

/// The recorded headline (see [`RecordedHeadline`]).
pub fn recorded_headline() -> anyhow::Result<RecordedHeadline> {
    Ok(serde_json::from_str(include_str!(
        "../assets/evaluation-headline.json"
    ))?)
}

/// The recorded headline as a report table.
pub fn recorded_headline_table() -> anyhow::Result<crate::report::Table> {
    let h = recorded_headline()?;
    let mut rows = Vec::new();
    for (w, ms) in &h.by_wind {
        for m in ms {
            rows.push(metrics_cells(w, m));
        }
    }
    Ok(crate::report::Table {
        caption: format!(
            "Calibrated detection on the 18-scenario grid (recorded, not recomputed by the demo): `{}`, {} recordings, {:.0} min on {}",
            h.command,
            h.recordings,
            h.wall_seconds / 60.0,
            h.machine
        ),
        header: [
            "wind",
            "method",
            "AUC mean / min",
            &format!("detection rate at α = {}", h.false_alarm_rate),
            "false alarms (measured)",
            "median angle error",
            "within ±5°",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_recorded_headline_parses_into_a_table() {
        let t = recorded_headline_table().unwrap();
        assert_eq!(t.rows.len(), 8);
        assert!(t.rows.iter().all(|r| r.len() == t.header.len()));
        assert!(t.rows.iter().any(|r| r[1] == "mrdmd"));
    }

    /// Known answers: scipy 1.x `binomtest(k, n).proportion_ci(
    /// confidence_level=0.95, method="exact")`, and the closed forms at
    /// `k = 0` (`1 − 0.025^{1/n}`) and `k = n`. Bisection to the last
    /// bits, so `10⁻¹²` is the beta quantile's own accuracy with margin.
    #[test]
    fn clopper_pearson_is_scipys_exact_interval() {
        let known = [
            (3, 40, 0.015742179851041527, 0.20386474873289898),
            (1, 20, 0.0012650894979560339, 0.24873276277202772),
            (6, 60, 0.03759126910832449, 0.2050577367084333),
            (12, 100, 0.06356890256102586, 0.20023568362003882),
            (2, 40, 0.006113646599346682, 0.16919686395941763),
            (0, 40, 0.0, 0.08809730287880335),
            (40, 40, 0.9119026971211966, 1.0),
        ];
        for (k, n, lo, hi) in known {
            let (a, b) = clopper_pearson(k, n, 0.95);
            assert!((a - lo).abs() < 1e-12, "{k}/{n}: {a} against {lo}");
            assert!((b - hi).abs() < 1e-12, "{k}/{n}: {b} against {hi}");
        }
        for n in [1usize, 7, 19, 200] {
            let (_, b) = clopper_pearson(0, n, 0.95);
            let closed = 1.0 - 0.025f64.powf(1.0 / n as f64);
            assert!((b - closed).abs() < 1e-12, "{n}: {b} against {closed}");
        }
        // the interval holds the rate and narrows with n
        let (a1, b1) = clopper_pearson(2, 40, 0.95);
        let (a2, b2) = clopper_pearson(20, 400, 0.95);
        assert!(a1 < 0.05 && 0.05 < b1 && a2 > a1 && b2 < b1);
    }

    #[test]
    fn the_headline_row_states_the_false_alarms_and_their_interval() {
        let m = Metrics {
            method: Method::Mrdmd,
            n_cracked: 40,
            n_healthy: 40,
            detection_rate: 1.0,
            false_alarm_rate: 2.0 / 40.0,
            auc: 1.0,
            auc_min: 1.0,
            angle_error_median: Some(1.0),
            located_within_5deg: Some(1.0),
        };
        let cells = metrics_cells("5 m/s", &m);
        assert_eq!(cells[4], "5 % (2/40; 95 % interval 0.6–16.9 %)");
    }

    #[test]
    fn protocol_counts_and_pairing() {
        let cfg = EvalConfig {
            seeds: 3,
            calibration_seeds: 2,
            ..EvalConfig::default()
        };
        let recs = recordings(&cfg);
        // 6 conditions × (2 calibration + 3 healthy + 3 severities × 3 cracked)
        assert_eq!(recs.len(), 6 * (2 + 3 + 9));
        let cal_seeds: Vec<u64> = recs
            .iter()
            .filter(|r| r.role == Role::Calibration)
            .map(|r| r.seed)
            .collect();
        assert!(cal_seeds.iter().all(|&s| s >= CALIBRATION_SEED_BASE));
        // cracked seeds are the healthy test seeds
        let test: Vec<u64> = recs
            .iter()
            .filter(|r| r.role == Role::Healthy && r.excitation == 1 && r.wind == 5.0)
            .map(|r| r.seed)
            .collect();
        let cracked: Vec<u64> = recs
            .iter()
            .filter(|r| {
                r.role == Role::Cracked
                    && r.excitation == 1
                    && r.wind == 5.0
                    && r.severity == Some(0.13)
            })
            .map(|r| r.seed)
            .collect();
        assert_eq!(test, cracked);
        assert_eq!(scenario_name(2, 0.16, 13.0), "grid-e2-s16-w13");
        let names: Vec<String> = gearsim::scenario::scenario_grid()
            .into_iter()
            .map(|p| p.name)
            .collect();
        for e in [1, 2, 3] {
            for s in [0.10, 0.13, 0.16] {
                for w in [5.0, 13.0] {
                    assert!(names.contains(&scenario_name(e, s, w)));
                }
            }
        }
    }

    fn fake(
        e: u32,
        w: f64,
        role: Role,
        sev: Option<f64>,
        seed: u64,
        index: f64,
        loc: f64,
    ) -> Outcome {
        Outcome {
            recording: Recording {
                excitation: e,
                wind: w,
                severity: sev,
                seed,
                role,
            },
            indicators: vec![Indicator {
                method: Method::Mrdmd,
                damage_index: index,
                location_deg: Some(loc),
                events: vec![],
                features: BTreeMap::new(),
            }],
            seconds: 1.0,
            cpu_seconds: None,
            peak_rss_bytes: None,
        }
    }

    /// Two runs' checkpoints merged (every recording twice, with other
    /// indices the second time), given as `reuse`: nothing is recomputed,
    /// and each outcome has one indicator per method, the first run's, and
    /// the first run's cost.
    #[test]
    fn a_recording_reused_twice_keeps_the_first_indicator() {
        let cfg = EvalConfig {
            seeds: 2,
            calibration_seeds: 2,
            excitations: vec![1],
            winds: vec![5.0],
            severities: vec![0.13],
            methods: vec![Method::Mrdmd],
            ..EvalConfig::default()
        };
        let mut reuse = Vec::new();
        for copy in [1.0, 2.0] {
            for r in recordings(&cfg) {
                let mut o = fake(r.excitation, r.wind, r.role, r.severity, r.seed, copy, 0.0);
                o.seconds = copy * 10.0;
                reuse.push(o);
            }
        }
        let engine = crate::engines::by_name("dense").unwrap();
        let computed = std::sync::atomic::AtomicUsize::new(0);
        let finished = |_: &Outcome| {
            computed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let out = run(&cfg, engine.as_ref(), &reuse, &|| {}, &finished).unwrap();
        assert_eq!(computed.into_inner(), 0);
        assert_eq!(out.len(), recordings(&cfg).len());
        for o in &out {
            assert_eq!(o.indicators.len(), 1, "{:?}", o.recording);
            assert_eq!(o.indicators[0].damage_index, 1.0);
            assert_eq!(o.seconds, 10.0);
        }
    }

    #[test]
    fn cost_table_gives_median_p90_and_worst_per_group() {
        let mut outs: Vec<Outcome> = (0..10)
            .map(|i| {
                let mut o = fake(1, 5.0, Role::Healthy, None, i, 1.0, 0.0);
                o.seconds = (i + 1) as f64 * 10.0;
                o.cpu_seconds = Some((i + 1) as f64);
                o.peak_rss_bytes = Some((i + 1) * 1_000_000_000);
                o
            })
            .collect();
        let mut cracked = fake(1, 13.0, Role::Cracked, Some(0.13), 0, 1.0, 0.0);
        cracked.seconds = 7.0;
        outs.push(cracked);
        let t = markdown_cost(&outs);
        assert!(
            t.contains("| 5 m/s | healthy | 10 | 50 s / 90 s / 100 s (10) | 5 s / 9 s / 10 s (10) | 5.00 GB / 9.00 GB / 10.00 GB (10) |"),
            "{t}"
        );
        // no CPU or memory figures recorded: a dash, not zeros
        assert!(
            t.contains("| 13 m/s | cracked | 1 | 7 s / 7 s / 7 s (1) | – | – |"),
            "{t}"
        );
        assert_eq!(nearest_rank(&mut [], 0.5), None);
        assert_eq!(nearest_rank(&mut [3.0, 1.0, 2.0], 0.5), Some(2.0));
    }

    #[test]
    fn summary_of_a_known_outcome_set() {
        let cfg = EvalConfig {
            seeds: 4,
            calibration_seeds: 9,
            false_alarm_rate: 0.1,
            excitations: vec![1],
            winds: vec![5.0],
            severities: vec![0.13],
            methods: vec![Method::Mrdmd],
            ..EvalConfig::default()
        };
        let mut o = Vec::new();
        for i in 0..9 {
            o.push(fake(
                1,
                5.0,
                Role::Calibration,
                None,
                10_000 + i,
                i as f64,
                0.0,
            ));
        }
        // threshold = 9th smallest of 0..8 = 8 (k = ceil(10 · 0.9) = 9)
        for (i, v) in [1.0, 3.0, 8.5, 2.0].into_iter().enumerate() {
            o.push(fake(1, 5.0, Role::Healthy, None, i as u64, v, 0.0));
        }
        for (i, (v, loc)) in [(9.0, 68.0), (20.0, 66.0), (5.0, 200.0), (30.0, 427.0 + 3.0)]
            .into_iter()
            .enumerate()
        {
            o.push(fake(1, 5.0, Role::Cracked, Some(0.13), i as u64, v, loc));
        }
        let ev = summarise(&cfg, &o, 1.0).unwrap();
        let m = &ev.scenarios["grid-e1-s13-w5"][0];
        assert_eq!(ev.thresholds["e1-w5"][0].threshold, 8.0);
        assert_eq!(m.detection_rate, 0.75);
        assert_eq!(m.false_alarm_rate, 0.25);
        // pairs (c > h): 9 beats 4, 20 beats 4, 5 beats 3, 30 beats 4 → 15/16
        assert!((m.auc - 15.0 / 16.0).abs() < 1e-15);
        // errors 1, 1, 133, 3 → median 2, 3 of 4 within 5°
        assert_eq!(m.angle_error_median, Some(2.0));
        assert_eq!(m.located_within_5deg, Some(0.75));
        let table = markdown_table(&ev);
        assert!(
            table.contains(
                "| 5 m/s | mrdmd | 0.938 / 0.938 | 75 % | 25 % (1/4; 95 % interval 0.6–80.6 %) | 2.0° | 75 % |"
            ),
            "{table}"
        );
    }
}
