"""PyDMD's own test cases for DMD and MrDMD (PyDMD 2025.8.1, tests/test_dmd.py
and tests/test_mrdmd.py), rewritten, each run against both PyDMD and
gearscope's PyDMD-compatible classes (fixture ``lib``).

Data: PyDMD loads ``tests/test_datasets/input_sample.npy``; it is the
400 × 15 complex field ``sech(x+3) e^{2.3it} + 2 sech(x) tanh(x) e^{2.8it}``
on ``x = linspace(-10, 10, 400)``, ``t = linspace(0, 4π, 15)`` (regenerated
here; it equals the file to 4.5e-16). The mrDMD data are PyDMD's
``create_data`` with a seeded generator (PyDMD draws unseeded noise; the
cases only check shapes and a loose error bound).

Where a reference value depends on the phase of a complex singular vector
(``Ã``'s off-diagonal entries, a mode's dynamics), the SVD determines it only
up to a unit factor per column: LAPACK and faer pick different phases, so
those values are compared through their phase-invariant parts (diagonal,
moduli, rows up to a unit factor). Eigenvalues are compared sorted, since
solver order is not part of the contract.
"""
import types

import numpy as np
import pytest


def _backend(name):
    if name == "pydmd":
        import pydmd

        return types.SimpleNamespace(
            name=name, DMD=pydmd.DMD, FbDMD=pydmd.FbDMD, HankelDMD=pydmd.HankelDMD, MrDMD=pydmd.MrDMD
        )
    import gearscope

    return types.SimpleNamespace(
        name=name,
        DMD=gearscope.DMD,
        FbDMD=gearscope.FbDMD,
        HankelDMD=gearscope.HankelDMD,
        MrDMD=gearscope.MrDMD,
    )


@pytest.fixture(params=["pydmd", "gearscope"])
def lib(request):
    """PyDMD's or gearscope's DMD, FbDMD, HankelDMD and MrDMD."""
    return _backend(request.param)


def sample_data():
    x = np.linspace(-10, 10, 400)
    t = np.linspace(0, 4 * np.pi, 15)
    xg, tg = np.meshgrid(x, t)
    f1 = 1 / np.cosh(xg + 3) * np.exp(2.3j * tg)
    f2 = 2 / np.cosh(xg) * np.tanh(xg) * np.exp(2.8j * tg)
    return (f1 + f2).T


SAMPLE = sample_data()
# The sample field has rank 2: LAPACK returns singular values near 1e-15 for
# 12 of its 14, faer often exact zeros. gearscope keeps as many modes as PyDMD
# there (the shape and count cases below run on it, as PyDMD's own tests do;
# the modes beyond the numerical rank have eigenvalue 0, docs/python.md). The
# cases that compare values of those modes run on the field plus seeded
# noise of 1e-3, which has full rank in both libraries.
_rng = np.random.default_rng(23)
FULL = SAMPLE + 1e-3 * (_rng.standard_normal(SAMPLE.shape) + 1j * _rng.standard_normal(SAMPLE.shape))


def sorted_eigs(e):
    e = np.asarray(e, dtype=complex)
    return e[np.lexsort((e.imag, e.real))]


def assert_rows_up_to_phase(got, want, **tol):
    """Each row of ``got`` equals the row of ``want`` times a unit complex factor."""
    got = np.atleast_2d(got)
    want = np.atleast_2d(want)
    assert got.shape == want.shape
    for g, w in zip(got, want):
        inner = np.vdot(g, w)
        phase = inner / abs(inner) if abs(inner) > 0 else 1.0
        np.testing.assert_allclose(g * phase, w, **tol)


# ---------------------------------------------------------------- DMD


def test_shape(lib):
    dmd = lib.DMD(svd_rank=-1).fit(X=SAMPLE)
    assert dmd.modes.shape[1] == SAMPLE.shape[1] - 1


def test_truncation_shape(lib):
    assert lib.DMD(svd_rank=3).fit(X=SAMPLE).modes.shape[1] == 3


def test_energy_rank(lib):
    assert len(lib.DMD(svd_rank=0.9).fit(X=SAMPLE).eigs) == 2


