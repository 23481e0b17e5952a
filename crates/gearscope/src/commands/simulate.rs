//! `gearscope simulate` (DESIGN.md section 3): the gearbox vibration
//! simulator of the paper (section 4, appendix A) on the command line.
//!
//! Output columns, in this order: `t, angle_deg, acc, x, v` — time
//! (dimensionless, step 0.015), the damaged gear's cumulative angle in
//! degrees (0 at `t = 0`), the acceleration `ẍ` from the equation of motion,
//! the displacement `x` and the velocity `ẋ`. CSV gets the header line
//! `t,angle_deg,acc,x,v`; NPY is a 2-D float64 array of shape `(n, 5)` with
//! the columns in the same order.
//!
//! Recordings of real-data shape (docs/simulator.md, "Speed profiles" and
//! "Measurement chain"), only with their options, so that the default output
//! is unchanged: `--speed-profile` drives the shaft at a varying speed
//! (`angle_deg` then follows it), `--tach-pulses N` appends a `tach` column
//! (0/5 V, N pulses per revolution of a shaft turning `--tach-ratio` times
//! per damaged-gear revolution), `--resonance ORDERS:ZETA` and `--snr DB`
//! append a `measured` column (the acceleration through the case's
//! resonance, then with seeded white noise, `--noise-seed`).
//!
//! A `--preset` sets a starting scenario; the other flags override it.
//! `--severity S` implies `--crack`. `--seed` and `--turbulence-class` act on
//! synthetic wind only.
use anyhow::{bail, Context};
use clap::Args;
use gearsim::load::{TimeMapping, NATURAL_FREQUENCY};
use gearsim::measurement::Resonance;
use gearsim::scenario::{presets, Load, Scenario};
use gearsim::torque::read_torque;
use gearsim::{Excitation, SpeedProfile, Tolerances, TurbulenceClass, WindLoad};
use std::path::PathBuf;

/// Arguments of `gearscope simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Start from a named scenario (see --list-presets); other flags override it.
    #[arg(long)]
    pub preset: Option<String>,
    /// List the scenario presets and exit.
    #[arg(long)]
    pub list_presets: bool,
    /// Wind load: `none` (steady load) or a mean hub-height speed in m/s (3 to 25).
    #[arg(long)]
    pub wind: Option<String>,
    /// Simulate the cracked tooth (severity 0.13 unless --severity is given).
    #[arg(long)]
    pub crack: bool,
    /// Crack severity as a fraction of the nominal stiffness (0.10, 0.13, 0.16 in the paper); implies --crack.
    #[arg(long, allow_negative_numbers = true)]
    pub severity: Option<f64>,
    /// Internal-excitation setting of the paper's appendix A table (1, 2 or 3).
    #[arg(long)]
    pub excitation: Option<u32>,
    /// Seed of the wind turbulence.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Number of output samples (Δt = 0.015).
    #[arg(long)]
    pub samples: Option<usize>,
    /// Integrator tolerance (relative and absolute), default 1e-9.
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// IEC 61400-1 turbulence class of the synthetic wind (A, B or C).
    #[arg(long)]
    pub turbulence_class: Option<String>,
    /// Sample time of the synthetic wind and turbine model in seconds (default 0.015).
    #[arg(long)]
    pub wind_dt: Option<f64>,
    /// Torque file instead of synthetic wind: OpenFAST .out/.outb or CSV.
    #[arg(long)]
    pub torque: Option<PathBuf>,
    /// Channel of the torque file (name or index; default HSShftTq, GenTq or torque).
    #[arg(long)]
    pub torque_column: Option<String>,
    /// Torque-time mapping: `step` (one torque sample per output step, default),
    /// `physical` (model time = ω_n · seconds, ω_n = 40647 rad/s) or a number of
    /// model time units per second.
    #[arg(long)]
    pub torque_mapping: Option<String>,
    /// Speed of the driving shaft relative to the nominal one: constant,
    /// ramp:FROM:TO (linear over the record, e.g. ramp:0.8:1.2) or
    /// drift:AMPL:PERIOD (1 + AMPL sin(2π t/P), P in nominal revolutions of
    /// the damaged gear, e.g. drift:0.2:1.5) or turbulent:INTENSITY[:SEED[:TAU]]
    /// (a seeded random speed of relative std INTENSITY ≤ 0.5, time constant
    /// TAU nominal revolutions [default 1], never below 20 % of nominal)
    /// [default: constant].
    #[arg(long)]
    pub speed_profile: Option<String>,
    /// Append a tachometer column `tach` (0/5 V) with this many pulses per
    /// revolution of the tachometer shaft.
    #[arg(long)]
    pub tach_pulses: Option<usize>,
    /// Revolutions of the tachometer shaft per revolution of the damaged
    /// gear (needs --tach-pulses) [default: 1].
    #[arg(long)]
    pub tach_ratio: Option<f64>,
    /// Structural resonance of the sensor path as ORDERS:ZETA (frequency in
    /// multiples of the nominal mesh frequency, damping ratio), applied to
    /// the acceleration in the appended column `measured`.
    #[arg(long)]
    pub resonance: Option<String>,
    /// Signal-to-noise ratio in dB of white measurement noise added to the
    /// `measured` column.
    #[arg(long, allow_negative_numbers = true)]
    pub snr: Option<f64>,
    /// Seed of the measurement noise (needs --snr) [default: 0].
    #[arg(long)]
    pub noise_seed: Option<u64>,
    /// Output file (.csv or .npy).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

