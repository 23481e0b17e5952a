"""Shared fixtures of the oracle tests.

gearscope is imported from the installed package (scripts/test.sh installs
the wheel into .venv; by hand: pip install ./crates/gearscope-py) and the CLI
binary is found through $GEARSCOPE_BIN.
"""
import os
import shutil
import subprocess

import numpy as np
import pytest


@pytest.fixture(scope="session")
def gs():
    import gearscope

    return gearscope


@pytest.fixture(scope="session")
def gearscope_bin():
    path = os.environ.get("GEARSCOPE_BIN") or shutil.which("gearscope")
    if not path:
        pytest.fail("set GEARSCOPE_BIN to the gearscope binary")
    return path


@pytest.fixture
def run_cli(gearscope_bin):
    def _run(*args, check=True):
        proc = subprocess.run(
            [gearscope_bin, *map(str, args)], capture_output=True, text=True
        )
        if check and proc.returncode != 0:
            raise AssertionError(f"gearscope {args} failed: {proc.stderr}")
        return proc

    return _run


def rel_l2(a, b):
    a = np.asarray(a)
    b = np.asarray(b)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))