def test_atilde_shape(lib):
    dmd = lib.DMD(svd_rank=3).fit(X=SAMPLE)
    assert dmd.operator.as_numpy_array.shape == (dmd.operator._svd_rank, dmd.operator._svd_rank)


def test_atilde_values(lib):
    # PyDMD's reference (LAPACK's phases); the diagonal and the moduli of
    # the off-diagonal entries are invariant under U -> U D, V -> V D
    want = np.array(
        [
            [-0.70558526 + 0.67815084j, 0.22914898 + 0.20020143j],
            [0.10459069 + 0.09137814j, -0.57730040 + 0.79022994j],
        ]
    )
    got = lib.DMD(svd_rank=2).fit(X=SAMPLE).operator.as_numpy_array
    np.testing.assert_allclose(np.diag(got), np.diag(want), rtol=1e-7)
    np.testing.assert_allclose(np.abs(got), np.abs(want), rtol=1e-7)
    np.testing.assert_allclose(got[0, 1] * got[1, 0], want[0, 1] * want[1, 0], rtol=1e-7)


def test_eigs_full_rank(lib):
    assert len(lib.DMD(svd_rank=-1).fit(X=SAMPLE).eigs) == 14


def test_eigs_fixed_rank(lib):
    assert len(lib.DMD(svd_rank=5).fit(X=SAMPLE).eigs) == 5


def test_eigs_values(lib):
    want = np.array([-8.09016994e-01 + 5.87785252e-01j, -4.73868662e-01 + 8.80595532e-01j])
    got = lib.DMD(svd_rank=2).fit(X=SAMPLE).eigs
    np.testing.assert_almost_equal(sorted_eigs(got), sorted_eigs(want), decimal=6)


def test_dynamics_shape(lib):
    assert lib.DMD(svd_rank=5).fit(X=SAMPLE).dynamics.shape == (5, SAMPLE.shape[1])


DYNAMICS_RANK1 = np.array(
    [
        -2.20639502 - 9.10168802e-16j, 1.55679980 - 1.49626864e00j, -0.08375915 + 2.11149018e00j,
        -1.37280962 - 1.54663768e00j, 2.01748787 + 1.60312745e-01j, -1.53222592 + 1.25504678e00j,
        0.23000498 - 1.92462280e00j, 1.14289644 + 1.51396355e00j, -1.83310653 - 2.93174173e-01j,
        1.49222925 - 1.03626336e00j, -0.35015209 + 1.74312867e00j, -0.93504202 - 1.46738182e00j,
        1.65485808 + 4.01263449e-01j, -1.43976061 + 8.39117825e-01j, 0.44682540 - 1.56844403e00j,
    ]
)

DYNAMICS_RANK1_OPT = np.array(
    [
        -4.609718826226513 - 6.344781724790875j, 7.5552686987577165 + 1.3506997434096375j,
        -6.246864367654589 + 4.170577993207872j, 1.5794144248628537 - 7.179014663490048j,
        3.754043295828462 + 6.13648812118528j, -6.810262177959786 - 1.7840079278093528j,
        6.015047060133346 - 3.35961532862783j, -1.9658025630719695 + 6.449604262000736j,
        -2.9867632454837936 - 5.8838563367460734j, 6.097558230017521 + 2.126086276430128j,
        -5.7441543819530265 + 2.6349291080417103j, 2.266111252852836 - 5.7545702519088895j,
        2.303531963541068 + 5.597105176945707j, -5.421019770795679 - 2.3870927539102658j,
        5.443800581850978 - 1.9919716610066682j,
    ]
)


def test_dynamics_values(lib):
    dyn = lib.DMD(svd_rank=1).fit(X=SAMPLE).dynamics
    assert_rows_up_to_phase(dyn, DYNAMICS_RANK1, rtol=1e-7, atol=1e-12)


def test_dynamics_opt_shape(lib):
    dyn = lib.DMD(svd_rank=5, opt=True).fit(X=SAMPLE).dynamics
    assert dyn.shape == (5, SAMPLE.shape[1])
    assert np.all(np.isfinite(dyn))


