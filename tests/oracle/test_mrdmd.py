"""gearscope's DMD / mrDMD against PyDMD (the oracle the paper used).

Tolerances: r_0 relative L2 difference < 1e-8 and eigenvalue sets matched
within 1e-8 (issue #2). Both sides run the same algorithm in float64 with
LAPACK-quality SVD/eigen solvers (numpy's LAPACK vs faer); the differences are
rounding, amplified by the conditioning of the eigenvectors, and stay orders of
magnitude below 1e-8 on these inputs. Eigenvalues are compared as sets
(optimal matching by sorting on the complex plane, then nearest neighbour),
because solver order differs.
"""
import warnings

import numpy as np
import pytest
from pydmd import DMD, MrDMD

from conftest import rel_l2

warnings.filterwarnings("ignore")


def hankel(y, d):
    n = len(y)
    return np.array([y[i : i + d + 1] for i in range(n - d)]).T.copy()


def damped_sinusoids(n=600, seed=1):
    """A multi-scale sum of damped/undamped sinusoids plus small noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    y = (
        np.exp(-t / 3000) * np.sin(2 * np.pi * t / 500)
        + 0.5 * np.exp(-t / 800) * np.sin(2 * np.pi * t / 37 + 0.3)
        + 0.2 * np.sin(2 * np.pi * t / 9.3)
        + 1e-3 * rng.standard_normal(n)
    )
    return y


def chirp_noise(n=900, seed=2):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / n
    return np.sin(2 * np.pi * (5 * t + 40 * t**2)) + 0.05 * rng.standard_normal(n)


def gear_like(n=3000, seed=3):
    """Mesh tone (period 837.76 samples) with harmonics, an impulse train, noise."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    w = 2 * np.pi / 837.758
    y = sum(a * np.cos(j * w * k + p) for j, a, p in [(1, 1.0, 0.1), (2, 0.4, 0.7), (3, 0.2, 1.9)])
    for c in range(150, n, 1117):
        y[c : c + 20] += 0.3 * np.exp(-np.arange(20) / 4.0) * np.cos(1.9 * np.arange(20))
    return y + 0.02 * rng.standard_normal(n)


def match_eigs(a, b):
    """Max distance after greedy nearest-neighbour matching of two sets."""
    a = list(np.asarray(a))
    b = list(np.asarray(b))
    assert len(a) == len(b), (len(a), len(b))
    worst = 0.0
    for z in sorted(a, key=lambda z: (-abs(z), z.real, z.imag)):
        j = int(np.argmin([abs(z - w) for w in b]))
        worst = max(worst, abs(z - b[j]))
        b.pop(j)
    return worst


def pydmd_mrdmd(X, svd_rank, max_level, max_cycles=1, exact=False):
    m = MrDMD(DMD(svd_rank=svd_rank, exact=exact), max_level=max_level, max_cycles=max_cycles)
    m.fit(X)
    return m


_FITS = {}


def cached_pydmd(factory, delay, max_level, svd_rank, exact=False):
    """PyDMD fits are the slow part of this suite: fit each case once."""
    key = (factory.__name__, delay, max_level, svd_rank, exact)
    if key not in _FITS:
        y = factory()
        X = hankel(y, delay)
        _FITS[key] = (y, X, pydmd_mrdmd(X, svd_rank, max_level, exact=exact))
    return _FITS[key]


def pydmd_residual0(m, X):
    rec = np.zeros(X.shape[0], dtype=complex)
    for level in range(m.max_level + 1):
        rec += m.partial_reconstructed_data(level)[:, 0]
    return X[:, 0] - rec.real


