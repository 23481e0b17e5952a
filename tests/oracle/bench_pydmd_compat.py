"""Speed of gearscope's PyDMD-compatible classes against PyDMD itself.

Times ``MrDMD(DMD(svd_rank=0), max_level=L, max_cycles=1).fit(X)`` followed
by ``reconstructed_data`` (or, for the HankelDMD case,
``HankelDMD(svd_rank=0, d=d).fit(y)`` followed by ``reconstructed_data``)
for ``pydmd`` and ``gearscope`` on the same data, in the same process,
alternating, and prints every run as it ends, then the medians of ``--runs``
(default 5) wall-clock and process CPU times (all threads; the CPU ratio is
the steadier one on a machine shared with other jobs) and their ratios. Cases (``--case``, repeatable;
default small and medium):

* small: PyDMD's own mrDMD test field (tests/test_mrdmd.py::create_data,
  seeded), 80 x 1600 complex, max_level 4;
* medium: the Hankel matrix of test_mrdmd.py's gear-like signal
  (3000 samples, delay 1000), 1001 x 2000 real, max_level 6;
* paper: the paper's scale (section 4: 10051 samples, delay 8000), the
  Hankel matrix of the gear-like signal, 8001 x 2051 real, max_level 9;
* hankeldmd: ``HankelDMD(d=8001)`` of the same 10051-sample signal (the
  same 8001 x 2051 matrix, one DMD, reconstruction averaged back to the
  signal).

``--level`` overrides the case's max_level (for a smaller mrDMD at the same
matrix size when PyDMD's run would take too long).

Usage: python tests/oracle/bench_pydmd_compat.py [--runs 5] [--case paper] [--level 9]
(gearscope installed in the interpreter's environment, as scripts/test.sh does)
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

CASES = {
    "small": ("80 x 1600 complex (PyDMD's mrDMD test field)", lambda: create_data(), 4, "mrdmd"),
    "medium": ("1001 x 2000 real (Hankel, 3000 samples, delay 1000)", lambda: hankel(gear_like(3000), 1000), 6, "mrdmd"),
    "paper": ("8001 x 2051 real (Hankel, 10051 samples, delay 8000)", lambda: hankel(gear_like(10051), 8000), 9, "mrdmd"),
    "hankeldmd": ("HankelDMD d=8001 of 10051 samples (8001 x 2051)", lambda: gear_like(10051)[None, :], 0, "hankeldmd"),
}


def once(lib, X, max_level, kind):
    c0 = time.process_time()
    t0 = time.perf_counter()
    if kind == "mrdmd":
        m = lib.MrDMD(lib.DMD(svd_rank=0), max_level=max_level, max_cycles=1).fit(X)
    else:
        m = lib.HankelDMD(svd_rank=0, d=8001).fit(X)
    rec = m.reconstructed_data
    return time.perf_counter() - t0, time.process_time() - c0, rec


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--case", action="append", choices=sorted(CASES))
    p.add_argument("--level", type=int, default=None)
    a = p.parse_args()
    for case in a.case or ["small", "medium"]:
        label, make, level, kind = CASES[case]
        if a.level is not None and kind == "mrdmd":
            level = a.level
        name = f"{case}: {label}" + (f", max_level {level}" if kind == "mrdmd" else "")
        X = make()
        times = {"pydmd": [], "gearscope": []}
        cpus = {"pydmd": [], "gearscope": []}
        recs = {}
        for run in range(a.runs):
            for lib_name, lib in (("pydmd", pydmd), ("gearscope", gearscope)):
                t, c, recs[lib_name] = once(lib, X, level, kind)
                times[lib_name].append(t)
                cpus[lib_name].append(c)
                print(f"  {case} run {run + 1} {lib_name}: wall {t:.3f} s, CPU {c:.3f} s", flush=True)
        med = {k: statistics.median(v) for k, v in times.items()}
        cmed = {k: statistics.median(v) for k, v in cpus.items()}
        diff = np.linalg.norm(recs["gearscope"] - recs["pydmd"]) / np.linalg.norm(recs["pydmd"])
        print(
            f"{name}: pydmd {med['pydmd']:.3f} s, gearscope {med['gearscope']:.3f} s, "
            f"speed-up {med['pydmd'] / med['gearscope']:.1f}x; CPU pydmd {cmed['pydmd']:.3f} s, "
            f"gearscope {cmed['gearscope']:.3f} s, {cmed['pydmd'] / cmed['gearscope']:.1f}x (median of {a.runs}; "
            f"reconstructions differ by {diff:.1e} relative)",
            flush=True,
        )


if __name__ == "__main__":
    main()
