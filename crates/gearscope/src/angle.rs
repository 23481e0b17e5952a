//! Analysis in degrees of the monitored gear under a drifting speed: the
//! `--tach COLUMN --pulses-per-rev N [--gear-ratio R] [--samples-per-rev M]`
//! and `--speed-from-mesh ORDER` options of `detect` and `baseline`
//! (docs/order-tracking.md).
//!
//! The recording is resampled onto a uniform angle grid of the monitored
//! gear by computed order tracking ([`sigproc::order_tracking`]), and the
//! resampled signal gets an `angle_deg` column (cumulative gear degrees, 0 at
//! the first accepted pulse), so that everything downstream (periodicity
//! test, events, figures) works in gear degrees:
//!
//! - **Tachometer**: pulses at the rising mid-level crossings with 10 %
//!   hysteresis ([`sigproc::tach::pulses_with_hysteresis`]); outliers
//!   (intervals far from the local median, relative tolerance 0.2) are
//!   rejected ([`sigproc::tach::speed_from_pulses`]) with one warning line
//!   naming how many.
//! - **Mesh harmonic** (no tachometer): the speed track of the short-time
//!   spectrum's mesh-harmonic peak ([`sigproc::order_tracking::mesh_speed_track_near`]),
//!   searched near `ORDER / --nominal-samples-per-rev` when that is given,
//!   integrated to virtual pulses, with its standard error stated.
//! - `M` (samples per revolution of the monitored gear): `--samples-per-rev`
//!   (a whole number), else the recording's mean samples per revolution,
//!   rounded, so that the resampled signal is about as long as the input.
use std::path::Path;

use anyhow::{bail, Context};
use clap::Args;
use serde_json::json;

use crate::io::{self, ColumnSel, Signal, Table};
use crate::protocol::{Preset, ProtocolArgs};

/// Hysteresis of the pulse detection (fraction of the tachometer's range).
pub const HYSTERESIS: f64 = 0.1;
/// Relative tolerance of the outlier rejection ([`sigproc::tach`]).
pub const PULSE_TOLERANCE: f64 = 0.2;

/// The order-tracking options (`detect` and `baseline`).
#[derive(Debug, Args, Clone, Default, serde::Serialize)]
pub struct AngleArgs {
    /// Tachometer column (name or 0-based index): resample the signal onto
    /// uniform angle of the monitored gear (needs --pulses-per-rev).
    #[arg(long)]
    pub tach: Option<String>,
    /// Tachometer pulses per revolution of its shaft.
    #[arg(long)]
    pub pulses_per_rev: Option<usize>,
    /// Revolutions of the monitored gear per revolution of the tachometer
    /// shaft [default: 1].
    #[arg(long)]
    pub gear_ratio: Option<f64>,
    /// Without a tachometer: estimate the speed from the spectral peak of the
    /// mesh harmonic of this order (in orders of the monitored gear, e.g. the
    /// tooth count 16 for the first mesh harmonic) and resample like with a
    /// tachometer.
    #[arg(long, conflicts_with = "tach")]
    pub speed_from_mesh: Option<f64>,
    /// With --speed-from-mesh: input samples per revolution of the monitored
    /// gear at the nominal speed; the mesh harmonic is then searched within
    /// ±30 % of ORDER / this (cycles per sample) instead of taking the
    /// spectrum's strongest line.
    #[arg(long)]
    pub nominal_samples_per_rev: Option<f64>,
}

impl AngleArgs {
    /// Whether the signal is to be order-tracked.
    pub fn active(&self) -> bool {
        self.tach.is_some() || self.speed_from_mesh.is_some()
    }

