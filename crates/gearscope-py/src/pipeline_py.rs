//! Binding of the command line's detection (`gearscope detect`) on an array:
//! the same protocol resolution (options, then the calibration's settings,
//! then the paper's defaults), the same mrDMD, index and calibration rule,
//! one window covering the whole array. Computed with the GIL released and
//! Ctrl-C honoured ([`crate::interrupt`]).
use gearscope::commands::detect::parse_calibration;
use gearscope::detection::builtin::builtin_calibrations;
use gearscope::io::{Format, Signal};
use gearscope::protocol::ProtocolArgs;
use gearscope::recording::{self, CalibrationChoice, WindowSpec};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::error::value_error as err;
use crate::interrupt::{interruptible, Watched};
use crate::mrdmd_py::{bin_dict, engine_of};

/// Algorithm 2 and the automated detection of `gearscope detect` on one
/// window: the whole `signal` (`angle_deg`: the gear's angle per sample).
/// `None` options take the calibration's value, else the paper's default.
/// `calibration` is the JSON text of a calibration file, `calibration_name`
/// what the verdict's reason calls it. Returns a dict (see
/// `gearscope.detect`).
#[pyfunction]
#[pyo3(signature = (signal, angle_deg=None, delay=None, max_level=None, max_cycles=None,
                    svd_rank=None, exact=false, snapshot=None, dt=None, engine=None,
                    samples_per_rev=None, deg_per_sample=None, teeth=None,
                    calibration=None, calibration_name="the calibration".to_string()))]
