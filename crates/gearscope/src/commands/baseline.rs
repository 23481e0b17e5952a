//! `gearscope baseline {fft,tsa,emd}` (DESIGN.md section 3; paper section
//! 4.1, "Benchmark methods"): the classical methods the paper compares the
//! mrDMD with, computed by the `sigproc` crate.
//!
//! ```text
//! gearscope baseline fft INPUT [--column C] [--fs HZ | --dt DT] [--mesh-period SAMPLES] [--harmonics H] --out DIR
//! gearscope baseline tsa INPUT [--column C] [--period SAMPLES | --tach COLUMN] [--fs HZ | --dt DT] --out DIR
//! gearscope baseline tsa INPUT --tach COLUMN --pulses-per-rev N [--gear-ratio R] [--samples-per-rev M] --out DIR
//! gearscope baseline emd INPUT [--column C] [--max-imf K] [--fs HZ | --dt DT] --out DIR
//! ```
//!
//! Outputs (float64 NPY):
//! * `fft`: `spectrum.npy` (2 × (n/2+1): frequency, amplitude `2|X_k|/n` with
//!   DC and Nyquist not doubled), `spectrum.png/.svg` (full spectrum and a zoom
//!   on the mesh harmonics, marked).
//! * `tsa`: `tsa.npy` (the synchronous average), `amplitude.npy` and
//!   `phase.npy` (Hilbert amplitude and unwrapped phase of the average),
//!   `residual.npy` (signal minus the repeated average over the whole
//!   segments, starting at sample `residual_first_sample`), `tsa.png/.svg`.
//! * `emd`: `imfs.npy` (IMFs as rows, the residue as the last row, as PyEMD
//!   returns them), `imf_amplitude.npy` (Hilbert amplitude of each IMF, one row
//!   per IMF), `imfs.png/.svg`, `imf1_amplitude.png/.svg`.
//! * every method: `summary.json` (input, parameters, sizes, run time).
//!
//! Frequencies are in cycles per sample unless a time step is known
//! (`--fs`, `--dt`, a WAV sample rate or a uniform `t` column): then in
//! cycles per unit of that time (Hz for seconds). Time axes of the figures
//! are in degrees of the damaged gear when the input has an `angle_deg`
//! column (as `gearscope simulate` writes).
//!
//! With `--pulses-per-rev` (and `--tach`) or `--speed-from-mesh`, any
//! method runs on the signal order-tracked onto `M` samples per revolution
//! of the monitored gear ([`crate::angle`], docs/order-tracking.md): axes in
//! gear degrees, the mesh period `M / teeth` angle samples, and the
//! summary's `order_tracking` block. `--tach` alone keeps the pulse-synchronous
//! TSA of earlier releases.
//!
//! The mesh period defaults to the simulator's `2π/Ω_mesh = 4π` time units
//! = `4π/0.015 ≈ 837.758` samples (DESIGN.md §2). The paper's TSA period
//! "T_r = 1/Ω_mesh = 2" contradicts its own model (Ω_mesh = 0.5 rad per unit
//! gives a period of 4π ≈ 12.57 units); gearscope uses the mesh period.
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use serde_json::json;

use crate::detection::{baselines, GearContext};
use crate::io::{self, ColumnSel, Signal};
use crate::plot::{Figure, Panel, Rgb, XUnit};

/// The simulator's mesh period in samples: `4π / 0.015` (DESIGN.md §2).
pub const DEFAULT_MESH_PERIOD: f64 = 4.0 * std::f64::consts::PI / 0.015;

/// Which baseline method to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// One-sided amplitude spectrum with the mesh frequency and its harmonics marked.
    Fft,
    /// Time-synchronous average with its Hilbert amplitude and phase.
    Tsa,
    /// Empirical mode decomposition (PyEMD's defaults) with the IMFs' Hilbert amplitude.
    Emd,
}