    /// Checks the options that need no input.
    pub fn validate(&self) -> anyhow::Result<()> {
        match (&self.tach, self.pulses_per_rev) {
            (Some(_), None) => bail!(
                "--tach needs --pulses-per-rev N (pulses per revolution of the tachometer shaft)"
            ),
            (_, Some(0)) => bail!("--pulses-per-rev must be at least 1"),
            (None, Some(_)) => bail!("--pulses-per-rev needs --tach COLUMN"),
            _ => {}
        }
        if let Some(r) = self.gear_ratio {
            if !(r > 0.0 && r.is_finite()) {
                bail!("--gear-ratio must be a positive number, got {r}");
            }
            if self.tach.is_none() {
                bail!("--gear-ratio needs --tach COLUMN");
            }
        }
        if let Some(o) = self.speed_from_mesh {
            if !(o > 0.0 && o.is_finite()) {
                bail!("--speed-from-mesh must be a positive mesh order, got {o}");
            }
        }
        if let Some(s) = self.nominal_samples_per_rev {
            if self.speed_from_mesh.is_none() {
                bail!("--nominal-samples-per-rev needs --speed-from-mesh ORDER");
            }
            if !(s > 0.0 && s.is_finite()) {
                bail!("--nominal-samples-per-rev must be a positive number of samples, got {s}");
            }
        }
        Ok(())
    }
}

/// What the order tracking did (for `summary.json` and the messages).
#[derive(Debug, Clone)]
pub struct Tracking {
    /// `summary.json`'s `order_tracking` block.
    pub json: serde_json::Value,
    /// The lines for stderr (the outlier warning, the mesh estimate).
    pub messages: Vec<String>,
    /// Samples per revolution of the monitored gear of the resampled signal.
    pub samples_per_rev: usize,
}

/// Reads the input as `protocol` says and, when `angle` asks for it,
/// resamples it onto uniform angle of the monitored gear (module docs).
/// `fs` is the sampling rate in Hz when known (for speeds in the summary).
pub fn read_signal(
    protocol: &ProtocolArgs,
    angle: &AngleArgs,
    path: &Path,
    preset: Option<&Preset>,
) -> anyhow::Result<(Signal, Option<Tracking>)> {
    angle.validate()?;
    if !angle.active() {
        return Ok((protocol.read_signal(path, preset)?, None));
    }
    let table = protocol.read_table(path, preset)?;
    let tach = tach_column(&table, angle)?;
    let signal = table.into_signal(protocol.column_sel(preset).as_ref())?;
    let fs = match (protocol.fs, protocol.dt) {
        (Some(f), _) => Some(f),
        (None, Some(dt)) => Some(1.0 / dt),
        _ => signal.sample_rate,
    };
    let samples_per_rev = requested_samples_per_rev(protocol.samples_per_rev)?;
    let (signal, tracking) = track(signal, tach.as_deref(), angle, samples_per_rev, fs)?;
    Ok((signal, Some(tracking)))
}

/// The `--tach` column of `table`, when one is asked for.
pub fn tach_column(table: &Table, angle: &AngleArgs) -> anyhow::Result<Option<Vec<f64>>> {
    match &angle.tach {
        None => Ok(None),
        Some(name) => {
            let sel = match name.parse::<ColumnSel>() {
                Ok(c) => c,
                Err(never) => match never {},
            };
            Ok(Some(
                table
                    .column(&sel)
                    .with_context(|| format!("reading the tachometer column {sel}"))?
                    .to_vec(),
            ))
        }
    }
}

/// `--samples-per-rev` as the whole number of angle samples per revolution.
pub fn requested_samples_per_rev(s: Option<f64>) -> anyhow::Result<Option<usize>> {
    match s {
        None => Ok(None),
        Some(m) if m.is_finite() && m >= 2.0 && (m - m.round()).abs() < 1e-9 => {
            Ok(Some(m.round() as usize))
        }
        Some(m) => bail!(
            "with order tracking --samples-per-rev is the number of angle samples per revolution and must be a whole number of at least 2, got {m}"
        ),
    }
}

