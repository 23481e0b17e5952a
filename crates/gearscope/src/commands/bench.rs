//! `gearscope bench`: wall time and peak memory of the mrDMD engines for
//! `r_0` at three sizes (project issue #5), beside PyDMD's `MrDMD` on the
//! same input in the same run.
//!
//! | size | samples `n` | delay `d` | `max_level` |
//! |---|---|---|---|
//! | small | 3000 | 2000 | 6 |
//! | medium | 10051 | 8000 | 9 |
//! | paper | 40201 | 32000 | 11 |
//!
//! The input is a seeded gear-like signal: a mesh tone of period 837.76
//! samples with 3 harmonics, a damped impulse response once per 13404
//! samples (one revolution of the 16-tooth gear, DESIGN.md §2), Gaussian
//! noise. Every measurement runs in a fresh child process (this binary with
//! the hidden `--child` flag), so the peak resident memory (`VmHWM`) is that
//! of one engine on one signal. PyDMD runs through
//! `tests/oracle/bench_pydmd.py` (`MrDMD(DMD(svd_rank), max_level,
//! max_cycles=1)`, `fit` and the reconstruction of snapshot 0); it is never
//! run at paper scale, where the issue measured ~21 min for level 0 alone and
//! an out-of-memory kill at 24 GB.
//!
//! `--population` is the other mode: the engine's cost on many seeded
//! simulator signals as median, 90th percentile and worst case
//! ([`population`]).

mod population;

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use mrdmd::{
    DenseEngine, DmdOptions, HankelEngine, HankelMode, ModeKind, MrdmdOptions, Rank, Request,
    TimeDelayMrdmd,
};

/// Arguments of `gearscope bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Sizes to run: any of small, medium, paper (comma-separated).
    #[arg(long, default_value = "small,medium,paper", value_delimiter = ',')]
    pub sizes: Vec<String>,
    /// Engines to run: any of dense, hankel, hankel-fast (comma-separated).
    /// The dense engine is skipped at paper scale (a 2 GB matrix and its SVD).
    #[arg(
        long,
        default_value = "dense,hankel,hankel-fast",
        value_delimiter = ','
    )]
    pub engines: Vec<String>,
    /// Runs per row; the table shows the median.
    #[arg(long, default_value_t = 3)]
    pub runs: usize,
    /// Runs per row at paper scale.
    #[arg(long, default_value_t = 1)]
    pub paper_runs: usize,
    /// SVD rank rule (as for detect).
    #[arg(long, default_value = "0", allow_hyphen_values = true)]
    pub svd_rank: String,
    /// Seed of the synthetic signal.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Python interpreter with PyDMD ("none" to skip PyDMD).
    #[arg(long, default_value = ".venv/bin/python")]
    pub python: String,
    /// The PyDMD timing script.
    #[arg(long, default_value = "tests/oracle/bench_pydmd.py")]
    pub pydmd_script: PathBuf,
    /// Directory for the signals and the residuals.
    #[arg(long, default_value = "target/bench")]
    pub work_dir: PathBuf,
    /// Internal: run one measurement `ENGINE SIGNAL DELAY MAX_LEVEL OUT` and print it
    /// (SIGNAL a float64 file or `sim:SCALE:SCENARIO:CASE:SEED`).
    #[arg(long, hide = true, num_args = 5)]
    pub child: Option<Vec<String>>,
    /// Population mode: the engine on seeded simulator signals, median / 90th
    /// percentile / worst of time and memory, beside PyDMD and the dense engine.
    #[arg(long)]
    pub population: bool,
    /// Population scale: small (3000 samples, d = 2000, max_level 6), medium
    /// (every 4th sample: 10051, 8001, 10) or paper (40201, 32000, 11).
    #[arg(long, default_value = "medium", requires = "population")]
    pub scale: String,
    /// Population: seeds per scenario and case.
    #[arg(long, default_value_t = 3, requires = "population")]
    pub seeds: u64,
    /// Population: the first turbulence seed.
    #[arg(long, default_value_t = 30001, requires = "population")]
    pub first_seed: u64,
    /// Population: grid scenarios eE-wW (E 1-3, W 5 or 13), or all.
    #[arg(
        long,
        default_value = "all",
        value_delimiter = ',',
        requires = "population"
    )]
    pub scenarios: Vec<String>,
    /// Population: any of healthy, cracked, offset (offset-5, offset-100), trend.
    #[arg(
        long,
        default_value = "healthy,cracked,offset,trend",
        value_delimiter = ',',
        requires = "population"
    )]
    pub cases: Vec<String>,
    /// Population: crack severities of the cracked case.
    #[arg(
        long,
        default_value = "0.10,0.13,0.16",
        value_delimiter = ',',
        requires = "population"
    )]
    pub severities: Vec<f64>,
    /// Population: references run on the same signals (pydmd, dense or none;
    /// never at paper scale).
    #[arg(
        long,
        default_value = "pydmd,dense",
        value_delimiter = ',',
        requires = "population"
    )]
    pub references: Vec<String>,
    /// Population: the engine measured (dense, hankel, hankel-fast).
    #[arg(long, default_value = "hankel", requires = "population")]
    pub engine: String,
    /// Population: the JSONL file, one line per signal, appended and resumed
    /// (default WORK_DIR/population-SCALE.jsonl).
    #[arg(long, requires = "population")]
    pub out: Option<PathBuf>,
}