/// Arguments of `gearscope baseline`.
#[derive(Debug, Args)]
pub struct BaselineArgs {
    /// The method: fft, tsa or emd.
    #[arg(value_enum)]
    pub method: Method,
    /// Input signal (CSV, NPY, WAV, MAT, HDF5, TDMS, Parquet or whitespace text).
    pub input: PathBuf,
    /// Signal column: header name or 0-based index (default: the only column, or `acc`).
    #[arg(long)]
    pub column: Option<String>,
    /// Variable of a MAT file (NAME/COLUMN with --column), see `detect --variable`.
    #[arg(long)]
    pub variable: Option<String>,
    /// TSA period in samples (non-integer allowed; default: the mesh period).
    #[arg(long, conflicts_with = "tach", allow_hyphen_values = true)]
    pub period: Option<f64>,
    /// TSA with a tachometer column of the input: pulses at its rising
    /// mid-level crossings; with --pulses-per-rev, order tracking onto
    /// uniform gear angle instead.
    #[arg(long)]
    pub tach: Option<String>,
    /// Tachometer pulses per revolution of its shaft: resample onto uniform
    /// angle of the monitored gear (needs --tach).
    #[arg(long)]
    pub pulses_per_rev: Option<usize>,
    /// Revolutions of the monitored gear per tachometer-shaft revolution [default: 1].
    #[arg(long)]
    pub gear_ratio: Option<f64>,
    /// Without a tachometer: order-track with the speed of the mesh harmonic
    /// of this order (orders of the monitored gear).
    #[arg(long, conflicts_with = "tach")]
    pub speed_from_mesh: Option<f64>,
    /// EMD: stop after K IMFs (K <= 0: no limit, as PyEMD's max_imf).
    #[arg(long, allow_hyphen_values = true)]
    pub max_imf: Option<i64>,
    /// Sampling frequency in Hz (sets the time axis and frequency unit).
    #[arg(long, conflicts_with = "dt", allow_hyphen_values = true)]
    pub fs: Option<f64>,
    /// Sample interval (sets the time axis and frequency unit).
    #[arg(long, allow_hyphen_values = true)]
    pub dt: Option<f64>,
    /// Mesh period in samples (default 4π/0.015 ≈ 837.758, the simulator's).
    #[arg(long, allow_hyphen_values = true)]
    pub mesh_period: Option<f64>,
    /// FFT: number of mesh harmonics to mark (including the mesh frequency).
    #[arg(long, default_value_t = 5)]
    pub harmonics: usize,
    /// Samples per revolution of the monitored gear, for the damage index
    /// (default: the angle_deg column, else --teeth mesh periods).
    #[arg(long)]
    pub samples_per_rev: Option<f64>,
    /// Teeth of the monitored gear (default 16, the simulator's).
    #[arg(long, default_value_t = 16)]
    pub teeth: usize,
    /// Output directory (created if needed).
    #[arg(long)]
    pub out: PathBuf,
}

/// The time step and its origin: `None` means "samples".
fn time_step(args: &BaselineArgs, sig: &Signal) -> anyhow::Result<Option<(f64, &'static str)>> {
    let positive = |v: f64, flag: &str| -> anyhow::Result<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            bail!("{flag} must be a finite positive number, got {v}")
        }
    };
    if let Some(fs) = args.fs {
        return Ok(Some((1.0 / positive(fs, "--fs")?, "s")));
    }
    if let Some(dt) = args.dt {
        return Ok(Some((positive(dt, "--dt")?, "time unit")));
    }
    if let Some(fs) = sig.sample_rate {
        return Ok(Some((1.0 / fs, "s")));
    }
    Ok(sig.sample_interval().map(|dt| (dt, "time unit")))
}

/// x axis of per-sample figures: degrees if the input has `angle_deg`, else
/// time if a step is known, else samples.
fn sample_axis(sig: &Signal, dt: Option<(f64, &str)>) -> (Vec<f64>, XUnit) {
    if let Some(a) = &sig.angle_deg {
        return (a.clone(), XUnit::Degrees);
    }
    match dt {
        Some((dt, "s")) => (
            (0..sig.len()).map(|i| i as f64 * dt).collect(),
            XUnit::Seconds,
        ),
        Some((dt, _)) => {
            let x = match &sig.t {
                Some(t) => t.clone(),
                None => (0..sig.len()).map(|i| i as f64 * dt).collect(),
            };
            (x, XUnit::Custom("time".into()))
        }
        None => ((0..sig.len()).map(|i| i as f64).collect(), XUnit::Samples),
    }
}

