"""Randomised check of the hankel engine against PyDMD (README, Accuracy).

Six seeds of `test_mrdmd._random_low_noise` with noise 1e-3 .. 1e-6, six
rank rules, max_level 4. A case counts where the dense engine agrees with
PyDMD (r_0 < 1e-7, same slow-mode counts); there the hankel engine must
give r_0 < 1e-6 and the same counts. Prints the number of cases, the worst
r_0 difference and every miss. Not collected by pytest (slow); run from
tests/oracle with gearscope importable:

    PYTHONPATH=<stage> ../../.venv/bin/python checks/random_low_noise.py [seeds]
"""
import os
import sys
import warnings

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
warnings.filterwarnings("ignore")

import gearscope as gs  # noqa: E402
from conftest import rel_l2  # noqa: E402
from test_mrdmd import _pydmd_r0_and_slow_counts, _random_low_noise, hankel  # noqa: E402


def main(seeds):
    worst, compared, misses = 0.0, 0, []
    for seed in seeds:
        for kind, noise, d, y in _random_low_noise(seed, lowest=True):
            X = hankel(y, d)
            for rank in [0, 0.99, 0.9999, 6, 20, -1]:
                r0, want = _pydmd_r0_and_slow_counts(X, rank)
                dense = gs._core.time_delay_mrdmd(y, d, svd_rank=float(rank), max_level=4, engine="dense")
                slow = [len(b[0]["slow_eigs"]) for b in dense["levels"]]
                if rel_l2(dense["residuals"][0], r0) > 1e-7 or slow != want:
                    continue
                out = gs._core.time_delay_mrdmd(y, d, svd_rank=float(rank), max_level=4, engine="hankel")
                e = rel_l2(out["residuals"][0], r0)
                got = [len(b[0]["slow_eigs"]) for b in out["levels"]]
                compared += 1
                worst = max(worst, e)
                if e > 1e-6 or got != want:
                    misses.append((seed, kind, noise, d, rank, f"{e:.2e}", got, want))
    print(f"compared {compared}, worst r_0 {worst:.2e}, misses {len(misses)}")
    for m in misses:
        print("miss", m)
    return 1 if misses else 0


if __name__ == "__main__":
    seeds = [int(s) for s in sys.argv[1].split(",")] if len(sys.argv) > 1 else list(range(6))
    sys.exit(main(seeds))
