#!/usr/bin/env bash
# Healthy recordings at the paper's own configuration (40201 samples at
# dt = 0.015, d = 32000, max_level 11), one `gearscope detect` per seed, for
# the built-in paper-scale calibration (docs/detection.md, "Built-in
# calibrations"). Resumable: a seed whose summary.json exists is skipped, so
# the job can be stopped at any time and continued by running it again; the
# summaries are committed as they finish, each with the engine's trace
# (MRDMD_TRACE: time per bin and which fit it took) and its wall time and
# peak memory in trace.log.
#
#   bash scripts/paper_calibration.sh [FIRST_SEED] [COUNT] [WINDS]
#
# Seeds start at 10000: the evaluation's healthy calibration seeds
# (`gearscope evaluate`, excitation 1), disjoint from its test seeds 0.. and
# from every test, so the same runs serve the built-in paper-scale
# calibration and the full-rate evaluation's calibration set. Only
# summary.json (and the trace) is kept per recording. When at least 19 exist per wind speed:
#   gearscope calibrate docs/evaluation/paper-scale/healthy-e1-w13-*/summary.json \
#       --out crates/gearscope/assets/calibration-mrdmd-paper-w13.json
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
first="${1:-10000}"
count="${2:-19}"
winds="${3:-5 13}"
bin="${GEARSCOPE_BIN:-$root/target/release/gearscope}"
out="$root/docs/evaluation/paper-scale"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"
for ((i = 0; i < count; i++)); do
  seed=$((first + i))
  for w in $winds; do
    dir="$out/healthy-e1-w$w-s$seed"
    [ -f "$dir/summary.json" ] && continue
    "$bin" simulate --wind "$w" --seed "$seed" --out "$tmp/rec.csv" >/dev/null 2>&1
    MRDMD_TRACE=1 /usr/bin/time -f "%e s wall, %M KB peak" -o "$tmp/time" \
      "$bin" detect "$tmp/rec.csv" --no-figures --out "$tmp/det" 2>"$tmp/log" || {
        echo "seed $seed wind $w failed: $(tail -1 "$tmp/log")" >&2; continue; }
    mkdir -p "$dir"
    # the engine's per-bin trace (which fit each bin took, and its time)
    { cat "$tmp/time"; grep '^mrdmd trace' "$tmp/log" || true; } > "$dir/trace.log"
    cp "$tmp/det/summary.json" "$dir/summary.json.tmp"
    mv "$dir/summary.json.tmp" "$dir/summary.json"
    echo "wind $w seed $seed: $(cat "$tmp/time"), $(grep -m1 -o '"damage_index": [0-9.e+-]*' "$dir/summary.json")"
    rm -rf "$tmp/det"
  done
done
