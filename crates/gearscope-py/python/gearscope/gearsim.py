"""Gearbox vibration simulator (thin wrapper over the Rust crate ``gearsim``).

``simulate(...)`` returns a dict of float64 numpy arrays: ``t`` (dimensionless
time, step 0.015), ``angle_deg`` (cumulative angle of the damaged gear, 0 at
t = 0), ``acc`` (acceleration from the equation of motion), ``x``, ``v``; with a
wind or torque load also ``f_var`` (the force on the model grid), ``torque``
(N m) and, for synthetic wind, ``wind`` (hub-height speed, m/s).
"""
from gearscope import _core

__all__ = ["simulate", "presets", "NATURAL_FREQUENCY"]

#: Model time units per second of physical time (omega_n = sqrt(K_m / m_c)).
NATURAL_FREQUENCY = _core.natural_frequency()


def simulate(preset=None, wind=None, crack=False, severity=None, excitation=None,
             seed=None, samples=None, tolerance=None, turbulence_class=None,
             wind_dt=None, torque_file=None, torque_column=None,
             torque_units_per_second=None):
    """Simulate the spur-gear pair of the paper (section 4, appendix A).

    preset: a scenario name (see ``presets()``); the other arguments override it.
    wind: mean hub-height wind speed in m/s (3..25) for Kaimal turbulence
    through the NREL 5-MW model; None keeps the preset's load (steady by default).
    crack / severity: cracked tooth (severity 0.13 by default; implies crack).
    excitation: internal-excitation setting 1, 2 or 3. seed, turbulence_class
    ('A', 'B', 'C'), wind_dt (s): synthetic wind only. torque_file: OpenFAST
    .out/.outb or CSV torque record; torque_units_per_second: model units per
    second of torque time (None: one torque sample per output step).
    Raises ValueError with a one-sentence message on bad input.
    """
    return _core.simulate(
        preset=preset, wind=None if wind is None else float(wind), crack=bool(crack),
        severity=None if severity is None else float(severity), excitation=excitation,
        seed=seed, samples=samples, tolerance=tolerance,
        turbulence_class=turbulence_class, wind_dt=wind_dt,
        torque_file=None if torque_file is None else str(torque_file),
        torque_column=None if torque_column is None else str(torque_column),
        torque_units_per_second=torque_units_per_second,
    )


def presets():
    """The scenario presets as a list of ``(name, description)``."""
    return list(_core.simulation_presets())
