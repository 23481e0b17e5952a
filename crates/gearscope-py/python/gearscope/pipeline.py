"""The paper's damage-detection pipeline with the command line's automation
(``gearscope detect``), on a numpy array.

Algorithm 2 of the paper (section 3.3): embed the signal in time-delay
snapshots ``ỹ_i = [y_i ... y_{i+d}]``, run the mrDMD (section 3.2), keep the
residual ``r_i = Re(ỹ_i − ŷ_i)`` of its slow-mode reconstruction and its
analytic signal ``z = r + i H[r]`` (``scipy.signal.hilbert`` semantics):
instantaneous amplitude ``|z|``, phase ``unwrap(arg z)`` and frequency
``diff(phase) / (2π Δt)``. The paper stops there and reads the envelope by
eye (section 4.1, "Automation"); gearscope adds the damage index (the
kurtosis of the squared envelope), its events and located angle, and a
verdict under a calibration made for the same configuration
(docs/detection.md).
"""
from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from typing import Any, Dict, List, Literal, Mapping, Optional, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike

from gearscope import _core
from gearscope._arrays import as_signal

__all__ = ["detect", "DetectionResult", "Event", "LevelSummary", "Configuration"]

Verdict = Literal["healthy", "damaged", "uncalibrated", "unavailable"]


@dataclass(frozen=True)
class Event:
    """One burst of the envelope ``|H(r_i)|``: ``sample`` in the signal,
    ``time`` (``sample · dt``, when ``dt`` is known), cumulative gear angle
    ``angle_deg`` (when the rotation is known), the envelope's ``amplitude``
    at the peak and its ``strength`` (prominence over the envelope's robust
    noise level)."""

    sample: int
    time: Optional[float]
    angle_deg: Optional[float]
    amplitude: float
    strength: float


@dataclass(frozen=True)
class LevelSummary:
    """Level ``l`` of the mrDMD as ``r_i`` sees it: the bin holding snapshot
    ``i`` (of ``bins_total = 2^l``), its retained rank, number of slow modes,
    how it was fitted (``svd``, ``gram``, ``krylov``, ``refined``,
    ``explicit``, ``deflated``, ``deflated-refined``), ``σ_r/σ_1`` and the slow eigenvalues ``λ``."""

    level: int
    bins_total: int
    bin: int
    rank: int
    slow_modes: int
    fit: str
    sigma_ratio: float
    slow_eigenvalues: np.ndarray


@dataclass(frozen=True)
class Configuration:
    """The configuration a run used, as a calibration records it
    (``calibration.json``'s ``configuration``): a calibration gives a
    verdict only for a run whose configuration matches (docs/detection.md)."""

    sample_interval: Optional[float]
    samples: int
    delay: int
    max_level: int
    max_cycles: float
    rank_rule: str
    modes: str
    snapshot: int
    samples_per_rev: Optional[float]
    teeth: int
    engine: str
    detector: str


