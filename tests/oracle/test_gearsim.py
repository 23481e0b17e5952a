"""gearsim against scipy: the full nonlinear gear model integrated by
scipy.integrate.solve_ivp (DOP853, tight tolerances) as an independent oracle,
plus the binding's contract (shapes, determinism, errors)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import gearscope.gearsim as gsim

Z, FM, W = 0.05, 0.1, 0.5
KJ = (0.2, 0.1, 0.05)
FTE = (0.01, 0.004, 0.002)
REV = 2 * np.pi * 16 / W


def rhs(t, y, severity=None):
    x, v = y
    c = [np.cos((j + 1) * W * t) for j in range(3)]
    k = 1 - sum(kj * cj for kj, cj in zip(KJ, c))
    if severity is not None:
        ang = (t % REV) / REV * 360.0
        if 67.0 <= ang < 72.0:
            k -= severity
    f = FM + sum(fj * ((j + 1) * W) ** 2 * cj for j, (fj, cj) in enumerate(zip(FTE, c)))
    b = x - 1 if x >= 1 else (x + 1 if x <= -1 else 0.0)
    return [v, f - 2 * Z * v - k * b]


def test_steady_healthy_matches_scipy_dop853():
    n = 4001
    out = gsim.simulate(samples=n, tolerance=1e-11)
    t = out["t"]
    sol = solve_ivp(rhs, (-2 * REV, t[-1]), [1 + FM, 0.0], method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=t, max_step=0.05)
    assert sol.success
    acc = np.array([rhs(ti, yi)[1] for ti, yi in zip(sol.t, sol.y.T)])
    # scipy steps over the backlash kinks without locating them (local order
    # drops there), so agreement is at the 1e-7 level, not the tolerance.
    assert np.max(np.abs(sol.y[0] - out["x"])) < 1e-7
    assert np.max(np.abs(acc - out["acc"])) < 1e-6


def test_cracked_window_matches_scipy():
    n = 4001  # covers the first hit at 67 deg (t = 37.4)
    out = gsim.simulate(crack=True, samples=n, tolerance=1e-11)
    t = out["t"]
    sol = solve_ivp(lambda tt, y: rhs(tt, y, 0.13), (-2 * REV, t[-1]), [1 + FM, 0.0],
                    method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t, max_step=0.01)
    assert sol.success
    # The crack window edges are jumps in K that scipy does not step to: 1e-6.
    assert np.max(np.abs(sol.y[0] - out["x"])) < 1e-6


def test_contract_shapes_determinism_errors():
    a = gsim.simulate(preset="wind13-cracked", samples=3000)
    b = gsim.simulate(preset="wind13-cracked", samples=3000)
    for key in ("t", "angle_deg", "acc", "x", "v", "f_var", "torque", "wind"):
        assert key in a
    assert a["acc"].shape == (3000,) and a["acc"].dtype == np.float64
    assert np.array_equal(a["acc"], b["acc"])
    names = [p[0] for p in gsim.presets()]
    assert "steady-healthy" in names and len(names) == 24
    with pytest.raises(ValueError, match="unknown preset"):
        gsim.simulate(preset="nope")
    with pytest.raises(ValueError, match="severity"):
        gsim.simulate(severity=-0.1, samples=10)
    with pytest.raises(ValueError, match="operating range"):
        gsim.simulate(wind=40.0, samples=10)
