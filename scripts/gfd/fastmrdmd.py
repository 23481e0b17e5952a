"""First-bin mrDMD of a time-delay (Hankel) embedding, PyDMD semantics.

Reproduces what `pydmd.MrDMD(pydmd.DMD(svd_rank=0), max_level, max_cycles=1)`
gives for the first snapshot column (r_0 = x_0 - sum_levels Re(slow recon)),
but only fits the first bin of each level (the only bins that touch column 0)
and computes the SVD of each bin through its Gram matrix (the smaller side),
so a 2152 x 15058 Hankel costs seconds instead of minutes.

PyDMD semantics kept: levels 0..max_level, bins by numpy.array_split, DMD on
X[:, :-1] -> X[:, 1:], optimal hard threshold rank on the singular values of
X[:, :-1] (beta = min/max of its shape), projected modes Phi = U W, amplitudes
= lstsq(Phi, first column), slow modes |ln lambda| < 2 pi max_cycles / n_bin
(amplitudes not refitted), reconstruction Phi_s diag(b_s) lambda_s^t cast to
real, subtracted before the next level; max_level capped at
int(log2(n/4)) + 1.
"""
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


def svht_rank(s, rows, cols):
    beta = min(rows, cols) / max(rows, cols)
    omega = 0.56 * beta**3 - 0.95 * beta**2 + 1.82 * beta + 1.43
    tau = np.median(s) * omega
    r = int(np.sum(s > tau))
    return max(r, 1)


def _svd_gram(X, G=None):
    """Economy SVD via the Gram matrix of the smaller side; returns U, s, V (cols = right sing. vectors)."""
    p, c = X.shape
    if c >= p:
        if G is None:
            G = X @ X.T
        w, U = np.linalg.eigh(G)
        idx = np.argsort(w)[::-1]
        w = np.clip(w[idx], 0.0, None)
        U = U[:, idx]
        s = np.sqrt(w)
        return U, s, None  # V computed lazily for the kept rank
    G = X.T @ X
    w, V = np.linalg.eigh(G)
    idx = np.argsort(w)[::-1]
    w = np.clip(w[idx], 0.0, None)
    V = V[:, idx]
    s = np.sqrt(w)
    return None, s, V


def hankel_gram(y, p, c):
    """G = X X^T for the p x c Hankel X[i, t] = y[i + t], by the lagged-product recurrence
    G[i+1, j+1] = G[i, j] + y[c+i] y[c+j] - y[i] y[j] (O(p^2) instead of O(p^2 c))."""
    y = np.asarray(y, float)
    G = np.empty((p, p))
    for k in range(p):
        g0 = float(np.dot(y[:c], y[k:k + c]))
        m = p - k
        inc = y[c:c + m - 1] * y[c + k:c + k + m - 1] - y[:m - 1] * y[k:k + m - 1]
        diag = np.empty(m)
        diag[0] = g0
        np.cumsum(inc, out=diag[1:])
        diag[1:] += g0
        idx = np.arange(m)
        G[idx, idx + k] = diag
        G[idx + k, idx] = diag
    return G


def hankel(y, d):
    """(d+1) x (n-d) Hankel matrix of snapshots [y_i .. y_{i+d}] (a strided view)."""
    return sliding_window_view(np.asarray(y, float), d + 1).T


def first_bin_mrdmd(y, d, max_level=8, max_cycles=1, keep_levels=False):
    H = hankel(y, d)
    p, n = H.shape
    cap = int(np.log(n / 4.0) / np.log(2.0)) + 1
    L = min(max_level, cap)
    # first-bin sizes by numpy.array_split
    sizes = [len(np.array_split(np.arange(n), 2**l)[0]) for l in range(L + 1)]
    Xcur = np.array(H[:, : sizes[0]], dtype=float, copy=True)  # current data on the first bin of level 0
    x0 = Xcur[:, 0].copy()
    info = []
    parts = []
    pristine = True  # Xcur is still the exact Hankel matrix of y (no slow modes subtracted yet)
    y = np.asarray(y, float)
    for l in range(L + 1):
        nb = sizes[l]
        B = Xcur[:, :nb]
        X = B[:, :-1]
        Y = B[:, 1:]
        G = hankel_gram(y, p, nb - 1) if (pristine and nb - 1 >= p) else None
        U, s, V = _svd_gram(X, G)
        r = svht_rank(s, X.shape[0], X.shape[1])
        sr = s[:r]
        if U is None:
            V = V[:, :r]
            U = (X @ V) / sr
        else:
            U = U[:, :r]
            V = (X.T @ U) / sr
        atilde = (U.T @ Y) @ V / sr
        lam, W = np.linalg.eig(atilde)
        Phi = U @ W
        b = np.linalg.lstsq(Phi, B[:, 0].astype(complex), rcond=None)[0]
        with np.errstate(divide="ignore"):
            slow = np.abs(np.log(lam.astype(complex))) < 2 * np.pi * max_cycles / nb
        ns = int(slow.sum())
        # reconstruction over the columns the next level needs (its first bin), or column 0 only
        ncols = sizes[l + 1] if l < L else 1
        if ns:
            t = np.arange(ncols)
            dyn = (lam[slow][:, None] ** t[None, :]) * b[slow][:, None]
            R = np.real(Phi[:, slow] @ dyn)
        else:
            R = np.zeros((p, ncols))
        if ns:
            pristine = False
        parts.append(R[:, 0].copy())
        info.append(dict(level=l, bin_snapshots=nb, rank=r, slow=ns,
                         sigma_median=float(np.median(s)), sigma_max=float(s[0])))
        Xcur = Xcur[:, :ncols] - R
    r0 = Xcur[:, 0].copy()
    out = dict(r0=r0, x0=x0, levels=info, max_level=L)
    if keep_levels:
        out["p0"] = np.array(parts)
    return out