/// Order-tracks `signal` with the tachometer samples `tach` (or, without
/// them, the mesh harmonic `angle.speed_from_mesh`) onto `samples_per_rev`
/// samples per monitored-gear revolution (default: the mean rate).
pub fn track(
    signal: Signal,
    tach: Option<&[f64]>,
    angle: &AngleArgs,
    samples_per_rev: Option<usize>,
    fs: Option<f64>,
) -> anyhow::Result<(Signal, Tracking)> {
    let n = signal.len();
    let mut messages = Vec::new();
    let (pulses, pulse_revs, ratio, mut json) = match (tach, angle.speed_from_mesh) {
        (Some(tach), _) => {
            if tach.len() != n {
                bail!(
                    "the tachometer column has {} samples but the signal {n}",
                    tach.len()
                );
            }
            let ppr = angle.pulses_per_rev.unwrap_or(1);
            let found = sigproc::tach::pulses_with_hysteresis(tach, HYSTERESIS)
                .context("finding the tachometer pulses")?;
            let speed = sigproc::tach::speed_from_pulses(&found, ppr, PULSE_TOLERANCE)
                .context("checking the tachometer pulses")?;
            let revs = sigproc::order_tracking::pulse_angles(&speed, ppr)?;
            let rejected = speed.rejected_pulses.len() + speed.rejected_intervals.len();
            if rejected > 0 {
                messages.push(format!(
                    "warning: {} of {} tachometer pulses rejected as outliers ({} spurious pulses, {} intervals far from the local median)",
                    rejected,
                    found.len(),
                    speed.rejected_pulses.len(),
                    speed.rejected_intervals.len()
                ));
            }
            let ratio = angle.gear_ratio.unwrap_or(1.0);
            let json = json!({
                "source": "tachometer",
                "tach_column": angle.tach,
                "pulses_per_rev": ppr,
                "gear_ratio": ratio,
                "hysteresis": HYSTERESIS,
                "outlier_tolerance": PULSE_TOLERANCE,
                "pulses_found": found.len(),
                "pulses_used": speed.pulses.len(),
                "rejected_pulses": speed.rejected_pulses.len(),
                "rejected_intervals": speed.rejected_intervals.len(),
                "missed_pulse_gaps": speed.gaps.len(),
            });
            (speed.pulses, revs, ratio, json)
        }
        (None, Some(order)) => {
            let nominal = angle.nominal_samples_per_rev;
            let est = sigproc::order_tracking::mesh_speed_track_near(
                &signal.values,
                order,
                nominal.map(|s| 1.0 / s),
            )
            .context("estimating the speed from the mesh harmonic")?;
            let scale = fs.unwrap_or(1.0);
            let unit = if fs.is_some() {
                "Hz"
            } else {
                "cycles per sample"
            };
            messages.push(format!(
                "note: speed from the mesh harmonic (order {order}): {:.5} to {:.5} {unit} in the mesh band, standard error {:.2e} {unit} per frame ({:.3} % of the mean; frequency resolution {:.2e} {unit} / sqrt(12))",
                est.band.0 * scale,
                est.band.1 * scale,
                est.std_error * scale,
                100.0 * est.std_error / est.mean_frequency,
                est.resolution * scale,
            ));
            let json = json!({
                "source": "mesh harmonic",
                "mesh_order": order,
                "frame_length": est.frame,
                "hop": est.hop,
                "frames": est.centres.len(),
                "frequency_unit": unit,
                "frequency_resolution": est.resolution * scale,
                "frequency_std_error": est.std_error * scale,
                "frequency_std_error_relative": est.std_error / est.mean_frequency,
                "mesh_frequency_min": est.band.0 * scale,
                "mesh_frequency_max": est.band.1 * scale,
                "nominal_samples_per_rev": nominal,
                "search": match nominal {
                    None => "the strongest line of the mean spectrum".to_string(),
                    Some(s) => format!(
                        "the strongest line within ±{:.0} % of {order} / {s} cycles per sample",
                        100.0 * sigproc::order_tracking::NOMINAL_SEARCH_BAND
                    ),
                },
                "std_error_rule": "bin width / sqrt(12) per frame (uniform error within one bin of the short-time FFT)",
            });
            (est.pulses, est.pulse_revs, 1.0, json)
        }
        (None, None) => bail!("order tracking needs --tach COLUMN or --speed-from-mesh ORDER"),
    };
    if pulses.len() < 4 {
        bail!(
            "order tracking needs at least 4 pulses over the recording, found {}",
            pulses.len()
        );
    }
    // the mean samples per monitored-gear revolution over the pulses' span
    let span_revs = (pulse_revs[pulse_revs.len() - 1] - pulse_revs[0]) * ratio;
    let mean_spr = (pulses[pulses.len() - 1] - pulses[0]) / span_revs;
    let m = match samples_per_rev {
        Some(m) => m,
        None => (mean_spr.round() as usize).max(2),
    };
    let r =
        sigproc::order_tracking::resample_to_angle(&signal.values, &pulses, &pulse_revs, m, ratio)
            .context("resampling onto uniform angle")?;
    let rev_per_s = |samples_per_angle_step: f64| {
        let rev_per_sample = 1.0 / (samples_per_angle_step * m as f64);
        fs.map_or(rev_per_sample, |f| rev_per_sample * f)
    };
    let obj = json.as_object_mut().expect("a JSON object");
    obj.insert("samples_per_rev".into(), json!(m));
    obj.insert(
        "samples_per_rev_source".into(),
        json!(if samples_per_rev.is_some() {
            "option"
        } else {
            "mean rate"
        }),
    );
    obj.insert("input_samples".into(), json!(n));
    obj.insert("resampled_samples".into(), json!(r.values.len()));
    obj.insert("first_sample".into(), json!(r.times[0]));
    obj.insert("last_sample".into(), json!(r.times[r.times.len() - 1]));
    obj.insert("mean_samples_per_rev".into(), json!(mean_spr));
    obj.insert(
        "speed_unit".into(),
        json!(if fs.is_some() { "rev/s" } else { "rev/sample" }),
    );
    obj.insert("speed_min".into(), json!(rev_per_s(r.step_range.0)));
    obj.insert("speed_max".into(), json!(rev_per_s(r.step_range.1)));
    obj.insert(
        "anti_aliasing_nyquist_cycles_per_sample".into(),
        json!(r.lowpass_nyquist),
    );
    obj.insert(
        "anti_aliasing_rule".into(),
        json!("zero-phase low-pass, pass band to 0.8 f_N, raised cosine to f_N = 1/(2 max angle step in samples), when the angle step exceeds one sample (docs/order-tracking.md)"),
    );
    let angle_deg: Vec<f64> = r.angle_rev.iter().map(|a| 360.0 * a).collect();
    let tracked = Signal {
        values: r.values,
        t: None,
        angle_deg: Some(angle_deg),
        sample_rate: None,
        ..signal
    };
    Ok((
        tracked,
        Tracking {
            json,
            messages,
            samples_per_rev: m,
        },
    ))
}

