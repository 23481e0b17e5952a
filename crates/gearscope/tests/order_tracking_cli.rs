//! Order tracking end to end (docs/order-tracking.md): a simulated cracked
//! gear whose speed drifts by ±20 %, with an 8-pulse tachometer, through
//! `gearscope simulate` and `gearscope detect --tach`. The crack is located
//! within 2° of its window only with the resampling: the same recording
//! resampled at the nominal constant speed (a tachometer that knows nothing
//! of the drift) is not, and neither is the recording analysed as it is,
//! without `--tach` (the constant-rate assumption, on the recording
//! decimated to 1031 samples per nominal revolution so that the run takes
//! about a second). A turbulent-speed recording is located with `--tach`
//! too, and `--speed-from-mesh` locates the drifting one without a
//! tachometer.

use std::path::{Path, PathBuf};
mod common;
use common::run;

/// Four nominal revolutions of the damaged gear (13404 samples each).
const SAMPLES: &str = "53616";
/// Angle samples per gear revolution after resampling (64 per mesh period).
const M: &str = "1024";

/// Simulates the drifting recording and writes `acc,tach` (no time or angle
/// column: the shape of a real recording); returns it with the true gear
/// angle at every sample.
fn drifting_recording(dir: &Path) -> (PathBuf, Vec<f64>, Vec<f64>) {
    let sim = dir.join("sim.csv");
    let (ok, _, err) = run(&[
        "simulate",
        "--crack",
        "--samples",
        SAMPLES,
        "--speed-profile",
        "drift:0.2:3",
        "--tach-pulses",
        "8",
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let table = gearscope::io::read_table(&sim).unwrap();
    let col = |name: &str| {
        table
            .column(&name.parse().unwrap())
            .unwrap_or_else(|e| panic!("{name}: {e}"))
            .to_vec()
    };
    let (acc, tach, angle, t) = (col("acc"), col("tach"), col("angle_deg"), col("t"));
    // a tachometer of the same kind at the constant nominal speed: order
    // tracking with it is the constant-rate assumption of a run without a
    // tachometer, at the same angle density and cost
    let rev = gearsim::GearParams::default().revolution_period();
    let nominal_angle: Vec<f64> = t.iter().map(|t| 360.0 * t / rev).collect();
    let nominal = gearsim::measurement::tachometer(&nominal_angle, 8, 1.0).unwrap();
    // the speed really drifts by about ±20 %
    let rate: Vec<f64> = angle.windows(2).map(|w| w[1] - w[0]).collect();
    let (lo, hi) = rate
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &r| (l.min(r), h.max(r)));
    let nominal_rate = 360.0 / 13404.13;
    assert!(
        lo < 0.82 * nominal_rate && hi > 1.18 * nominal_rate,
        "{lo} {hi}"
    );
    let mut text = String::from("acc,tach,nominal\n");
    for ((a, t), n) in acc.iter().zip(&tach).zip(&nominal) {
        text.push_str(&format!("{a:.17e},{t},{n}\n"));
    }
    let rec = dir.join("drift.csv");
    std::fs::write(&rec, text).unwrap();
    (rec, tach, angle)
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn angular_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// Distance of `loc` from the crack window [67°, 72°) (0 inside).
fn from_crack(loc: f64) -> f64 {
    let a = loc.rem_euclid(360.0);
    if (67.0..72.0).contains(&a) {
        0.0
    } else {
        angular_distance(a, 67.0).min(angular_distance(a, 72.0))
    }
}

#[test]
fn the_crack_is_located_in_gear_degrees_only_with_the_tachometer() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, tach, angle) = drifting_recording(dir.path());
    // angle 0 of the tracking is the first detected pulse: its true gear angle
    let pulses = sigproc::tach::pulses_with_hysteresis(&tach, 0.1).unwrap();
    let k = pulses[0].floor() as usize;
    let first = angle[k] + (pulses[0] - k as f64) * (angle[k + 1] - angle[k]);
    assert!((first - 45.0).abs() < 0.01, "first pulse at {first}°");

    let out = dir.path().join("tach");
    let (ok, _, err) = run(&[
        "detect",
        rec.to_str().unwrap(),
        "--tach",
        "tach",
        "--pulses-per-rev",
        "8",
        "--samples-per-rev",
        M,
        "--max-level",
        "6",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(!err.contains("rejected"), "{err}");
    let s = summary(&out);
    let ot = &s["order_tracking"];
    assert_eq!(ot["source"], "tachometer");
    assert_eq!(ot["samples_per_rev"], 1024);
    assert_eq!(ot["rejected_pulses"], 0);
    assert_eq!(s["detection"]["periodic"], true, "{}", s["detection"]);
    let loc = s["detection"]["location_deg"].as_f64().unwrap();
    // gear degrees from the first pulse, back to the gear's own zero
    let located = loc + first;
    assert!(
        from_crack(located) <= 2.0,
        "located at {located}° (tracking {loc}° + first pulse {first}°)"
    );

    // the same recording without the speed information (resampled as if the
    // speed were the nominal constant one): no periodic detection at the crack
    let out2 = dir.path().join("plain");
    let (ok, _, err) = run(&[
        "detect",
        rec.to_str().unwrap(),
        "--tach",
        "nominal",
        "--pulses-per-rev",
        "8",
        "--samples-per-rev",
        M,
        "--max-level",
        "6",
        "--no-figures",
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let s2 = summary(&out2);
    let periodic = s2["detection"]["periodic"].as_bool().unwrap_or(false);
    let loc2 = s2["detection"]["location_deg"].as_f64();
    let located_without = periodic && loc2.is_some_and(|l| from_crack(l) <= 2.0);
    assert!(
        !located_without,
        "without --tach: periodic {periodic}, location {loc2:?}"
    );
}

/// Decimation factor of the no-resampling comparison: 13404.13 / 13 =
/// 1031.1 samples per nominal revolution, the density of the `--tach` runs'
/// 1024-sample angle grid.
///
/// Why decimate: `detect` without `--tach` analyses the recording on its
/// own time grid with the default delay `round(0.796 n)`; on the full-rate
/// 53616 samples that is a 42 700-row embedding and takes minutes, on 4125
/// samples it takes about a second, and the comparison with `--tach` is
/// then at the same size. The decimation is uniform in time (a zero-phase
/// low-pass at the new Nyquist frequency, `sigproc::order_tracking::lowpass`,
/// then every 13th sample), so it changes the sampling rate but not the
/// constant-rate assumption: a revolution is still taken as 1031 samples
/// wherever the speed is. The low-pass matters: without it the crack's
/// broadband transients alias and `--tach` places the crack at 340°; with
/// it `--tach` gives the full-rate run's 22.5° exactly.
const DECIMATION: usize = 13;

/// Simulates `--speed-profile PROFILE` with an 8-pulse tachometer and
/// writes `acc,tach` decimated by [`DECIMATION`]; returns the file, the
/// true gear angle of the first tachometer pulse the detector uses (its
/// angle 0) and the true gear angle at every decimated sample.
fn decimated_recording(dir: &Path, profile: &str, name: &str) -> (PathBuf, f64, Vec<f64>) {
    let sim = dir.join(format!("{name}-sim.csv"));
    let (ok, _, err) = run(&[
        "simulate",
        "--crack",
        "--samples",
        SAMPLES,
        "--speed-profile",
        profile,
        "--tach-pulses",
        "8",
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let table = gearscope::io::read_table(&sim).unwrap();
    let col = |name: &str| table.column(&name.parse().unwrap()).unwrap().to_vec();
    let (acc, tach, angle) = (col("acc"), col("tach"), col("angle_deg"));
    let smooth = sigproc::order_tracking::lowpass(&acc, 0.5 / DECIMATION as f64);
    let pick = |x: &[f64]| -> Vec<f64> { x.iter().step_by(DECIMATION).copied().collect() };
    let (acc, tach, angle) = (pick(&smooth), pick(&tach), pick(&angle));
    let pulses = sigproc::tach::pulses_with_hysteresis(&tach, 0.1).unwrap();
    let k = pulses[0].floor() as usize;
    let first = angle[k] + (pulses[0] - k as f64) * (angle[k + 1] - angle[k]);
    let mut text = String::from("acc,tach\n");
    for (a, t) in acc.iter().zip(&tach) {
        text.push_str(&format!("{a:.17e},{t}\n"));
    }
    let rec = dir.join(format!("{name}.csv"));
    std::fs::write(&rec, text).unwrap();
    (rec, first, angle)
}

/// `detect` with the given options after the recording; the summary and
/// the wall time.
fn detect(rec: &Path, out: &Path, options: &[&str]) -> serde_json::Value {
    let mut args = vec!["detect", rec.to_str().unwrap()];
    args.extend_from_slice(options);
    args.extend([
        "--max-level",
        "6",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (ok, _, err) = run(&args);
    assert!(ok, "{args:?}: {err}");
    summary(out)
}

/// `(periodic, location_deg)` of a summary.
fn located(s: &serde_json::Value) -> (bool, Option<f64>) {
    (
        s["detection"]["periodic"].as_bool().unwrap_or(false),
        s["detection"]["location_deg"].as_f64(),
    )
}

const TACH: [&str; 8] = [
    "--column",
    "acc",
    "--tach",
    "tach",
    "--pulses-per-rev",
    "8",
    "--samples-per-rev",
    M,
];

/// `detect --tach` on a decimated recording: the crack located within 2° of
/// its window (gear degrees from the first pulse at `first`).
fn located_with_tach(rec: &Path, out: &Path, first: f64) {
    let s = detect(rec, out, &TACH);
    let (periodic, loc) = located(&s);
    assert!(periodic, "{}", s["detection"]);
    let with_tach = loc.unwrap() + first;
    assert!(
        from_crack(with_tach) <= 2.0,
        "with --tach located at {with_tach}°"
    );
}

/// The same samples without `--tach`: one revolution taken as the nominal
/// 1031 samples (13404.13 / 13) everywhere, angle 0 at the first sample.
fn detect_without_tach(rec: &Path, out: &Path) -> serde_json::Value {
    detect(rec, out, &["--column", "acc", "--samples-per-rev", "1031"])
}

#[test]
fn without_resampling_the_drifting_crack_is_not_located() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, first, _) = decimated_recording(dir.path(), "drift:0.2:3", "drift");
    assert!((first - 45.0).abs() < 0.5, "first pulse at {first}°");

    // with the tachometer: within 2° of the crack window
    located_with_tach(&rec, &dir.path().join("tach"), first);

    // the same samples without --tach: one revolution taken as the nominal
    // 1031 samples (13404.13 / 13) everywhere, angle 0 at the first sample
    // (the gear's own zero); the crack is either not found periodic or
    // placed more than 2° from its window
    let s = detect_without_tach(&rec, &dir.path().join("plain"));
    assert!(s.get("order_tracking").is_none_or(|v| v.is_null()));
    let (periodic, loc) = located(&s);
    if periodic {
        let l = loc.unwrap();
        assert!(
            from_crack(l) > 2.0,
            "without --tach the crack was located at {l}°, within 2° of its window"
        );
    }
}

#[test]
fn a_turbulent_speed_crack_is_located_with_the_tachometer() {
    // turbulent:0.2:1:3: relative std 0.2 and a time constant of 3 nominal
    // revolutions, seed 1. The outcome depends on the realisation (four
    // revolutions only): of eleven profiles tried (docs/order-tracking.md)
    // six were located within 2° with --tach; this seed is one of them, and
    // the test guards that the tracking keeps locating it.
    let dir = tempfile::tempdir().unwrap();
    let (rec, first, _) = decimated_recording(dir.path(), "turbulent:0.2:1:3", "turb");
    located_with_tach(&rec, &dir.path().join("tach"), first);
    let s = detect_without_tach(&rec, &dir.path().join("plain"));
    let (periodic, loc) = located(&s);
    assert!(
        !(periodic && loc.is_some_and(|l| from_crack(l) <= 2.0)),
        "without --tach: periodic {periodic}, location {loc:?}"
    );
}

#[test]
fn speed_from_mesh_locates_the_drifting_crack_within_its_angle_uncertainty() {
    // the decimated drifting recording (1031 samples per nominal
    // revolution), analysed without its tachometer column
    let dir = tempfile::tempdir().unwrap();
    let (rec, _, angle) = decimated_recording(dir.path(), "drift:0.2:3", "drift");
    // ORDER 32: the second mesh harmonic of the 16-tooth gear, this
    // signal's strongest line (its spectrum in orders peaks at 29–32, ten
    // times the order-16 line), the harmonic to pick (docs/order-tracking.md)
    let s = detect(
        &rec,
        &dir.path().join("mesh32"),
        &[
            "--column",
            "acc",
            "--speed-from-mesh",
            "32",
            "--samples-per-rev",
            M,
        ],
    );
    let ot = &s["order_tracking"];
    assert_eq!(ot["source"], "mesh harmonic");
    // the tolerance from the stated uncertainty: an independent frequency
    // error σ_f per frame integrates over K frames of `hop` samples to an
    // angle error of σ_f / ORDER · hop · √K revolutions; two of them
    let sigma_f = ot["frequency_std_error"].as_f64().unwrap();
    let hop = ot["hop"].as_f64().unwrap();
    let frames = ot["frames"].as_f64().unwrap();
    let sigma_deg = 360.0 * sigma_f / 32.0 * hop * frames.sqrt();
    let tolerance = 2.0 * sigma_deg;
    assert!(
        (5.0..20.0).contains(&tolerance),
        "tolerance {tolerance}° (σ_f {sigma_f}, hop {hop}, {frames} frames)"
    );
    // angle 0 of the tracking is the first frame centre: its true gear angle
    let c = ot["first_sample"].as_f64().unwrap();
    let k = c.floor() as usize;
    let zero = angle[k] + (c - k as f64) * (angle[k + 1] - angle[k]);
    let (periodic, loc) = located(&s);
    assert!(periodic, "{}", s["detection"]);
    let at = loc.unwrap() + zero;
    assert!(
        from_crack(at) <= tolerance,
        "--speed-from-mesh 32 located the crack at {at}°, {:.1}° from its window (tolerance {tolerance:.1}°)",
        from_crack(at)
    );

    // ORDER 16 (the first mesh harmonic, ten times weaker): without the
    // nominal speed the strongest line (order 32) is taken for it, the speed
    // comes out doubled; with --nominal-samples-per-rev the order-16 line is
    // tracked, within ±30 % of 16 / 1031 cycles per sample
    let nominal = 16.0 / (13404.13 / DECIMATION as f64);
    let band = |s: &serde_json::Value| {
        (
            s["order_tracking"]["mesh_frequency_min"].as_f64().unwrap(),
            s["order_tracking"]["mesh_frequency_max"].as_f64().unwrap(),
        )
    };
    let s = detect(
        &rec,
        &dir.path().join("mesh16"),
        &[
            "--column",
            "acc",
            "--speed-from-mesh",
            "16",
            "--samples-per-rev",
            M,
        ],
    );
    let (lo, hi) = band(&s);
    assert!(lo > 1.5 * nominal, "without the nominal speed: {lo}..{hi}");
    let s = detect(
        &rec,
        &dir.path().join("mesh16n"),
        &[
            "--column",
            "acc",
            "--speed-from-mesh",
            "16",
            "--nominal-samples-per-rev",
            "1031.087",
            "--samples-per-rev",
            M,
        ],
    );
    let (lo, hi) = band(&s);
    assert!(
        lo >= 0.7 * nominal && hi <= 1.4 * nominal && lo < 0.85 * nominal,
        "with the nominal speed: {lo}..{hi} around {nominal}"
    );
    assert_eq!(s["order_tracking"]["nominal_samples_per_rev"], 1031.087);
}

#[test]
fn outlier_pulses_give_one_warning_and_bad_options_one_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _, _) = drifting_recording(dir.path());
    // add a spurious pulse: a short 5 V blip in the middle of a low phase
    let text = std::fs::read_to_string(&rec).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut low_run = 0;
    let mut spot = None;
    for (i, l) in lines.iter().enumerate().skip(20_000) {
        if l.split(',').nth(1) == Some("0") {
            low_run += 1;
            if low_run == 300 {
                spot = Some(i);
                break;
            }
        } else {
            low_run = 0;
        }
    }
    let spot = spot.expect("a low phase");
    for line in lines.iter_mut().skip(spot).take(3) {
        let mut f: Vec<&str> = line.split(',').collect();
        f[1] = "5";
        *line = f.join(",");
    }
    let bad = dir.path().join("blip.csv");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    let out = dir.path().join("o");
    let (ok, _, err) = run(&[
        "detect",
        bad.to_str().unwrap(),
        "--tach",
        "tach",
        "--pulses-per-rev",
        "8",
        "--samples-per-rev",
        "256",
        "--max-level",
        "4",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let warnings: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("rejected as outliers"))
        .collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(warnings[0].starts_with("warning: 1 of "), "{}", warnings[0]);
    assert_eq!(summary(&out)["order_tracking"]["rejected_pulses"], 1);

    for (args, needle) in [
        (vec!["--tach", "tach"], "--tach needs --pulses-per-rev"),
        (
            vec!["--pulses-per-rev", "8"],
            "--pulses-per-rev needs --tach",
        ),
        (
            vec![
                "--tach",
                "tach",
                "--pulses-per-rev",
                "8",
                "--samples-per-rev",
                "100.5",
            ],
            "whole number",
        ),
        (
            vec!["--tach", "nope", "--pulses-per-rev", "8"],
            "tachometer column",
        ),
        (vec!["--tach", "acc", "--pulses-per-rev", "0"], "at least 1"),
        (
            vec!["--nominal-samples-per-rev", "1000"],
            "--nominal-samples-per-rev needs --speed-from-mesh",
        ),
        (
            vec!["--speed-from-mesh", "16", "--nominal-samples-per-rev", "0"],
            "positive number of samples",
        ),
        (
            vec!["--speed-from-mesh", "16", "--nominal-samples-per-rev", "2"],
            "outside",
        ),
    ] {
        let mut a = vec!["detect", rec.to_str().unwrap()];
        a.extend(args.iter().copied());
        a.extend(["--out", out.to_str().unwrap()]);
        let (ok, _, err) = run(&a);
        assert!(!ok, "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn speed_from_mesh_states_its_uncertainty_and_baseline_tsa_tracks() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _, _) = drifting_recording(dir.path());
    let out = dir.path().join("mesh");
    let (ok, _, err) = run(&[
        "detect",
        rec.to_str().unwrap(),
        "--column",
        "acc",
        "--speed-from-mesh",
        "32",
        "--samples-per-rev",
        "512",
        "--max-level",
        "5",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(err.contains("standard error"), "{err}");
    let ot = summary(&out)["order_tracking"].clone();
    assert_eq!(ot["source"], "mesh harmonic");
    let se = ot["frequency_std_error"].as_f64().unwrap();
    let res = ot["frequency_resolution"].as_f64().unwrap();
    assert!((se - res / 12f64.sqrt()).abs() < 1e-15);
    // the strongest line of this signal is the second mesh harmonic (order
    // 32); the tracked band covers the ±20 % drift around the nominal
    // 32 / 13404 cycles per sample
    let nominal = 32.0 / 13404.13;
    let (lo, hi) = (
        ot["mesh_frequency_min"].as_f64().unwrap(),
        ot["mesh_frequency_max"].as_f64().unwrap(),
    );
    assert!(lo < 0.85 * nominal && hi > 1.15 * nominal, "{lo} {hi}");
    assert!(lo > 0.7 * nominal && hi < 1.3 * nominal, "{lo} {hi}");

    let tsa = dir.path().join("tsa");
    let (ok, _, err) = run(&[
        "baseline",
        "tsa",
        rec.to_str().unwrap(),
        "--column",
        "acc",
        "--tach",
        "tach",
        "--pulses-per-rev",
        "8",
        "--samples-per-rev",
        "1024",
        "--out",
        tsa.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let s = summary(&tsa);
    assert_eq!(s["mesh_period_samples"], 64.0);
    assert_eq!(s["order_tracking"]["samples_per_rev"], 1024);
    let avg = gearscope::io::read_signal(tsa.join("tsa.npy"), None).unwrap();
    assert_eq!(avg.values.len(), 64);
}