enum OutKind {
    Csv,
    Npy,
}

/// Runs `gearscope simulate`.
pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    if args.list_presets {
        for p in presets() {
            println!("{:<22} {}", p.name, p.description);
        }
        return Ok(());
    }
    let out = match &args.out {
        Some(o) => o.clone(),
        None => bail!("--out FILE.csv or FILE.npy is required"),
    };
    let kind = match out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("csv") => OutKind::Csv,
        Some("npy") => OutKind::Npy,
        _ => bail!("the output file {} must end in .csv or .npy", out.display()),
    };
    let _lock = crate::out_lock::OutLock::acquire_file(&out)?;
    let scenario = build_scenario(&args)?;
    let chain = measurement_chain(&args, &scenario)?;
    let result = scenario.run_with_speed(chain.speed)?;
    let s = &result.signal;
    let mut header = vec!["t", "angle_deg", "acc", "x", "v"];
    let mut columns: Vec<Vec<f64>> = Vec::new();
    if let Some((pulses, ratio)) = chain.tach {
        header.push("tach");
        columns.push(gearsim::measurement::tachometer(
            &s.angle_deg,
            pulses,
            ratio,
        )?);
    }
    if chain.resonance.is_some() || chain.snr.is_some() {
        let mut m = match &chain.resonance {
            Some(r) => r.apply(&s.acc, scenario.dt)?,
            None => s.acc.clone(),
        };
        if let Some(snr) = chain.snr {
            m = gearsim::measurement::add_noise(&m, snr, chain.noise_seed)?;
        }
        header.push("measured");
        columns.push(m);
    }
    let mut all: Vec<&[f64]> = vec![&s.t, &s.angle_deg, &s.acc, &s.x, &s.v];
    all.extend(columns.iter().map(|c| c.as_slice()));
    match kind {
        OutKind::Csv => crate::io::write_csv(&out, &header, &all)?,
        OutKind::Npy => {
            let (n, k) = (s.t.len(), all.len());
            let mut data = Vec::with_capacity(n * k);
            for i in 0..n {
                data.extend(all.iter().map(|c| c[i]));
            }
            crate::io::write_npy_2d(&out, n, k, &data)?
        }
    }
    println!(
        "wrote {} samples ({}) to {}",
        s.t.len(),
        header.join(", "),
        out.display()
    );
    Ok(())
}

/// The options of a recording of real-data shape (speed, tachometer,
/// transfer path, noise), checked.
struct Chain {
    speed: SpeedProfile,
    tach: Option<(usize, f64)>,
    resonance: Option<Resonance>,
    snr: Option<f64>,
    noise_seed: u64,
}

