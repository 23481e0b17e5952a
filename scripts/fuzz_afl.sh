#!/usr/bin/env bash
# Coverage-guided fuzzing of one parser with AFL++ (`cargo afl`, stable Rust):
# builds the instrumented binary of the `fuzz/` crate, writes the seed corpus
# (the seeds of crates/gearscope/tests/fuzz.rs; for hdf5 also files written
# by h5py when the venv, $VENV or .venv, has it), runs afl-fuzz for a fixed time and prints
# the executions, corpus entries, edges and crashes/hangs found.
#
#   scripts/fuzz_afl.sh TARGET SECONDS     # e.g. scripts/fuzz_afl.sh npy 120
#   scripts/fuzz_afl.sh list               # the targets
#
# Needs `cargo install cargo-afl` (its AFL++ runtime is built on install, or
# with `cargo afl config --build`). Not part of the test command: CI runs
# the proptest targets only. Everything goes under
# $CARGO_TARGET_DIR/afl/ (default target/afl/): the binaries, seeds/TARGET/,
# out/TARGET/default/{crashes,hangs,queue,fuzzer_stats}. The run is niced.
# Exit status 1 when a crash or hang was found; make each one a
# `regression_*` test in crates/gearscope/tests/fuzz.rs and fix the reader.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
targets="text npy wav gzip openfast-out openfast-outb torque-csv calibration-json summary-json checkpoint-jsonl mat hdf5 tdms parquet phm09"
if [ "${1:-}" = list ]; then
  echo "$targets"
  exit 0
fi
if [ $# -ne 2 ] || ! [[ " $targets " == *" $1 "* ]] || ! [[ "$2" =~ ^[0-9]+$ ]]; then
  echo "usage: scripts/fuzz_afl.sh TARGET SECONDS, where TARGET is one of: $targets" >&2
  exit 2
fi
target="$1"
seconds="$2"
if ! cargo afl --version >/dev/null 2>&1; then
  echo "cargo afl is not installed; run: cargo install cargo-afl" >&2
  exit 2
fi
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
afl="$CARGO_TARGET_DIR/afl"
mkdir -p "$afl"

# 1. the instrumented binary (its own target directory: every dependency is
# built with AFL's instrumentation). cargo afl compiles everything with one
# codegen unit, debug assertions and overflow checks; AFL_OPT_LEVEL 1
# (cargo afl's default is 3) keeps the first build of the ~330 crates
# affordable on a small machine.
(cd fuzz && CARGO_TARGET_DIR="$afl" AFL_OPT_LEVEL="${AFL_OPT_LEVEL:-1}" \
  nice -n 10 cargo afl build --release --quiet --bin "$target")

# 2. the seed corpus, written by the proptest seed generators
seeds="$afl/seeds"
rm -rf "${seeds:?}/$target"
GEARSCOPE_AFL_SEEDS="$seeds" nice -n 10 cargo test --release --quiet -p gearscope --test fuzz \
  -- --exact afl_seed_corpus_runs_clean >/dev/null
venv="${VENV:-$root/.venv}"
if [ "$target" = hdf5 ] && [ -x "$venv/bin/python" ] \
  && "$venv/bin/python" -c 'import h5py' 2>/dev/null; then
  # files of the HDF5 library itself: symbol-table groups, chunked and
  # compressed datasets, attributes, a MATLAB v7.3-like user block
  "$venv/bin/python" - "$seeds/hdf5" <<'EOF'
import sys, numpy as np, h5py
d = sys.argv[1]
x = np.sin(np.arange(24) / 4.0)
with h5py.File(f"{d}/h5py-earliest.h5", "w", libver="earliest") as f:
    f["acc"] = x
    f["fs"] = np.array([[2.0]])
with h5py.File(f"{d}/h5py-latest.h5", "w", libver="latest") as f:
    f.create_dataset("acc", data=x, chunks=(8,), compression="gzip", shuffle=True)
    f["x"] = np.stack([np.arange(24.0), x])
    f["x"].attrs["MATLAB_class"] = np.bytes_("double")
with h5py.File(f"{d}/h5py-userblock.mat", "w", userblock_size=512) as f:
    f.create_dataset("acc", data=(x * 1000).astype("<i2"), chunks=(12,), compression="gzip")
EOF
fi
echo "afl $target: $(ls "$seeds/$target" | wc -l) seeds in $seeds/$target"

# 3. the run: a 2-s hang limit (the proptest harness's), 2 GiB of memory
# (an allocation sized by a damaged header aborts: a crash), no core binding
# (the machine is shared), no UI. Every dependency is instrumented, so the
# binary has about 406 000 edges, more than afl-fuzz's default coverage map:
# without AFL_MAP_SIZE set to the binary's own figure afl-fuzz aborts at
# start-up ("fuzzing target reports that the required size is very large").
# No AFL_SKIP_BIN_CHECK: that check is where afl-fuzz finds the persistent
# and deferred-forkserver markers of `afl::fuzz!`; skipped, the runtime
# starts the forkserver before main, the harness's __afl_manual_init then
# sees AFL_DISABLE_LLVM_INSTRUMENTATION and leaves persistent mode, and every
# seed times out in the dry run.
out="$afl/out/$target"
rm -rf "$out"
# afl-fuzz makes -o itself but not its parent
mkdir -p "$afl/out"
# (the binary prints its map size and exits with status 255)
map_size=$(AFL_DUMP_MAP_SIZE=1 "$afl/release/$target" || true)
if ! [[ "$map_size" =~ ^[0-9]+$ ]]; then
  echo "$afl/release/$target did not report its coverage map size (got: $map_size)" >&2
  exit 2
fi
start=$(date +%s)
AFL_NO_UI=1 AFL_SKIP_CPUFREQ=1 AFL_NO_AFFINITY=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 \
  AFL_MAP_SIZE="$map_size" \
  nice -n 10 cargo afl fuzz -V "$seconds" -t 2000 -m 2048 -i "$seeds/$target" -o "$out" \
  -- "$afl/release/$target" >"$afl/$target.log" 2>&1 || {
  # afl-fuzz's reason (a line with ABORT or ERROR) comes before its banner
  grep -E 'PROGRAM ABORT|SYSTEM ERROR|Location|OS message' "$afl/$target.log" || tail -30 "$afl/$target.log"
  echo "afl-fuzz failed (log: $afl/$target.log)" >&2
  exit 2
}
took=$(( $(date +%s) - start ))

# 4. the figures (AFL++'s fuzzer_stats)
stats="$out/default/fuzzer_stats"
get() { awk -F' *: *' -v k="$1" '$1 == k { print $2 }' "$stats"; }
crashes=$(get saved_crashes)
hangs=$(get saved_hangs)
echo "afl $target: $(get execs_done) executions, $(get corpus_count) corpus entries, $(get edges_found) of $(get total_edges) edges, ${crashes} crashes, ${hangs} hangs in ${took} s"
status=0
for f in "$out"/default/crashes/id:* "$out"/default/hangs/id:*; do
  [ -e "$f" ] || continue
  echo "  found: $f"
  status=1
done
exit $status
