"""The paper's headline figure from Python: the instantaneous amplitude
|H(r_0)| of the mrDMD residual against the damaged gear's angle, healthy and
cracked, under 13 m/s turbulent wind (paper section 4.1, Algorithm 2).

Simulates the paper's 13 m/s scenarios (40201 samples, 3 revolutions of the
16-tooth gear; the crack is hit at 67°, 427° and 787°) with gearscope.gearsim
and takes every 4th sample (10051 samples at dt = 0.06), the scale of the
evaluation grid: gearscope.detect then runs with the command line's defaults
(delay round(0.796 n) = 8001, max_level 11 capped to 10, optimal hard
threshold, the hankel engine) and the built-in calibration of that
configuration gives a verdict. Plots both envelopes with the crack passages
marked and saves a PNG to $GEARSCOPE_FIGURES (default: a temporary
directory). Fails unless both runs are calibrated, the cracked one is
"damaged" and the healthy one "healthy", the cracked index is the larger,
and the crack is located within 10 degrees of its passages.

    python examples/python/paper_figure.py        # about 20 s on 2 cores
"""
import os
import pathlib
import tempfile
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gearscope  # noqa: E402

STEP = 4
CRACK_START = 67.0  # degrees of the damaged gear where the cracked tooth meshes


def run(preset):
    sim = gearscope.gearsim.simulate(preset)
    y, angle = sim["acc"][::STEP], sim["angle_deg"][::STEP]
    t0 = time.monotonic()
    res = gearscope.detect(y, dt=0.015 * STEP, angle_deg=angle)
    print(f"{preset}: {len(y)} samples, d = {res.delay}, max_level {res.parameters.max_level}; "
          f"damage index {res.damage_index:.1f} (threshold {res.threshold}), "
          f"verdict {res.verdict}, located at {res.location_deg}, "
          f"{len(res.events)} events, {time.monotonic() - t0:.1f} s")
    return res, angle[:res.delay + 1]


healthy, angle_h = run("wind13-healthy")
cracked, angle_c = run("wind13-cracked")

out = pathlib.Path(os.environ.get("GEARSCOPE_FIGURES") or tempfile.mkdtemp(prefix="gearscope-"))
out.mkdir(parents=True, exist_ok=True)
fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
for ax, res, angle, name in ((axes[0], healthy, angle_h, "healthy"),
                             (axes[1], cracked, angle_c, "cracked")):
    ax.plot(angle, res.amplitude, lw=0.7, color="tab:blue", label="|H(r_0)|")
    for k, passage in enumerate(CRACK_START + 360.0 * np.arange(3)):
        if passage <= angle[-1]:
            ax.axvline(passage, color="tab:red", ls="--", lw=0.8,
                       label="crack passage" if k == 0 else None)
    ev = [e for e in res.events if e.angle_deg is not None]
    ax.plot([e.angle_deg for e in ev], [e.amplitude for e in ev], "o", ms=4,
            color="tab:orange", label=f"events ({len(ev)})")
    ax.set_title(f"{name}, 13 m/s wind: damage index {res.damage_index:.0f}, verdict {res.verdict}")
    ax.set_ylabel("instantaneous amplitude")
    ax.legend(loc="upper right", fontsize=8)
axes[1].set_xlabel("angle of the damaged gear (degrees)")
fig.tight_layout()
png = out / "paper_figure_wind13.png"
fig.savefig(png, dpi=110)
print(f"wrote {png}")

assert png.stat().st_size > 10_000
assert healthy.verdict in ("healthy", "damaged") and cracked.verdict in ("healthy", "damaged"), \
    (healthy.verdict_reason, cracked.verdict_reason)
assert cracked.verdict == "damaged", cracked.verdict_reason
assert healthy.verdict == "healthy", healthy.verdict_reason
assert cracked.damage_index > healthy.damage_index
# the envelope's maximum and the located angle sit at a crack passage
peak = angle_c[int(np.argmax(cracked.amplitude))]
assert np.min(np.abs(peak - (CRACK_START + 360.0 * np.arange(3)))) <= 10.0, peak
assert cracked.location_deg is not None and abs(cracked.location_deg - CRACK_START) <= 10.0
# the cracked envelope peaks about 2.4 times as high as the healthy one (0.059 against 0.024)
assert cracked.amplitude.max() > 2 * healthy.amplitude.max()
