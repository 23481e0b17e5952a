"""Oracle tests of gearscope's EMD against PyEMD 1.10.0 (EMD-signal==1.10.0)
and of its envelope splines against scipy 1.17.1.

Tolerances: the issue asks for the same number of IMFs and each IMF within
1e-8 relative L2 of PyEMD. gearscope reproduces PyEMD's floating-point order
(numpy pairwise sums, LAPACK dgtsv elimination, scipy PPoly evaluation), so in
practice the rows agree bit for bit; 1e-8 leaves room for a different libm or
LAPACK build without hiding a real difference (an algorithmic difference, e.g.
one extremum or one sift more, shows up as >1e-3).
"""
import numpy as np
import pytest
from PyEMD import EMD
from scipy.interpolate import CubicSpline
from PyEMD.splines import cubic_spline_3pts


# ------------------------------------------------------------------ signals

def two_tone(n=1000):
    t = np.arange(n)
    return np.sin(2 * np.pi * t / 25) + 2 * np.sin(2 * np.pi * t / 180 + 0.3)


def chirp(n=2000):
    t = np.arange(n)
    return np.sin(2 * np.pi * (0.002 * t + 0.00002 * t * t))


def tone_plus_impulses(n=1500):
    t = np.arange(n)
    s = np.sin(2 * np.pi * t / 40)
    s[::250] += 3.0
    s[137] -= 2.0
    return s


def plateaus_and_zeros(n=1200):
    """Quantised two-tone: many plateaus (flat maxima/minima and flat
    non-extremal steps) and runs of exact zeros; flat start (a run from
    sample 0, whose 'before' difference wraps around) and flat end."""
    t = np.arange(n)
    s = np.round(3 * np.sin(2 * np.pi * t / 60) + 1.5 * np.sin(2 * np.pi * t / 17))
    s[:5] = 0.0
    s[-4:] = s[-5]
    return s


def gear_like(n=10000, seed=5):
    """Mesh tone 1/837.758 cycles/sample with 3 harmonics, amplitude
    modulation and a decaying impulse once per 13404 samples, noise."""
    t = np.arange(n)
    fm = 0.015 / (4 * np.pi)
    rng = np.random.default_rng(seed)
    mesh = sum(np.sin(2 * np.pi * h * fm * t + h) / h for h in (1, 2, 3))
    am = 1 + 0.3 * np.sin(2 * np.pi * t / 13404)
    k = (t % 13404) - 4000.0
    kk = np.maximum(k, 0.0)
    imp = np.where(k >= 0, 2.0 * np.exp(-kk / 30.0) * np.sin(0.8 * kk), 0.0)
    # a second impulse train so that a 10000-sample window holds several
    k2 = (t % 2500) - 600.0
    kk2 = np.maximum(k2, 0.0)
    imp += np.where(k2 >= 0, 0.8 * np.exp(-kk2 / 20.0) * np.sin(1.1 * kk2), 0.0)
    return mesh * am + imp + 0.05 * rng.standard_normal(n)


SIGNALS = {
    "two_tone": two_tone,
    "chirp": chirp,
    "tone_plus_impulses": tone_plus_impulses,
    "plateaus_and_zeros": plateaus_and_zeros,
    "gear_like": gear_like,
}


def _rel(a, b):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300)


# ------------------------------------------------------------ full EMD

@pytest.mark.parametrize("name", list(SIGNALS))
def test_emd_matches_pyemd(gs, name):
    s = SIGNALS[name]()
    ref = EMD().emd(s)
    got = gs.sigproc.emd(s)
    assert got.shape == ref.shape, f"{name}: {got.shape[0]} rows vs PyEMD {ref.shape[0]}"
    for i, (a, b) in enumerate(zip(got, ref)):
        assert _rel(a, b) < 1e-8, (name, i, _rel(a, b))
    # Completeness: the rows sum to the signal.
    assert np.max(np.abs(got.sum(axis=0) - s)) < 1e-9 * max(1.0, np.max(np.abs(s)))


def test_plateau_signal_exercises_plateaus_and_zeros(gs):
    """The plateau signal really contains what its name says (so the test
    above covers those code paths)."""
    s = plateaus_and_zeros()
    d = np.diff(s)
    assert np.sum(d == 0) > 100 and np.sum(s == 0) > 50
    mx, mn, _ = gs.sigproc.find_extrema(s)
    plateau_max = [i for i in mx if s[i] == s[i - 1] or s[i] == s[i + 1]]
    assert len(plateau_max) > 5


@pytest.mark.parametrize("kwargs", [dict(crack=True), dict(wind=5.0, crack=True, seed=1)])
def test_emd_matches_pyemd_on_simulated_gear(gs, kwargs):
    """The paper's 40201-sample simulated signal (steady and 5 m/s wind,
    cracked tooth) from gearscope's own simulator."""
    import gearscope.gearsim

    s = gearscope.gearsim.simulate(**kwargs)["acc"]
    assert s.shape == (40201,)
    ref = EMD().emd(s)
    got = gs.sigproc.emd(s)
    assert got.shape == ref.shape
    for i, (a, b) in enumerate(zip(got, ref)):
        assert _rel(a, b) < 1e-8, (i, _rel(a, b))


@pytest.mark.parametrize("max_imf", [1, 2, 3])
def test_max_imf_matches_pyemd(gs, max_imf):
    s = gear_like(4000, seed=9)
    ref = EMD().emd(s, max_imf=max_imf)
    got = gs.sigproc.emd(s, max_imf=max_imf)
    assert got.shape == ref.shape
    for a, b in zip(got, ref):
        assert _rel(a, b) < 1e-8


