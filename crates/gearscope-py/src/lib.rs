//! Python bindings of gearscope: a thin layer over the Rust API.
//! Built with maturin into the `gearscope._core` extension module.
use pyo3::prelude::*;

mod batch_py;
mod convert;
mod detection_py;
mod error;
mod gearsim_py;
mod interrupt;
mod mrdmd_py;
mod pipeline_py;
mod pydmd_py;
mod sigproc_py;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    mrdmd_py::register(m)?;
    pydmd_py::register(m)?;
    sigproc_py::register(m)?;
    gearsim_py::register(m)?;
    detection_py::register(m)?;
    pipeline_py::register(m)?;
    batch_py::register(m)?;
    Ok(())
}