def test_dynamics_opt_values(lib):
    dyn = lib.DMD(svd_rank=1, opt=True).fit(X=SAMPLE).dynamics
    assert_rows_up_to_phase(dyn, DYNAMICS_RANK1_OPT, rtol=1e-7, atol=1e-12)


def test_optimal_amplitudes_fit_better_than_the_first_snapshot(lib):
    # the optimal amplitudes minimise the error over all snapshots
    errs = []
    for opt in (False, True):
        dmd = lib.DMD(svd_rank=1, opt=opt).fit(X=SAMPLE)
        errs.append(np.linalg.norm(dmd.reconstructed_data - SAMPLE))
    assert errs[1] < errs[0]


def test_reconstructed_data(lib):
    np.testing.assert_allclose(lib.DMD().fit(X=SAMPLE).reconstructed_data, SAMPLE)


def test_original_time(lib):
    dmd = lib.DMD(svd_rank=2).fit(X=SAMPLE)
    np.testing.assert_equal(dmd.original_time, {"dt": 1, "t0": 0, "tend": 14})


def test_original_timesteps(lib):
    dmd = lib.DMD().fit(X=SAMPLE)
    np.testing.assert_allclose(dmd.original_timesteps, np.arange(SAMPLE.shape[1]))


def test_dmd_time_default(lib):
    dmd = lib.DMD(svd_rank=2).fit(X=SAMPLE)
    np.testing.assert_equal(dmd.dmd_time, {"dt": 1, "t0": 0, "tend": 14})


@pytest.mark.parametrize("t0,tend", [(10, 14), (8, 11)])
def test_dmd_time_window(lib, t0, tend):
    dmd = lib.DMD().fit(X=SAMPLE)
    dmd.dmd_time["t0"] = t0
    dmd.dmd_time["tend"] = tend
    np.testing.assert_allclose(dmd.reconstructed_data, SAMPLE[:, t0 : tend + 1])


def test_dmd_time_forecast(lib):
    dmd = lib.DMD(svd_rank=3).fit(X=SAMPLE)
    dmd.dmd_time["t0"] = 20
    dmd.dmd_time["tend"] = 20
    want = np.array([[-7.29383297e00 - 4.90248179e-14j], [-5.69109796e00 - 2.74068833e00j], [3.38410649e-83 + 3.75677740e-83j]])
    got = dmd.dynamics
    # rows in solver order: match them to PyDMD's by modulus
    order_got = np.argsort(np.abs(got[:, 0]))
    order_want = np.argsort(np.abs(want[:, 0]))
    np.testing.assert_allclose(np.abs(got[order_got, 0]), np.abs(want[order_want, 0]), rtol=1e-6, atol=1e-6)


def test_dmd_time_fractional_step(lib):
    dmd = lib.DMD(svd_rank=3).fit(X=SAMPLE)
    dmd.dmd_time["t0"] = 5
    dmd.dmd_time["tend"] = 20
    dmd.dmd_time["dt"] = 0.5
    rec = dmd.reconstructed_data
    assert rec.shape[1] == 31
    assert np.linalg.norm(rec[0] - rec[1]) != 0


def test_dmd_time_rejects_other_keys(lib):
    dmd = lib.DMD().fit(X=SAMPLE)
    with pytest.raises(KeyError):
        dmd.dmd_time["t1"] = 3


def test_predict(lib):
    x = np.linspace(-2, 2, 4)
    t = np.linspace(0, 4 * np.pi, 10)
    xg, tg = np.meshgrid(x, t)
    X = (1.0 / np.cosh(xg + 3) * np.exp(2.3j * tg) + 2.0 / np.cosh(xg) * np.tanh(xg) * np.exp(2.8j * tg)).T
    want_first_row = np.array(
        [0.35407111 + 0.31966903j, 0.0581077 - 0.51616519j, -0.4936891 + 0.36476117j, 0.70397844 + 0.05332291j,
         -0.56648961 - 0.50687223j, 0.15372065 + 0.74444603j, 0.30751808 - 0.63550106j, -0.5633934 + 0.24365451j,
         0.47550633 + 0.20903766j, -0.0985528 - 0.46673545j]
    )
    got = lib.DMD().fit(X).predict(X)
    np.testing.assert_almost_equal(got[0], want_first_row, decimal=6)


