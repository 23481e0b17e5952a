#!/usr/bin/env python3
"""How much of the crack is in each cracked test recording of the full-rate
evaluation, and what that allows any damage index (docs/detection.md,
"What limits it", (5)).

    .venv/bin/python scripts/crack_visibility.py [--winds 5,13] [--seeds 0:20]
        [--excitation 1] [--severity 0.13]
        [--indices docs/evaluation/paper-scale/indices.csv]

The evaluation's healthy and cracked test recordings of one seed share their
turbulence (`gearscope.gearsim.simulate` with the same seed), so their
difference is the crack's effect. For every seed and wind this prints, over
the samples the damage index reads (`r_0`, the first `d + 1 = 32001` of the
40201 samples at the paper's configuration):

- the relative difference `‖a_c − a_h‖ / ‖a_h‖` of the two accelerations;
- per passage of the crack window (62–77°, the window [67°, 72°) and the
  ringing after it), the largest `|a_c − a_h|` relative to `std(a_h)`;
- the two recordings' damage indices from the evaluation's `indices.csv`.

A cracked recording whose difference is below `--twin` (default 1 %) is its
healthy twin as far as any index can tell. Such a recording is ordered
against the healthy ones as its twin is, whatever the index; the script
prints, for each wind, the largest AUC an index can then reach: the twin
counts as below every healthy recording the index ranks above the twin and
the rest is taken as perfectly separated. With the evaluation's own index
the twin's rank is read from `indices.csv`; "for any index" means the twin
ranked above every other healthy recording. About a second per seed.
"""
import argparse
import csv

import numpy as np

import gearscope

ANALYSED = 32001  # d + 1 at the paper's configuration: the samples of r_0


def crack_effect(wind, seed, exc, sev):
    h = gearscope.gearsim.simulate(wind=wind, crack=False, excitation=exc, seed=seed)
    c = gearscope.gearsim.simulate(wind=wind, crack=True, severity=sev, excitation=exc, seed=seed)
    ah, ac = h["acc"][:ANALYSED], c["acc"][:ANALYSED]
    angle = c["angle_deg"][:ANALYSED]
    diff = ac - ah
    rel = float(np.linalg.norm(diff) / np.linalg.norm(ah))
    passages = []
    for r in range(int(angle.max() // 360) + 1):
        m = (angle >= r * 360 + 62) & (angle < r * 360 + 77)
        if m.any():
            passages.append(float(np.abs(diff[m]).max() / ah.std()))
    return rel, passages


def read_indices(path, exc, sev):
    out = {}
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                if row["method"] != "mrdmd" or int(row["excitation"]) != exc:
                    continue
                if row["role"] == "cracked" and abs(float(row["severity"]) - sev) > 1e-9:
                    continue
                out[(float(row["wind"]), row["role"], int(row["seed"]))] = float(
                    row["damage_index"]
                )
    except FileNotFoundError:
        pass
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--winds", default="5,13")
    p.add_argument("--seeds", default="0:20", help="FIRST:END (end exclusive)")
    p.add_argument("--excitation", type=int, default=1)
    p.add_argument("--severity", type=float, default=0.13)
    p.add_argument("--twin", type=float, default=0.01)
    p.add_argument("--indices", default="docs/evaluation/paper-scale/indices.csv")
    a = p.parse_args()
    try:
        first, end = (int(x) for x in a.seeds.split(":"))
    except ValueError:
        p.error(f"--seeds {a.seeds!r}: give FIRST:END, e.g. 0:20")
    if end <= first:
        p.error(f"--seeds {a.seeds!r}: END must be above FIRST")
    seeds = range(first, end)
    idx = read_indices(a.indices, a.excitation, a.severity)
    for w in (float(x) for x in a.winds.split(",")):
        print(f"## {w:g} m/s, excitation {a.excitation}, severity {a.severity}")
        print("| seed | ‖a_c − a_h‖/‖a_h‖ | max |a_c − a_h|/std per passage | index healthy | index cracked |")
        print("|---|---|---|---|---|")
        twins = []
        for s in seeds:
            rel, passages = crack_effect(w, s, a.excitation, a.severity)
            ih, ic = idx.get((w, "healthy", s)), idx.get((w, "cracked", s))
            fmt = lambda v: "–" if v is None else f"{v:.1f}"
            print(
                f"| {s} | {rel:.2e} | {' '.join(f'{q:.3f}' for q in passages)} | {fmt(ih)} | {fmt(ic)} |"
            )
            if rel < a.twin:
                twins.append(s)
        n = len(seeds)
        healthy = [idx[(w, "healthy", s)] for s in seeds if (w, "healthy", s) in idx]
        print(f"\ncracked recordings within {a.twin:.0%} of their healthy twin: {twins or 'none'}")
        if twins and len(healthy) == n:
            # the evaluation's index: each twin below every healthy index above
            # its twin's, and tied with its twin
            lost = sum(sum(h > idx[(w, "healthy", s)] for h in healthy) + 0.5 for s in twins)
            # any index: at best each twin ties with its own twin (half a pair)
            best = 1 - 0.5 * len(twins) / (n * n)
            print(
                f"AUC ceiling with the evaluation's index (twins ordered as their healthy "
                f"twins, everything else separated): {1 - lost / (n * n):.3f}; "
                f"for an index that ranked every twin's healthy twin above all other "
                f"healthy recordings: {best:.4f}"
            )
        print()


if __name__ == "__main__":
    main()