CASES = [
    # (name, signal factory, delay, max_level, svd_rank)
    ("damped", damped_sinusoids, 400, 0, 0),
    ("damped", damped_sinusoids, 400, 3, 0),
    ("damped", damped_sinusoids, 450, 6, 0),
    ("chirp", chirp_noise, 600, 0, 0),
    ("chirp", chirp_noise, 600, 3, 0),
    ("chirp", chirp_noise, 650, 6, 0),
    ("gear", gear_like, 2000, 0, 0),
    ("gear", gear_like, 2000, 3, 0),
    ("gear", gear_like, 2000, 6, 0),
    ("chirp-energy", chirp_noise, 600, 3, 0.99),
    ("gear-fixed", gear_like, 2000, 3, 12),
    ("damped-full", damped_sinusoids, 560, 3, -1),
]


# exact modes: every input kind and rank rule, at the smaller sizes
EXACT_CASES = [c for c in CASES if c[0] != "gear" or c[3] == 3]

PARAMS = [(*c, False) for c in CASES] + [(*c, True) for c in EXACT_CASES]


@pytest.mark.parametrize("name,factory,delay,max_level,svd_rank,exact", PARAMS)
def test_mrdmd_matches_pydmd(gs, name, factory, delay, max_level, svd_rank, exact):
    y, X, ref = cached_pydmd(factory, delay, max_level, svd_rank, exact)
    ours = gs._core.mrdmd(X, svd_rank=float(svd_rank), max_level=max_level, max_cycles=1.0, exact=exact)
    assert ours["max_level"] == ref.max_level
    for level in range(ref.max_level + 1):
        leaves = list(ref.dmd_tree.index_leaves(level))
        assert len(ours["levels"][level]) == len(leaves)
        for leaf, b in zip(leaves, ours["levels"][level]):
            d = ref.dmd_tree[level, leaf]
            assert b["rank"] == d.operator.as_numpy_array.shape[0], (level, leaf)
            assert len(b["slow_eigs"]) == len(d.eigs), (level, leaf)
            if len(d.eigs):
                assert match_eigs(b["slow_eigs"], d.eigs) < 1e-8, (level, leaf)
    r0_ref = pydmd_residual0(ref, X)
    r0 = X[:, 0] - ours["reconstruction"][:, 0]
    assert rel_l2(r0, r0_ref) < 1e-8
    # the whole slow reconstruction, not just column 0
    assert rel_l2(ours["reconstruction"], ref.reconstructed_data.real) < 1e-8


@pytest.mark.parametrize("name,factory,delay,max_level,svd_rank", CASES[:9])
def test_time_delay_pipeline_matches_pydmd(gs, name, factory, delay, max_level, svd_rank):
    """The Hankel-embedding entry point (first bins only) gives PyDMD's r_0."""
    y, X, ref = cached_pydmd(factory, delay, max_level, svd_rank)
    out = gs._core.time_delay_mrdmd(y, delay, svd_rank=float(svd_rank), max_level=max_level)
    assert rel_l2(out["residuals"][0], pydmd_residual0(ref, X)) < 1e-8
    for level in range(ref.max_level + 1):
        first = out["levels"][level][0]
        d = ref.dmd_tree[level, 0]
        assert len(first["slow_eigs"]) == len(d.eigs)


def test_full_dmd_eigenvalues_and_reconstruction(gs):
    """Single DMD: all eigenvalues, amplitudes' reconstruction, singular values."""
    y = damped_sinusoids(400)
    X = hankel(y, 200)
    for exact in (False, True):
        ref = DMD(svd_rank=0, exact=exact).fit(X)
        ours = gs._core.dmd(X, svd_rank=0.0, exact=exact)
        assert ours["rank"] == len(ref.eigs)
        assert match_eigs(ours["eigs"], ref.eigs) < 1e-10
        assert rel_l2(ours["reconstruction"], ref.reconstructed_data.real) < 1e-9
        s_ref = np.linalg.svd(X[:, :-1], compute_uv=False)
        assert rel_l2(ours["singular_values"], s_ref) < 1e-12


