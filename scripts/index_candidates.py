#!/usr/bin/env python3
"""Candidate readings of the mrDMD residual's envelope, compared by ROC AUC
on development recordings (docs/detection.md, "What limits it", (4)).

    .venv/bin/python scripts/index_candidates.py [--winds 5,13] [--seeds 5001:5041]
        [--excitation 1] [--severity 0.13] [--step 4] [--cache target/index-candidates]

For every seed and wind: the healthy and the cracked simulator recording
(`gearscope.gearsim.simulate`, the same seed, so the same turbulence), taken
every `step`-th sample, the `hankel` engine's `detect` at the evaluation
grid's configuration (delay round(0.796 n), max_level 10 at every 4th
sample, 11 at full rate), its envelope `e = |H(r_0)|` and the gear angle of
each envelope sample cached as .npz; then each candidate statistic on each
envelope, and the AUC healthy-vs-cracked per condition (Mann-Whitney, ties
counted half). The seeds default to 5001-5040: development seeds, disjoint
from every test, calibration and evaluation seed. It also reports how often
the crack changes nothing: the largest |cracked - healthy| acceleration over
each passage of the crack window (62-77 degrees), relative to the
recording's standard deviation (the two recordings share their turbulence,
so the difference is the crack's effect). About 1.2 s per recording at
every 4th sample.
"""
import argparse
import os
from pathlib import Path

import numpy as np
from scipy.signal import find_peaks

import gearscope
from gearscope import _core


def recording(cache, wind, crack, seed, exc, sev, step):
    tag = f"c{round(sev * 100):02d}" if crack else "h"
    path = Path(cache) / f"e{exc}-w{wind:g}-{tag}-{seed}-d{step}.npz"
    if path.exists():
        return np.load(path)
    sim = gearscope.gearsim.simulate(
        wind=wind, crack=crack, severity=sev if crack else None, excitation=exc, seed=seed
    )
    acc = sim["acc"][::step]
    angle = sim["angle_deg"][::step]
    n = len(acc)
    delay = int(round(0.796 * n)) if step != 1 else 32000
    res = _core.detect(acc, delay=delay, max_level=10 if step == 4 else 11, engine="hankel")
    amp = res["amplitude"]
    np.savez(path, amp=amp, angle=angle[: len(amp)], acc=acc, angle_full=angle)
    return np.load(path)


def auc(healthy, cracked):
    h = np.asarray(healthy)[None, :]
    c = np.asarray(cracked)[:, None]
    return float((c > h).mean() + 0.5 * (c == h).mean())


def kurtosis(x):
    x = x - x.mean()
    return (x**4).mean() / (x**2).mean() ** 2


def per_degree_max(e, angle):
    """Per revolution and degree, the largest envelope sample (NaN where uncovered)."""
    rev = np.floor(angle / 360).astype(int)
    deg = np.floor(angle % 360).astype(int)
    p = np.full((rev.max() + 1, 360), -np.inf)
    np.maximum.at(p, (rev, deg), e)
    p[np.isinf(p)] = np.nan
    return p


def synchronous_minimum(e, angle, half=2):
    """max over degrees of the smallest (over the revolutions covering the
    degree, at least 2) of each revolution's maximum within ±half degrees,
    over the median of e: a response that recurs in every revolution."""
    p = per_degree_max(e, angle)
    padded = np.concatenate([p[:, -half:], p, p[:, :half]], axis=1)
    w = np.stack([padded[:, j : j + 360] for j in range(2 * half + 1)]).max(axis=0)
    best = 0.0
    for k in range(360):
        v = w[~np.isnan(w[:, k]), k]
        if len(v) >= 2:
            best = max(best, v.min())
    return best / np.median(e)


def second_revolution_maximum(e, angle):
    """The second largest of the revolutions' maxima, over the RMS of e."""
    rev = np.floor(angle / 360).astype(int)
    m = sorted((e[rev == r].max() for r in range(rev.max() + 1)), reverse=True)
    return m[1] / np.sqrt((e**2).mean())


