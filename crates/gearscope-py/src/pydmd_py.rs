//! Bindings of `mrdmd::compat`, the core of the PyDMD-compatible classes in
//! `gearscope.pydmd_compat`: conversion of real or complex snapshot
//! matrices and of the options, one call with the GIL released, the fitted
//! quantities back as numpy arrays in dicts. Errors become `ValueError`.
//!
//! Copies: the snapshot matrix is copied once into a faer matrix before the
//! GIL is released (a borrowed view would let other Python threads write
//! into the array while the core reads it; the core works on its own copy
//! in any case, the mrDMD subtracts level by level); the results are
//! faer's column-major matrices and are copied once into numpy arrays. The
//! 1-D results (`eigs`, `amplitudes`, `singular_values`) move without a copy.
use faer::{c64, Mat};
use mrdmd::compat::{
    fit_tree, Amplitudes, CompatDmd, CompatOptions, CompatTree, Data, EigenOrder, GivenSvds,
    SvdFactors,
};
use mrdmd::{ModeKind, Rank};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// An owned snapshot matrix, real or complex.
enum Owned {
    Real(Mat<f64>),
    Complex(Mat<c64>),
}

impl Owned {
    fn extract(x: &Bound<'_, PyAny>) -> PyResult<Owned> {
        if let Ok(a) = x.extract::<PyReadonlyArray2<'_, f64>>() {
            let a = a.as_array();
            return Ok(Owned::Real(Mat::from_fn(a.nrows(), a.ncols(), |i, j| {
                a[[i, j]]
            })));
        }
        if let Ok(a) = x.extract::<PyReadonlyArray2<'_, c64>>() {
            let a = a.as_array();
            return Ok(Owned::Complex(Mat::from_fn(
                a.nrows(),
                a.ncols(),
                |i, j| a[[i, j]],
            )));
        }
        Err(PyValueError::new_err(
            "snapshots must be a 2-D float64 or complex128 array",
        ))
    }
    fn data(&self) -> Data<'_> {
        match self {
            Owned::Real(m) => Data::Real(m.as_ref()),
            Owned::Complex(m) => Data::Complex(m.as_ref()),
        }
    }
}

/// The SVD `(σ, U, V)` of one matrix as numpy returns it (`V` already
/// conjugate-transposed back), real or complex.
type FactorTuple<'py> = (
    PyReadonlyArray1<'py, f64>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
);

fn factors_of(t: &FactorTuple<'_>) -> PyResult<SvdFactors> {
    let sigma = t.0.as_array().to_vec();
    Ok(match (Owned::extract(&t.1)?, Owned::extract(&t.2)?) {
        (Owned::Real(u), Owned::Real(v)) => SvdFactors::Real { sigma, u, v },
        (Owned::Complex(u), Owned::Complex(v)) => SvdFactors::Complex { sigma, u, v },
        _ => {
            return Err(PyValueError::new_err(
                "the given U and V must both be real or both complex",
            ))
        }
    })
}

/// Options as the Python layer passes them:
/// `(rank, exact, opt, tlsq_rank, forward_backward, sorted_eigs)` with
/// `rank` in `Rank::parse`'s words (`oht`, `energy:F`, `fixed:R`, `full`),
/// `opt` `None` for the optimal amplitudes or a snapshot index, and
/// `sorted_eigs` `""`, `"abs"` or `"real"`.
type OptionTuple = (String, bool, Option<i64>, usize, bool, String);

fn options_of(t: &OptionTuple) -> PyResult<CompatOptions> {
    let (rank, exact, opt, tlsq_rank, forward_backward, order) = t;
    Ok(CompatOptions {
        rank: Rank::parse(rank).map_err(err)?,
        modes: if *exact {
            ModeKind::Exact
        } else {
            ModeKind::Projected
        },
        amplitudes: match opt {
            None => Amplitudes::Optimal,
            Some(k) => Amplitudes::Snapshot(*k),
        },
        tlsq_rank: *tlsq_rank,
        forward_backward: *forward_backward,
        order: match order.as_str() {
            "" => EigenOrder::Solver,
            "abs" => EigenOrder::Modulus,
            "real" => EigenOrder::RealThenImaginary,
            other => {
                return Err(PyValueError::new_err(format!(
                    "Invalid value for sorted_eigs: {other}"
                )))
            }
        },
    })
}