def test_max_level_clamped_like_pydmd(gs):
    y = chirp_noise(300)
    X = hankel(y, 260)  # 41 snapshots: cap int(log2(41/4)) + 1 = 4
    ref = pydmd_mrdmd(X, 0, 9)
    ours = gs._core.mrdmd(X, max_level=9)
    assert ours["max_level"] == ref.max_level == 4
    assert ours["clamped_from"] == 9
    assert rel_l2(ours["reconstruction"], ref.reconstructed_data.real) < 1e-8


@pytest.mark.parametrize("name,factory,delay,max_level,svd_rank", CASES[:9] + CASES[9:11])
def test_hankel_engine_matches_pydmd(gs, name, factory, delay, max_level, svd_rank):
    """The structure-exploiting engine against PyDMD directly (issue #5 asks
    1e-6 against the dense engine; it is far closer)."""
    y, X, ref = cached_pydmd(factory, delay, max_level, svd_rank)
    out = gs._core.time_delay_mrdmd(y, delay, svd_rank=float(svd_rank), max_level=max_level, engine="hankel")
    assert rel_l2(out["residuals"][0], pydmd_residual0(ref, X)) < 1e-6
    for level in range(ref.max_level + 1):
        assert len(out["levels"][level][0]["slow_eigs"]) == len(ref.dmd_tree[level, 0].eigs)


def two_tones_low_noise(n=900, seed=4):
    """Two undamped tones and noise 1e-5 of the signal: the Gram's rounding
    exceeds the 1e-6 bound here, so the hankel engine must refit the bins it
    cannot resolve from their explicit data."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    return np.cos(0.031 * t) + 0.5 * np.sin(0.11 * t + 0.3) + 1e-5 * rng.standard_normal(n)


def trend_low_noise(n=900, seed=5):
    """A damped tone on an offset and a linear trend, noise 1e-4."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    y = np.cos(0.031 * t) * np.exp(-t / 3000) + 0.2 + 0.001 * t
    return y + 1e-4 * rng.standard_normal(n)


LOW_NOISE_CASES = [
    ("tones", two_tones_low_noise, 600, 4, 0),
    ("tones-fixed", two_tones_low_noise, 600, 4, 8),
    ("trend", trend_low_noise, 600, 4, 0),
    ("trend-energy", trend_low_noise, 600, 4, 0.999999),
    ("trend-fixed", trend_low_noise, 600, 4, 40),
]


@pytest.mark.parametrize("name,factory,delay,max_level,svd_rank", LOW_NOISE_CASES)
def test_hankel_engine_matches_pydmd_at_low_noise(gs, name, factory, delay, max_level, svd_rank):
    """Low-noise signals, where the Gram alone misses the 1e-6 bound (README,
    Accuracy): r_0 and the slow-mode counts of every level against PyDMD."""
    y, X, ref = cached_pydmd(factory, delay, max_level, svd_rank)
    r0 = pydmd_residual0(ref, X)
    for engine in ("dense", "hankel"):
        out = gs._core.time_delay_mrdmd(y, delay, svd_rank=float(svd_rank), max_level=max_level, engine=engine)
        assert rel_l2(out["residuals"][0], r0) < 1e-6, engine
        for level in range(ref.max_level + 1):
            got = len(out["levels"][level][0]["slow_eigs"])
            assert got == len(ref.dmd_tree[level, 0].eigs), (engine, level)


def _pydmd_r0_and_slow_counts(X, rank, max_level=4):
    """PyDMD's r_0 and the slow-mode count of each level's first bin."""
    ref = pydmd_mrdmd(X, rank, max_level)
    want = [len(ref.dmd_tree[level, 0].eigs) for level in range(ref.max_level + 1)]
    return pydmd_residual0(ref, X), want


