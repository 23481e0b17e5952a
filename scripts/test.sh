#!/usr/bin/env bash
# The one command that runs every test of gearscope (README "Set-up").
#
# 1. formatting check;
# 2. every Rust test (unit, integration, CLI) in release mode;
# 3. a Python virtual environment (.venv) with the pinned oracles
#    (tests/oracle/requirements.txt: numpy, scipy, PyDMD, PyEMD, pytest);
# 4. the Python extension, staged into target/python;
# 5. the oracle tests: gearscope beside PyDMD, scipy and PyEMD;
# 6. the examples: crates/*/examples after the Rust tests, examples/python
#    after the oracle tests.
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

step "Python extension (gearscope._core)"
stage="$target/python"
CARGO_TARGET_DIR="$target" scripts/build_py.sh "$stage" >/dev/null

step "oracle tests (PyDMD, scipy, PyEMD)"
GEARSCOPE_BIN="$target/release/gearscope" PYTHONPATH="$stage" \
  .venv/bin/python -m pytest -q -p no:cacheprovider tests/oracle tests/python

step "Python example (examples/python/detect.py)"
PYTHONPATH="$stage" .venv/bin/python examples/python/detect.py
