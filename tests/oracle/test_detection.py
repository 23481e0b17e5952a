"""Oracle tests of the automated detection (issue 7).

- AUC against ``scipy.stats.mannwhitneyu`` (U / (m n)), ties included;
- the calibrated threshold against numpy's order statistic, and its false-alarm
  rate on fresh draws of a known distribution;
- the damage index against ``scipy.stats.kurtosis(e**2, fisher=False)`` and the
  events against ``scipy.signal.find_peaks`` with the same criteria.
"""
import math

import numpy as np
import pytest
from scipy import signal, stats


@pytest.mark.parametrize("seed", range(6))
def test_auc_is_the_mann_whitney_statistic(gs, seed):
    rng = np.random.default_rng(seed)
    m, n = rng.integers(3, 60, size=2)
    h = rng.normal(size=m)
    c = rng.normal(loc=rng.uniform(0, 2), size=n)
    if seed % 2:  # ties across and within the sets
        h = np.round(h, 1)
        c = np.round(c, 1)
    u = stats.mannwhitneyu(c, h).statistic
    assert gs.detection.auc(h, c) == pytest.approx(u / (m * n), rel=0, abs=1e-14)
    thr, fpr, tpr = gs.detection.roc_curve(h, c)
    assert np.trapezoid(tpr[::-1], fpr[::-1]) == pytest.approx(u / (m * n), abs=1e-12)


def test_auc_rejects_empty_and_nan(gs):
    with pytest.raises(ValueError, match="at least one"):
        gs.detection.auc([], [1.0])
    with pytest.raises(ValueError, match="not a number"):
        gs.detection.auc([np.nan], [1.0])


@pytest.mark.parametrize("n,alpha", [(19, 0.05), (20, 0.05), (57, 0.1), (200, 0.01), (9, 0.1)])
def test_threshold_is_the_conformal_order_statistic(gs, n, alpha):
    h = np.random.default_rng(n).exponential(size=n)
    k = math.ceil((n + 1) * (1 - alpha) - 1e-9)
    cal = gs.detection.calibrate(h, alpha)
    assert cal["order_statistic"] == k
    assert cal["threshold"] == np.sort(h)[k - 1]
    assert cal["false_alarm_bound"] == pytest.approx((n + 1 - k) / (n + 1))


def test_calibration_keeps_its_false_alarm_rate_on_a_known_distribution(gs):
    # lognormal healthy indices; averaged over calibrations the false-alarm
    # rate of the threshold is (n + 1 - k)/(n + 1) exactly (exchangeability)
    rng = np.random.default_rng(7)
    n, alpha = 39, 0.05  # k = 38: bound 2/40 = 0.05
    rates = []
    for _ in range(2000):
        thr = gs.detection.calibrate(rng.lognormal(size=n), alpha)["threshold"]
        rates.append(np.mean(rng.lognormal(size=50) > thr))
    assert np.mean(rates) == pytest.approx(0.05, abs=0.004)
    # and for large n the threshold is the known quantile exp(z_0.95)
    big = gs.detection.calibrate(rng.lognormal(size=100_000), alpha)["threshold"]
    assert big == pytest.approx(math.exp(stats.norm.ppf(0.95)), rel=0.02)


def test_too_few_healthy_recordings_is_an_error(gs):
    with pytest.raises(ValueError, match="at least 19 healthy recordings"):
        gs.detection.calibrate(np.ones(10), 0.05)


def _impulsive_envelope(rng, n=8001, spr=3351.0, angles=(69.0, 429.0, 789.0)):
    k = np.arange(n)
    e = 1.0 + 0.1 * np.cos(2 * np.pi * k / (spr / 16)) + 0.05 * rng.random(n)
    for a in angles:
        c = a / 360 * spr
        e += 5.0 * np.exp(-(((k - c) / 4.0) ** 2))
    return e


@pytest.mark.parametrize("seed", range(3))
def test_damage_index_and_events_match_scipy(gs, seed):
    rng = np.random.default_rng(seed)
    spr = 3351.0
    e = _impulsive_envelope(rng, spr=spr)
    r = gs.detection.damage_index(e, samples_per_rev=spr, teeth=16)
    assert r["damage_index"] == pytest.approx(stats.kurtosis(e**2, fisher=False), rel=1e-12)
    med = np.median(e)
    sigma = 1.4826 * np.median(np.abs(e - med))
    mesh = spr / 16
    peaks, _ = signal.find_peaks(
        e, prominence=6.0 * sigma, width=(0.0, 0.5 * mesh), distance=max(mesh / 4, 1.0)
    )
    assert [ev["sample"] for ev in r["events"]] == list(peaks)
    assert r["periodic"] and r["periodic_revolutions"] == 3
    assert min(abs(r["location_deg"] - 69.0), 360 - abs(r["location_deg"] - 69.0)) < 0.5


def test_detect_cli_reports_the_index_and_an_honest_verdict(run_cli, tmp_path):
    # a short cracked signal: the CLI adds the detection keys to summary.json
    import json

    sim = tmp_path / "s.csv"
    run_cli("simulate", "--preset", "steady-cracked", "--samples", "6000", "--out", sim)
    out = tmp_path / "d"
    run_cli("detect", sim, "--delay", "4800", "--max-level", "6", "--out", out)
    s = json.loads((out / "summary.json").read_text())
    for key in ("damage_index", "threshold", "verdict", "verdict_reason", "events", "configuration"):
        assert key in s
    # no built-in calibration is made for 6000 samples at d = 4800: the
    # verdict says so instead of borrowing another configuration's threshold
    assert s["verdict"] == "uncalibrated"
    assert s["threshold"] is None
    # the nearest built-in calibration (fewest differing fields) is named:
    # the paper's, whose sampling interval 0.015 is this signal's
    assert "samples is 40201 in the calibration but 6000 here" in s["verdict_reason"]
    assert s["configuration"]["delay"] == 4800 and s["configuration"]["samples"] == 6000
    # the index in summary.json is the kurtosis of the squared envelope written
    amp = np.load(out / "amplitude.npy")
    assert s["damage_index"] == pytest.approx(stats.kurtosis(amp**2, fisher=False), rel=1e-12)
