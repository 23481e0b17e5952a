"""gearscope.detect and gearscope.TimeDelayMrDMD against the native functions
they wrap, the command line's rules (defaults, calibration) and bad inputs."""
import json
import dataclasses

import numpy as np
import pytest

import gearscope
from gearscope import _core

N, D, L, DT = 6000, 4800, 7, 0.015


@pytest.fixture(scope="module")
def sims():
    return {p: gearscope.gearsim.simulate(p, samples=N)
            for p in ("steady-cracked", "steady-healthy")}


@pytest.fixture(scope="module")
def results(sims):
    return {p: gearscope.detect(s["acc"], delay=D, max_level=L, dt=DT, angle_deg=s["angle_deg"])
            for p, s in sims.items()}


def test_detect_wraps_the_core_pipeline(sims, results):
    res = results["steady-cracked"]
    ref = _core.detect(sims["steady-cracked"]["acc"], delay=D, max_level=L, dt=DT,
                       engine="hankel")
    for k in ("residual", "amplitude", "squared_amplitude", "phase", "frequency"):
        np.testing.assert_array_equal(getattr(res, k), ref[k], err_msg=k)
    assert res.residual.shape == (D + 1,) and res.frequency.shape == (D,)
    assert res.residual.dtype == np.float64
    amp, _, _ = gearscope.sigproc.hilbert_features(res.residual, DT)
    np.testing.assert_allclose(res.amplitude, amp, rtol=0, atol=1e-15)
    idx = gearscope.detection.damage_index(res.amplitude, angle_deg=sims["steady-cracked"]["angle_deg"][:D + 1], dt=DT)
    assert res.damage_index == idx["damage_index"]
    assert res.location_deg == idx["location_deg"]
    assert [e.sample for e in res.events] == [e["sample"] for e in idx["events"]]


def test_result_is_typed_and_finds_the_crack(results):
    res, healthy = results["steady-cracked"], results["steady-healthy"]
    assert isinstance(res, gearscope.DetectionResult)
    assert all(isinstance(e, gearscope.Event) for e in res.events)
    assert res.events and all(e.time is not None and e.angle_deg is not None for e in res.events)
    assert abs(res.events[0].time - res.events[0].sample * DT) < 1e-9
    assert res.damage_index > healthy.damage_index
    assert res.location_deg is not None and abs(res.location_deg - 67.0) <= 10.0
    assert [lv.level for lv in res.levels] == list(range(res.parameters.max_level + 1))
    assert all(lv.bin == 0 and lv.rank >= 1 for lv in res.levels)
    assert res.parameters.delay == D and res.parameters.samples == N
    assert res.parameters.engine == "hankel" and res.parameters.rank_rule == "oht"
    assert res.sources["delay"] == "option" and res.sources["max_cycles"] == "default"
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.verdict = "damaged"


def test_without_a_calibration_the_verdict_is_uncalibrated_with_the_reason(results):
    res = results["steady-cracked"]
    assert res.verdict == "uncalibrated" and res.threshold is None
    assert "built-in calibration" in res.verdict_reason
    assert res.mismatches and all(len(m) == 3 for m in res.mismatches)


def test_to_dict_is_json(results):
    d = results["steady-cracked"].to_dict()
    back = json.loads(json.dumps(d))
    assert len(back["residual"]) == D + 1
    assert back["parameters"]["delay"] == D
    assert back["events"][0]["sample"] == results["steady-cracked"].events[0].sample
    assert all(len(z) == 2 for lv in back["levels"] for z in lv["slow_eigenvalues"])


def calibration_for(res, healthy_index):
    # 19 healthy indices around one healthy run's (the order statistic of
    # 19 at 5 % is their maximum)
    healthy = healthy_index * np.linspace(0.9, 1.1, 19)
    cal = gearscope.detection.calibrate(healthy, 0.05)
    return {
        "method": "mrdmd", "false_alarm_rate": 0.05, "threshold": cal["threshold"],
        "n_healthy": cal["n_healthy"], "order_statistic": cal["order_statistic"],
        "false_alarm_bound": cal["false_alarm_bound"], "source": "test",
        "healthy_indices": sorted(healthy.tolist()),
        "configuration": dataclasses.asdict(res.parameters),
    }


def test_a_matching_calibration_gives_a_verdict_and_its_settings_become_defaults(
        sims, results, tmp_path):
    healthy = results["steady-healthy"]
    cracked = results["steady-cracked"]
    assert cracked.damage_index > 1.1 * healthy.damage_index
    cal = calibration_for(healthy, healthy.damage_index)
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps(cal))
    for given in (cal, str(path), path):
        # delay and max_level come from the calibration, not the paper's defaults
        c = gearscope.detect(sims["steady-cracked"]["acc"], dt=DT,
                             angle_deg=sims["steady-cracked"]["angle_deg"], calibration=given)
        assert c.sources["delay"] == "calibration" and c.parameters.delay == D
        assert c.verdict == "damaged" and c.threshold == cal["threshold"]
        assert "above" in c.verdict_reason
        np.testing.assert_array_equal(c.residual, cracked.residual)
    h = gearscope.detect(sims["steady-healthy"]["acc"], dt=DT,
                         angle_deg=sims["steady-healthy"]["angle_deg"], calibration=cal)
    assert h.verdict == "healthy" and "at or below" in h.verdict_reason


