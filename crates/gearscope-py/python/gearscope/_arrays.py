"""Input arrays for the native module: float64 and 1-D, without a copy when
the input already is (the native side reads C-contiguous arrays in place)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def as_signal(x: ArrayLike, name: str = "signal") -> np.ndarray:
    """``x`` as a 1-D float64 array (no copy for a float64 array)."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers") from None
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got an array of shape {a.shape}")
    return a
