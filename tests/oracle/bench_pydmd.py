"""Time PyDMD's MrDMD on a signal for `gearscope bench` (issue #5).

Builds the delay embedding the way the paper's code does (a materialised
Hankel matrix, snapshots as columns), fits
``MrDMD(DMD(svd_rank=R), max_level=L, max_cycles=1)`` and takes
``r_0 = X[:, 0] - reconstructed_data[:, 0]`` (PyDMD reconstructs every
snapshot). Prints ``<median wall s> <peak RSS bytes> <median CPU s>`` (CPU of
all threads) and writes ``r_0``
(float64, little endian) to ``--out``.

Usage: bench_pydmd.py --signal FILE.f64 --delay D --max-level L
       [--svd-rank R] [--runs K] --out FILE.f64
Tested with numpy 2.3.5, pydmd 2025.8.1.
"""

import argparse
import resource
import statistics
import time

import numpy as np
from pydmd import DMD, MrDMD


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--signal", required=True)
    p.add_argument("--delay", type=int, required=True)
    p.add_argument("--max-level", type=int, required=True)
    p.add_argument("--svd-rank", type=float, default=0)
    p.add_argument("--runs", type=int, default=1)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    y = np.fromfile(a.signal, dtype="<f8")
    d = a.delay
    rank = a.svd_rank
    if rank == int(rank) and rank >= 1 or rank in (0, -1):
        rank = int(rank)
    times = []
    cpus = []
    r0 = None
    for _ in range(a.runs):
        t0 = time.perf_counter()
        c0 = time.process_time()
        x = np.lib.stride_tricks.sliding_window_view(y, d + 1).T.copy()
        mr = MrDMD(DMD(svd_rank=rank), max_level=a.max_level, max_cycles=1)
        mr.fit(x)
        rec = mr.reconstructed_data
        r0 = np.real(x[:, 0] - rec[:, 0])
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        del mr, rec, x
    r0.astype("<f8").tofile(a.out)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(f"{statistics.median(times)} {peak} {statistics.median(cpus)}")


if __name__ == "__main__":
    main()
