"""Oracle tests of gearscope's signal processing against numpy/scipy.

Versions: numpy 2.3.5, scipy 1.17.1 (tests/oracle/requirements.txt).
"""
import numpy as np
import pytest
import scipy.signal


def _signals(n, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    yield rng.standard_normal(n)
    yield np.sin(2 * np.pi * 0.013 * t) + 0.3 * np.cos(2 * np.pi * 0.21 * t + 0.4)
    yield np.exp(-t / max(n, 1)) * np.cos(0.7 * t) + 5.0  # offset: DC bin kept once


# ---------------------------------------------------------------- Hilbert

@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6, 7, 64, 99, 100, 1001, 4096, 40201])
def test_analytic_signal_matches_scipy(gs, n):
    for i, x in enumerate(_signals(n, n)):
        z = gs.sigproc.analytic_signal(x)
        ref = scipy.signal.hilbert(x)
        assert z.shape == ref.shape and z.dtype == np.complex128
        # FFT rounding only (rustfft vs pocketfft): relative to max |z|.
        err = np.max(np.abs(z - ref)) / max(np.max(np.abs(ref)), 1e-300)
        assert err < 1e-12, (n, i, err)


@pytest.mark.parametrize("n", [2, 3, 100, 1001, 40201])
def test_hilbert_features_match_numpy(gs, n):
    dt = 0.015
    for x in _signals(n, 7 * n):
        amp, phase, freq = gs.sigproc.hilbert_features(x, dt)
        z = scipy.signal.hilbert(x)
        scale = max(np.max(np.abs(z)), 1e-300)
        assert np.max(np.abs(amp - np.abs(z))) / scale < 1e-12
        ref_phase = np.unwrap(np.angle(z))
        # The unwrap decisions are identical (a 2*pi slip would be an error
        # of ~6); the residual is the FFT rounding of the angle, amplified
        # where |z| is small: compare |z| * dphase (a length in the plane).
        assert np.max(np.abs(phase - ref_phase) * np.abs(z)) / scale < 1e-10
        assert freq.shape == (n - 1,)
        ref_freq = np.diff(ref_phase) / (2 * np.pi * dt)
        w = np.minimum(np.abs(z[1:]), np.abs(z[:-1]))
        assert np.max(np.abs(freq - ref_freq) * w * 2 * np.pi * dt) / scale < 1e-10


def test_unwrap_is_numpy_unwrap_exactly(gs):
    rng = np.random.default_rng(3)
    # Random jumps, including exact +-pi and multiples of pi: the boundary rules.
    p = np.cumsum(rng.choice([0.1, np.pi, -np.pi, 2 * np.pi, 3.5, -4.0, 7.0], 500))
    p = np.concatenate([p, np.angle(np.exp(1j * np.linspace(0, 60, 300)))])
    np.testing.assert_array_equal(gs.sigproc.unwrap_phase(p), np.unwrap(p))


def test_hilbert_errors(gs):
    with pytest.raises(ValueError, match="empty"):
        gs.sigproc.analytic_signal(np.array([]))
    with pytest.raises(ValueError, match="non-finite"):
        gs.sigproc.analytic_signal(np.array([1.0, np.nan, 2.0]))
    with pytest.raises(ValueError, match="sampling interval"):
        gs.sigproc.hilbert_features(np.ones(4), 0.0)


# ---------------------------------------------------------------- TSA
# Python transcription of BASELINES.md §3 (MATLAB tsa defaults), written from
# the document, not from gearscope: boundaries tMin:P:tMax (or the pulses),
# N = round(min diff), each segment linearly interpolated (np.interp) at
# N equally spaced points from its boundary (end excluded), mean over the
# whole segments.

def tsa_reference(x, period=None, pulses=None):
    n = len(x)
    t = np.arange(n, dtype=float)
    if period is not None:
        b = np.arange(0, np.floor((n - 1) / period) + 1) * period
    else:
        b = np.asarray(pulses, dtype=float)
    npts = int(np.floor(np.min(np.diff(b)) + 0.5))  # MATLAB round (positive)
    rows = []
    for k in range(len(b) - 1):
        tk = b[k] + np.arange(npts) * ((b[k + 1] - b[k]) / npts)
        rows.append(np.interp(tk, t, x))
    return np.mean(np.array(rows), axis=0), len(b) - 1, b