/// Linear interpolation of a per-sample axis at fractional sample positions.
fn axis_at(axis: &[f64], t: f64) -> f64 {
    let last = axis.len() - 1;
    if t <= 0.0 {
        return axis[0];
    }
    if t >= last as f64 {
        return axis[last];
    }
    let j = t.floor() as usize;
    axis[j] + (axis[j + 1] - axis[j]) * (t - j as f64)
}

fn column_sel(s: &str) -> ColumnSel {
    match s.parse::<ColumnSel>() {
        Ok(c) => c,
        Err(never) => match never {},
    }
}

/// Runs `gearscope baseline`.
pub fn run(args: BaselineArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let sel: Option<ColumnSel> =
        ColumnSel::from_options(args.variable.as_deref(), args.column.as_deref());
    let table = io::read_table(&args.input)?;
    let tach = match &args.tach {
        Some(name) => {
            let tsel = column_sel(name);
            Some(
                table
                    .column(&tsel)
                    .with_context(|| format!("reading the tachometer column {tsel}"))?
                    .to_vec(),
            )
        }
        None => None,
    };
    let sig = table.into_signal(sel.as_ref())?;
    let angle = crate::angle::AngleArgs {
        tach: args.tach.clone().filter(|_| args.pulses_per_rev.is_some()),
        pulses_per_rev: args.pulses_per_rev,
        gear_ratio: args.gear_ratio,
        speed_from_mesh: args.speed_from_mesh,
        nominal_samples_per_rev: None,
    };
    if args.pulses_per_rev.is_some() && args.tach.is_none() {
        bail!("--pulses-per-rev needs --tach COLUMN");
    }
    angle.validate()?;
    let (sig, tach, tracking) = if angle.active() {
        let fs = match (args.fs, args.dt) {
            (Some(f), _) => Some(f),
            (None, Some(dt)) => Some(1.0 / dt),
            _ => sig.sample_rate,
        };
        let m = crate::angle::requested_samples_per_rev(args.samples_per_rev)?;
        let (s, t) = crate::angle::track(sig, tach.as_deref(), &angle, m, fs)?;
        for line in &t.messages {
            eprintln!("{line}");
        }
        (s, None, Some(t))
    } else {
        (sig, tach, None)
    };
    let mesh_period = args.mesh_period.unwrap_or(match &tracking {
        Some(t) => t.samples_per_rev as f64 / args.teeth.max(1) as f64,
        None => DEFAULT_MESH_PERIOD,
    });
    if !(mesh_period.is_finite() && mesh_period > 0.0) {
        bail!("--mesh-period must be a finite positive number of samples, got {mesh_period}");
    }
    // the angle samples of an order-tracked signal have no time step
    let dt = match &tracking {
        Some(_) => None,
        None => time_step(&args, &sig)?,
    };
    io::ensure_out_dir(&args.out)?;
    let _lock = crate::out_lock::OutLock::acquire(&args.out)?;
    // summary.json is written last: removing the previous one first means a
    // summary.json in the directory always describes the files beside it
    io::remove_previous(&args.out.join("summary.json"))?;
    let mut summary = json!({
        "method": format!("{:?}", args.method).to_lowercase(),
        "input": sig.path.display().to_string(),
        "format": sig.format,
        "column": sig.name,
        "samples": sig.len(),
        "time_step": dt.map(|d| d.0),
        "time_unit": dt.map(|d| d.1).unwrap_or("sample"),
        "mesh_period_samples": mesh_period,
        "mesh_period_default": args.mesh_period.is_none(),
    });
    match args.method {
        Method::Fft => run_fft(&args, &sig, dt, mesh_period, &mut summary)?,
        Method::Tsa => run_tsa(&args, &sig, dt, mesh_period, tach, &mut summary)?,
        Method::Emd => run_emd(&args, &sig, dt, &mut summary)?,
    }
    // the method's damage indicator (docs/detection.md, the baselines'
    // indicators), the same one `gearscope evaluate` compares
    if args.teeth == 0 {
        bail!("--teeth must be at least 1");
    }
    if let Some(s) = args.samples_per_rev {
        if !(s > 1.0 && s.is_finite()) {
            bail!("--samples-per-rev must be a number above 1, got {s}");
        }
    }
    let ctx = GearContext {
        angle_deg: sig.angle_deg.clone(),
        samples_per_rev: args.samples_per_rev.or(sig
            .angle_deg
            .is_none()
            .then_some(mesh_period * args.teeth as f64)),
        teeth: Some(args.teeth),
        dt: dt.map(|d| d.0),
    };
    let indicator = match args.method {
        Method::Fft => baselines::fft_indicator(&sig.values, &ctx),
        Method::Tsa => baselines::tsa_indicator(&sig.values, &ctx),
        Method::Emd => baselines::emd_indicator(&sig.values, &ctx),
    };
    match indicator {
        Ok(ind) => {
            summary["damage_index"] = json!(ind.damage_index);
            summary["location_deg"] = json!(ind.location_deg);
            summary["features"] = json!(ind.features);
            summary["index"] = json!(match args.method {
                Method::Fft => "sideband energy ratio of the first 3 mesh harmonics",
                Method::Tsa => "FM4 (kurtosis) of the TSA difference signal",
                Method::Emd => "kurtosis of the Hilbert envelope of IMF 1",
            });
        }
        Err(e) => {
            summary["damage_index"] = serde_json::Value::Null;
            summary["index_error"] = json!(format!("cannot compute the damage index: {e}"));
        }
    }
    summary["samples_per_rev"] = json!(ctx.samples_per_rev());
    if let Some(t) = &tracking {
        summary["order_tracking"] = t.json.clone();
    }
    summary["run_time_s"] = json!(start.elapsed().as_secs_f64());
    io::write_json(args.out.join("summary.json"), &summary)?;
    Ok(())
}

