//! Bindings of the `mrdmd` crate and of the detection pipeline: thin
//! conversions and one call each, computed with the GIL released; errors
//! become `ValueError`.
use gearscope::pipeline::{self, DetectOptions};
use mrdmd::{
    BinSummary, Decomposition, Dmd, DmdOptions, ModeKind, Mrdmd, MrdmdOptions, Rank, Request,
    TimeDelayMrdmd,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::samples;
use crate::error::value_error as err;
use crate::interrupt::{interruptible, Watched};

fn to_faer(x: &PyReadonlyArray2<'_, f64>) -> faer::Mat<f64> {
    let a = x.as_array();
    faer::Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[[i, j]])
}

fn mat_to_py<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    m: faer::MatRef<'_, T>,
) -> Bound<'py, PyArray2<T>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn rank_of(svd_rank: f64) -> PyResult<Rank> {
    Rank::from_pydmd(svd_rank).map_err(err)
}

fn mode_kind(exact: bool) -> ModeKind {
    if exact {
        ModeKind::Exact
    } else {
        ModeKind::Projected
    }
}

pub(crate) fn engine_of(name: &str) -> PyResult<Box<dyn TimeDelayMrdmd>> {
    gearscope::engines::by_name(name).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown engine {name:?}; known engines: {}",
            gearscope::engines::NAMES.join(", ")
        ))
    })
}

/// DMD of the snapshot matrix `x` (columns are snapshots), PyDMD semantics.
/// Returns a dict with `eigs`, `modes`, `amplitudes`, `singular_values`,
/// `rank` and `reconstruction` (real part).
#[pyfunction]
#[pyo3(signature = (x, svd_rank=0.0, exact=false))]
fn dmd<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    svd_rank: f64,
    exact: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let data = to_faer(&x);
    let opts = DmdOptions {
        rank: rank_of(svd_rank)?,
        modes: mode_kind(exact),
    };
    let fit = py.detach(|| Dmd::fit(data.as_ref(), &opts)).map_err(err)?;
    let rec = py.detach(|| fit.reconstruct());
    let d = PyDict::new(py);
    d.set_item("eigs", fit.eigenvalues().to_vec().into_pyarray(py))?;
    d.set_item("modes", mat_to_py(py, fit.modes()))?;
    d.set_item("amplitudes", fit.amplitudes().to_vec().into_pyarray(py))?;
    d.set_item(
        "singular_values",
        fit.singular_values().to_vec().into_pyarray(py),
    )?;
    d.set_item("rank", fit.rank())?;
    d.set_item("reconstruction", mat_to_py(py, rec.as_ref()))?;
    Ok(d)
}

pub(crate) fn bin_dict<'py>(py: Python<'py>, b: &BinSummary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("level", b.level)?;
    d.set_item("index", b.index)?;
    d.set_item("start", b.start)?;
    d.set_item("len", b.len)?;
    d.set_item("rank", b.rank)?;
    d.set_item("fit", b.fit.name())?;
    d.set_item("sigma_ratio", b.sigma_ratio)?;
    d.set_item("eigs", b.eigenvalues.clone().into_pyarray(py))?;
    d.set_item("slow_eigs", b.slow_eigenvalues().into_pyarray(py))?;
    d.set_item(
        "slow_amplitudes",
        b.slow_amplitudes.clone().into_pyarray(py),
    )?;
    if let Some(m) = &b.slow_modes {
        d.set_item("slow_modes", mat_to_py(py, m.as_ref()))?;
    }
    Ok(d)
}

/// Multi-resolution DMD of the snapshot matrix `x`, PyDMD `MrDMD` semantics.
/// Returns `max_level`, `clamped_from`, `levels` (a list per level of bin
/// dicts with `start`, `len`, `rank`, `fit` (how the bin was computed:
/// `svd`, `gram`, `krylov`, `refined`, `explicit`), `eigs`, `slow_eigs`,
/// `slow_amplitudes`) and `reconstruction`.
#[pyfunction(name = "mrdmd")]
#[pyo3(signature = (x, svd_rank=0.0, max_level=2, max_cycles=1.0, exact=false))]
fn mrdmd_fit<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    svd_rank: f64,
    max_level: usize,
    max_cycles: f64,
    exact: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let data = to_faer(&x);
    let opts = MrdmdOptions {
        dmd: DmdOptions {
            rank: rank_of(svd_rank)?,
            modes: mode_kind(exact),
        },
        max_level,
        max_cycles,
    };
    let (fit, rec) = py
        .detach(|| -> mrdmd::Result<(Mrdmd, faer::Mat<f64>)> {
            let fit = Mrdmd::fit(data.as_ref(), &opts)?;
            let rec = fit.reconstruction()?;
            Ok((fit, rec))
        })
        .map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("max_level", fit.max_level())?;
    d.set_item("clamped_from", fit.clamped_from())?;
    let levels = PyList::empty(py);
    for bins in fit.levels() {
        let l = PyList::empty(py);
        for b in bins {
            l.append(bin_dict(py, &BinSummary::from_bin(b, false))?)?;
        }
        levels.append(l)?;
    }
    d.set_item("levels", levels)?;
    d.set_item("reconstruction", mat_to_py(py, rec.as_ref()))?;
    Ok(d)
}