def tsa_residual_reference(x, avg, b):
    npts = len(avg)
    first = int(np.ceil(b[0]))
    i = np.arange(first, int(np.ceil(b[-1])))
    i = i[i < b[-1]]
    k = np.searchsorted(b, i, side="right") - 1
    phi = npts * (i - b[k]) / (b[k + 1] - b[k])
    ext = np.append(avg, avg[0])
    return first, x[i] - np.interp(phi, np.arange(npts + 1), ext)


def _gear_like(n, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    fm = 0.015 / (4 * np.pi)
    s = sum(np.sin(2 * np.pi * h * fm * t + h) / h for h in (1, 2, 3))
    return s * (1 + 0.3 * np.sin(2 * np.pi * t / 13404)) + 0.2 * rng.standard_normal(n)


@pytest.mark.parametrize("n,period", [(40201, 4 * np.pi / 0.015), (5000, 100.0),
                                      (5001, 99.37), (1000, 333.3), (3, 1.0)])
def test_tsa_matches_transcription(gs, n, period):
    x = _gear_like(n, seed=n)
    avg, k, b = gs.sigproc.tsa(x, period=period)
    ravg, rk, rb = tsa_reference(x, period=period)
    assert k == rk and avg.shape == ravg.shape
    np.testing.assert_array_equal(b, rb)
    # Same operations in the same order: rounding only.
    assert np.max(np.abs(avg - ravg)) <= 1e-12 * np.max(np.abs(ravg))
    first, res = gs.sigproc.tsa_residual(x, period=period)
    rfirst, rres = tsa_residual_reference(x, ravg, rb)
    assert first == rfirst and res.shape == rres.shape
    assert np.max(np.abs(res - rres)) <= 1e-12 * np.max(np.abs(x))


def test_tsa_pulses_match_transcription(gs):
    rng = np.random.default_rng(4)
    n = 20000
    x = _gear_like(n, seed=1)
    pulses = np.cumsum(rng.uniform(800, 900, 22))
    pulses = pulses[pulses <= n - 1]
    pulses = np.concatenate([[3.25], pulses])
    avg, k, b = gs.sigproc.tsa(x, pulses=pulses)
    ravg, rk, rb = tsa_reference(x, pulses=pulses)
    assert k == rk == len(pulses) - 1
    assert np.max(np.abs(avg - ravg)) <= 1e-12 * np.max(np.abs(ravg))
    first, res = gs.sigproc.tsa_residual(x, pulses=pulses)
    rfirst, rres = tsa_residual_reference(x, ravg, rb)
    assert first == rfirst == 4
    assert np.max(np.abs(res - rres)) <= 1e-12 * np.max(np.abs(x))


def test_tsa_noise_scaling(gs):
    """Periodic signal + white noise: the average's error RMS is sigma/sqrt(K)
    (integer period: each point is the mean of K noise samples). Fixed seed;
    the RMS over N = 500 points has a relative standard error 1/sqrt(2N) ~ 3%,
    bounds +-15%; the log-log slope must be -1/2 within 0.05."""
    rng = np.random.default_rng(123)
    p, sigma = 500, 0.3
    ks, errs = [2, 8, 32, 128], []
    for k in ks:
        n = p * k + 1
        t = np.arange(n)
        clean = np.sin(2 * np.pi * t / p) + 0.2 * np.cos(6 * np.pi * t / p)
        avg, kk, _ = gs.sigproc.tsa(clean + sigma * rng.standard_normal(n), period=p)
        assert kk == k
        err = np.sqrt(np.mean((avg - clean[:p]) ** 2))
        assert abs(err / (sigma / np.sqrt(k)) - 1) < 0.15, (k, err)
        errs.append(err)
    slope = np.polyfit(np.log(ks), np.log(errs), 1)[0]
    assert abs(slope + 0.5) < 0.05, slope


def test_difference_signal_matches_numpy(gs):
    rng = np.random.default_rng(6)
    for npts, m, sb in [(838, 1, 0), (320, 16, 0), (320, 16, 2), (321, 5, 1)]:
        avg = rng.standard_normal(npts)
        got = gs.sigproc.difference_signal(avg, m, sb)
        spec = np.fft.rfft(avg)
        half = npts // 2
        for h in range(1, (half + sb) // m + 1):
            for b in range(h * m - sb, h * m + sb + 1):
                if 0 < b <= half:
                    spec[b] = 0
        ref = np.fft.irfft(spec, n=npts)
        assert np.max(np.abs(got - ref)) < 1e-12 * np.max(np.abs(avg))


def test_tsa_errors(gs):
    x = np.sin(np.arange(100.0))
    with pytest.raises(ValueError, match="longer than the signal"):
        gs.sigproc.tsa(x, period=150)
    with pytest.raises(ValueError, match="at least 2"):
        gs.sigproc.tsa(x, period=60)
    with pytest.raises(ValueError, match="at least 2"):
        gs.sigproc.tsa(x, pulses=[0, 50])
    with pytest.raises(ValueError, match="strictly increasing"):
        gs.sigproc.tsa(x, pulses=[0, 50, 40, 90])
    with pytest.raises(ValueError, match="non-finite"):
        gs.sigproc.tsa(np.append(x, np.nan), period=10)


# ---------------------------------------------------------------- spectrum

@pytest.mark.parametrize("n", [1, 2, 3, 64, 65, 1000, 40201])
def test_amplitude_spectrum_matches_numpy(gs, n):
    x = np.random.default_rng(n).standard_normal(n) + 0.5
    f, a = gs.sigproc.amplitude_spectrum(x)
    ref = np.abs(np.fft.rfft(x)) * 2 / n
    ref[0] /= 2
    if n % 2 == 0:
        ref[-1] /= 2
    np.testing.assert_allclose(f, np.fft.rfftfreq(n), rtol=1e-14, atol=0)
    assert np.max(np.abs(a - ref)) <= 1e-12 * np.max(ref)


@pytest.mark.parametrize("n,nperseg,fs", [(10000, 256, 1.0), (4097, 512, 2000.0),
                                          (1000, 1001, 1.0), (777, 100, 66.6)])
def test_welch_matches_scipy(gs, n, nperseg, fs):
    x = _gear_like(n, seed=2) + 0.1
    f, p = gs.sigproc.welch_psd(x, nperseg, fs)
    with np.errstate(all="ignore"):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # nperseg > n warning
            rf, rp = scipy.signal.welch(x, fs=fs, nperseg=nperseg)
    np.testing.assert_allclose(f * fs, rf, rtol=1e-13, atol=1e-13 * fs)
    assert np.max(np.abs(p - rp)) <= 1e-10 * np.max(rp)


def test_mesh_harmonics_marked(gs):
    """Known mesh frequency (the simulator's 1/837.758 cycles/sample) with 3
    harmonics plus noise: each marked peak is the numpy argmax within +-2
    bins of the nearest bin, and within one bin of h*f_mesh."""
    n = 40201
    fm = 0.015 / (4 * np.pi)
    t = np.arange(n)
    x = sum(np.sin(2 * np.pi * h * fm * t) / h for h in (1, 2, 3))
    x = x + 0.3 * np.random.default_rng(0).standard_normal(n)
    marks = gs.sigproc.mark_harmonics(x, fm, count=3, search=2)
    assert [m[0] for m in marks] == [1, 2, 3]
    a = np.abs(np.fft.rfft(x)) * 2 / n
    for order, expected, b, f, amp in marks:
        near = int(round(expected * n))
        lo, hi = near - 2, near + 2
        assert b == lo + int(np.argmax(a[lo:hi + 1]))
        assert abs(f - expected) <= 1.0 / n
        assert abs(amp - a[b]) <= 1e-12
        assert amp > 0.6 / order  # the tone, not the noise floor (~0.003)
