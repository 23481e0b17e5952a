"""Times PyEMD 1.10.0 on the signal of benches/emd.rs (bit-identical) and
checks gearscope's EMD against it when gearscope is importable.

Run: .venv/bin/python crates/sigproc/benches/pyemd_time.py
"""
import time

import numpy as np
from PyEMD import EMD

MASK = (1 << 64) - 1


def noise(n, seed):
    state = seed
    out = np.empty(n)
    for i in range(n):
        state = (state + 0x9E3779B97F4A7C15) & MASK
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        out[i] = (z >> 11) / float(1 << 53) - 0.5
    return out


def gear_like(n):
    fm = 0.015 / (4.0 * np.pi)
    rev = 13404.0
    w = noise(n, 42)
    s = np.empty(n)
    for i in range(n):
        t = float(i)
        mesh = 0.0
        for h in (1, 2, 3):
            mesh += np.sin(2.0 * np.pi * h * fm * t + h) / h
        am = 1.0 + 0.3 * np.sin(2.0 * np.pi * t / rev)
        k = (t % rev) - 4000.0
        imp = 2.0 * np.exp(-k / 30.0) * np.sin(0.8 * k) if k >= 0 else 0.0
        s[i] = mesh * am + imp + 0.1 * w[i]
    return s


if __name__ == "__main__":
    s = gear_like(40201)
    times, cpu = [], []
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        ref = EMD().emd(s)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    print(f"PyEMD 1.10.0 EMD of gear_like(40201): {ref.shape[0]} rows, "
          f"wall best {min(times):.3f} s, CPU best {min(cpu):.3f} s")
    try:
        import gearscope.sigproc as sp
    except ImportError:
        raise SystemExit(0)
    times, cpu = [], []
    for _ in range(5):
        t0, c0 = time.perf_counter(), time.process_time()
        got = sp.emd(s)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    same = got.shape == ref.shape and np.array_equal(got, ref)
    print(f"gearscope EMD (release, via Python): wall best {min(times):.3f} s, "
          f"CPU best {min(cpu):.3f} s; bit-identical to PyEMD: {same}")
