#!/usr/bin/env bash
# The one command that runs every test of gearscope (README "Set-up").
#
# 1. formatting check;
# 2. every Rust test (unit, integration, CLI) in release mode;
# 3. a Python virtual environment (.venv) with the pinned oracles
#    (tests/oracle/requirements.txt: numpy, scipy, PyDMD, PyEMD, pytest,
#    maturin, matplotlib, and h5py, nptdms, pyarrow as the format tests'
#    independent writers);
# 4. the Python package as a wheel (maturin, reusing the Rust build in
#    $CARGO_TARGET_DIR), installed into .venv: every Python test runs
#    against the installed package, nothing is put on PYTHONPATH;
# 5. the oracle tests (gearscope beside PyDMD, scipy and PyEMD) and the
#    tests of the Python API (tests/python);
# 6. a fresh virtual environment that installs the package the way a user
#    does (`pip install ./crates/gearscope-py`) and runs one fit and one
#    detection with nothing but its own site-packages;
# 7. the examples: crates/*/examples after the Rust tests, examples/python
#    after the Python tests.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
export CARGO_TERM_COLOR=never
target="${CARGO_TARGET_DIR:-$root/target}"

step() { printf '\n== %s\n' "$*"; }

step "cargo fmt --check"
cargo fmt --all -- --check

step "headless Chromium for the report check (Debian's chromium package)"
if ! command -v chromium >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  fi
fi
command -v chromium >/dev/null 2>&1 || { echo "chromium is needed for the report test (apt-get install chromium)" >&2; exit 1; }
export GEARSCOPE_REQUIRE_BROWSER=1

step "cargo test (release; the Python extension is built separately below)"
cargo build --release -p gearscope --bins
cargo test --release --workspace --exclude gearscope-py

step "examples (each prints its number and asserts it)"
cargo run --release --example damped_sinusoids -p mrdmd
cargo run --release --example mrdmd_residual -p mrdmd
cargo run --release --example detect_crack -p gearscope

step "Python virtual environment with the pinned oracles"
python=python3
command -v "$python" >/dev/null || { echo "python3 is needed for the oracle tests" >&2; exit 1; }
if ! "$python" -c 'import venv, ensurepip' 2>/dev/null; then
  if command -v apt-get >/dev/null; then
    apt-get update -qq && apt-get install -y -qq python3-venv
  fi
fi
if [ ! -x .venv/bin/python ]; then
  "$python" -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check -r tests/oracle/requirements.txt

step "Python package: one wheel (maturin build --release), installed into .venv"
wheels="$target/wheels"
rm -rf "$wheels"
CARGO_TARGET_DIR="$target" .venv/bin/maturin build --release --quiet \
  --manifest-path crates/gearscope-py/Cargo.toml --out "$wheels" \
  --interpreter .venv/bin/python
wheel="$(ls "$wheels"/gearscope-*.whl)"
.venv/bin/python -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$wheel"

step "oracle tests (PyDMD, scipy, PyEMD) and the Python API tests, against the installed package"
GEARSCOPE_BIN="$target/release/gearscope" \
  .venv/bin/python -m pytest -q -p no:cacheprovider tests/oracle tests/python

step "fresh virtual environment: pip install ./crates/gearscope-py, one fit, one detection"
CARGO_TARGET_DIR="$target" scripts/fresh_venv_check.sh .venv/bin/python

step "Python examples (examples/python)"
.venv/bin/python examples/python/detect.py
GEARSCOPE_FIGURES="$target/python-examples" .venv/bin/python examples/python/paper_figure.py