/// The three sizes `(name, n, d, max_level)`.
const SIZES: [(&str, usize, usize, usize); 3] = [
    ("small", 3000, 2000, 6),
    ("medium", 10051, 8000, 9),
    ("paper", 40201, 32000, 11),
];

/// The seeded gear-like benchmark signal.
pub fn gear_signal(n: usize, seed: u64) -> Vec<f64> {
    let mut state = seed;
    let mut uni = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let w = 2.0 * std::f64::consts::PI / 837.76;
    (0..n)
        .map(|i| {
            let t = i as f64;
            let mut v = 0.0;
            for (h, a) in [(1.0, 1.0), (2.0, 0.5), (3.0, 0.25)] {
                v += a * (h * w * t + 0.3 * h).cos();
            }
            let tau = ((i + 13404 - 2500) % 13404) as f64;
            v += 2.0 * (-tau / 40.0).exp() * (0.9 * tau).sin();
            let (u1, u2) = (uni(), uni());
            v + 0.05 * (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        })
        .collect()
}

fn engine(name: &str) -> anyhow::Result<Box<dyn TimeDelayMrdmd>> {
    Ok(match name {
        "dense" => Box::new(DenseEngine),
        "hankel" => Box::new(HankelEngine::new(HankelMode::Exact)),
        "hankel-fast" => Box::new(HankelEngine::new(HankelMode::Fast)),
        other => bail!("unknown engine {other:?}: use dense, hankel or hankel-fast"),
    })
}

fn write_f64(path: &PathBuf, v: &[f64]) -> anyhow::Result<()> {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    Ok(crate::io::write_atomic(path, &bytes)?)
}

fn read_f64(path: &PathBuf) -> anyhow::Result<Vec<f64>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("chunks of 8")))
        .collect())
}

