"""Randomised check of the hankel engine against the dense engine on
signals with a sensor offset and drift (README, Accuracy).

Two tones on an offset of 0 to ±200 and a trend of 0 to ±20, noise
1e-6 .. 1e-2, n 900 .. 2200, delay n/3 .. 3n/4; rank rules: optimal hard
threshold, energy 0.9999, fixed 20; max_level 4. A case counts where a
1e-15 relative perturbation of the input moves the dense engine's r_0 by
less than 1e-8 (two engines cannot agree better than that); there the
hankel engine must give r_0 < 1e-6 and the same slow-mode counts. Prints
each case's fits per level (g gram, r refined, e explicit) where r_0 is
above 1e-7, then the totals. Not collected by pytest; run with gearscope
importable:

    .venv/bin/python tests/oracle/checks/offsets_and_trends.py [seed] [signals]
"""
import sys
import warnings

import numpy as np

import gearscope as gs

warnings.filterwarnings("ignore")


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b)


def signals(seed, count):
    """The check's signals: (n, d, offset, trend, noise, y) for each of
    `count` draws of seed `seed` (also used by the oracle tests to
    regenerate a case)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n = int(rng.integers(900, 2200))
        d = int(rng.integers(n // 3, 3 * n // 4))
        t = np.arange(n)
        f1, f2 = rng.uniform(0.01, 0.2, 2)
        off = rng.choice([0.0, 1.0, 5.0, 30.0, 50.0, 200.0]) * rng.choice([-1, 1])
        tr = rng.choice([0.0, 0.0, 3.0, 20.0]) * rng.choice([-1, 1])
        noise = 10.0 ** rng.uniform(-6, -2)
        y = off + tr * t / n + np.cos(f1 * t) + 0.4 * np.sin(f2 * t + 1.0) + noise * rng.standard_normal(n)
        yield n, d, off, tr, noise, y


def main(seed, count):
    stable, worst, misses = 0, 0.0, 0
    for n, d, off, tr, noise, y in signals(seed, count):
        for rank in [0, 0.9999, 20]:
            kw = dict(svd_rank=float(rank), max_level=4)
            de = gs._core.time_delay_mrdmd(y, d, engine="dense", **kw)
            de2 = gs._core.time_delay_mrdmd(y * (1 + 1e-15), d, engine="dense", **kw)
            if rel(de2["residuals"][0], de["residuals"][0]) >= 1e-8:
                continue
            ha = gs._core.time_delay_mrdmd(y, d, engine="hankel", **kw)
            e = rel(ha["residuals"][0], de["residuals"][0])
            same = [len(b[0]["slow_eigs"]) for b in ha["levels"]] == [len(b[0]["slow_eigs"]) for b in de["levels"]]
            stable += 1
            worst = max(worst, e)
            if e > 1e-6 or not same:
                misses += 1
            if e > 1e-7 or not same:
                fits = "".join(b[0]["fit"][0] for b in ha["levels"])
                print(f"n {n} d {d} offset {off} trend {tr} noise {noise:.0e} rank {rank}: r_0 {e:.1e} fits {fits} counts equal {same}")
    print(f"stable cases {stable}, worst r_0 {worst:.2e}, misses {misses}")
    return 1 if misses else 0


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(int(args[0]) if args else 0, int(args[1]) if len(args) > 1 else 60))