def pair_one_revolution_apart(e, angle, tol=3):
    """The strongest pair of degrees one revolution apart (± tol degrees):
    max over degrees of min(P(k), max P(k+360±tol)), over the RMS of e."""
    deg = np.floor(angle).astype(int)
    p = np.zeros(deg.max() + 1)
    np.maximum.at(p, deg, e)
    best = 0.0
    for k in range(len(p) - 360 - tol):
        best = max(best, min(p[k], p[k + 360 - tol : k + 361 + tol].max()))
    return best / np.sqrt((e**2).mean())


def top_peaks(e, count=10, distance=50):
    p, _ = find_peaks(e, distance=distance)
    return np.sort(e[p])[::-1][:count]


CANDIDATES = {
    "kurtosis of e² (the damage index)": lambda e, a: kurtosis(e**2),
    "kurtosis of e": lambda e, a: kurtosis(e),
    "sixth moment of e, mean(e⁶)/mean(e²)³": lambda e, a: (e**6).mean() / (e**2).mean() ** 3,
    "crest factor max e / RMS": lambda e, a: e.max() / np.sqrt((e**2).mean()),
    "largest peak / median of the next 9": lambda e, a: (lambda v: v[0] / np.median(v[1:]))(
        top_peaks(e)
    ),
    "second largest revolution maximum / RMS": second_revolution_maximum,
    "strongest pair one revolution apart / RMS": pair_one_revolution_apart,
    "synchronous minimum over revolutions / median": synchronous_minimum,
}


def crack_effect(c, h):
    """Per passage of the crack window, max |acc_c − acc_h| / std(acc_c)."""
    angle = c["angle_full"]
    diff = np.abs(c["acc"] - h["acc"])
    sd = c["acc"].std()
    out = []
    for r in range(int(angle.max() // 360) + 1):
        m = (angle >= r * 360 + 62) & (angle < r * 360 + 77)
        if m.any():
            out.append(diff[m].max() / sd)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--winds", default="5,13")
    ap.add_argument("--seeds", default="5001:5041")
    ap.add_argument("--excitation", type=int, default=1)
    ap.add_argument("--severity", type=float, default=0.13)
    ap.add_argument("--step", type=int, default=4)
    ap.add_argument("--cache", default="target/index-candidates")
    args = ap.parse_args()
    os.makedirs(args.cache, exist_ok=True)
    lo, hi = (int(v) for v in args.seeds.split(":"))
    winds = [float(w) for w in args.winds.split(",")]
    header = "| statistic of e = abs(H(r_0)) | " + " | ".join(f"{w:g} m/s" for w in winds) + " |"
    results = {name: [] for name in CANDIDATES}
    effects = []
    for w in winds:
        vals = {name: ([], []) for name in CANDIDATES}
        eff = []
        for seed in range(lo, hi):
            h = recording(args.cache, w, False, seed, args.excitation, args.severity, args.step)
            c = recording(args.cache, w, True, seed, args.excitation, args.severity, args.step)
            for name, f in CANDIDATES.items():
                vals[name][0].append(f(h["amp"], h["angle"]))
                vals[name][1].append(f(c["amp"], c["angle"]))
            eff += crack_effect(c, h)
        for name in CANDIDATES:
            results[name].append(auc(*vals[name]))
        eff = np.array(eff)
        effects.append(
            f"{w:g} m/s: {len(eff)} passages, {int((eff < 0.01).sum())} with an effect below "
            f"1 % of the acceleration's std, median {np.median(eff):.2f}, quartiles "
            f"{np.percentile(eff, 25):.2f}-{np.percentile(eff, 75):.2f}"
        )
    print(
        f"excitation {args.excitation}, severity {args.severity}, every {args.step}th sample, "
        f"seeds {lo}-{hi - 1} (healthy and cracked per seed)"
    )
    print(header)
    print("|---|" + "---|" * len(winds))
    for name, aucs in results.items():
        print(f"| {name} | " + " | ".join(f"{a:.3f}" for a in aucs) + " |")
    print("crack effect per passage of the crack window:")
    for line in effects:
        print("  " + line)


if __name__ == "__main__":
    main()
