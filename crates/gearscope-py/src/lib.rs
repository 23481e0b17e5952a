//! Python bindings of gearscope: a thin layer over the Rust API.
//! Built with maturin into the `gearscope._core` extension module.
use pyo3::prelude::*;

mod detection_py;
mod gearsim_py;
mod mrdmd_py;
mod pydmd_py;
mod sigproc_py;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    mrdmd_py::register(m)?;
    pydmd_py::register(m)?;
    sigproc_py::register(m)?;
    gearsim_py::register(m)?;
    detection_py::register(m)?;
    Ok(())
}