/// One measurement in this process: prints `seconds peak_bytes ranks...`.
fn child(args: &[String], rank: Rank) -> anyhow::Result<()> {
    let [name, signal, delay, max_level, out] = args else {
        bail!("--child needs ENGINE SIGNAL DELAY MAX_LEVEL OUT");
    };
    let y = if signal.starts_with("sim:") {
        population::SignalSpec::parse_child_arg(signal)?.signal()?
    } else {
        read_f64(&PathBuf::from(signal))?
    };
    let delay: usize = delay.parse()?;
    let max_level: usize = max_level.parse()?;
    let eng = engine(name)?;
    // the peak from here on is the decomposition's (plus the signal and the
    // process's baseline), not the simulation's
    crate::resources::reset_peak_rss();
    let opts = MrdmdOptions {
        dmd: DmdOptions {
            rank,
            modes: ModeKind::Projected,
        },
        max_level,
        max_cycles: 1.0,
    };
    let cpu0 = crate::resources::cpu_seconds().unwrap_or(f64::NAN);
    let t = Instant::now();
    let dec = eng.decompose(&y, delay, &opts, &Request::default())?;
    let secs = t.elapsed().as_secs_f64();
    let cpu = crate::resources::cpu_seconds().unwrap_or(f64::NAN) - cpu0;
    write_f64(
        &PathBuf::from(out),
        dec.residual(0).expect("r_0 was requested"),
    )?;
    let ranks: Vec<String> = dec
        .levels
        .iter()
        .map(|l| format!("{}/{}", l[0].rank, l[0].slow.len()))
        .collect();
    println!(
        "{secs} {} {cpu} {}",
        crate::resources::peak_rss().unwrap_or(0),
        ranks.join(",")
    );
    Ok(())
}

struct Measured {
    secs: f64,
    peak: u64,
    cpu: f64,
    ranks: String,
}

