//! Integration test of `gearscope demo --quick`: every figure file is written,
//! `index.html` references only files that exist (and no network URL), the
//! summary is measured and shows the steady-load crack in the mrDMD residual,
//! and — when Debian's chromium is installed — the page renders in headless
//! Chromium without console errors (tests/browser/check_page.sh; the
//! screenshot is kept as `$CARGO_TARGET_DIR/demo-artefacts/screenshot.png`,
//! or in the system temporary directory).

use std::path::{Path, PathBuf};
use std::process::Command;

use gearscope::report::referenced_urls;

const FIGURES: &[&str] = &[
    "fig01_tiling",
    "fig04_steady",
    "fig05_wind",
    "fig06_wind5",
    "fig07_wind13",
    "fig08_difference",
    "fig09_spectra",
    "fig10_tsa_amplitude",
    "fig11_tsa_phase",
    "fig12_imfs",
    "fig13_imf1_envelope",
    "fig14_residual_steady",
    "fig15_residual_wind5",
    "fig16_residual_wind13",
    "fig17_squared_amplitude",
    "fig18_shallow",
    "fig19_modes",
    "fig25_components",
    "fig26_partial",
];

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("workspace root")
        .to_path_buf()
}

#[test]
fn quick_demo_writes_a_complete_page() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let out = dir.path().join("demo");
    let run = Command::new(env!("CARGO_BIN_EXE_gearscope"))
        .args(["demo", "--quick", "--out"])
        .arg(&out)
        .output()
        .expect("run gearscope");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "demo failed: {stderr}");
    // a progress line for every stage
    for stage in [
        "simulating",
        "baselines",
        "mrDMD L = 7",
        "counter-example",
        "figures",
        "report",
    ] {
        assert!(
            stderr.contains(stage),
            "no progress line for {stage}: {stderr}"
        );
    }

    for stem in FIGURES {
        for ext in ["png", "svg"] {
            let f = out.join(format!("{stem}.{ext}"));
            let len = std::fs::metadata(&f).map(|m| m.len()).unwrap_or(0);
            assert!(len > 1000, "{} missing or tiny ({len} bytes)", f.display());
        }
    }

    let html = std::fs::read_to_string(out.join("index.html")).expect("index.html");
    assert!(
        html.contains("quick"),
        "the page must say it is the quick configuration"
    );
    assert!(!html.contains("<script"), "the page must have no scripts");
    let urls = referenced_urls(&html);
    let mut images = 0;
    for u in &urls {
        assert!(
            !u.contains("://"),
            "network or absolute URL in the page: {u}"
        );
        if u.starts_with('#') || u.starts_with("data:") {
            continue;
        }
        assert!(
            out.join(u).is_file(),
            "index.html references a missing file {u}"
        );
        images += u.ends_with(".png") as usize;
    }
    assert_eq!(images, FIGURES.len(), "one PNG per figure");
    for stem in FIGURES {
        assert!(
            html.contains(&format!("src=\"{stem}.png\"")),
            "{stem} not on the page"
        );
    }
    for heading in [
        "Summary: does the damage stand out?",
        "Parameters",
        "Run times",
    ] {
        assert!(html.contains(heading), "no table {heading:?}");
    }

    // The summary is measured: the steady-load crack stands out in the mrDMD
    // residual envelope near 67–72° and the healthy control does not.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["mode"], "quick");
    let scen = summary["scenarios"].as_array().unwrap();
    assert_eq!(scen.len(), 6);
    let get = |name: &str| scen.iter().find(|s| s["scenario"] == name).unwrap().clone();
    let cracked = get("steady-cracked");
    let healthy = get("steady-healthy");
    let ratio = summary["stands_out_ratio"].as_f64().unwrap();
    let rc = cracked["mrdmd_ratio"].as_f64().unwrap();
    let rh = healthy["mrdmd_ratio"].as_f64().unwrap();
    assert!(rc > ratio, "steady crack does not stand out: ρ = {rc}");
    assert!(rh < ratio, "healthy control flagged: ρ = {rh}");
    let peak = cracked["mrdmd_peak_angle"].as_f64().unwrap();
    assert!((62.0..=77.0).contains(&peak), "peak at {peak}°");
    // The modal analysis (figures 19, 25, 26) of the 13 m/s cracked run: one
    // component p_0^l per level 0..=7, the first modes of levels 1, 3, 5 with
    // |ω| growing with the level (deeper bins admit faster slow modes), and
    // the partial reconstruction of levels 0..=3 leaving exactly the L = 3
    // residual of figure 18.
    let modal = &summary["modal"];
    assert_eq!(modal["scenario"], "wind13-cracked");
    assert_eq!(modal["mode_levels"], serde_json::json!([1, 3, 5]));
    let levels = modal["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 8, "{levels:?}");
    let omega = |l: usize| levels[l]["first_mode_abs_omega"].as_f64();
    let (w1, w3, w5) = (omega(1).unwrap(), omega(3).unwrap(), omega(5).unwrap());
    assert!(0.0 < w1 && w1 < w3 && w3 < w5, "|ω| = {w1}, {w3}, {w5}");
    // a slow mode of a bin of n snapshots has |ln λ| < 2π / n
    for l in [1usize, 3, 5] {
        let n = levels[l]["bin_snapshots"].as_f64().unwrap();
        let w = omega(l).unwrap();
        assert!(
            w * 0.015 < 2.0 * std::f64::consts::PI / n,
            "level {l}: |ω| = {w}"
        );
    }
    assert_eq!(modal["partial_levels"], 3);
    let e = modal["partial_equals_counter_residual_rel"]
        .as_f64()
        .unwrap();
    assert!(
        e < 1e-9,
        "partial reconstruction + L = 3 residual ≠ ỹ_0: {e}"
    );
    let left = modal["partial_leftover_ratio"].as_f64().unwrap();
    let shallow = get("wind13-cracked")["mrdmd_counter_ratio"]
        .as_f64()
        .unwrap();
    assert!(
        (left - shallow).abs() <= 1e-9 * shallow,
        "{left} vs {shallow}"
    );
    for text in [
        "|ω| = |ln λ|/Δt",
        "p_0^l",
        "levels 1, 3, 5",
        "Modal analysis of wind13-cracked",
    ] {
        assert!(
            html.contains(&gearscope::report::escape(text)),
            "the page does not say {text:?}"
        );
    }
    assert!(!html.contains("Not generated yet"));

    // Every run time is recorded.
    let stages = summary["timings"]["stages"].as_array().unwrap();
    assert!(stages.len() >= 6, "{stages:?}");

    // Headless Chromium, when installed.
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    if !Path::new(&chromium).exists() {
        // scripts/test.sh installs chromium and sets GEARSCOPE_REQUIRE_BROWSER
        assert!(
            std::env::var_os("GEARSCOPE_REQUIRE_BROWSER").is_none(),
            "{chromium} not found, but the browser check is required"
        );
        eprintln!("skipping the browser check: {chromium} not found (apt-get install -y chromium)");
        return;
    }
    // the screenshot is kept as a test artefact
    let artefacts = std::env::var_os("GEARSCOPE_ARTEFACTS")
        .or_else(|| std::env::var_os("CARGO_TARGET_DIR"))
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("target"))
        .join("demo-artefacts");
    std::fs::create_dir_all(&artefacts).unwrap();
    let shot = artefacts.join("screenshot.png");
    let check = Command::new("bash")
        .arg(workspace_root().join("tests/browser/check_page.sh"))
        .arg(out.join("index.html"))
        .arg(&shot)
        .output()
        .expect("run check_page.sh");
    assert!(
        check.status.success(),
        "browser check failed: {}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    assert!(std::fs::metadata(&shot).unwrap().len() > 20_000);
}

#[test]
fn a_demo_that_will_not_fit_in_memory_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let run = Command::new(env!("CARGO_BIN_EXE_gearscope"))
        .args(["demo", "--quick", "--memory-budget", "1M", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        stderr.contains("more than the memory budget of 1.00 MiB (--memory-budget;"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing may be written");
}