@pytest.mark.parametrize("exact", [False, True])
def test_predict_is_the_next_snapshot(lib, exact):
    dmd = lib.DMD(exact=exact).fit(SAMPLE)
    np.testing.assert_allclose(dmd.predict(SAMPLE[:, :-1]), SAMPLE[:, 1:], atol=1e-8)


def test_amplitudes_from_the_last_snapshot(lib):
    a = lib.DMD(svd_rank=0.99).fit(SAMPLE)
    b = lib.DMD(svd_rank=0.99, opt=-1).fit(SAMPLE)
    np.testing.assert_almost_equal(b.reconstructed_data.real, a.reconstructed_data.real, decimal=6)


def test_sorted_eigs_settings(lib):
    assert lib.DMD().operator._sorted_eigs is False
    assert lib.DMD(sorted_eigs="real").operator._sorted_eigs == "real"


@pytest.mark.parametrize("order", ["abs", "real"])
def test_sorted_eigs_keep_their_quantities(lib, order):
    s = lib.DMD(svd_rank=20, sorted_eigs=order).fit(SAMPLE)
    plain = lib.DMD(svd_rank=20).fit(SAMPLE)
    assert len(s.eigs) == len(plain.eigs)
    assert set(s.eigs) == set(plain.eigs)
    for prev, cur in zip(s.eigs[:-1], s.eigs[1:]):
        if order == "abs":
            assert abs(prev) <= abs(cur)
        else:
            assert cur.real > prev.real or (cur.real == prev.real and cur.imag >= prev.imag)
    for idx, eig in enumerate(plain.eigs):
        new = int(np.flatnonzero(s.eigs == eig)[0])
        assert np.all(s.operator.eigenvectors[:, new] == plain.operator.eigenvectors[:, idx])
        np.testing.assert_almost_equal(s.modes[:, new], plain.modes[:, idx], decimal=6)
        np.testing.assert_almost_equal(s.dynamics[new], plain.dynamics[idx], decimal=6)
        np.testing.assert_almost_equal(s.frequency[new], plain.frequency[idx], decimal=6)
        np.testing.assert_almost_equal(s.amplitudes[new], plain.amplitudes[idx], decimal=6)


def test_invalid_sorted_eigs(lib):
    with pytest.raises(ValueError):
        lib.DMD(sorted_eigs="banana").fit(SAMPLE)


def test_save_and_load(lib, tmp_path):
    dmd = lib.DMD(svd_rank=-1).fit(X=FULL)
    dmd.save(tmp_path / "dmd.pickle")
    loaded = lib.DMD.load(tmp_path / "dmd.pickle")
    assert isinstance(loaded, lib.DMD)
    np.testing.assert_array_equal(dmd.reconstructed_data, loaded.reconstructed_data)


def test_bitmask_default_and_set(lib):
    dmd = lib.DMD(svd_rank=10).fit(X=SAMPLE)
    assert np.all(dmd.modes_activation_bitmask)
    dmd = lib.DMD(svd_rank=3).fit(X=SAMPLE)
    mask = np.full(len(dmd.amplitudes), True)
    mask[0] = False
    dmd.modes_activation_bitmask = mask
    assert not dmd.modes_activation_bitmask[0]
    assert np.all(dmd.modes_activation_bitmask[1:])


def test_bitmask_errors(lib):
    with pytest.raises(RuntimeError):
        lib.DMD(svd_rank=3).modes_activation_bitmask
    with pytest.raises(RuntimeError):
        lib.DMD(svd_rank=3).modes_activation_bitmask = np.full(3, True)
    dmd = lib.DMD(svd_rank=3).fit(X=SAMPLE)
    with pytest.raises(RuntimeError):
        dmd.modes_activation_bitmask = np.full(3, 0.1)
    with pytest.raises(ValueError):
        dmd.modes_activation_bitmask = np.full(4, True)


def test_fitted(lib):
    dmd = lib.DMD(svd_rank=3)
    assert not dmd.fitted
    dmd.fit(X=SAMPLE)
    assert dmd.fitted


