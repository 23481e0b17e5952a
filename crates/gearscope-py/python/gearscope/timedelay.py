"""The multi-resolution DMD of a time-delay embedding (paper sections 3.2, 3.3).

A scalar signal ``y_0 ... y_{n-1}`` becomes the Hankel matrix of snapshots
``ỹ_i = [y_i ... y_{i+d}]`` (``d + 1`` rows, ``n - d`` columns, section
3.3). The mrDMD (section 3.2, PyDMD's ``MrDMD(DMD(svd_rank), max_level,
max_cycles)`` semantics) fits a DMD to the whole window, keeps its slow
modes ``|ln λ| < 2π · max_cycles / n_bin``, subtracts their reconstruction,
halves the window and repeats down to ``max_level``. The reconstruction of
snapshot ``i`` is ``ŷ_i = Σ_l p_i^l`` with the level-``l`` component
(section 4.2)

    p_i^l = Σ_k b_k φ_k λ_k^(i − start)   (the slow modes of the bin of level l holding i),

and the residual is ``r_i = Re(ỹ_i − ŷ_i)`` (Algorithm 2).

The computation is the Rust core's (``mrdmd``): the ``hankel`` engine never
forms the Hankel matrix; ``dense`` is the reference that does.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Literal, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from gearscope import _core
from gearscope._arrays import as_signal

__all__ = ["TimeDelayMrDMD", "TimeDelayFit", "Bin"]

Engine = Literal["hankel", "dense", "hankel-fast"]


@dataclass(frozen=True)
class Bin:
    """One fitted bin of the mrDMD: level ``l``, index ``j`` in the level,
    its snapshots ``start .. start + len``, the retained SVD rank, how it was
    computed (``fit``: ``svd``, ``gram``, ``krylov``, ``refined``,
    ``explicit``, ``deflated``, ``deflated-refined``), ``σ_r/σ_1`` of the retained singular values,
    all DMD eigenvalues ``λ`` and the slow ones with their amplitudes ``b``
    (``slow_modes``: the slow modes ``φ`` as columns, when requested)."""

    level: int
    index: int
    start: int
    len: int
    rank: int
    fit: str
    sigma_ratio: float
    eigs: np.ndarray
    slow_eigs: np.ndarray
    slow_amplitudes: np.ndarray
    slow_modes: Optional[np.ndarray] = None

    @classmethod
    def _from_core(cls, d: dict) -> "Bin":
        return cls(level=d["level"], index=d["index"], start=d["start"], len=d["len"],
                   rank=d["rank"], fit=d["fit"], sigma_ratio=d["sigma_ratio"],
                   eigs=d["eigs"], slow_eigs=d["slow_eigs"],
                   slow_amplitudes=d["slow_amplitudes"], slow_modes=d.get("slow_modes"))


@dataclass(frozen=True)
class TimeDelayFit:
    """A fitted time-delay mrDMD (returned by :meth:`TimeDelayMrDMD.fit`).

    ``residuals[i]`` is ``r_i`` (length ``d + 1``) for each requested
    snapshot ``i``; ``components[i]`` the per-level ``p_i^l`` as rows
    (``max_level + 1`` rows, real part), when requested; ``levels[l]`` the
    fitted bins of level ``l``. ``max_level`` is the level actually used:
    PyDMD lowers a ``max_level`` above ``floor(log2(n_snapshots / 4)) + 1``,
    and ``clamped_from`` then holds the requested one.
    """

    engine: str
    delay: int
    n_snapshots: int
    max_level: int
    clamped_from: Optional[int]
    levels: List[List[Bin]]
    residuals: Dict[int, np.ndarray]
    components: Dict[int, np.ndarray] = field(default_factory=dict)

    def residual(self, i: int = 0) -> np.ndarray:
        """``r_i = Re(ỹ_i − ŷ_i)`` (Algorithm 2); ``i`` must have been requested."""
        if i not in self.residuals:
            raise ValueError(f"snapshot {i} was not requested; fit with snapshots=[..., {i}]")
        return self.residuals[i]

    def component(self, i: int = 0) -> np.ndarray:
        """``p_i^l`` for every level ``l`` (rows) of snapshot ``i`` (section 4.2)."""
        if i not in self.components:
            raise ValueError(
                f"the components of snapshot {i} were not computed; fit with components=True")
        return self.components[i]


@dataclass(frozen=True)
class TimeDelayMrDMD:
    """The mrDMD of the delay-``delay`` embedding of a signal (module docs).

    ``svd_rank`` takes PyDMD's numbers: ``0`` optimal hard threshold
    (Gavish–Donoho), a float in (0, 1) an energy fraction, an integer ≥ 1 a
    fixed rank, ``-1`` no truncation. ``exact`` selects exact instead of
    projected DMD modes. ``engine``: ``"hankel"`` (default; no Hankel
    matrix, the command line's engine), ``"dense"`` (the reference) or
    ``"hankel-fast"``.

    >>> fit = TimeDelayMrDMD(delay=800, max_level=4).fit(signal)   # doctest: +SKIP
    >>> r0 = fit.residual(0)                                        # doctest: +SKIP
    """

    delay: int
    max_level: int = 11
    max_cycles: float = 1.0
    svd_rank: float = 0
    exact: bool = False
    engine: Engine = "hankel"

    def __post_init__(self) -> None:
        if isinstance(self.delay, bool) or not isinstance(self.delay, (int, np.integer)) \
                or self.delay < 1:
            raise ValueError(f"delay must be a positive integer, got {self.delay!r}")
        if isinstance(self.max_level, bool) or not isinstance(self.max_level, (int, np.integer)) \
                or self.max_level < 0:
            raise ValueError(f"max_level must be a non-negative integer, got {self.max_level!r}")
        if not (float(self.max_cycles) > 0 and np.isfinite(self.max_cycles)):
            raise ValueError(f"max_cycles must be a positive number, got {self.max_cycles!r}")

    def fit(self, signal: ArrayLike, *, snapshots: Sequence[int] = (0,),
            components: bool = True, all_bins: bool = False,
            modes: bool = False) -> TimeDelayFit:
        """Fits the mrDMD to ``signal`` (1-D, float64; a C-contiguous float64
        array is read in place). ``snapshots``: the ``i`` whose ``r_i`` (and
        ``p_i^l`` with ``components``) are returned; ``all_bins`` fits every
        bin instead of only those the snapshots depend on; ``modes`` keeps
        every fitted bin's slow modes. The GIL is released and Ctrl-C raises
        ``KeyboardInterrupt`` within about one bin's fit."""
        y = as_signal(signal)
        snaps = [int(i) for i in snapshots]
        if not snaps or any(i < 0 for i in snaps):
            raise ValueError(f"snapshots must be non-negative indices, got {list(snapshots)!r}")
        out = _core.time_delay_mrdmd(
            y, int(self.delay), svd_rank=float(self.svd_rank), max_level=int(self.max_level),
            max_cycles=float(self.max_cycles), exact=bool(self.exact), snapshots=snaps,
            all_bins=bool(all_bins), components=bool(components), modes=bool(modes),
            engine=str(self.engine))
        return TimeDelayFit(
            engine=out["engine"], delay=out["delay"], n_snapshots=out["n_snapshots"],
            max_level=out["max_level"], clamped_from=out["clamped_from"],
            levels=[[Bin._from_core(b) for b in bins] for bins in out["levels"]],
            residuals=dict(out["residuals"]), components=dict(out["components"]))