fn parse_child(stdout: &str) -> anyhow::Result<Measured> {
    let line = stdout
        .lines()
        .last()
        .context("no output from the measurement")?;
    let mut it = line.split_whitespace();
    Ok(Measured {
        secs: it.next().context("no time")?.parse()?,
        peak: it.next().context("no memory")?.parse()?,
        cpu: it.next().context("no CPU time")?.parse()?,
        ranks: it.next().unwrap_or("").to_string(),
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

/// The `--svd-rank` rule as `bench_pydmd.py` takes it.
fn pydmd_rank(svd_rank: &str) -> anyhow::Result<String> {
    Ok(match Rank::parse(svd_rank)? {
        Rank::OptimalHardThreshold => "0".to_string(),
        Rank::Full => "-1".to_string(),
        Rank::Energy(f) => f.to_string(),
        Rank::Fixed(r) => r.to_string(),
    })
}

/// One measurement of `engine` in a fresh child process (this binary,
/// `bench --child`): `signal` a float64 file or a `sim:` signal, `r_0`
/// written to `out`; a failure as the child's own sentence.
fn run_engine_child(
    exe: &std::path::Path,
    svd_rank: &str,
    engine: &str,
    signal: &str,
    (delay, max_level): (usize, usize),
    out: &std::path::Path,
) -> anyhow::Result<Measured> {
    let o = Command::new(exe)
        .args(["bench", "--svd-rank", svd_rank, "--child", engine, signal])
        .args([delay.to_string(), max_level.to_string()])
        .arg(out)
        .output()
        .context("cannot run the measurement")?;
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr);
        let err = err.trim();
        bail!(
            "{}",
            if err.is_empty() {
                format!("the process ended with {}", o.status)
            } else {
                err.trim_start_matches("error: ").to_string()
            }
        );
    }
    parse_child(&String::from_utf8_lossy(&o.stdout))
}

/// PyDMD's `MrDMD` on the float64 signal `signal` through the timing
/// script (`runs` runs, the median), `r_0` written to `out`; a failure as
/// the script's last line of stderr.
fn run_pydmd(
    args: &BenchArgs,
    signal: &std::path::Path,
    (delay, max_level): (usize, usize),
    pydmd_rank: &str,
    runs: usize,
    out: &std::path::Path,
) -> anyhow::Result<Measured> {
    let o = Command::new(&args.python)
        .arg(&args.pydmd_script)
        .args(["--signal", &signal.to_string_lossy()])
        .args(["--delay", &delay.to_string()])
        .args(["--max-level", &max_level.to_string()])
        .args(["--svd-rank", pydmd_rank, "--runs", &runs.to_string()])
        .args(["--out", &out.to_string_lossy()])
        .output()
        .with_context(|| format!("cannot run {}", args.python))?;
    if !o.status.success() {
        bail!(
            "{}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("PyDMD failed")
        );
    }
    parse_child(&String::from_utf8_lossy(&o.stdout))
}

/// Runs `gearscope bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    let rank = Rank::parse(&args.svd_rank)?;
    if let Some(c) = &args.child {
        return child(c, rank);
    }
    if args.population {
        return population::run(&args);
    }
    if args.runs == 0 || args.paper_runs == 0 {
        bail!("the number of runs must be at least 1");
    }
    for e in &args.engines {
        engine(e)?;
    }
    // every size checked before the table starts
    let sizes = args
        .sizes
        .iter()
        .map(|size| {
            SIZES
                .iter()
                .find(|s| s.0 == size)
                .with_context(|| format!("unknown size {size:?}: use small, medium or paper"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    std::fs::create_dir_all(&args.work_dir)
        .with_context(|| format!("cannot create {}", args.work_dir.display()))?;
    let exe = std::env::current_exe().context("cannot find the gearscope binary")?;
    let pydmd_rank = pydmd_rank(&args.svd_rank)?;
    println!(
        "| size | n | d | max_level | engine | runs | wall (s, median) | CPU (s, median) | peak memory (MB) | first-bin rank/slow per level | r_0 rel. diff. vs PyDMD | PyDMD wall (s) | PyDMD CPU (s) | PyDMD peak (MB) | wall speed-up | CPU speed-up |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &&(name, n, d, max_level) in &sizes {
        let runs = if name == "paper" {
            args.paper_runs
        } else {
            args.runs
        };
        let y = gear_signal(n, args.seed);
        let sig_path = args.work_dir.join(format!("{name}.f64"));
        write_f64(&sig_path, &y)?;
        // PyDMD first (same input, same run)
        let mut pydmd: Option<(f64, u64, f64, Vec<f64>)> = None;
        if args.python != "none" && name != "paper" {
            let out = args.work_dir.join(format!("{name}.pydmd.r0.f64"));
            match run_pydmd(&args, &sig_path, (d, max_level), &pydmd_rank, runs, &out) {
                Ok(m) => pydmd = Some((m.secs, m.peak, m.cpu, read_f64(&out)?)),
                Err(e) => eprintln!("PyDMD did not run at size {name}: {e:#}"),
            }
        }
        for e in &args.engines {
            if e == "dense" && name == "paper" {
                continue;
            }
            let out = args.work_dir.join(format!("{name}.{e}.r0.f64"));
            let mut times = Vec::new();
            let mut peaks = Vec::new();
            let mut cpus = Vec::new();
            let mut ranks = String::new();
            for _ in 0..runs {
                let m = run_engine_child(
                    &exe,
                    &args.svd_rank,
                    e,
                    &sig_path.to_string_lossy(),
                    (d, max_level),
                    &out,
                )
                .with_context(|| format!("the {e} engine failed at size {name}"))?;
                times.push(m.secs);
                peaks.push(m.peak as f64);
                cpus.push(m.cpu);
                ranks = m.ranks;
            }
            let t = median(times);
            let cpu = median(cpus);
            let peak = median(peaks) / 1e6;
            let r0 = read_f64(&out)?;
            let dash = || "–".to_string();
            let (vs, pt, pc, pm, ratio, cratio) = match &pydmd {
                Some((ps, pp, pcpu, pr)) => (
                    format!("{:.1e}", rel_l2(&r0, pr)),
                    format!("{ps:.2}"),
                    format!("{pcpu:.2}"),
                    format!("{:.0}", *pp as f64 / 1e6),
                    format!("{:.0}×", ps / t),
                    format!("{:.0}×", pcpu / cpu),
                ),
                None => (dash(), dash(), dash(), dash(), dash(), dash()),
            };
            println!(
                "| {name} | {n} | {d} | {max_level} | {e} | {runs} | {t:.2} | {cpu:.2} | {peak:.0} | {ranks} | {vs} | {pt} | {pc} | {pm} | {ratio} | {cratio} |"
            );
        }
    }
    Ok(())
}
