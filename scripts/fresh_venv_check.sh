#!/usr/bin/env bash
# The install a user does, checked in a new virtual environment:
# `pip install ./crates/gearscope-py` (maturin builds the wheel; with
# CARGO_TARGET_DIR set to an existing build it reuses it), then
# `import gearscope`, one small TimeDelayMrDMD fit and one gearscope.detect
# call and one PyDMD-compatible MrDMD fit of complex snapshots, run with that environment's own site-packages only (no PYTHONPATH,
# no user site, from a directory outside the checkout), so a package that
# does not install, or imports only from the source tree, fails.
#
# Usage: scripts/fresh_venv_check.sh [PYTHON]   (PYTHON makes the venv; default python3)
# Build requirements (maturin) and numpy are pinned by tests/oracle/requirements.txt.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
python="${1:-python3}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$python" -m venv "$tmp/venv"
export PIP_CONSTRAINT="$root/tests/oracle/requirements.txt" PIP_DISABLE_PIP_VERSION_CHECK=1
"$tmp/venv/bin/python" -m pip install -q "$root/crates/gearscope-py"
cd "$tmp"
env -u PYTHONPATH PYTHONNOUSERSITE=1 "$tmp/venv/bin/python" -I - "$tmp/venv" <<'PY'
import pathlib, sys
import numpy as np
import gearscope

venv = pathlib.Path(sys.argv[1]).resolve()
where = pathlib.Path(gearscope.__file__).resolve()
assert venv in where.parents and "site-packages" in where.parts, where
assert not any("gearscope-py" in p for p in sys.path), sys.path
sim = gearscope.gearsim.simulate("steady-cracked", samples=3000)
fit = gearscope.TimeDelayMrDMD(delay=2000, max_level=4).fit(sim["acc"])
r0, p0 = fit.residual(0), fit.component(0)
assert r0.shape == (2001,) and p0.shape == (fit.max_level + 1, 2001)
assert np.allclose(p0.sum(axis=0) + r0, sim["acc"][:2001], atol=1e-9 * np.abs(sim["acc"]).max())
res = gearscope.detect(sim["acc"], delay=2000, max_level=4, dt=0.015, angle_deg=sim["angle_deg"])
assert res.verdict == "uncalibrated" and res.damage_index is not None
assert np.allclose(res.residual, r0, rtol=0, atol=1e-12 * np.abs(r0).max())
# the PyDMD-compatible classes, complex snapshots included
X = np.exp(1j * np.outer(np.arange(8), np.linspace(0.0, 3.0, 64)))
mr = gearscope.MrDMD(gearscope.DMD(svd_rank=0), max_level=2, max_cycles=1).fit(X)
assert mr.reconstructed_data.shape == X.shape
print(f"fresh venv: gearscope {gearscope.__version__} from {where.parent}; "
      f"damage index {res.damage_index:.1f}, {len(res.events)} events")
PY