fn mat_to_py<'py>(py: Python<'py>, m: faer::MatRef<'_, c64>) -> Bound<'py, PyArray2<c64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn dmd_dict<'py>(py: Python<'py>, d: CompatDmd) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("singular_values", d.singular_values.into_pyarray(py))?;
    out.set_item("rank", d.rank)?;
    out.set_item("real", d.real)?;
    out.set_item("operator", mat_to_py(py, d.operator.as_ref()))?;
    out.set_item("eigs", d.eigenvalues.into_pyarray(py))?;
    out.set_item("eigenvectors", mat_to_py(py, d.eigenvectors.as_ref()))?;
    out.set_item("modes", mat_to_py(py, d.modes.as_ref()))?;
    out.set_item("amplitudes", d.amplitudes.into_pyarray(py))?;
    out.set_item("n_snapshots", d.n_snapshots)?;
    Ok(out)
}

/// One PyDMD-compatible DMD of the snapshot matrix `x` (columns are
/// snapshots, float64 or complex128). Returns `singular_values`, `rank`,
/// `real`, `operator` (`Ã`), `eigs`, `eigenvectors` (`W`), `modes`,
/// `amplitudes`, `n_snapshots`. `svds`, when given, is numpy's SVD of `X`
/// and of `Y` (after TLSQ), `((σ, U, V), (σ_b, U_b, V_b))`, used instead of
/// faer's (the forward-backward DMD: PyDMD's result depends on LAPACK's
/// singular-vector signs).
#[pyfunction]
#[pyo3(signature = (x, options, svds=None))]
fn pydmd_fit<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    options: OptionTuple,
    svds: Option<(FactorTuple<'py>, FactorTuple<'py>)>,
) -> PyResult<Bound<'py, PyDict>> {
    let data = Owned::extract(x)?;
    let opts = options_of(&options)?;
    let given = match &svds {
        Some((f, b)) => Some(GivenSvds {
            forward: factors_of(f)?,
            backward: factors_of(b)?,
        }),
        None => None,
    };
    let fit = py
        .detach(|| CompatDmd::fit_given(data.data(), &opts, given.as_ref()))
        .map_err(err)?;
    dmd_dict(py, fit)
}

/// PyDMD's `MrDMD.fit` on `x` with the options of every bin in tree order
/// (`2^(max_level+1) − 1` tuples, level by level). `max_level` must already
/// be PyDMD's capped level. Returns `max_level` and `bins`: per bin a DMD
/// dict (as `pydmd_fit`'s) with `level`, `leaf`, `start`, `len` and `slow`
/// (the indices of the slow modes).
#[pyfunction]
fn pydmd_mrdmd<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    options: Vec<OptionTuple>,
    max_level: usize,
    max_cycles: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let data = Owned::extract(x)?;
    let expected = (2usize << max_level.min(60)) - 1;
    if options.len() != expected {
        return Err(PyValueError::new_err(format!(
            "{} bin options given for max_level {max_level}, {expected} needed",
            options.len()
        )));
    }
    let opts: Vec<CompatOptions> = options.iter().map(options_of).collect::<PyResult<_>>()?;
    let tree: CompatTree = py
        .detach(|| {
            fit_tree(data.data(), max_level, max_cycles, &|l, j| {
                opts[(1usize << l) - 1 + j]
            })
        })
        .map_err(err)?;
    let out = PyDict::new(py);
    out.set_item("max_level", tree.max_level)?;
    let bins = PyList::empty(py);
    for b in tree.bins {
        let d = dmd_dict(py, b.dmd)?;
        d.set_item("level", b.level)?;
        d.set_item("leaf", b.leaf)?;
        d.set_item("start", b.start)?;
        d.set_item("len", b.len)?;
        d.set_item(
            "slow",
            b.slow
                .iter()
                .map(|&k| k as i64)
                .collect::<Vec<_>>()
                .into_pyarray(py),
        )?;
        bins.append(d)?;
    }
    out.set_item("bins", bins)?;
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(pydmd_fit, m)?)?;
    m.add_function(wrap_pyfunction!(pydmd_mrdmd, m)?)?;
    Ok(())
}
