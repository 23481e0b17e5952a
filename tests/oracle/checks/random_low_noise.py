"""Randomised check of the hankel engine against PyDMD (README, Accuracy).

Six seeds of `test_mrdmd._random_low_noise` with noise 1e-3 .. 1e-6, six
rank rules, max_level 4. A case counts where the dense engine agrees with
PyDMD (r_0 < 1e-7, same slow-mode counts); there the hankel engine must
give r_0 < 1e-6 and the same counts. Prints the number of cases, the worst
r_0 difference and every miss. Not collected by pytest (slow); run from
tests/oracle with gearscope importable:

    ../../.venv/bin/python checks/random_low_noise.py [seeds]
"""
import os
import sys
import warnings

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
warnings.filterwarnings("ignore")

import gearscope as gs  # noqa: E402
from test_mrdmd import _random_low_noise, hankel_against_pydmd  # noqa: E402


def main(seeds):
    worst, compared, misses = 0.0, 0, []
    for seed in seeds:
        cases = _random_low_noise(seed, lowest=True)
        for what, err, got, want in hankel_against_pydmd(gs, seed, cases):
            compared += 1
            worst = max(worst, err)
            if err > 1e-6 or got != want:
                misses.append((*what, f"{err:.2e}", got, want))
    print(f"compared {compared}, worst r_0 {worst:.2e}, misses {len(misses)}")
    for m in misses:
        print("miss", m)
    return 1 if misses else 0


if __name__ == "__main__":
    seeds = [int(s) for s in sys.argv[1].split(",")] if len(sys.argv) > 1 else list(range(6))
    sys.exit(main(seeds))
