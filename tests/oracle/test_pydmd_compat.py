"""gearscope's PyDMD-compatible classes against PyDMD 2025.8.1 itself.

``gearscope.DMD`` / ``gearscope.MrDMD`` and ``pydmd.DMD`` / ``pydmd.MrDMD`` are
fitted to the same real (Hankel matrices of the signals of test_mrdmd.py)
and complex (PyDMD's travelling-wave test field) data, with every rank rule
(−1, 0, an energy fraction, a fixed integer) and every form of the ``dmd``
argument (one DMD, a list, a tuple, a function), and every result compared.

How: eigenvalues as sets (sorted, then nearest neighbours: solver order is
not part of the contract); modes column by column up to a unit factor (an
eigenvector is determined up to phase, and LAPACK and faer normalise complex
SVD factors differently); amplitudes and dynamics through their invariant
parts (``|b_k|`` and ``φ_k b_k``, dynamics rows up to the conjugate phase);
reconstructions directly.

Tolerance: 1e-8 relative, as test_mrdmd.py's (both sides run the same
algorithm in float64 with LAPACK-quality solvers, numpy's LAPACK against
faer, so the differences are rounding amplified by the conditioning of the
eigenvectors); eigenvalues 1e-8 absolute (they lie near the unit circle).
For an mrDMD bin the tolerance is at least ten times PyDMD's own spread on
the same data with a one-ulp relative perturbation (``oracle_spread``): a
bin of the residual can be conditioned so that PyDMD's result moves by more
than 1e-8 under rounding (real data, rank -1, level 1 leaf 1: 0.7-1.3e-8 in
``φ_k b_k``), and no implementation can agree with it more closely than it
agrees with itself.
"""
import warnings

import numpy as np
import pydmd
import pytest

import gearscope
from conftest import rel_l2
from test_mrdmd import chirp_noise, damped_sinusoids, hankel

warnings.filterwarnings("ignore")

TOL = 1e-8