def test_a_calibration_for_another_configuration_is_not_used(sims, results):
    healthy = results["steady-healthy"]
    cal = calibration_for(healthy, healthy.damage_index)
    c = gearscope.detect(sims["steady-cracked"]["acc"], max_level=L - 1, dt=DT,
                         angle_deg=sims["steady-cracked"]["angle_deg"], calibration=cal)
    assert c.verdict == "uncalibrated" and c.threshold is None
    assert "another configuration" in c.verdict_reason and "max_level" in c.verdict_reason
    assert [m[0] for m in c.mismatches] == ["max_level"]
    assert c.damage_index is not None


def test_the_default_delay_is_the_papers_fraction():
    y = gearscope.gearsim.simulate("steady-healthy", samples=1500)["acc"]
    res = gearscope.detect(y, max_level=3)
    assert res.parameters.delay == round(1500 * 32000 / 40201)
    assert res.sources["delay"] == "default" and res.sources["max_level"] == "option"
    assert res.max_level_requested == 3 and res.parameters.teeth == 16


def test_non_contiguous_and_other_dtypes_give_the_same_result():
    y = gearscope.gearsim.simulate("steady-cracked", samples=3000)["acc"]
    wide = np.repeat(y, 2)[::2]          # a strided view of the same values
    assert not wide.flags["C_CONTIGUOUS"]
    a = gearscope.detect(y, delay=2000, max_level=4)
    b = gearscope.detect(wide, delay=2000, max_level=4)
    c = gearscope.detect(list(y), delay=2000, max_level=4)
    np.testing.assert_array_equal(a.residual, b.residual)
    np.testing.assert_array_equal(a.residual, c.residual)


@pytest.mark.parametrize("kwargs, words", [
    (dict(signal=np.ones((10, 10))), "1-D"),
    (dict(signal=["a", "b"]), "array of numbers"),
    (dict(delay=2999), "delay 2999"),
    (dict(engine="fast"), "unknown engine"),
    (dict(svd_rank="sometimes"), "invalid SVD rank"),
    (dict(dt=-1.0), "dt must be a positive number"),
    (dict(max_cycles=0), "max_cycles must be a positive number"),
    (dict(samples_per_rev=1.0), "samples_per_rev must be a number above 1"),
    (dict(angle_deg=np.zeros(5)), "angle_deg has 5 samples"),
    (dict(calibration="/nonexistent/calibration.json"), "cannot read the calibration file"),
    (dict(calibration={"threshold": 1}), "is not a calibration file"),
    (dict(calibration=3), "calibration must be a path"),
])
def test_bad_inputs_raise_one_value_error(kwargs, words):
    y = np.sin(np.arange(3000) * 0.3)
    args = dict(signal=y, delay=2000, max_level=3)
    args.update(kwargs)
    with pytest.raises(ValueError) as e:
        gearscope.detect(args.pop("signal"), **args)
    assert words in str(e.value), str(e.value)
    assert "--" not in str(e.value), "a command-line flag in a Python message"


# ------------------------------------------------------------ TimeDelayMrDMD

def test_time_delay_mrdmd_wraps_the_core_and_reconstructs_the_snapshot():
    y = gearscope.gearsim.simulate("steady-cracked", samples=3000)["acc"]
    model = gearscope.TimeDelayMrDMD(delay=2000, max_level=5)
    fit = model.fit(y, snapshots=[0, 7])
    ref = _core.time_delay_mrdmd(y, 2000, max_level=5, snapshots=[0, 7], components=True,
                                 engine="hankel")
    for i in (0, 7):
        np.testing.assert_array_equal(fit.residual(i), ref["residuals"][i])
        np.testing.assert_array_equal(fit.component(i), ref["components"][i])
        p = fit.component(i)
        assert p.shape == (fit.max_level + 1, 2001)
        # ỹ_i = Σ_l p_i^l + r_i (the mrDMD identity)
        np.testing.assert_allclose(p.sum(axis=0) + fit.residual(i), y[i:i + 2001],
                                   rtol=0, atol=1e-9 * np.abs(y).max())
    assert fit.engine == "hankel" and fit.delay == 2000 and fit.n_snapshots == 1000
    assert all(isinstance(b, gearscope.Bin) for bins in fit.levels for b in bins)
    dense = dataclasses.replace(model, engine="dense").fit(y)
    rel = np.linalg.norm(dense.residual(0) - fit.residual(0)) / np.linalg.norm(dense.residual(0))
    assert rel < 1e-6


def test_time_delay_mrdmd_reports_a_clamped_level_and_refuses_bad_input():
    y = np.sin(np.arange(600) * 0.21) + 0.01 * np.cos(np.arange(600) * 1.7)
    fit = gearscope.TimeDelayMrDMD(delay=400, max_level=20).fit(y)
    assert fit.clamped_from == 20 and fit.max_level == int(np.log2(200 / 4)) + 1
    with pytest.raises(ValueError, match="was not requested"):
        fit.residual(3)
    with pytest.raises(ValueError, match="delay must be a positive integer"):
        gearscope.TimeDelayMrDMD(delay=0)
    with pytest.raises(ValueError, match="max_cycles must be a positive number"):
        gearscope.TimeDelayMrDMD(delay=10, max_cycles=0)
    with pytest.raises(ValueError, match="delay 700"):
        gearscope.TimeDelayMrDMD(delay=700).fit(y)
    with pytest.raises(ValueError, match="unknown engine"):
        gearscope.TimeDelayMrDMD(delay=100, engine="nope").fit(y)