@pytest.mark.parametrize("what", ["amplitudes", "eigs"])
def test_bitmask_filters(lib, what):
    dmd = lib.DMD(svd_rank=10).fit(X=SAMPLE)
    before = getattr(dmd, what)
    mask = np.full(len(before), True)
    mask[[0, -1]] = False
    dmd.modes_activation_bitmask = mask
    np.testing.assert_almost_equal(getattr(dmd, what), np.delete(before, [0, -1]))
    modes = lib.DMD(svd_rank=10).fit(X=SAMPLE).modes
    np.testing.assert_almost_equal(dmd.modes, np.delete(modes, [0, -1], axis=1))
    assert dmd.reconstructed_data.shape == SAMPLE.shape


def test_second_fit_replaces_the_first(lib):
    dmd = lib.DMD(svd_rank=-1).fit(X=FULL)
    modes = dmd.modes
    dmd.fit(X=FULL + 1)
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(modes, dmd.modes)


def test_getitem(lib):
    dmd = lib.DMD(svd_rank=-1).fit(X=FULL)
    n = dmd.modes.shape[1]
    np.testing.assert_almost_equal(dmd[[0, -1]].modes, dmd.modes[:, [0, -1]])
    np.testing.assert_almost_equal(dmd[1::2].modes, dmd.modes[:, 1::2])
    assert dmd[2].modes.shape[1] == 1
    assert dmd.modes.shape[1] == n
    with pytest.raises(ValueError):
        dmd[[0, 1, 1, 0, 1]]
    with pytest.raises(ValueError):
        dmd[[True, True, False, True]]
    with pytest.raises(ValueError):
        dmd[1.0]


def test_snapshot_errors(lib):
    with pytest.raises(ValueError):
        lib.DMD().fit(np.ones(10))
    with pytest.raises(ValueError):
        lib.DMD().fit(np.ones((10, 1)))


def test_snapshots_of_higher_dimension(lib):
    X = SAMPLE.reshape(20, 20, 15)
    dmd = lib.DMD(svd_rank=2).fit(X)
    assert dmd.snapshots.shape == (400, 15)
    assert dmd.snapshots_shape == (20, 20)


def test_not_fitted_operator(lib):
    with pytest.raises(ValueError):
        lib.DMD().operator.as_numpy_array
    with pytest.raises(RuntimeError):
        lib.DMD().original_time


# ---------------------------------------------------------------- MrDMD


def create_data(t_size=1600, seed=0):
    rng = np.random.default_rng(seed)
    x = np.linspace(-10, 10, 80)
    t = np.linspace(0, 20, t_size)
    Xm, Tm = np.meshgrid(x, t)
    D = np.exp(-np.power(Xm / 2, 2)) * np.exp(0.8j * Tm)
    D += np.sin(0.9 * Xm) * np.exp(1j * Tm)
    D += np.cos(1.1 * Xm) * np.exp(2j * Tm)
    D += 0.6 * np.sin(1.2 * Xm) * np.exp(3j * Tm)
    D += 0.6 * np.cos(1.3 * Xm) * np.exp(4j * Tm)
    D += 0.2 * np.sin(2.0 * Xm) * np.exp(6j * Tm)
    D += 0.2 * np.cos(2.1 * Xm) * np.exp(8j * Tm)
    D += 0.1 * np.sin(5.7 * Xm) * np.exp(10j * Tm)
    D += 0.1 * np.cos(5.9 * Xm) * np.exp(12j * Tm)
    D += 0.1 * rng.standard_normal(Xm.shape)
    D += 0.03 * rng.standard_normal(Xm.shape)
    D += 5 * np.exp(-np.power((Xm + 5) / 5, 2)) * np.exp(-np.power((Tm - 5) / 5, 2))
    D[:800, 40:] += 2
    D[200:600, 50:70] -= 3
    D[800:, :40] -= 2
    D[1000:1400, 10:30] += 3
    D[1000:1080, 50:70] += 2
    D[1160:1240, 50:70] += 2
    D[1320:1400, 50:70] += 2
    return D.T


MR = create_data()


