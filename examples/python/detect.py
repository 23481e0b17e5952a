"""Detect a cracked tooth in a short simulated signal with gearscope._core
(the native functions; examples/python/paper_figure.py uses the public API).

Simulates the first 6000 samples of the steady-load scenarios, healthy and
cracked (0 to 161 degrees of the damaged gear, one crack hit at 67 degrees),
runs the mrDMD residual pipeline (paper Algorithm 2: delay 4800, L = 7, the
hankel engine) and the damage index on |H(r_0)|, and checks that the cracked
index is the larger and that the crack is located within 10 degrees of 67.

Run with the installed package (pip install ./crates/gearscope-py):
    python3 examples/python/detect.py
"""
import gearscope


def index_of(preset):
    sim = gearscope._core.simulate(preset=preset, samples=6000)
    out = gearscope._core.detect(sim["acc"], delay=4800, max_level=7,
                                 dt=0.015, engine="hankel")
    n = len(out["residual"])
    idx = gearscope._core.damage_index(out["amplitude"],
                                       angle_deg=sim["angle_deg"][:n], dt=0.015)
    loc = idx["location_deg"]
    where = "nowhere" if loc is None else f"{loc:.1f} deg"
    print(f"{preset}: damage index {idx['damage_index']:.1f}, "
          f"{len(idx['events'])} events, located at {where}")
    return idx


cracked = index_of("steady-cracked")
healthy = index_of("steady-healthy")
ratio = cracked["damage_index"] / healthy["damage_index"]
print(f"cracked / healthy damage index: {ratio:.2f}")
assert ratio > 1.0, ratio
assert cracked["location_deg"] is not None
assert abs(cracked["location_deg"] - 67.0) <= 10.0, cracked["location_deg"]