def _random_low_noise(seed, lowest=False):
    """The signals of one seed: two tones, a damped tone on a random offset
    and trend, a chirp with a tone; noise 1e-3, 1e-4, 1e-5 (1e-6 drawn for
    the random stream, returned only when `lowest`); random delay."""
    rng = np.random.default_rng(100 + seed)
    t = np.arange(900)
    for kind in range(3):
        for noise in [1e-3, 1e-4, 1e-5, 1e-6]:
            f1, f2 = rng.uniform(0.01, 0.2, 2)
            if kind == 0:
                y = np.cos(f1 * t) + 0.5 * np.sin(f2 * t + 0.3)
            elif kind == 1:
                y = np.cos(f1 * t) * np.exp(-t / rng.uniform(500, 5000))
                y = y + rng.uniform(-1, 1) + rng.uniform(-2e-3, 2e-3) * t
            else:
                y = np.sin(f1 * t + 2e-5 * t * t) + 0.3 * np.cos(f2 * t)
            y = y + noise * rng.standard_normal(900)
            d = int(rng.integers(300, 700))
            if noise > 2e-6 or lowest:
                yield kind, noise, d, y


@pytest.mark.parametrize(
    "seed,kind,noise,rank", [(2, 0, 1e-6, 6), (1, 1, 1e-5, 20)]
)
def test_hankel_refit_refused_where_the_gram_subspace_is_unresolved(gs, seed, kind, noise, rank):
    """Fixed ranks that cut a cluster of noise-level eigenvalues whose modes
    turn slow: a refit in the Gram's subspace agrees with the Gram fit (both
    share the subspace) yet misses PyDMD by 2e-3 and 2.5e-6 when accepted on
    that agreement alone; the angle at the rank cut (0.6, 3.5 here) must send
    these bins to the explicit data."""
    case = [c for c in _random_low_noise(seed, lowest=True) if c[:2] == (kind, noise)]
    (_, _, d, y), = case
    X = hankel(y, d)
    r0, want = _pydmd_r0_and_slow_counts(X, rank)
    dense = gs._core.time_delay_mrdmd(y, d, svd_rank=float(rank), max_level=4, engine="dense")
    assert rel_l2(dense["residuals"][0], r0) < 1e-7
    out = gs._core.time_delay_mrdmd(y, d, svd_rank=float(rank), max_level=4, engine="hankel")
    assert [len(b[0]["slow_eigs"]) for b in out["levels"]] == want
    assert rel_l2(out["residuals"][0], r0) < 1e-6


@pytest.mark.parametrize("offset,trend", [(30.0, 0.0), (-12.0, 15.0), (4.0, -8.0)])
def test_hankel_engine_on_offsets_and_trends(gs, offset, trend):
    """Two tones on a large offset and trend (a sensor's bias and drift):
    level 0 has slow modes carrying most of the energy. The hankel engine
    must match PyDMD, and without fitting level 0 from its explicit data (a
    Gram fit or a refit in the Gram's subspace; at paper scale the explicit
    fit took 554 s and 7.9 GB). With offset 30 the rank cut's angle
    (2.2e-2) is above the refit's limit: level 0 is refitted in the span of
    the Gram's top 26 eigenvectors (angle 7.7e-3; it took the explicit data
    before 2026-12-17)."""
    rng = np.random.default_rng(7)
    t = np.arange(1500)
    y = offset + trend * t / t.size + np.cos(0.037 * t) + 0.4 * np.cos(0.151 * t + 1.0)
    y = y + 1e-3 * rng.standard_normal(t.size)
    d = 1000
    X = hankel(y, d)
    r0, want = _pydmd_r0_and_slow_counts(X, 0)
    out = gs._core.time_delay_mrdmd(y, d, svd_rank=0.0, max_level=4, engine="hankel")
    assert [len(b[0]["slow_eigs"]) for b in out["levels"]] == want
    assert want[0] > 0
    assert rel_l2(out["residuals"][0], r0) < 1e-6
    assert out["levels"][0][0]["fit"] in ("gram", "refined"), out["levels"][0][0]["fit"]


