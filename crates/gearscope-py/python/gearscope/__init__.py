"""gearscope: damage detection in wind-turbine gearboxes with the mrDMD.

A pure-Python API over the private native module ``gearscope._core``.
"""
from gearscope import _core  # noqa: F401
from gearscope import sigproc  # noqa: F401
from gearscope import gearsim  # noqa: F401
from gearscope import detection  # noqa: F401
from gearscope.pydmd_compat import DMD, FbDMD, HankelDMD, MrDMD  # noqa: F401

__all__ = ["DMD", "FbDMD", "HankelDMD", "MrDMD"]
