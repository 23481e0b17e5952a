#!/usr/bin/env bash
# Healthy recordings at the paper's own configuration (40201 samples at
# dt = 0.015, d = 32000, max_level 11), one `gearscope detect` per seed, for
# the built-in paper-scale calibration (docs/detection.md, "Built-in
# calibrations"). Resumable: a seed whose summary.json exists is skipped, so
# the job can be stopped at any time and continued by running it again; the
# summaries are committed as they finish.
#
#   bash scripts/paper_calibration.sh [FIRST_SEED] [COUNT] [WINDS]
#
# Seeds start at 20000 (disjoint from the tests, from the evaluation's test
# seeds 0.. and from its calibration seeds 10000..). Only summary.json is
# kept per recording. When at least 19 exist per wind speed:
#   gearscope calibrate docs/evaluation/paper-scale/healthy-w13-*/summary.json \
#       --out crates/gearscope/assets/calibration-mrdmd-paper-w13.json
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
first="${1:-20000}"
count="${2:-19}"
winds="${3:-13 5}"
bin="${GEARSCOPE_BIN:-$root/target/release/gearscope}"
out="$root/docs/evaluation/paper-scale"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"
for ((i = 0; i < count; i++)); do
  seed=$((first + i))
  for w in $winds; do
    dir="$out/healthy-w$w-s$seed"
    [ -f "$dir/summary.json" ] && continue
    "$bin" simulate --wind "$w" --seed "$seed" --out "$tmp/rec.csv" >/dev/null 2>&1
    /usr/bin/time -f "%e s wall, %M KB peak" -o "$tmp/time" \
      "$bin" detect "$tmp/rec.csv" --no-figures --out "$tmp/det" 2>"$tmp/log" || {
        echo "seed $seed wind $w failed: $(tail -1 "$tmp/log")" >&2; continue; }
    mkdir -p "$dir"
    cp "$tmp/det/summary.json" "$dir/summary.json.tmp"
    mv "$dir/summary.json.tmp" "$dir/summary.json"
    echo "wind $w seed $seed: $(cat "$tmp/time"), $(grep -m1 -o '"damage_index": [0-9.e+-]*' "$dir/summary.json")"
    rm -rf "$tmp/det"
  done
done