@dataclass(frozen=True)
class DetectionResult:
    """What :func:`detect` found (the fields of ``gearscope detect``'s
    ``summary.json``, plus the arrays).

    ``residual`` is ``r_i`` (length ``d + 1``, samples ``i .. i + d`` of
    the signal), ``amplitude``/``squared_amplitude``/``phase`` those of its
    analytic signal and ``frequency`` the instantaneous frequency (length
    ``d``, cycles per unit of ``dt``). ``damage_index`` is ``None`` when the
    index cannot be computed (then ``verdict`` is ``"unavailable"``);
    ``threshold`` is the matching calibration's, else ``None`` and the
    verdict ``"uncalibrated"``, with ``verdict_reason`` naming the fields
    that differ (also in ``mismatches``: ``(field, calibrated, this run)``).
    ``location_deg`` is the located fault angle of the gear (mod 360) when
    the events repeat once per revolution (``periodic``). ``parameters`` is
    the configuration of the run, ``sources`` where each setting came from
    (``option``, ``calibration``, ``default``, ...).
    """

    residual: np.ndarray
    amplitude: np.ndarray
    squared_amplitude: np.ndarray
    phase: np.ndarray
    frequency: np.ndarray
    damage_index: Optional[float]
    threshold: Optional[float]
    verdict: Verdict
    verdict_reason: str
    location_deg: Optional[float]
    periodic: Optional[bool]
    periodic_revolutions: Optional[int]
    samples_per_rev: Optional[float]
    events: List[Event]
    levels: List[LevelSummary]
    parameters: Configuration
    sources: Dict[str, str]
    mismatches: List[Tuple[str, str, str]] = field(default_factory=list)
    n_snapshots: int = 0
    max_level_requested: int = 0
    clamped_from: Optional[int] = None
    mrdmd_seconds: float = 0.0

    @property
    def delay(self) -> int:
        """The delay ``d`` that was used."""
        return self.parameters.delay

    def to_dict(self) -> Dict[str, Any]:
        """Every field as plain Python values (arrays as lists, complex
        eigenvalues as ``[re, im]`` pairs): ready for ``json.dumps``."""
        def plain(v: Any) -> Any:
            if isinstance(v, np.ndarray):
                if np.iscomplexobj(v):
                    return [[float(z.real), float(z.imag)] for z in v]
                return v.tolist()
            if isinstance(v, dict):
                return {k: plain(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [plain(x) for x in v]
            return v
        return {k: plain(v) for k, v in asdict(self).items()}


CalibrationLike = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def _calibration_text(calibration: Optional[CalibrationLike]) -> Tuple[Optional[str], str]:
    if calibration is None:
        return None, "the calibration"
    if isinstance(calibration, Mapping):
        try:
            return json.dumps(dict(calibration)), "the calibration dict"
        except (TypeError, ValueError) as e:
            raise ValueError(f"the calibration dict cannot be written as JSON ({e})") from None
    if isinstance(calibration, (str, os.PathLike)):
        path = os.fspath(calibration)
        try:
            with open(path, encoding="utf-8") as f:
                return f.read(), path
        except OSError as e:
            raise ValueError(f"cannot read the calibration file {path} ({e.strerror})") from None
    raise ValueError(
        "calibration must be a path to a calibration.json or its contents as a dict, "
        f"got {type(calibration).__name__}")


def _rank_text(svd_rank: Union[None, int, float, str]) -> Optional[str]:
    if svd_rank is None or isinstance(svd_rank, str):
        return svd_rank
    if isinstance(svd_rank, bool) or not isinstance(svd_rank, (int, float, np.number)):
        raise ValueError(f"svd_rank must be a number or a rule such as 'oht', got {svd_rank!r}")
    return repr(int(svd_rank)) if float(svd_rank).is_integer() else repr(float(svd_rank))


def detect(signal: ArrayLike, *, delay: Optional[int] = None, max_level: Optional[int] = None,
           max_cycles: Optional[float] = None, svd_rank: Union[None, int, float, str] = None,
           exact: bool = False, snapshot: Optional[int] = None, engine: Optional[str] = None,
           dt: Optional[float] = None, angle_deg: Optional[ArrayLike] = None,
           samples_per_rev: Optional[float] = None, deg_per_sample: Optional[float] = None,
           teeth: Optional[int] = None,
           calibration: Optional[CalibrationLike] = None) -> DetectionResult:
    """Algorithm 2 and the automated detection, as ``gearscope detect``.

    The settings resolve as on the command line: a value given here, else
    the ``calibration``'s, else the paper's default — ``delay`` the paper's
    fraction ``round(n · 32000 / 40201)`` of the signal (32000 for 40201
    samples), ``max_level`` 11, ``max_cycles`` 1, ``svd_rank`` 0 (optimal
    hard threshold; also a fraction, a fixed rank, -1, or the command line's
    ``"oht"``, ``"energy:F"``, ``"fixed:R"``, ``"full"``), projected modes
    (``exact=True`` for exact ones), ``snapshot`` 0 (``r_0``), ``teeth`` 16,
    the ``hankel`` engine.

    ``dt`` is the sampling interval (events then get times). The gear's
    rotation, for the located angle and the once-per-revolution test:
    ``angle_deg`` (one cumulative angle per sample, as ``gearsim.simulate``
    returns it), ``samples_per_rev`` or ``deg_per_sample``; otherwise it is
    estimated from the envelope.

    ``calibration``: a ``calibration.json`` path (``gearscope calibrate``) or
    its contents as a dict. The verdict is ``"healthy"``/``"damaged"``
    (index above the threshold) only when the run's configuration matches
    the calibration's; otherwise ``"uncalibrated"`` with the reason. Unlike
    the command line, the whole array is one window: slice a long
    recording into the calibration's window length yourself.

    The GIL is released during the computation and Ctrl-C raises
    ``KeyboardInterrupt`` within about one bin's fit. Bad input raises
    ``ValueError`` with one sentence.
    """
    for name, v in (("dt", dt), ("max_cycles", max_cycles), ("deg_per_sample", deg_per_sample)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number, got {v!r}")
    if samples_per_rev is not None and not (np.isfinite(samples_per_rev) and samples_per_rev > 1):
        raise ValueError(f"samples_per_rev must be a number above 1, got {samples_per_rev!r}")
    if teeth is not None and not teeth >= 1:
        raise ValueError(f"teeth must be at least 1, got {teeth!r}")
    y = as_signal(signal)
    angle = None if angle_deg is None else as_signal(angle_deg, "angle_deg")
    text, name = _calibration_text(calibration)
    out = _core.detect_protocol(
        y, angle_deg=angle, delay=None if delay is None else int(delay),
        max_level=None if max_level is None else int(max_level),
        max_cycles=None if max_cycles is None else float(max_cycles),
        svd_rank=_rank_text(svd_rank), exact=bool(exact),
        snapshot=None if snapshot is None else int(snapshot),
        dt=None if dt is None else float(dt), engine=engine,
        samples_per_rev=None if samples_per_rev is None else float(samples_per_rev),
        deg_per_sample=None if deg_per_sample is None else float(deg_per_sample),
        teeth=None if teeth is None else int(teeth),
        calibration=text, calibration_name=name)
    return _result(out)


def _result(out: Dict[str, Any]) -> DetectionResult:
    snapshot = out["snapshot"]
    levels = []
    for l, bins in enumerate(out["levels"]):
        b = next(b for b in bins if b["start"] <= snapshot < b["start"] + b["len"])
        levels.append(LevelSummary(
            level=l, bins_total=2 ** l, bin=b["index"], rank=b["rank"],
            slow_modes=len(b["slow_eigs"]), fit=b["fit"], sigma_ratio=b["sigma_ratio"],
            slow_eigenvalues=b["slow_eigs"]))
    return DetectionResult(
        residual=out["residual"], amplitude=out["amplitude"],
        squared_amplitude=out["squared_amplitude"], phase=out["phase"],
        frequency=out["frequency"], damage_index=out["damage_index"],
        threshold=out["threshold"], verdict=out["verdict"],
        verdict_reason=out["verdict_reason"], location_deg=out["location_deg"],
        periodic=out["periodic"], periodic_revolutions=out["periodic_revolutions"],
        samples_per_rev=out["samples_per_rev"],
        events=[Event(**e) for e in out["events"]], levels=levels,
        parameters=Configuration(**json.loads(out["configuration_json"])),
        sources=dict(out["sources"]), mismatches=[tuple(m) for m in out["mismatches"]],
        n_snapshots=out["n_snapshots"], max_level_requested=out["max_level_requested"],
        clamped_from=out["clamped_from"], mrdmd_seconds=out["mrdmd_seconds"])