def _offset_case_with_a_deflated_slow_mode():
    """The case of `checks/offsets_and_trends.py` (seed 0) that the deflated
    fit missed: n 1629, d 896, two tones on an offset of 1, noise 4e-5."""
    from checks.offsets_and_trends import signals

    for n, d, *_, y in signals(0, 60):
        if (n, d) == (1629, 896):
            return y, d
    raise AssertionError("the generator no longer draws the case")


@pytest.mark.parametrize("max_level", [0, 4])
def test_hankel_deflated_fit_with_a_slow_mode_matches_pydmd(gs, max_level):
    """A level-0 bin whose Gram fit has a noise-mode pair within its error of
    the slow-mode boundary goes to the deflated Gram, which resolves it and
    keeps the offset's slow mode. The deflated fit's error model put its
    slow reconstruction within 2.3e-8 of the truth; it was 6.3e-5 off and
    r_0 2.8e-6 from PyDMD's (and level 2 gained a slow mode PyDMD does not
    have). A deflated fit with slow modes is therefore always refitted in
    its own subspace: r_0 within 3e-14 of PyDMD's at level 0."""
    y, d = _offset_case_with_a_deflated_slow_mode()
    X = hankel(y, d)
    r0, want = _pydmd_r0_and_slow_counts(X, 20, max_level)
    out = gs._core.time_delay_mrdmd(y, d, svd_rank=20.0, max_level=max_level, engine="hankel")
    assert [len(b[0]["slow_eigs"]) for b in out["levels"]] == want
    assert rel_l2(out["residuals"][0], r0) < 1e-9
    assert out["levels"][0][0]["fit"] == "deflated-refined", out["levels"][0][0]["fit"]


@pytest.mark.parametrize("seed", [0, 4])
def test_hankel_engine_on_random_low_noise_signals(gs, seed):
    """Randomised low-noise signals, six rank rules, max_level 4: wherever the
    dense engine agrees with PyDMD (r_0 < 1e-7, same slow-mode counts), the
    hankel engine must too (r_0 < 1e-6, same counts). Seed 4 holds the case
    whose level-4 Gram was rounded relative to the energy removed before
    (rank 15 instead of 16). Noise 1e-6: the next test."""
    _compare_on_random_low_noise(gs, seed, _random_low_noise(seed), at_least=40)


@pytest.mark.parametrize("seed", [2, 4])
def test_hankel_engine_on_random_signals_at_noise_1e6(gs, seed):
    """As above at noise 1e-6, where the optimal hard threshold keeps
    singular values down to 3e-7 of the largest and the slow modes reach
    them: the snapshot coefficients of a slow reconstruction are then 1e4
    times larger than what they reconstruct. Seeds 2 and 4 hold the two
    chirps whose r_0 missed PyDMD by 1.6e-6 and 1.9e-6 while later levels'
    data were formed from FFT products of those coefficients (README,
    Accuracy); with the corrections' row-space images, 1.6e-8 and 4e-9."""
    cases = [c for c in _random_low_noise(seed, lowest=True) if c[1] < 2e-6]
    _compare_on_random_low_noise(gs, seed, cases, at_least=12)


def hankel_against_pydmd(gs, seed, cases):
    """For each case and six rank rules where the dense engine agrees with
    PyDMD (r_0 < 1e-7, same slow-mode counts): `(what, r_0 difference of
    the hankel engine, its slow-mode counts, PyDMD's)`. Also used by
    checks/random_low_noise.py."""
    for kind, noise, d, y in cases:
        X = hankel(y, d)
        for rank in [0, 0.99, 0.9999, 6, 20, -1]:
            r0, want = _pydmd_r0_and_slow_counts(X, rank)
            dense = gs._core.time_delay_mrdmd(y, d, svd_rank=float(rank), max_level=4, engine="dense")
            slow = [len(b[0]["slow_eigs"]) for b in dense["levels"]]
            if rel_l2(dense["residuals"][0], r0) > 1e-7 or slow != want:
                continue
            out = gs._core.time_delay_mrdmd(y, d, svd_rank=float(rank), max_level=4, engine="hankel")
            got = [len(b[0]["slow_eigs"]) for b in out["levels"]]
            yield (seed, kind, noise, d, rank), rel_l2(out["residuals"][0], r0), got, want


