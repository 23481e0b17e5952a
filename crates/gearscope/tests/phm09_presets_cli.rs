//! The ten PHM 2009 spur presets end to end through the command line: each
//! `phm09-spur-{30..50}hz-{high,low}` preset on a format-faithful PHM 2009
//! recording (whitespace text without a header, accelerometer 1,
//! accelerometer 2, tachometer; 4 s at 66666.67 Hz = 266667 lines,
//! synthesised here: the gear-mesh tones of the rig's geometry and noise on
//! both accelerometers, a 5 V pulse once per input-shaft revolution) runs
//! through `gearscope detect --preset NAME --dry-run`, and the
//! `summary.json` it writes must hold the paper's Appendix B, Table B delay
//! and window length (`d + 15000`), the channel `acc2`, the 80-tooth output
//! gear's revolution and the PHM sampling interval; `--channels all` plans
//! both accelerometers (not the tachometer) under the same protocol.
//!
//! What this runs: the CLI's reading of the PHM layout, the preset's
//! protocol resolution, the window plan and the memory estimate — not the
//! mrDMD (a full fit of a 48333-sample window with `d = 33333` takes
//! minutes per preset; `--dry-run` is the check-only mode that stops before
//! it). The library-level resolution is also checked in `tests/io.rs`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
mod common;
use common::run;

const LINES: usize = 266_667;
const FS: f64 = 66666.67;

/// Table B: input-shaft speed (Hz), delay, window length (`d + 15000`).
const TABLE_B: [(u32, usize, usize); 5] = [
    (30, 33333, 48333),
    (35, 28572, 43572),
    (40, 24999, 39999),
    (45, 22221, 37221),
    (50, 19998, 34998),
];

/// A PHM 2009 file at `input_hz`: the 32-tooth input mesh and the 48-tooth
/// output mesh (output shaft at 0.2 × input) with deterministic noise on
/// both accelerometers, the tachometer's pulse of 10 samples once per
/// input-shaft revolution.
fn write_phm09(dir: &Path, name: &str, input_hz: f64) -> PathBuf {
    use std::f64::consts::PI;
    let mut state = 0x9e37_79b9_7f4a_7c15u64 ^ input_hz.to_bits();
    let mut noise = || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let per_rev = FS / input_hz;
    let mut text = String::with_capacity(LINES * 36);
    for i in 0..LINES {
        let t = i as f64 / FS;
        let mesh_in = (2.0 * PI * 32.0 * input_hz * t).sin();
        let mesh_out = (2.0 * PI * 48.0 * 0.2 * input_hz * t).sin();
        let a = 0.8 * mesh_in + 0.2 * mesh_out + 0.1 * noise();
        let b = 0.3 * mesh_in + 0.6 * mesh_out + 0.1 * noise();
        let tach = if (i as f64 % per_rev) < 10.0 {
            5.0
        } else {
            0.0
        };
        writeln!(text, "{a:.6e}\t{b:.6e}\t{tach:.1}").unwrap();
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn every_table_b_preset_resolves_to_its_delay_and_length_through_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    for (hz, delay, length) in TABLE_B {
        let file = write_phm09(dir.path(), &format!("Spur 1 {hz}hz.txt"), f64::from(hz));
        for load in ["high", "low"] {
            let name = format!("phm09-spur-{hz}hz-{load}");
            let out = dir.path().join(&name);
            let (ok, _, err) = run(&[
                "detect",
                file.to_str().unwrap(),
                "--preset",
                name.as_str(),
                "--dry-run",
                "--memory-budget",
                "none",
                "--out",
                out.to_str().unwrap(),
            ]);
            assert!(ok, "{name}: {err}");
            assert!(err.contains("no mrDMD"), "{err}");
            let s: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                    .unwrap();
            assert_eq!(s["dry_run"], true);
            assert!(s["verdict"].is_null());
            let p = &s["parameters"];
            assert_eq!(p["delay"], delay, "{name}");
            assert_eq!(p["window"], length, "{name}");
            assert_eq!(p["preset"], name.as_str());
            assert_eq!(p["sources"]["delay"], "preset", "{name}");
            assert_eq!(p["sources"]["window"], "preset", "{name}");
            assert_eq!(p["max_level_requested"], 8);
            assert_eq!(p["teeth"], 80);
            assert_eq!(p["dt"].as_f64().unwrap(), 1.0 / FS);
            // the 80-tooth output gear at 0.2 × the input speed
            let spr = p["samples_per_rev"].as_f64().unwrap();
            assert!(
                (spr - FS / (0.2 * f64::from(hz))).abs() < 1e-6,
                "{name}: {spr}"
            );
            // the layout: acc2 of the columns acc1, acc2, tach
            assert_eq!(s["input"]["column"], "acc2");
            assert_eq!(s["input"]["column_index"], 1);
            assert_eq!(s["input"]["samples"], LINES);
            // the plan: 15000 snapshots of length d + 1, whole windows of the 4 s
            let plan = &s["plan"];
            assert_eq!(plan["snapshots"], 15000, "{name}");
            assert_eq!(plan["snapshot_length"], delay + 1);
            let m = LINES / length;
            assert_eq!(plan["windows"].as_array().unwrap().len(), m, "{name}");
            assert_eq!(plan["windows"][m - 1]["start"], (m - 1) * length);
            assert_eq!(plan["unanalysed_tail_samples"], LINES - m * length);
            assert!(plan["memory_estimate_bytes"].as_f64().unwrap() > 0.0);
        }
        // both accelerometers at once: `all` leaves the tachometer out, and
        // each channel gets the preset's protocol
        let name = format!("phm09-spur-{hz}hz-high");
        let out = dir.path().join(format!("{name}-channels"));
        let (ok, _, err) = run(&[
            "detect",
            file.to_str().unwrap(),
            "--preset",
            name.as_str(),
            "--channels",
            "all",
            "--dry-run",
            "--memory-budget",
            "none",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{name}: {err}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["dry_run"], true);
        assert_eq!(
            s["input"]["columns"],
            serde_json::json!(["acc1", "acc2", "tach"])
        );
        let rows = s["channels"].as_array().unwrap();
        assert_eq!(rows.len(), 2, "{s}");
        for (i, ch) in ["acc1", "acc2"].iter().enumerate() {
            assert_eq!(rows[i]["channel"], *ch);
            let cs: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(out.join(ch).join("summary.json")).unwrap(),
            )
            .unwrap();
            assert_eq!(cs["input"]["column"], *ch);
            assert_eq!(cs["parameters"]["delay"], delay);
            assert_eq!(cs["parameters"]["window"], length);
        }
    }
}