def complex_field(t_size=320, seed=3):
    """PyDMD's mrDMD test field (tests/test_mrdmd.py::create_data), smaller,
    seeded: complex travelling waves of 9 frequencies, noise, steps."""
    rng = np.random.default_rng(seed)
    x = np.linspace(-10, 10, 60)
    t = np.linspace(0, 20, t_size)
    Xm, Tm = np.meshgrid(x, t)
    D = np.exp(-np.power(Xm / 2, 2)) * np.exp(0.8j * Tm)
    for a, fx, ft in [(1, 0.9, 1), (1, 1.1, 2), (0.6, 1.2, 3), (0.6, 1.3, 4), (0.2, 2.0, 6), (0.1, 5.7, 10)]:
        D += a * np.sin(fx * Xm) * np.exp(1j * ft * Tm)
    D += 0.05 * (rng.standard_normal(Xm.shape) + 1j * rng.standard_normal(Xm.shape))
    D += 5 * np.exp(-np.power((Xm + 5) / 5, 2)) * np.exp(-np.power((Tm - 5) / 5, 2))
    D[: t_size // 2, 30:] += 2
    return D.T


def real_hankel():
    return hankel(damped_sinusoids(420), 260)  # 261 x 160


def real_chirp():
    return hankel(chirp_noise(500), 300)  # 301 x 200


DATA = {"real": real_hankel, "chirp": real_chirp, "complex": complex_field}
RANKS = [-1, 0, 0.97, 8]


def match(a, b):
    """Pairs of indices (i in a, j in b) by greedy nearest neighbours,
    largest |a| first; asserts equal sizes."""
    a = np.asarray(a, dtype=complex)
    b = np.asarray(b, dtype=complex)
    assert a.shape == b.shape, (a.shape, b.shape)
    free = list(range(len(b)))
    pairs = []
    for i in sorted(range(len(a)), key=lambda i: (-abs(a[i]), a[i].real, a[i].imag)):
        j = min(free, key=lambda j: abs(a[i] - b[j]))
        free.remove(j)
        pairs.append((i, j))
    return pairs


def unit_phase(x, y):
    """The unit factor c minimising ‖c x − y‖."""
    inner = np.vdot(x, y)
    return inner / abs(inner) if abs(inner) > 0 else 1.0


def compare_dmd(ours, ref, tol=TOL):
    """Every quantity of one fitted DMD (active modes)."""
    e_ours, e_ref = np.atleast_1d(ours.eigs), np.atleast_1d(ref.eigs)
    pairs = match(e_ours, e_ref)
    modes_o, modes_r = ours.modes, ref.modes
    b_o, b_r = np.atleast_1d(ours.amplitudes), np.atleast_1d(ref.amplitudes)
    dyn_o, dyn_r = ours.dynamics, ref.dynamics
    assert modes_o.shape == modes_r.shape
    assert dyn_o.shape == dyn_r.shape
    scale_b = max(np.abs(b_r).max(initial=0), 1e-300)
    for i, j in pairs:
        assert abs(e_ours[i] - e_ref[j]) < tol, (e_ours[i], e_ref[j])
        c = unit_phase(modes_o[:, i], modes_r[:, j])
        assert rel_l2(c * modes_o[:, i], modes_r[:, j]) < tol
        # φ b is invariant under φ → c φ, b → b / c
        assert abs(abs(b_o[i]) - abs(b_r[j])) <= tol * scale_b
        np.testing.assert_allclose(
            modes_o[:, i] * b_o[i], modes_r[:, j] * b_r[j], rtol=0, atol=tol * np.abs(modes_r[:, j] * b_r[j]).max() + 1e-300
        )
        assert rel_l2(dyn_o[i] / c, dyn_r[j]) < tol or np.abs(dyn_r[j]).max() == 0
    rec_r = ref.reconstructed_data
    assert ours.reconstructed_data.shape == rec_r.shape
    assert rel_l2(ours.reconstructed_data, rec_r) < tol or np.linalg.norm(rec_r) == 0


# ------------------------------------------------------------------ DMD


@pytest.mark.parametrize("data", list(DATA))
@pytest.mark.parametrize("svd_rank", RANKS)
@pytest.mark.parametrize("exact", [False, True])
def test_dmd_matches_pydmd(data, svd_rank, exact):
    X = DATA[data]()
    ref = pydmd.DMD(svd_rank=svd_rank, exact=exact).fit(X)
    ours = gearscope.DMD(svd_rank=svd_rank, exact=exact).fit(X)
    assert ours.operator.as_numpy_array.shape == ref.operator.as_numpy_array.shape
    assert ours.operator.as_numpy_array.dtype == ref.operator.as_numpy_array.dtype
    assert ours.eigs.dtype == ref.eigs.dtype
    compare_dmd(ours, ref)
    # Ã up to the SVD's phases: same eigenvalues and Frobenius norm
    assert abs(np.linalg.norm(ours.operator.as_numpy_array) - np.linalg.norm(ref.operator.as_numpy_array)) < 1e-9 * np.linalg.norm(ref.operator.as_numpy_array)
    np.testing.assert_array_equal(ours.dmd_timesteps, ref.dmd_timesteps)
    np.testing.assert_allclose(np.sort(ours.frequency), np.sort(ref.frequency), atol=1e-9)
    np.testing.assert_allclose(np.sort(ours.growth_rate), np.sort(ref.growth_rate), atol=1e-9)


@pytest.mark.parametrize("data", ["real", "complex"])
@pytest.mark.parametrize(
    "kwargs",
    [
        dict(opt=True),
        dict(opt=True, exact=True),
        dict(opt=5),
        dict(opt=-1, exact=True),
        dict(tlsq_rank=10),
        dict(tlsq_rank=10, exact=True),
        dict(sorted_eigs="abs"),
        dict(sorted_eigs="real", exact=True),
    ],
    ids=str,
)
def test_dmd_options_match_pydmd(data, kwargs):
    X = DATA[data]()
    ref = pydmd.DMD(svd_rank=8, **kwargs).fit(X)
    ours = gearscope.DMD(svd_rank=8, **kwargs).fit(X)
    compare_dmd(ours, ref)
    if "sorted_eigs" in kwargs:
        # sorted: same order as PyDMD's
        np.testing.assert_allclose(ours.eigs, ref.eigs, atol=TOL)


def noisy_field(complex_=False, m=40, n=120, seed=11):
    """Random spatial shapes times damped sinusoids, plus white noise at 1%:
    noisy, non-synthetic-looking data whose singular values have no clear gap
    after the signal (the case where the forward and backward SVD bases
    differ most)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    rows = []
    for k, (f, g) in enumerate([(0.031, 0.002), (0.11, 0.006), (0.23, 0.0), (0.41, 0.011)]):
        shape = rng.standard_normal(m)
        rows.append(np.outer(shape, np.exp(-g * t) * np.cos(2 * np.pi * f * t + k)))
        if complex_:
            rows.append(1j * np.outer(rng.standard_normal(m), np.exp(-g * t) * np.sin(2 * np.pi * f * t)))
    X = sum(rows) + 0.3 * rng.standard_normal((m, n))
    X += 0.01 * np.abs(X).max() * rng.standard_normal((m, n))
    if complex_:
        X = X + 0.01j * np.abs(X).max() * rng.standard_normal((m, n))
    return X


def compare_phase_free(ours, ref, tol=TOL):
    """Eigenvalues (as sets), |amplitudes| (paired with them), the
    reconstruction and the shapes: the quantities that do not depend on the
    phases of singular vectors or eigenvectors."""
    e_o, e_r = np.atleast_1d(ours.eigs), np.atleast_1d(ref.eigs)
    assert ours.modes.shape == ref.modes.shape
    assert ours.dynamics.shape == ref.dynamics.shape
    scale_b = np.abs(ref.amplitudes).max()
    for i, j in match(e_o, e_r):
        assert abs(e_o[i] - e_r[j]) < tol, (e_o[i], e_r[j])
        assert abs(abs(ours.amplitudes[i]) - abs(ref.amplitudes[j])) <= tol * scale_b
    assert rel_l2(ours.reconstructed_data, ref.reconstructed_data) < tol


# PyDMD multiplies Ã_f (in the basis of X's SVD) by Ã_b⁻¹ (in the basis of
# Y's own SVD); the product depends on the signs LAPACK gives the two sets of
# singular vectors, so gearscope's FbDMD takes numpy's SVDs of X and Y. With
# faer's SVDs the eigenvalues differed by 7e-3 on the real Hankel data.
@pytest.mark.parametrize("data", ["real", "chirp", "complex", "noisy", "noisy complex"])
@pytest.mark.parametrize("svd_rank", [0, 0.9, 8, 12])
@pytest.mark.parametrize("exact", [False, True])
def test_fbdmd_matches_pydmd(data, svd_rank, exact):
    X = noisy_field("complex" in data) if data.startswith("noisy") else DATA[data]()
    ref = pydmd.FbDMD(svd_rank=svd_rank, exact=exact).fit(X)
    ours = gearscope.FbDMD(svd_rank=svd_rank, exact=exact).fit(X)
    compare_phase_free(ours, ref)
    assert ours.operator.as_numpy_array.dtype == ref.operator.as_numpy_array.dtype


@pytest.mark.parametrize("kwargs", [dict(tlsq_rank=10), dict(opt=True, exact=True), dict(sorted_eigs="abs")], ids=str)
def test_fbdmd_options_match_pydmd(kwargs):
    X = noisy_field()
    ref = pydmd.FbDMD(svd_rank=8, **kwargs).fit(X)
    ours = gearscope.FbDMD(svd_rank=8, **kwargs).fit(X)
    compare_phase_free(ours, ref)


def test_mrdmd_of_fbdmd_matches_pydmd():
    X = noisy_field(n=256)
    ref = pydmd.MrDMD(pydmd.FbDMD(svd_rank=6), max_level=2, max_cycles=2).fit(X)
    ours = gearscope.MrDMD(gearscope.FbDMD(svd_rank=6), max_level=2, max_cycles=2).fit(X)
    for level in range(3):
        for leaf in range(2**level):
            compare_phase_free(ours.dmd_tree[level, leaf], ref.dmd_tree[level, leaf])
    assert rel_l2(ours.reconstructed_data, ref.reconstructed_data) < TOL


# ------------------------------------------------------------ rank-deficient


def rank_deficient_cases():
    """Snapshot matrices of exact low rank, each an exact linear dynamical
    system (so that PyDMD's reconstruction reproduces the data and can be
    compared): rank 3 in 40 x 10; 6 rows of rank 3 with 4 rows repeated
    (one scaled); a period-20 signal of rank 4 whose 20 columns are repeated."""
    rng = np.random.default_rng(5)
    t = np.arange(10)
    lam = 0.9 * np.exp(0.5j)
    rank3 = rng.standard_normal((40, 3)) @ np.array([0.95**t, (lam**t).real, (lam**t).imag])
    t = np.arange(30)
    base = rng.standard_normal((6, 3)) @ np.array([0.97**t, (lam**t).real, (lam**t).imag])
    duprows = np.vstack([base, base[:3], 2 * base[1:2]])
    t = np.arange(20)
    period = rng.standard_normal((15, 4)) @ np.array(
        [np.cos(2 * np.pi * t / 20), np.sin(2 * np.pi * t / 20), np.cos(6 * np.pi * t / 20), np.sin(6 * np.pi * t / 20)]
    )
    dupcols = np.hstack([period, period])
    return {"rank3": (rank3, 3), "duprows": (duprows, 3), "dupcols": (dupcols, 4)}


RD = rank_deficient_cases()


@pytest.mark.parametrize("case", list(RD))
@pytest.mark.parametrize("svd_rank", [0, -1, 7, 0.99, 0.999999])
@pytest.mark.parametrize("exact", [False, True])
def test_rank_deficient_data_keep_pydmds_mode_count(case, svd_rank, exact):
    """Same number of modes as PyDMD (the rank rule counts the rounding-level
    singular values as PyDMD does); the modes beyond the numerical rank are
    noise in PyDMD (a quotient of two rounding errors) and eigenvalue 0 in
    gearscope, so only the eigenvalues of the signal are compared, then the
    shapes and the reconstruction. The optimal hard threshold is the
    exception: its median is a rounding-level value there (more than half of
    the singular values are), PyDMD's count then depends on LAPACK's rounding
    and gearscope keeps the numerical rank (docs/python.md)."""
    X, true_rank = RD[case]
    ref = pydmd.DMD(svd_rank=svd_rank, exact=exact).fit(X)
    ours = gearscope.DMD(svd_rank=svd_rank, exact=exact).fit(X)
    e_o, e_r = np.atleast_1d(ours.eigs), np.atleast_1d(ref.eigs)
    if svd_rank == 0:
        assert len(e_o) == true_rank <= len(e_r)
    else:
        assert len(e_o) == len(e_r)
        assert ours.modes.shape == ref.modes.shape
        assert ours.dynamics.shape == ref.dynamics.shape
        assert ours.operator.as_numpy_array.shape == ref.operator.as_numpy_array.shape
    # the signal eigenvalues: ours beyond the numerical rank are 0
    signal = e_o[np.abs(e_o) > 1e-8]
    assert len(signal) == min(true_rank, len(e_o))
    for z in signal:
        assert np.abs(e_r - z).min() < TOL, (z, e_r)
    assert np.all(np.abs(e_o[np.abs(e_o) <= 1e-8]) < 1e-12)
    if len(e_r) >= true_rank:
        # both reproduce the data (PyDMD's noise modes carry rounding-level amplitudes)
        assert rel_l2(ref.reconstructed_data, X) < 1e-10
    assert rel_l2(ours.reconstructed_data, ref.reconstructed_data) < TOL


def test_rank_deficient_mrdmd_keeps_pydmds_mode_counts():
    X = np.hstack([RD["dupcols"][0]] * 4)  # 15 x 160, rank 4
    ref = pydmd.MrDMD(pydmd.DMD(svd_rank=-1), max_level=2).fit(X)
    ours = gearscope.MrDMD(gearscope.DMD(svd_rank=-1), max_level=2).fit(X)
    for level in range(3):
        for leaf in range(2**level):
            o, r = ours.dmd_tree[level, leaf], ref.dmd_tree[level, leaf]
            assert o.operator.as_numpy_array.shape == r.operator.as_numpy_array.shape
            assert o.modes.shape == r.modes.shape
    assert rel_l2(ours.reconstructed_data, ref.reconstructed_data) < TOL


def test_fbdmd_of_rank_deficient_data_is_refused():
    X, _ = RD["rank3"]
    with pytest.raises(ValueError, match="invertible backward operator"):
        gearscope.FbDMD(svd_rank=-1).fit(X)


@pytest.mark.parametrize("d", [1, 3])
def test_hankeldmd_matches_pydmd(d):
    X = complex_field(120)[:8]
    ref = pydmd.HankelDMD(svd_rank=6, d=d).fit(X)
    ours = gearscope.HankelDMD(svd_rank=6, d=d).fit(X)
    compare_dmd(ours, ref)
    ref.dmd_time["t0"] = 20
    ours.dmd_time["t0"] = 20
    ref.dmd_time["tend"] = 150
    ours.dmd_time["tend"] = 150
    assert rel_l2(ours.reconstructed_data, ref.reconstructed_data) < TOL


# ------------------------------------------------------------------ MrDMD


def oracle_spread(a, b):
    """The largest relative difference of the compared quantities (eigenvalues,
    modes up to phase, ``φ_k b_k``) between two PyDMD fits of one bin; 0 when
    their mode counts differ (a rank rule may round the other way)."""
    e_a, e_b = np.atleast_1d(a.eigs), np.atleast_1d(b.eigs)
    if e_a.shape != e_b.shape or a.modes.shape != b.modes.shape:
        return 0.0
    b_a, b_b = np.atleast_1d(a.amplitudes), np.atleast_1d(b.amplitudes)
    spread = 0.0
    for i, j in match(e_a, e_b):
        c = unit_phase(a.modes[:, i], b.modes[:, j])
        pb_b = b.modes[:, j] * b_b[j]
        scale = max(np.abs(pb_b).max(initial=0), 1e-300)
        spread = max(
            spread,
            abs(e_a[i] - e_b[j]),
            rel_l2(c * a.modes[:, i], b.modes[:, j]),
            np.abs(a.modes[:, i] * b_a[i] - pb_b).max(initial=0) / scale,
        )
    return spread


def compare_mrdmd(ours, ref, tol=TOL, perturbed=None):
    """``perturbed``: PyDMD's fit of the same data perturbed by one ulp, whose
    bins' spread from ``ref`` widens the bins' tolerance (module docstring)."""
    assert ours.max_level == ref.max_level
    for level in range(ref.max_level + 1):
        for leaf in range(2**level):
            bin_tol = tol
            if perturbed is not None:
                spread = oracle_spread(perturbed.dmd_tree[level, leaf], ref.dmd_tree[level, leaf])
                bin_tol = max(tol, 10 * spread)
            compare_dmd(ours.dmd_tree[level, leaf], ref.dmd_tree[level, leaf], bin_tol)
            assert ours.partial_time_interval(level, leaf) == ref.partial_time_interval(level, leaf)
        for node in (None, 2**level - 1):
            po, pr = ours.partial_eigs(level, node), ref.partial_eigs(level, node)
            assert po.shape == pr.shape
            for i, j in match(po, pr):
                assert abs(po[i] - pr[j]) < tol
            assert ours.partial_modes(level, node).shape == ref.partial_modes(level, node).shape
            assert ours.partial_dynamics(level, node).shape == ref.partial_dynamics(level, node).shape
            assert ours.partial_amplitudes(level, node).shape == ref.partial_amplitudes(level, node).shape
            np.testing.assert_allclose(
                np.sort(np.abs(ours.partial_amplitudes(level, node))),
                np.sort(np.abs(ref.partial_amplitudes(level, node))),
                rtol=tol,
                atol=tol * np.abs(ref.partial_amplitudes(level, node)).max(initial=0),
            )
            pro, prr = ours.partial_reconstructed_data(level, node), ref.partial_reconstructed_data(level, node)
            assert pro.shape == prr.shape
            assert rel_l2(pro, prr) < tol or np.linalg.norm(prr) == 0
    assert ours.modes.shape == ref.modes.shape
    assert ours.dynamics.shape == ref.dynamics.shape
    assert ours.eigs.shape == ref.eigs.shape
    assert rel_l2(ours.reconstructed_data, ref.reconstructed_data) < tol
    if ours.modes.shape[0] == ref.reconstructed_data.shape[0]:  # not for HankelDMD bins
        assert rel_l2(ours.modes @ ours.dynamics, ref.reconstructed_data) < tol
    mid = ref.original_time["tend"] / 3
    for what in ("eigs", "frequency", "growth_rate", "amplitudes"):
        a = getattr(ours, "time_window_" + what)(mid, 2 * mid)
        b = getattr(ref, "time_window_" + what)(mid, 2 * mid)
        assert a.shape == b.shape, what
    np.testing.assert_array_equal(ours.time_window_bins(mid, 2 * mid), ref.time_window_bins(mid, 2 * mid))


@pytest.mark.parametrize("data", list(DATA))
@pytest.mark.parametrize("svd_rank", RANKS)
def test_mrdmd_matches_pydmd(data, svd_rank):
    X = DATA[data]()
    ref = pydmd.MrDMD(pydmd.DMD(svd_rank=svd_rank), max_level=3, max_cycles=1).fit(X)
    ours = gearscope.MrDMD(gearscope.DMD(svd_rank=svd_rank), max_level=3, max_cycles=1).fit(X)
    ulp = 1 + np.finfo(float).eps * np.random.default_rng(0).standard_normal(X.shape)
    perturbed = pydmd.MrDMD(pydmd.DMD(svd_rank=svd_rank), max_level=3, max_cycles=1).fit(X * ulp)
    compare_mrdmd(ours, ref, perturbed=perturbed)


RANK_OF_LEVEL = [0, 0.97, 8, -1]


@pytest.mark.parametrize("data", ["real", "complex"])
@pytest.mark.parametrize("form", ["list", "tuple", "function"])
def test_mrdmd_dmd_argument_forms_match_pydmd(data, form):
    X = DATA[data]()

    def make(lib):
        if form == "list":
            return [lib.DMD(svd_rank=r) for r in RANK_OF_LEVEL]
        if form == "tuple":
            return tuple(lib.DMD(svd_rank=r, exact=True) for r in RANK_OF_LEVEL)
        # per bin: the rank rule and the mode kind change along the leaves
        return lambda level, leaf: lib.DMD(svd_rank=RANK_OF_LEVEL[(level + leaf) % 4], exact=leaf % 2 == 1)

    ref = pydmd.MrDMD(make(pydmd), max_level=3, max_cycles=2).fit(X)
    ours = gearscope.MrDMD(make(gearscope), max_level=3, max_cycles=2).fit(X)
    compare_mrdmd(ours, ref)


@pytest.mark.parametrize("data", ["real", "complex"])
def test_mrdmd_of_other_dmds_matches_pydmd(data):
    """HankelDMD bins are fitted from Python (bin by bin, as PyDMD does)."""
    X = DATA[data]()
    for make in (lambda lib: (lambda level, leaf: lib.HankelDMD(svd_rank=6 - leaf % 2, d=2)),):
        ref = pydmd.MrDMD(make(pydmd), max_level=2).fit(X)
        ours = gearscope.MrDMD(make(gearscope), max_level=2).fit(X)
        compare_mrdmd(ours, ref, tol=1e-7)


def test_mrdmd_level_cap_and_bin_data_match_pydmd():
    X = complex_field(40)
    ref = pydmd.MrDMD(pydmd.DMD(), max_level=7).fit(X)
    with pytest.warns(UserWarning, match="Redefining `max_level` to 4"):
        ours = gearscope.MrDMD(gearscope.DMD(), max_level=7).fit(X)
    assert ours.max_level == ref.max_level == 4
    compare_mrdmd(ours, ref)
    # each bin's snapshots: PyDMD's bins keep views of the working copy that
    # later levels overwrite, so they read the final residual
    for level in range(5):
        for leaf in range(2**level):
            a = ours.dmd_tree[level, leaf].snapshots
            b = ref.dmd_tree[level, leaf].snapshots
            assert a.shape == b.shape
            assert rel_l2(a, b) < TOL


def test_mrdmd_errors_match_pydmd():
    X = complex_field(40)
    for lib in (pydmd, gearscope):
        # a list for 4 levels, lowered to 4 levels + 1: PyDMD's ValueError from fit
        m = lib.MrDMD([lib.DMD() for _ in range(8)], max_level=7)
        with pytest.raises(ValueError):
            m.fit(X)
        with pytest.raises(ValueError):
            lib.MrDMD(lib.DMD(), max_level=2).fit(X[:, :1])
        with pytest.raises(ValueError):
            lib.MrDMD(lib.DMD(), max_level=2).fit(X[0])