fn run_fft(
    args: &BaselineArgs,
    sig: &Signal,
    dt: Option<(f64, &str)>,
    mesh_period: f64,
    summary: &mut serde_json::Value,
) -> anyhow::Result<()> {
    let spec = sigproc::amplitude_spectrum(&sig.values).context("computing the spectrum")?;
    let fmesh = 1.0 / mesh_period;
    let marks = sigproc::mark_harmonics(&spec, fmesh, args.harmonics, 2)
        .context("marking the mesh harmonics")?;
    // Frequency axis in cycles per time unit when a step is known.
    let (scale, unit) = match dt {
        Some((dt, "s")) => (1.0 / dt, "Hz".to_string()),
        Some((dt, u)) => (1.0 / dt, format!("cycles per {u}")),
        None => (1.0, "cycles per sample".to_string()),
    };
    let freq: Vec<f64> = spec.frequency.iter().map(|f| f * scale).collect();
    let n = freq.len();
    let mut data = freq.clone();
    data.extend_from_slice(&spec.value);
    io::write_npy_2d(args.out.join("spectrum.npy"), 2, n, &data)?;

    let x_label = format!("frequency [{unit}]");
    let mut full = Panel::new("amplitude spectrum")
        .x_label(x_label.clone())
        .y_label("amplitude")
        .log_y(true)
        .line_color(freq.clone(), spec.value.clone(), "", Rgb::BLUE);
    // Zoom: up to one harmonic past the last marked one.
    let zoom_hi = ((args.harmonics as f64 + 1.0) * fmesh * scale).min(freq[n - 1]);
    let zoom_n = freq.partition_point(|&f| f <= zoom_hi).max(2);
    let mut zoom = Panel::new("mesh frequency and harmonics")
        .x_label(x_label)
        .y_label("amplitude")
        .line_color(
            freq[..zoom_n].to_vec(),
            spec.value[..zoom_n].to_vec(),
            "",
            Rgb::BLUE,
        );
    let mut marked = Vec::new();
    for m in &marks {
        let f = m.frequency * scale;
        let label = if m.order == 1 {
            "Ω_mesh".to_string()
        } else {
            format!("{}Ω_mesh", m.order)
        };
        full = full.vline(f, "", Rgb::RED);
        zoom = zoom.vline(f, label, Rgb::RED);
        marked.push(json!({
            "order": m.order,
            "expected_frequency": m.expected * scale,
            "frequency": f,
            "bin": m.bin,
            "amplitude": m.value,
        }));
    }
    zoom = zoom.points(
        marks.iter().map(|m| m.frequency * scale).collect(),
        marks.iter().map(|m| m.value).collect(),
        "marked peaks",
        Rgb::RED,
    );
    Figure::new()
        .title(format!("FFT spectrum of {}", sig.name))
        .panel(full)
        .panel(zoom)
        .save(&args.out, "spectrum")?;
    summary["frequency_unit"] = json!(unit);
    summary["harmonics"] = json!(marked);
    summary["outputs"] = json!(["spectrum.npy", "spectrum.png", "spectrum.svg"]);
    Ok(())
}

