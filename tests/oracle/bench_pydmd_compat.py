"""Speed of gearscope's PyDMD-compatible classes against PyDMD itself.

Times ``MrDMD(DMD(svd_rank=0), max_level=L).fit(X)`` followed by
``reconstructed_data`` for ``pydmd`` and ``gearscope`` on the same data, in the
same process, alternating, and prints the median of ``--runs`` (default 5)
wall-clock times and the ratio. Cases:

* small: PyDMD's own mrDMD test field (tests/test_mrdmd.py::create_data,
  seeded), 80 x 1600 complex, max_level 4;
* medium: the Hankel matrix of test_mrdmd.py's gear-like signal
  (3000 samples, delay 1000), 1001 x 2000 real, max_level 6.

Usage: .venv/bin/python tests/oracle/bench_pydmd_compat.py [--runs 5]   (gearscope installed in .venv, as scripts/test.sh does)
Tested with numpy 2.3.5, pydmd 2025.8.1.
"""
import argparse
import os
import statistics
import sys
import time
import warnings

import numpy as np
import pydmd

import gearscope

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "python"))
sys.path.insert(0, os.path.dirname(__file__))
from test_mrdmd import gear_like, hankel  # noqa: E402
from test_pydmd_contract import create_data  # noqa: E402

warnings.filterwarnings("ignore")


def cases():
    yield "small: 80 x 1600 complex, max_level 4", create_data(), 4
    yield "medium: 1001 x 2000 real (Hankel), max_level 6", hankel(gear_like(3000), 1000), 6


def once(lib, X, max_level):
    t0 = time.perf_counter()
    m = lib.MrDMD(lib.DMD(svd_rank=0), max_level=max_level, max_cycles=1).fit(X)
    rec = m.reconstructed_data
    return time.perf_counter() - t0, rec


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, default=5)
    a = p.parse_args()
    for name, X, level in cases():
        times = {"pydmd": [], "gearscope": []}
        recs = {}
        for _ in range(a.runs):
            for label, lib in (("pydmd", pydmd), ("gearscope", gearscope)):
                t, recs[label] = once(lib, X, level)
                times[label].append(t)
        med = {k: statistics.median(v) for k, v in times.items()}
        diff = np.linalg.norm(recs["gearscope"] - recs["pydmd"]) / np.linalg.norm(recs["pydmd"])
        print(
            f"{name}: pydmd {med['pydmd']:.3f} s, gearscope {med['gearscope']:.3f} s, "
            f"speed-up {med['pydmd'] / med['gearscope']:.1f}x (median of {a.runs}; "
            f"reconstructions differ by {diff:.1e} relative)"
        )


if __name__ == "__main__":
    main()
