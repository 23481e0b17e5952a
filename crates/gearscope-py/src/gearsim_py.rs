//! Bindings of the `gearsim` crate: build a scenario from keyword arguments,
//! run it with the GIL released, return numpy arrays; errors become `ValueError`.
use gearsim::load::{TimeMapping, NATURAL_FREQUENCY};
use gearsim::scenario::{presets as all_presets, Load, Scenario};
use gearsim::{Excitation, Tolerances, TurbulenceClass, WindLoad};
use numpy::IntoPyArray;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn to_py_err(e: gearsim::GearsimError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Simulates the gear pair; returns a dict of float64 arrays
/// `t, angle_deg, acc, x, v` (and `f_var`, `torque`, `wind` when present).
#[pyfunction]
#[pyo3(signature = (preset=None, wind=None, crack=false, severity=None, excitation=None, seed=None, samples=None, tolerance=None, turbulence_class=None, wind_dt=None, torque_file=None, torque_column=None, torque_units_per_second=None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    preset: Option<String>,
    wind: Option<f64>,
    crack: bool,
    severity: Option<f64>,
    excitation: Option<u32>,
    seed: Option<u64>,
    samples: Option<usize>,
    tolerance: Option<f64>,
    turbulence_class: Option<String>,
    wind_dt: Option<f64>,
    torque_file: Option<String>,
    torque_column: Option<String>,
    torque_units_per_second: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut scn = match &preset {
        Some(p) => gearsim::preset(p).map_err(to_py_err)?,
        None => Scenario::default(),
    };
    if let Some(e) = excitation {
        scn.excitation = Excitation::from_number(e).map_err(to_py_err)?;
    }
    if severity.is_some() {
        scn.severity = severity;
    } else if crack && scn.severity.is_none() {
        scn.severity = Some(0.13);
    }
    if let Some(n) = samples {
        scn.samples = n;
    }
    if let Some(t) = tolerance {
        scn.tolerances = Tolerances::uniform(t);
    }
    if wind.is_some() && torque_file.is_some() {
        return Err(PyValueError::new_err(
            "choose either wind or torque_file, not both",
        ));
    }
    if let Some(v) = wind {
        scn.load = Load::Wind(WindLoad::new(v));
    }
    if let Some(path) = &torque_file {
        let series =
            gearsim::torque::read_torque(std::path::Path::new(path), torque_column.as_deref())
                .map_err(to_py_err)?;
        let mapping = match torque_units_per_second {
            None => TimeMapping::SamplePerStep,
            Some(u) => TimeMapping::Scaled {
                units_per_second: u,
            },
        };
        scn.load = Load::Torque { series, mapping };
    }
    if let Load::Wind(w) = &mut scn.load {
        if let Some(s) = seed {
            w.seed = s;
        }
        if let Some(c) = &turbulence_class {
            w.class = TurbulenceClass::parse(c).map_err(to_py_err)?;
        }
        if let Some(dt) = wind_dt {
            w.dt = dt;
        }
    } else if seed.is_some() || turbulence_class.is_some() || wind_dt.is_some() {
        return Err(PyValueError::new_err(
            "seed, turbulence_class and wind_dt need synthetic wind (wind=<m/s> or a wind preset)",
        ));
    }
    let out = py.detach(|| scn.run()).map_err(to_py_err)?;
    let d = PyDict::new(py);
    let s = out.signal;
    d.set_item("t", s.t.into_pyarray(py))?;
    d.set_item("angle_deg", s.angle_deg.into_pyarray(py))?;
    d.set_item("acc", s.acc.into_pyarray(py))?;
    d.set_item("x", s.x.into_pyarray(py))?;
    d.set_item("v", s.v.into_pyarray(py))?;
    if let Some(f) = out.force {
        d.set_item("f_var", f.values.into_pyarray(py))?;
    }
    if let Some(t) = out.torque {
        d.set_item("torque", t.values.into_pyarray(py))?;
    }
    if let Some(w) = out.wind {
        d.set_item("wind", w.into_pyarray(py))?;
    }
    Ok(d)
}

/// The scenario presets as `(name, description)` pairs.
#[pyfunction]
fn simulation_presets() -> Vec<(String, String)> {
    all_presets()
        .into_iter()
        .map(|p| (p.name, p.description))
        .collect()
}

/// The physical time scale ω_n (model units per second).
#[pyfunction]
fn natural_frequency() -> f64 {
    NATURAL_FREQUENCY
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulation_presets, m)?)?;
    m.add_function(wrap_pyfunction!(natural_frequency, m)?)?;
    Ok(())
}
