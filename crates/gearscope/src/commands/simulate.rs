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
//! A `--preset` sets a starting scenario; the other flags override it.
//! `--severity S` implies `--crack`. `--seed` and `--turbulence-class` act on
//! synthetic wind only.
use anyhow::{bail, Context};
use clap::Args;
use gearsim::load::{TimeMapping, NATURAL_FREQUENCY};
use gearsim::scenario::{presets, Load, Scenario};
use gearsim::torque::read_torque;
use gearsim::{Excitation, Tolerances, TurbulenceClass, WindLoad};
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
    let result = scenario.run()?;
    let s = &result.signal;
    let header = ["t", "angle_deg", "acc", "x", "v"];
    match kind {
        OutKind::Csv => {
            crate::io::write_csv(&out, &header, &[&s.t, &s.angle_deg, &s.acc, &s.x, &s.v])?
        }
        OutKind::Npy => {
            let n = s.t.len();
            let mut data = Vec::with_capacity(n * 5);
            for i in 0..n {
                data.extend_from_slice(&[s.t[i], s.angle_deg[i], s.acc[i], s.x[i], s.v[i]]);
            }
            crate::io::write_npy_2d(&out, n, 5, &data)?
        }
    }
    println!(
        "wrote {} samples (t, angle_deg, acc, x, v) to {}",
        s.t.len(),
        out.display()
    );
    Ok(())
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