fn run_tsa(
    args: &BaselineArgs,
    sig: &Signal,
    dt: Option<(f64, &str)>,
    mesh_period: f64,
    tach: Option<Vec<f64>>,
    summary: &mut serde_json::Value,
) -> anyhow::Result<()> {
    let period = match (&tach, args.period) {
        (Some(t), _) => sigproc::Period::Pulses(
            sigproc::tach_pulses(t).context("finding the tachometer pulses")?,
        ),
        (None, Some(p)) => sigproc::Period::Samples(p),
        (None, None) => sigproc::Period::Samples(mesh_period),
    };
    let r = sigproc::tsa(&sig.values, &period).context("time-synchronous averaging")?;
    let step = dt.map_or(1.0, |d| d.0);
    let feats =
        sigproc::hilbert_features(&r.average, 1.0).context("Hilbert transform of the average")?;
    let (first, residual) =
        sigproc::tsa_residual(&sig.values, &r).context("computing the TSA residual")?;
    io::write_npy_1d(args.out.join("tsa.npy"), &r.average)?;
    io::write_npy_1d(args.out.join("amplitude.npy"), &feats.amplitude)?;
    io::write_npy_1d(args.out.join("phase.npy"), &feats.phase)?;
    io::write_npy_1d(args.out.join("residual.npy"), &residual)?;

    // x axis of the average: its resampling instants in the first segment.
    let (axis, unit) = sample_axis(sig, dt);
    let b0 = r.boundaries[0];
    let seg = r.boundaries[1] - r.boundaries[0];
    let npts = r.len();
    let x: Vec<f64> = (0..npts)
        .map(|j| axis_at(&axis, b0 + j as f64 * seg / npts as f64))
        .collect();
    Figure::new()
        .title(format!(
            "TSA of {} over {} segments of {:.3} samples (mean)",
            sig.name,
            r.segments,
            (r.boundaries[r.boundaries.len() - 1] - b0) / r.segments as f64
        ))
        .panel(
            Panel::new("TSA signal")
                .x_unit(unit.clone())
                .y_label("average")
                .line_color(x.clone(), r.average.clone(), "", Rgb::BLUE),
        )
        .panel(
            Panel::new("instantaneous amplitude")
                .x_unit(unit.clone())
                .y_label("|H|")
                .line_color(x.clone(), feats.amplitude.clone(), "", Rgb::ORANGE),
        )
        .panel(
            Panel::new("instantaneous phase")
                .x_unit(unit)
                .y_label("phase [rad]")
                .line_color(x, feats.phase.clone(), "", Rgb::GREEN),
        )
        .save(&args.out, "tsa")?;
    let (kind, value) = match &period {
        sigproc::Period::Samples(p) => ("samples", json!(p)),
        sigproc::Period::Pulses(p) => ("tachometer", json!(p.len())),
    };
    summary["period_kind"] = json!(kind);
    summary["period"] = value;
    summary["segments"] = json!(r.segments);
    summary["points_per_segment"] = json!(npts);
    summary["boundaries_first_last"] = json!([b0, r.boundaries[r.boundaries.len() - 1]]);
    summary["residual_first_sample"] = json!(first);
    summary["average_time_step"] = json!(step * seg / npts as f64);
    summary["outputs"] = json!([
        "tsa.npy",
        "amplitude.npy",
        "phase.npy",
        "residual.npy",
        "tsa.png",
        "tsa.svg"
    ]);
    Ok(())
}

