"""Signal processing: Hilbert transform, spectra, TSA and EMD (thin wrappers
over the Rust crate ``sigproc``; see its docs for the exact semantics)."""
import numpy as np

from gearscope import _core

__all__ = ["analytic_signal", "unwrap_phase", "hilbert_features"]


def _f64(x):
    return np.ascontiguousarray(x, dtype=np.float64)


def analytic_signal(x):
    """Analytic signal ``x + i H[x]``, exactly as ``scipy.signal.hilbert``."""
    return _core.analytic_signal(_f64(x))


def unwrap_phase(p):
    """``numpy.unwrap(p)`` with the default discontinuity pi."""
    return _core.unwrap_phase(_f64(p))


def hilbert_features(x, dt=1.0):
    """``(amplitude, phase, frequency)`` of the analytic signal of ``x``:
    ``|z|``, ``unwrap(angle z)`` and ``diff(phase) / (2 pi dt)`` (length n-1)."""
    return _core.hilbert_features(_f64(x), float(dt))


def emd(x, max_imf=None, **thresholds):
    """EMD exactly as PyEMD 1.10.0 ``EMD().emd(x, max_imf)`` with default settings.

    Returns a 2-D array: the IMFs as rows, then the residue unless it is ~0
    (as PyEMD returns them). ``max_imf`` None or <= 0 means no limit.
    ``thresholds``: std_thr, svar_thr, energy_ratio_thr, total_power_thr,
    range_thr, nbsym, max_iteration (PyEMD's names).
    """
    if max_imf is not None and max_imf <= 0:
        max_imf = None
    rows, _ = _core.emd(_f64(x), max_imf, **thresholds)
    return rows


def emd_sifts(x, max_imf=None, **thresholds):
    """Like :func:`emd`, also returning the number of sifts of each IMF."""
    if max_imf is not None and max_imf <= 0:
        max_imf = None
    return _core.emd(_f64(x), max_imf, **thresholds)


def find_extrema(x):
    """PyEMD "simple" extrema: ``(max_idx, min_idx, n_zero_crossings)``."""
    mx, mn, nz = _core.find_extrema(_f64(x))
    return np.asarray(mx, dtype=np.intp), np.asarray(mn, dtype=np.intp), nz


def emd_knots(x, nbsym=2):
    """Envelope knots after PyEMD's mirroring: ``(max_knots, min_knots)``,
    each a 2-row array (times, values) like PyEMD's ``prepare_points``."""
    (tx, vx), (tn, vn) = _core.emd_knots(_f64(x), nbsym)
    return np.array([tx, vx]), np.array([tn, vn])


def cubic_spline(x, y, t):
    """Not-a-knot cubic spline (``scipy.interpolate.CubicSpline(x, y)(t)``)."""
    return _core.cubic_spline(_f64(x), _f64(y), _f64(t))


def spline_3pts(x, y, t):
    """PyEMD's natural 3-point cubic spline: ``(t_inside, values)``."""
    return _core.spline_3pts(list(map(float, x)), list(map(float, y)), _f64(t))


__all__ += ["emd", "emd_sifts", "find_extrema", "emd_knots", "cubic_spline", "spline_3pts"]


def tsa(x, period=None, pulses=None):
    """Time-synchronous average (MATLAB ``tsa`` defaults, times in samples).

    Give ``period`` (samples, may be non-integer) or ``pulses`` (tachometer
    pulse times in samples). Returns ``(average, n_segments, boundaries)``.
    """
    if pulses is not None:
        pulses = [float(v) for v in np.asarray(pulses, dtype=np.float64)]
    if period is not None:
        period = float(period)
    return _core.tsa(_f64(x), period, pulses)


def tsa_residual(x, period=None, pulses=None):
    """``(first_sample, x - repeated average)`` over the whole segments."""
    if pulses is not None:
        pulses = [float(v) for v in np.asarray(pulses, dtype=np.float64)]
    if period is not None:
        period = float(period)
    return _core.tsa_residual(_f64(x), period, pulses)


def difference_signal(average, mesh_periods, sidebands=0):
    """The average with the FFT bins ``h*mesh_periods (+-sidebands)``, h >= 1,
    zeroed (DC kept)."""
    return _core.difference_signal(_f64(average), int(mesh_periods), int(sidebands))


def amplitude_spectrum(x):
    """``(frequency [cycles/sample], 2|rfft|/n)`` with DC and Nyquist not doubled."""
    return _core.amplitude_spectrum(_f64(x))


def welch_psd(x, nperseg=256, fs=1.0):
    """Welch PSD with ``scipy.signal.welch`` defaults: ``(frequency [cycles/sample], psd)``."""
    return _core.welch_psd(_f64(x), int(nperseg), float(fs))


def mark_harmonics(x, mesh_frequency, count=3, search=2):
    """Mesh harmonics on the amplitude spectrum of ``x``: a list of
    ``(order, expected, bin, frequency, amplitude)`` (frequencies in cycles/sample)."""
    return _core.mark_harmonics(_f64(x), float(mesh_frequency), int(count), int(search))


__all__ += ["tsa", "tsa_residual", "difference_signal", "amplitude_spectrum",
            "welch_psd", "mark_harmonics"]
