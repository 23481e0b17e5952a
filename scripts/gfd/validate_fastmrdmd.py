"""Check fastmrdmd.first_bin_mrdmd against PyDMD MrDMD(DMD(svd_rank=0)) on small real windows."""
import numpy as np, warnings, sys, time
from pydmd import MrDMD, DMD
from fastmrdmd import first_bin_mrdmd, hankel
warnings.filterwarnings('ignore')
a = np.load('cache/b30hz40.npy')
for (c, start, d, n, L) in [(0, 0, 200, 3000, 5), (3, 5000, 430, 4000, 6), (1, 20000, 860, 5000, 8)]:
    y = a[start:start + n, c]
    t = time.time()
    fast = first_bin_mrdmd(y, d, L)
    t1 = time.time() - t
    H = np.array(hankel(y, d))
    t = time.time()
    m = MrDMD(DMD(svd_rank=0), max_level=L, max_cycles=1)
    import contextlib, io
    with contextlib.redirect_stdout(io.StringIO()):
        m.fit(H)
    t2 = time.time() - t
    r0 = H[:, 0] - np.real(m.reconstructed_data[:, 0])
    ranks = [m.dmd_tree[l, 0].operator.as_numpy_array.shape[0] if False else None for l in range(m.max_level + 1)]
    slow = [len(m.dmd_tree[l, 0].eigs) for l in range(m.max_level + 1)]
    err = np.max(np.abs(r0 - fast['r0'])) / np.max(np.abs(r0))
    print(f'ch a{c+1} d={d} n={n} L={L}: rel max err r0 {err:.2e}; slow pydmd {slow} fast {[i["slow"] for i in fast["levels"]]}; ranks {[i["rank"] for i in fast["levels"]]}; t fast {t1:.1f}s pydmd {t2:.1f}s')