def _compare_on_random_low_noise(gs, seed, cases, at_least):
    compared = 0
    for what, err, got, want in hankel_against_pydmd(gs, seed, cases):
        assert got == want, what
        assert err < 1e-6, what
        compared += 1
    assert compared >= at_least, compared


def _unusual_signals():
    """Inputs outside the random families above: scale extremes, noise
    alone, steps and edges, extreme delays, odd lengths, growth, a large
    offset, a quadratic trend, amplitude modulation."""
    rng = np.random.default_rng(11)
    n = 700
    t = np.arange(n)
    k = np.arange(n)
    w = 2 * np.pi / 83.7
    gear = sum(a * np.cos(j * w * k + p) for j, a, p in [(1, 1.0, 0.1), (2, 0.4, 0.7), (3, 0.2, 1.9)])
    gear = gear + 0.02 * rng.standard_normal(n)
    yield "gear x1e-12", 1e-12 * gear, 400
    yield "gear x1e12", 1e12 * gear, 400
    yield "white noise", rng.standard_normal(n), 350
    yield "step", (t > 400).astype(float) + 1e-3 * rng.standard_normal(n), 300
    yield "square", np.sign(np.sin(0.07 * t)), 250
    yield "sawtooth", (t % 37) / 37.0, 250
    yield "delay 1", gear, 1
    yield "delay n-3", gear, n - 3
    yield "odd length", np.concatenate([gear, [0.3]]), 411
    yield "growth", np.exp(t / 300.0) * np.cos(0.2 * t) + 1e-3 * rng.standard_normal(n), 300
    yield "offset 1e4", 1e4 + gear, 400
    yield "quadratic trend", 1e-5 * t**2 + gear, 400
    yield "modulated", (1 + 0.5 * np.cos(0.01 * t)) * np.cos(0.3 * t) + 1e-4 * rng.standard_normal(n), 333


@pytest.mark.parametrize("exact", [False, True])
def test_hankel_engine_on_unusual_signals(gs, exact):
    """Wherever the dense engine agrees with PyDMD (r_0 < 1e-7, same
    slow-mode counts), the hankel engine must too (r_0 < 1e-6, same counts),
    for the optimal hard threshold, two energy ranks and a fixed rank, at
    max_level 3 and 6. Not here: `svd_rank=-1` (every singular value, down
    to the rounding level) and noise-free low-rank signals such as a pure
    tone. There the modes beyond the signal's rank are fitted to rounding
    errors. The dense engine then disagrees with PyDMD as well, by up to
    O(1) (README, Accuracy)."""
    compared = 0
    for name, y, d in _unusual_signals():
        X = hankel(y, d)
        for rank in [0, 0.9, 0.999999, 5]:
            for max_level in [3, 6]:
                try:
                    ref = pydmd_mrdmd(X, rank, max_level, exact=exact)
                except Exception:  # PyDMD's own failures (none expected here)
                    continue
                want = [len(ref.dmd_tree[level, 0].eigs) for level in range(ref.max_level + 1)]
                r0 = pydmd_residual0(ref, X)
                kw = dict(svd_rank=float(rank), max_level=max_level, exact=exact)
                dense = gs._core.time_delay_mrdmd(y, d, engine="dense", **kw)
                slow = [len(b[0]["slow_eigs"]) for b in dense["levels"]]
                if rel_l2(dense["residuals"][0], r0) > 1e-7 or slow != want:
                    continue
                out = gs._core.time_delay_mrdmd(y, d, engine="hankel", **kw)
                got = [len(b[0]["slow_eigs"]) for b in out["levels"]]
                assert got == want, (name, rank, max_level)
                assert rel_l2(out["residuals"][0], r0) < 1e-6, (name, rank, max_level)
                compared += 1
    assert compared >= 90, compared  # 94 of 104 in each mode