#[allow(clippy::too_many_arguments)]
fn detect_protocol<'py>(
    py: Python<'py>,
    signal: PyReadonlyArray1<'py, f64>,
    angle_deg: Option<PyReadonlyArray1<'py, f64>>,
    delay: Option<usize>,
    max_level: Option<usize>,
    max_cycles: Option<f64>,
    svd_rank: Option<String>,
    exact: bool,
    snapshot: Option<usize>,
    dt: Option<f64>,
    engine: Option<String>,
    samples_per_rev: Option<f64>,
    deg_per_sample: Option<f64>,
    teeth: Option<usize>,
    calibration: Option<String>,
    calibration_name: String,
) -> PyResult<Bound<'py, PyDict>> {
    // the recording type of the core owns its samples: one copy
    let values = signal.as_array().to_vec();
    let n = values.len();
    let angle = angle_deg.map(|a| a.as_array().to_vec());
    if let Some(a) = &angle {
        if a.len() != n {
            return Err(err(format!(
                "angle_deg has {} samples but the signal has {n}; give one angle per sample",
                a.len()
            )));
        }
    }
    if n < 3 {
        return Err(err(format!(
            "the signal has {n} samples; the time-delay mrDMD needs at least 3"
        )));
    }
    let recording = Signal {
        path: "the signal".into(),
        format: Format::Npy,
        values,
        name: "signal".into(),
        index: 0,
        columns: vec!["signal".into()],
        t: None,
        angle_deg: angle,
        sample_rate: None,
    };
    let args = ProtocolArgs {
        dt,
        delay,
        max_level,
        max_cycles,
        svd_rank,
        exact,
        snapshot,
        deg_per_sample,
        samples_per_rev,
        teeth,
        engine,
        window: Some(n),
        ..Default::default()
    };
    let explicit = calibration
        .as_deref()
        .map(|text| parse_calibration(text, &calibration_name))
        .transpose()
        .map_err(err)?;
    let protocol = args
        .resolve(
            &recording,
            explicit.as_ref().and_then(|c| c.configuration.as_ref()),
        )
        .map_err(err)?;
    let eng = engine_of(&protocol.engine)?;
    gearscope::memory::check_detect(n, &protocol.options, &protocol.engine, None).map_err(err)?;
    let builtins = builtin_calibrations().map_err(err)?;
    let spec = WindowSpec {
        index: 0,
        start: 0,
        len: n,
    };
    let window = interruptible(py, |cancel| {
        let watched = Watched {
            inner: eng.as_ref(),
            cancel,
        };
        recording::analyse_window(&recording, spec, &protocol, &watched)
    })?
    .map_err(err)?;
    let choice = recording::choose_calibration(
        explicit.as_ref().map(|c| (c, calibration_name.as_str())),
        &builtins,
        &window.configuration,
    );
    let assessment = recording::window_verdict(&window, &choice);

    let d = PyDict::new(py);
    d.set_item("verdict", assessment.verdict.name())?;
    d.set_item("verdict_reason", assessment.reason)?;
    d.set_item("damage_index", window.damage_index())?;
    match &choice {
        CalibrationChoice::Matched {
            calibration,
            builtin,
        } => {
            d.set_item("threshold", calibration.threshold)?;
            d.set_item("calibration_builtin", *builtin)?;
            d.set_item("calibration_source", calibration.source.as_str())?;
            d.set_item("false_alarm_rate", calibration.false_alarm_rate)?;
            d.set_item("mismatches", PyList::empty(py))?;
        }
        CalibrationChoice::Uncalibrated { mismatches, .. } => {
            d.set_item("threshold", py.None())?;
            d.set_item("calibration_builtin", false)?;
            d.set_item("calibration_source", py.None())?;
            d.set_item("false_alarm_rate", py.None())?;
            let list = PyList::empty(py);
            for m in mismatches {
                list.append((m.field, m.calibrated.as_str(), m.this_run.as_str()))?;
            }
            d.set_item("mismatches", list)?;
        }
    }
    let offset = window.detection.snapshot;
    let events = PyList::empty(py);
    match &window.analysis {
        Ok(a) => {
            d.set_item("location_deg", a.indicator.location_deg)?;
            d.set_item("periodic", a.periodic)?;
            d.set_item("periodic_revolutions", a.periodic_revolutions)?;
            d.set_item("samples_per_rev", a.samples_per_rev)?;
            d.set_item(
                "revolution_source",
                serde_json::to_value(a.revolution_source)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from)),
            )?;
            for e in &a.indicator.events {
                let x = PyDict::new(py);
                x.set_item("sample", offset + e.sample)?;
                x.set_item(
                    "time",
                    e.time
                        .map(|t| t + offset as f64 * protocol.dt.unwrap_or(1.0)),
                )?;
                x.set_item("angle_deg", e.angle_deg)?;
                x.set_item("amplitude", e.amplitude)?;
                x.set_item("strength", e.strength)?;
                events.append(x)?;
            }
        }
        Err(_) => {
            d.set_item("location_deg", py.None())?;
            d.set_item("periodic", py.None())?;
            d.set_item("periodic_revolutions", py.None())?;
            d.set_item("samples_per_rev", py.None())?;
            d.set_item("revolution_source", py.None())?;
        }
    }
    d.set_item("events", events)?;
    let configuration = serde_json::to_string(&window.configuration).map_err(err)?;
    d.set_item("configuration_json", configuration)?;
    let sources = PyDict::new(py);
    for (k, v) in &protocol.sources {
        sources.set_item(*k, *v)?;
    }
    d.set_item("sources", sources)?;
    d.set_item("max_level_requested", protocol.max_level_requested)?;
    d.set_item("svd_rank", protocol.svd_rank.as_str())?;
    d.set_item("dt", protocol.dt)?;
    d.set_item("mrdmd_seconds", window.detection.mrdmd_time.as_secs_f64())?;
    let det = window.detection;
    let dec = det.decomposition;
    d.set_item("engine", dec.engine)?;
    d.set_item("n_snapshots", dec.n_snapshots)?;
    d.set_item("max_level", dec.max_level)?;
    d.set_item("clamped_from", dec.clamped_from)?;
    let levels = PyList::empty(py);
    for bins in &dec.levels {
        let l = PyList::empty(py);
        for b in bins {
            l.append(bin_dict(py, b)?)?;
        }
        levels.append(l)?;
    }
    d.set_item("levels", levels)?;
    d.set_item("delay", det.delay)?;
    d.set_item("snapshot", det.snapshot)?;
    d.set_item("residual", det.residual.into_pyarray(py))?;
    d.set_item("amplitude", det.amplitude.into_pyarray(py))?;
    d.set_item("squared_amplitude", det.squared_amplitude.into_pyarray(py))?;
    d.set_item("phase", det.phase.into_pyarray(py))?;
    d.set_item("frequency", det.frequency.into_pyarray(py))?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(detect_protocol, m)?)?;
    Ok(())
}
