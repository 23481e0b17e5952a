"""gearscope: damage detection in wind-turbine gearboxes with the
multi-resolution dynamic mode decomposition of a time-delay embedding
(Climaco, Garcke & Iza-Teran).

The API is pure Python over the private native module ``gearscope._core``:

- :func:`detect`: the paper's Algorithm 2 with the command line's automated
  index and calibrated verdict, returning a :class:`DetectionResult`;
- :class:`TimeDelayMrDMD`: the mrDMD of a time-delay embedding, its
  residuals ``r_i`` and components ``p_i^l``;
- :class:`DMD`, :class:`FbDMD`, :class:`HankelDMD`, :class:`MrDMD`:
  PyDMD 2025.8.1's classes of those names on the Rust core
  (:mod:`gearscope.pydmd_compat`), real or complex snapshots;
- :mod:`gearscope.gearsim` (the gearbox simulator), :mod:`gearscope.sigproc`
  (Hilbert transform, spectra, TSA, EMD, peaks), :mod:`gearscope.detection`
  (damage index, calibration, ROC).
"""
from gearscope import _core
from gearscope import detection, gearsim, sigproc
from gearscope.pipeline import Configuration, DetectionResult, Event, LevelSummary, detect
from gearscope.timedelay import Bin, TimeDelayFit, TimeDelayMrDMD
from gearscope.pydmd_compat import DMD, FbDMD, HankelDMD, MrDMD

__version__: str = _core.__version__

__all__ = [
    "detect", "DetectionResult", "Event", "LevelSummary", "Configuration",
    "TimeDelayMrDMD", "TimeDelayFit", "Bin",
    "DMD", "FbDMD", "HankelDMD", "MrDMD",
    "gearsim", "sigproc", "detection", "__version__",
]