@pytest.mark.parametrize("svd_rank,max_level", [(0.99, 0), (0.99, 4), (0, 4), (20, 4)])
def test_dense_engine_on_an_impulse(gs, svd_rank, max_level):
    """An impulse makes the DMD operator a nilpotent shift, whose
    eigenvectors overflowed in faer's back-substitution (the dense engine
    stopped with "the least-squares SVD did not converge" for the energy
    rank). With those columns recomputed, the dense engine gives PyDMD's
    r_0 and slow-mode counts."""
    y = np.zeros(1500)
    y[700] = 1.0
    d = 800
    X = hankel(y, d)
    ref = pydmd_mrdmd(X, svd_rank, max_level)
    r0 = pydmd_residual0(ref, X)
    want = [len(ref.dmd_tree[level, 0].eigs) for level in range(ref.max_level + 1)]
    out = gs._core.time_delay_mrdmd(y, d, svd_rank=float(svd_rank), max_level=max_level, engine="dense")
    assert [len(b[0]["slow_eigs"]) for b in out["levels"]] == want
    assert np.linalg.norm(out["residuals"][0] - r0) <= 1e-8 * max(np.linalg.norm(X[:, 0]), 1.0)


def chirp_long(n=2400, seed=6):
    """The chirp at 2400 samples (a small delay leaves many snapshots)."""
    return chirp_noise(n, seed)


# (name, factory, delay, max_level, svd_rank, every fitted bin on the row side)
ROW_SIDE_CASES = [
    ("gear", gear_like, 200, 2, 0, True),  # 201 x 2800: L = 2800, 1400, 700
    ("gear", gear_like, 200, 4, 0, False),  # L = 350, 175 from the Gram
    ("gear-fixed", gear_like, 200, 4, 12, False),
    ("chirp-energy", chirp_long, 150, 2, 0.99, True),  # 151 x 2250
    ("chirp-energy", chirp_long, 150, 4, 0.99, False),
]


@pytest.mark.parametrize("name,factory,delay,max_level,svd_rank,all_rows", ROW_SIDE_CASES)
@pytest.mark.parametrize("exact", [False, True])
def test_hankel_engine_row_side_matches_pydmd(gs, name, factory, delay, max_level, svd_rank, all_rows, exact):
    """Issue 22: where d + 1 is small against a bin's columns the hankel
    engine fits the bin from the row side (the thin SVD of the bin's
    explicit data, as PyDMD does) instead of its L x L Gram. Where every
    fitted bin is a row fit the algorithm is PyDMD's and the dense engine's,
    so r_0 is held to their 1e-8 (test_mrdmd_matches_pydmd); where deeper
    levels come from the Gram, to the hankel engine's 1e-6
    (test_hankel_engine_matches_pydmd: the Gram's rounding). Slow-mode
    counts must match at every level either way."""
    y, X, ref = cached_pydmd(factory, delay, max_level, svd_rank, exact)
    out = gs._core.time_delay_mrdmd(
        y, delay, svd_rank=float(svd_rank), max_level=max_level, exact=exact, engine="hankel"
    )
    fits = [b[0]["fit"] for b in out["levels"]]
    assert fits[0] == "rows", fits
    assert all(f == "rows" for f in fits) == all_rows, fits
    tol = 1e-8 if all_rows else 1e-6
    assert rel_l2(out["residuals"][0], pydmd_residual0(ref, X)) < tol
    for level in range(ref.max_level + 1):
        assert len(out["levels"][level][0]["slow_eigs"]) == len(ref.dmd_tree[level, 0].eigs), level