/// The decomposition as a dict; the residual vectors move into numpy
/// without a copy.
pub(crate) fn decomposition_dict(
    py: Python<'_>,
    dec: Decomposition,
) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("engine", dec.engine)?;
    d.set_item("delay", dec.delay)?;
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
    let res = PyDict::new(py);
    for (i, r) in dec.residuals {
        res.set_item(i, r.into_pyarray(py))?;
    }
    d.set_item("residuals", res)?;
    let comps = PyDict::new(py);
    for (i, per_level) in dec.components {
        let rows = per_level.len();
        let cols = per_level.first().map_or(0, |v| v.len());
        let flat: Vec<f64> = per_level.into_iter().flatten().collect();
        let arr = Array2::from_shape_vec((rows, cols), flat).map_err(err)?;
        comps.set_item(i, arr.into_pyarray(py))?;
    }
    d.set_item("components", comps)?;
    Ok(d)
}

/// mrDMD of the delay-`delay` Hankel embedding of `signal`.
/// `snapshots` lists the residuals `r_i` to return; `all_bins` fits every
/// bin; `components` returns `p_i^l` per level (rows); `modes` returns the
/// slow modes of each bin. `engine` is `"dense"` or a faster engine's name.
#[pyfunction]
#[pyo3(signature = (signal, delay, svd_rank=0.0, max_level=2, max_cycles=1.0, exact=false,
                    snapshots=vec![0], all_bins=false, components=false, modes=false, engine="dense"))]
#[allow(clippy::too_many_arguments)]
fn time_delay_mrdmd<'py>(
    py: Python<'py>,
    signal: PyReadonlyArray1<'py, f64>,
    delay: usize,
    svd_rank: f64,
    max_level: usize,
    max_cycles: f64,
    exact: bool,
    snapshots: Vec<usize>,
    all_bins: bool,
    components: bool,
    modes: bool,
    engine: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let y = samples(&signal);
    let opts = MrdmdOptions {
        dmd: DmdOptions {
            rank: rank_of(svd_rank)?,
            modes: mode_kind(exact),
        },
        max_level,
        max_cycles,
    };
    let request = Request {
        snapshots,
        all_bins,
        components,
        modes,
    };
    let eng = engine_of(engine)?;
    let dec = interruptible(py, |cancel| {
        eng.decompose_cancellable(&y, delay, &opts, &request, cancel)
    })?
    .map_err(err)?;
    decomposition_dict(py, dec)
}

/// Algorithm 2: the residual `r_i` of the mrDMD slow-mode reconstruction and
/// its Hilbert amplitude, squared amplitude, phase and frequency.
#[pyfunction]
#[pyo3(signature = (signal, delay=None, max_level=11, max_cycles=1.0, svd_rank=0.0, exact=false,
                    snapshot=0, dt=1.0, engine="dense"))]
#[allow(clippy::too_many_arguments)]
fn detect<'py>(
    py: Python<'py>,
    signal: PyReadonlyArray1<'py, f64>,
    delay: Option<usize>,
    max_level: usize,
    max_cycles: f64,
    svd_rank: f64,
    exact: bool,
    snapshot: usize,
    dt: f64,
    engine: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let y = samples(&signal);
    let opts = DetectOptions {
        delay,
        max_level,
        max_cycles,
        rank: rank_of(svd_rank)?,
        modes: mode_kind(exact),
        snapshot,
        dt,
        components: false,
    };
    let eng = engine_of(engine)?;
    let det = interruptible(py, |cancel| {
        let watched = Watched {
            inner: eng.as_ref(),
            cancel,
        };
        pipeline::detect(&y, &opts, &watched)
    })?
    .map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("delay", det.delay)?;
    d.set_item("residual", det.residual.into_pyarray(py))?;
    d.set_item("amplitude", det.amplitude.into_pyarray(py))?;
    d.set_item("squared_amplitude", det.squared_amplitude.into_pyarray(py))?;
    d.set_item("phase", det.phase.into_pyarray(py))?;
    d.set_item("frequency", det.frequency.into_pyarray(py))?;
    d.set_item("decomposition", decomposition_dict(py, det.decomposition)?)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(dmd, m)?)?;
    m.add_function(wrap_pyfunction!(mrdmd_fit, m)?)?;
    m.add_function(wrap_pyfunction!(time_delay_mrdmd, m)?)?;
    m.add_function(wrap_pyfunction!(detect, m)?)?;
    Ok(())
}
