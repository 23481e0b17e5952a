#!/usr/bin/env bash
# Builds the Python extension (crates/gearscope-py) in release mode and stages
# the importable package `gearscope` into the directory given as $1
# (default: target/python). Put that directory on PYTHONPATH.
# Users who want a wheel use maturin: `pip install ./crates/gearscope-py`.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
stage="${1:-$root/target/python}"
target="${CARGO_TARGET_DIR:-$root/target}"
cargo build --release -p gearscope-py --manifest-path "$root/Cargo.toml" >&2
rm -rf "$stage/gearscope"
mkdir -p "$stage"
cp -r "$root/crates/gearscope-py/python/gearscope" "$stage/gearscope"
cp "$target/release/lib_core.so" "$stage/gearscope/_core.so"
echo "$stage"