def test_max_level_threshold(lib):
    mr = lib.MrDMD(lib.DMD(), max_level=10, max_cycles=2).fit(X=MR)
    assert mr.max_level == int(np.log(MR.shape[1] / 4.0) / np.log(2.0)) + 1


def test_partial_time_interval(lib):
    mr = lib.MrDMD(lib.DMD(), max_level=4, max_cycles=2).fit(X=MR)
    assert mr.partial_time_interval(3, 6) == {"t0": 1200, "tend": 1400.0, "delta": 200.0}
    with pytest.raises(ValueError):
        mr.partial_time_interval(5, 0)
    with pytest.raises(ValueError):
        mr.partial_time_interval(3, 8)


def test_time_window_bins(lib):
    mr = lib.MrDMD(lib.DMD(), max_level=4, max_cycles=2).fit(X=MR)
    assert len(mr.time_window_bins(0, 1600)) == 2**5 - 1
    mr = lib.MrDMD(lib.DMD(), max_level=3, max_cycles=2).fit(X=MR)
    np.testing.assert_array_equal(
        mr.time_window_bins(200, 600), np.array([[0, 0], [1, 0], [2, 0], [2, 1], [3, 1], [3, 2]])
    )


@pytest.mark.parametrize("what", ["eigs", "frequency", "growth_rate", "amplitudes"])
def test_time_window_quantities(lib, what):
    mr = lib.MrDMD(lib.DMD(), max_level=2, max_cycles=1).fit(X=MR)
    want = sum(len(getattr(d, what)) for d in mr)
    assert len(getattr(mr, "time_window_" + what)(0, 1600)) == want


def test_shape_modes_and_dynamics(lib):
    mr = lib.MrDMD(lib.DMD(svd_rank=1), max_level=2, max_cycles=1).fit(X=MR)
    assert mr.modes.shape == (MR.shape[0], 2**3 - 1)
    assert mr.dynamics.shape == (2**3 - 1, MR.shape[1])


def test_reconstructed_data(lib):
    mr = lib.MrDMD(lib.DMD(svd_rank=1), max_level=6, max_cycles=2).fit(X=MR)
    assert np.linalg.norm(MR - mr.reconstructed_data) / np.linalg.norm(MR) < 1