fn measurement_chain(args: &SimulateArgs, scn: &Scenario) -> anyhow::Result<Chain> {
    let params = gearsim::GearParams::with_excitation(scn.excitation);
    let span = (scn.samples - 1) as f64 * scn.dt;
    let speed = match &args.speed_profile {
        None => SpeedProfile::Constant,
        Some(p) => SpeedProfile::parse(p, span, params.revolution_period())?,
    };
    let tach = match (args.tach_pulses, args.tach_ratio) {
        (Some(0), _) => bail!("--tach-pulses must be at least 1"),
        (Some(n), r) => {
            let r = r.unwrap_or(1.0);
            if !(r > 0.0 && r.is_finite()) {
                bail!("--tach-ratio must be a positive number (got {r})");
            }
            Some((n, r))
        }
        (None, Some(_)) => bail!("--tach-ratio needs --tach-pulses N"),
        (None, None) => None,
    };
    let resonance = match &args.resonance {
        None => None,
        Some(text) => {
            let parsed = text.split_once(':').and_then(|(a, b)| {
                Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?))
            });
            let Some((orders, zeta)) = parsed else {
                bail!("--resonance must be ORDERS:ZETA, e.g. 3.5:0.05 (got '{text}')");
            };
            Some(Resonance::at_mesh_orders(
                orders,
                zeta,
                params.mesh_frequency,
            )?)
        }
    };
    if let Some(snr) = args.snr {
        if !snr.is_finite() {
            bail!("--snr must be a finite number of dB (got {snr})");
        }
    } else if args.noise_seed.is_some() {
        bail!("--noise-seed needs --snr DB");
    }
    Ok(Chain {
        speed,
        tach,
        resonance,
        snr: args.snr,
        noise_seed: args.noise_seed.unwrap_or(0),
    })
}

fn build_scenario(args: &SimulateArgs) -> anyhow::Result<Scenario> {
    let mut scn = match &args.preset {
        Some(name) => gearsim::preset(name)?,
        None => Scenario::default(),
    };
    if let Some(e) = args.excitation {
        scn.excitation = Excitation::from_number(e)?;
    }
    if let Some(s) = args.severity {
        scn.severity = Some(s);
    } else if args.crack && scn.severity.is_none() {
        scn.severity = Some(0.13);
    }
    if let Some(n) = args.samples {
        if n < 2 {
            bail!("--samples must be at least 2 (got {n})");
        }
        scn.samples = n;
    }
    if let Some(t) = args.tolerance {
        scn.tolerances = Tolerances::uniform(t);
    }
    if args.torque.is_some() && args.wind.is_some() {
        bail!("choose either --wind or --torque, not both");
    }
    if let Some(w) = &args.wind {
        if w.eq_ignore_ascii_case("none") {
            scn.load = Load::Steady;
        } else {
            let v: f64 = w.parse().map_err(|_| {
                anyhow::anyhow!("--wind must be 'none' or a wind speed in m/s (got '{w}')")
            })?;
            scn.load = Load::Wind(WindLoad::new(v));
        }
    }
    if let Some(path) = &args.torque {
        let series = read_torque(path, args.torque_column.as_deref())?;
        let mapping = match args.torque_mapping.as_deref() {
            None | Some("step") => TimeMapping::SamplePerStep,
            Some("physical") => TimeMapping::Scaled {
                units_per_second: NATURAL_FREQUENCY,
            },
            Some(x) => TimeMapping::Scaled {
                units_per_second: x.parse().with_context(|| {
                    format!("--torque-mapping must be 'step', 'physical' or a number of model units per second (got '{x}')")
                })?,
            },
        };
        scn.load = Load::Torque { series, mapping };
    } else if args.torque_column.is_some() || args.torque_mapping.is_some() {
        bail!("--torque-column and --torque-mapping need --torque FILE");
    }
    let wind_flags =
        args.seed.is_some() || args.turbulence_class.is_some() || args.wind_dt.is_some();
    match &mut scn.load {
        Load::Wind(w) => {
            if let Some(seed) = args.seed {
                w.seed = seed;
            }
            if let Some(c) = &args.turbulence_class {
                w.class = TurbulenceClass::parse(c)?;
            }
            if let Some(dt) = args.wind_dt {
                w.dt = dt;
            }
        }
        _ if wind_flags => {
            bail!("--seed, --turbulence-class and --wind-dt need synthetic wind (--wind <m/s> or a wind preset)")
        }
        _ => {}
    }
    Ok(scn)
}