/// The protocol options of the resampled signal: `--samples-per-rev` is the
/// tracking's `M`, and `--dt`/`--fs` (which describe the time samples, not
/// the angle samples) are cleared.
pub fn angle_domain_protocol(protocol: &ProtocolArgs, tracking: &Tracking) -> ProtocolArgs {
    ProtocolArgs {
        samples_per_rev: Some(tracking.samples_per_rev as f64),
        dt: None,
        fs: None,
        ..protocol.clone()
    }
}

/// `detect`'s run options for the signal `tracking` resampled (unchanged
/// without tracking); prints the tracking's messages (the outlier warning).
pub fn angle_domain_run_args(
    run: &crate::commands::detect::DetectRunArgs,
    tracking: Option<&Tracking>,
) -> crate::commands::detect::DetectRunArgs {
    match tracking {
        None => run.clone(),
        Some(t) => {
            for line in &t.messages {
                eprintln!("{line}");
            }
            crate::commands::detect::DetectRunArgs {
                protocol: angle_domain_protocol(&run.protocol, t),
                ..run.clone()
            }
        }
    }
}

/// Adds the `order_tracking` block to the `summary.json` in `out` (written
/// again, atomically).
pub fn annotate_summary(
    out: &Path,
    summary: &mut serde_json::Value,
    tracking: &Tracking,
) -> anyhow::Result<()> {
    if let Some(obj) = summary.as_object_mut() {
        obj.insert("order_tracking".into(), tracking.json.clone());
    }
    io::write_json(out.join("summary.json"), summary)?;
    Ok(())
}