@pytest.mark.parametrize("max_level", [5, 6])
def test_partial_shapes(lib, max_level):
    level, rank = 2, 2
    mr = lib.MrDMD(lib.DMD(svd_rank=rank), max_level=max_level, max_cycles=2).fit(X=MR)
    assert mr.partial_modes(level).shape == (MR.shape[0], 2**level * rank)
    assert mr.partial_modes(level, 3).shape == (MR.shape[0], rank)
    assert mr.partial_dynamics(level).shape == (2**level * rank, MR.shape[1])
    assert mr.partial_dynamics(level, 3).shape == (rank, MR.shape[1] // 2**level)
    assert mr.partial_eigs(level).shape == (rank * 2**level,)
    assert mr.partial_eigs(level, 3).shape == (rank,)
    assert mr.partial_amplitudes(level).shape == (rank * 2**level,)
    assert mr.partial_amplitudes(level, 3).shape == (rank,)
    assert mr.partial_reconstructed_data(level).shape == MR.shape
    assert mr.partial_reconstructed_data(level, 3).shape == (MR.shape[0], MR.shape[1] // 2**level)


def test_eigs_full_rank_is_flat(lib):
    mr = lib.MrDMD(lib.DMD(svd_rank=-1), max_level=6, max_cycles=2).fit(X=MR)
    assert mr.eigs.ndim == 1


def test_wrong_level_or_bin(lib):
    mr = lib.MrDMD(lib.DMD(svd_rank=2), max_level=5, max_cycles=2).fit(X=MR)
    with pytest.raises(ValueError):
        mr.partial_reconstructed_data(6, 2)
    with pytest.raises(ValueError):
        mr.partial_modes(6)
    with pytest.raises(ValueError):
        mr.partial_modes(level=2, node=4)


@pytest.mark.parametrize("t_size", [1600, 1400])
def test_consistency(lib, t_size):
    mr = lib.MrDMD(lib.DMD(), max_level=5, max_cycles=1).fit(X=create_data(t_size))
    np.testing.assert_array_almost_equal(mr.reconstructed_data, mr.modes @ mr.dynamics)


def test_bitmask_and_getitem_not_implemented(lib):
    mr = lib.MrDMD(lib.DMD(), max_level=5, max_cycles=1).fit(X=MR)
    with pytest.raises(RuntimeError):
        mr.modes_activation_bitmask
    with pytest.raises(RuntimeError):
        mr.modes_activation_bitmask = None
    with pytest.raises(RuntimeError):
        mr[1:3]


def test_one_dmd(lib):
    m = lib.MrDMD(dmd=lib.DMD(svd_rank=4), max_level=5)
    for level in range(6):
        for leaf in range(2**level):
            d = m.dmd_tree[level, leaf]
            assert isinstance(d, lib.DMD)
            assert d.operator._svd_rank == 4


@pytest.mark.parametrize("kind", [list, tuple])
def test_list_or_tuple_dmd(lib, kind):
    m = lib.MrDMD(dmd=kind(lib.DMD(svd_rank=5 - i) for i in range(4)), max_level=3)
    for level in range(4):
        for leaf in range(2**level):
            d = m.dmd_tree[level, leaf]
            assert isinstance(d, lib.DMD)
            assert d.operator._svd_rank == 5 - level
    with pytest.raises(ValueError):
        lib.MrDMD(dmd=kind(lib.DMD(svd_rank=5 - i) for i in range(4)), max_level=4)
    with pytest.raises(ValueError):
        lib.MrDMD(dmd=kind(lib.DMD(svd_rank=5 - i) for i in range(5)), max_level=3)


def test_func_dmd(lib):
    m = lib.MrDMD(dmd=lambda level, leaf: lib.FbDMD(svd_rank=level * leaf), max_level=5)
    for level in range(6):
        for leaf in range(2**level):
            d = m.dmd_tree[level, leaf]
            assert isinstance(d, lib.FbDMD)
            assert d.operator._svd_rank == level * leaf


@pytest.mark.parametrize("kind", [list, tuple])
def test_quantitative_list_dmd(lib, kind):
    m1 = lib.MrDMD(dmd=kind(lib.DMD(svd_rank=4) for _ in range(4)), max_level=3).fit(X=MR).reconstructed_data
    m2 = lib.MrDMD(lib.DMD(svd_rank=4), max_level=3).fit(X=MR).reconstructed_data
    np.testing.assert_almost_equal(m1, m2)


def test_quantitative_func_dmd(lib):
    m1 = lib.MrDMD(dmd=lambda level, leaf: lib.FbDMD(svd_rank=4), max_level=4).fit(MR).reconstructed_data
    m2 = lib.MrDMD(dmd=lib.FbDMD(svd_rank=4), max_level=4).fit(MR).reconstructed_data
    np.testing.assert_almost_equal(m1, m2)


def test_iteration_visits_every_bin(lib):
    mr = lib.MrDMD(lib.DMD(svd_rank=2), max_level=3).fit(X=MR)
    bins = list(mr)
    assert len(bins) == 15
    np.testing.assert_array_equal(mr.eigs, np.concatenate([d.eigs for d in bins]))


# ---------------------------------------------------------------- gearscope only


def test_unimplemented_options_raise():
    import gearscope

    with pytest.raises(NotImplementedError, match="rescale_mode"):
        gearscope.DMD(rescale_mode="auto")
    with pytest.raises(NotImplementedError, match="tikhonov_regularization"):
        gearscope.DMD(tikhonov_regularization=1e-3)
    with pytest.raises(NotImplementedError, match="Y"):
        gearscope.DMD().fit(SAMPLE[:, :-1], SAMPLE[:, 1:])
    with pytest.raises(NotImplementedError, match="reconstruction_method"):
        gearscope.HankelDMD(d=2, reconstruction_method=[0.5, 0.5])
    with pytest.raises(NotImplementedError, match="tlsq_rank"):
        gearscope.DMD(tlsq_rank=3, opt=True).fit(SAMPLE)