fn run_emd(
    args: &BaselineArgs,
    sig: &Signal,
    dt: Option<(f64, &str)>,
    summary: &mut serde_json::Value,
) -> anyhow::Result<()> {
    let cfg = sigproc::EmdConfig {
        max_imf: args
            .max_imf
            .and_then(|k| if k > 0 { Some(k as usize) } else { None }),
        ..sigproc::EmdConfig::default()
    };
    let t0 = Instant::now();
    let d = sigproc::emd(&sig.values, &cfg).context("empirical mode decomposition")?;
    let emd_time = t0.elapsed().as_secs_f64();
    let rows = d.rows();
    let n = sig.len();
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    io::write_npy_2d(args.out.join("imfs.npy"), rows.len(), n, &flat)?;
    let feats = d
        .hilbert(dt.map_or(1.0, |d| d.0))
        .context("Hilbert transform of the IMFs")?;
    let amp: Vec<f64> = feats
        .iter()
        .flat_map(|f| f.amplitude.iter().copied())
        .collect();
    io::write_npy_2d(args.out.join("imf_amplitude.npy"), feats.len(), n, &amp)?;

    let (x, unit) = sample_axis(sig, dt);
    let mut fig = Figure::new()
        .title(format!("EMD of {}: {} IMFs", sig.name, d.imfs.len()))
        .size(1200, 160)
        .panel(Panel::new("signal").x_unit(unit.clone()).line_color(
            x.clone(),
            sig.values.clone(),
            "",
            Rgb::BLACK,
        ));
    for (i, row) in rows.iter().enumerate() {
        let title = if i < d.imfs.len() {
            format!("IMF {}", i + 1)
        } else {
            "residue".to_string()
        };
        fig = fig.panel(Panel::new(title).x_unit(unit.clone()).line_color(
            x.clone(),
            row.clone(),
            "",
            Rgb::palette(i),
        ));
    }
    fig.save(&args.out, "imfs")?;
    if let Some(f) = feats.first() {
        let mut panel = Panel::new("instantaneous amplitude of IMF 1")
            .x_unit(unit.clone())
            .y_label("|H(IMF 1)|")
            .line_color(x.clone(), f.amplitude.clone(), "", Rgb::BLUE);
        if unit == XUnit::Degrees {
            // The crack's mesh angles of DESIGN.md §2, for orientation.
            let (lo, hi) = (x[0].min(x[n - 1]), x[0].max(x[n - 1]));
            for a in [67.0, 427.0, 787.0] {
                if a >= lo && a <= hi {
                    panel = panel.vline(a, format!("{a}°"), Rgb::RED);
                }
            }
        }
        Figure::new()
            .title(format!("EMD + Hilbert transform of {}", sig.name))
            .panel(panel)
            .save(&args.out, "imf1_amplitude")?;
    }
    summary["max_imf"] = json!(cfg.max_imf);
    summary["imfs"] = json!(d.imfs.len());
    summary["residue_row"] = json!(d.residue_is_returned());
    summary["sifts"] = json!(d.sifts);
    summary["emd_time_s"] = json!(emd_time);
    summary["outputs"] = json!([
        "imfs.npy",
        "imf_amplitude.npy",
        "imfs.png",
        "imfs.svg",
        "imf1_amplitude.png",
        "imf1_amplitude.svg"
    ]);
    Ok(())
}