def test_short_and_random_signals_match_pyemd(gs):
    """Many small random signals: every branch of the mirroring and the
    stopping rules gets hit somewhere. Signals on which PyEMD itself raises
    must raise in gearscope too."""
    rng = np.random.default_rng(11)
    compared = 0
    for trial in range(300):
        n = int(rng.integers(8, 120))
        kind = trial % 3
        if kind == 0:
            s = rng.standard_normal(n)
        elif kind == 1:
            s = np.round(2 * rng.standard_normal(n))  # plateaus, zeros
        else:
            t = np.arange(n)
            s = np.sin(t * rng.uniform(0.2, 1.5)) + 0.3 * rng.standard_normal(n)
        if np.all(s == s[0]):
            continue
        try:
            ref = EMD().emd(s)
        except Exception:
            with pytest.raises(ValueError):
                gs.sigproc.emd(s)
            continue
        got = gs.sigproc.emd(s)
        assert got.shape == ref.shape, (trial, got.shape, ref.shape)
        for a, b in zip(got, ref):
            assert _rel(a, b) < 1e-8, trial
        compared += 1
    assert compared > 250


# ------------------------------------------------------- building blocks

def _pyemd_extrema(s):
    T = np.arange(len(s), dtype=float)
    mx, _, mn, _, zc = EMD._find_extrema_simple(T, s)
    return mx.astype(int), mn.astype(int), len(zc)


def _test_signals(rng, count):
    for i in range(count):
        n = int(rng.integers(3, 200))
        kind = i % 4
        if kind == 0:
            yield rng.standard_normal(n)
        elif kind == 1:
            yield np.round(1.5 * rng.standard_normal(n))
        elif kind == 2:
            yield np.repeat(rng.integers(-2, 3, n // 3 + 1), 3)[:n].astype(float)
        else:
            t = np.arange(n)
            yield np.sin(t * rng.uniform(0.05, 2.0) + rng.uniform(0, 6))


def test_find_extrema_matches_pyemd(gs):
    rng = np.random.default_rng(2)
    for s in _test_signals(rng, 2000):
        mx, mn, zc = gs.sigproc.find_extrema(s)
        rmx, rmn, rzc = _pyemd_extrema(s)
        np.testing.assert_array_equal(mx, rmx)
        np.testing.assert_array_equal(mn, rmn)
        assert zc == rzc


def test_mirrored_knots_match_pyemd(gs):
    rng = np.random.default_rng(4)
    checked = 0
    for s in _test_signals(rng, 3000):
        T = np.arange(len(s), dtype=float)
        mx, mxv, mn, mnv, _ = EMD._find_extrema_simple(T, s)
        if len(mx) == 0 or len(mn) == 0 or len(mx) + len(mn) < 3:
            continue
        try:
            rmax, rmin = EMD().prepare_points_simple(T, s, mx, mxv, mn, mnv)
        except Exception:
            with pytest.raises(ValueError):
                gs.sigproc.emd_knots(s)
            continue
        gmax, gmin = gs.sigproc.emd_knots(s)
        np.testing.assert_array_equal(gmax, rmax)
        np.testing.assert_array_equal(gmin, rmin)
        checked += 1
    assert checked > 1500


def test_cubic_spline_matches_scipy(gs):
    """Not-a-knot spline vs scipy.interpolate.CubicSpline, including
    irregular knots that make dgtsv pivot. Observed: bit-identical; the
    tolerance allows for a different LAPACK build (rounding only)."""
    rng = np.random.default_rng(8)
    for trial in range(300):
        k = int(rng.integers(4, 80))
        x = np.cumsum(rng.integers(1, 40, k)).astype(float) - 20.0
        if trial % 3 == 0:
            x = np.sort(rng.uniform(-50, 50, k))
            if np.any(np.diff(x) == 0):
                continue
        y = rng.standard_normal(k) * 10 ** rng.uniform(-3, 3)
        t = np.linspace(x[0] - 3, x[-1] + 3, 500)  # includes extrapolation
        got = gs.sigproc.cubic_spline(x, y, t)
        ref = CubicSpline(x, y)(t)
        assert np.max(np.abs(got - ref)) <= 1e-13 * np.max(np.abs(ref)), trial


def test_spline_3pts_matches_pyemd(gs):
    rng = np.random.default_rng(10)
    for _ in range(200):
        x = np.sort(rng.choice(np.arange(-20, 60), 3, replace=False)).astype(float)
        y = rng.standard_normal(3)
        T = np.arange(-25, 70, dtype=float)
        rt, rq = cubic_spline_3pts(x, y, T)
        gt, gq = gs.sigproc.spline_3pts(x, y, T)
        np.testing.assert_array_equal(gt, rt)
        # 3x3 solve: numpy.linalg.solve (LAPACK getrf/getrs) vs our
        # elimination: rounding only.
        assert np.max(np.abs(gq - rq)) <= 1e-12 * max(1.0, np.max(np.abs(rq)))


# ------------------------------------------------------------ bad input

def test_emd_errors(gs):
    with pytest.raises(ValueError, match="constant"):
        gs.sigproc.emd(np.full(100, 2.5))
    with pytest.raises(ValueError, match="non-finite"):
        gs.sigproc.emd(np.array([0.0, 1.0, np.nan, 1.0, 0.0]))
    with pytest.raises(ValueError, match="non-finite"):
        gs.sigproc.emd(np.array([0.0, 1.0, np.inf, 1.0, 0.0]))
    with pytest.raises(ValueError, match="empty"):
        gs.sigproc.emd(np.array([]))


def test_monotonic_signal_is_its_own_residue(gs):
    s = np.linspace(0.0, 3.0, 50) ** 2
    ref = EMD().emd(s)
    got = gs.sigproc.emd(s)
    assert got.shape == ref.shape == (1, 50)
    np.testing.assert_array_equal(got, ref)
