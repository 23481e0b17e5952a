#!/usr/bin/env bash
# Times `gearscope batch` on a fixed set of recordings with --jobs 1 and
# --jobs 2 and prints a markdown table (median of the runs) for
# docs/benchmarks.md.
#
#   scripts/bench_batch.sh                  # 8 every-4th-sample recordings, 2 runs per --jobs
#   BENCH_RUNS=3 BENCH_PAPER=2 scripts/bench_batch.sh   # and a second set of 2 paper-scale recordings
#
# The recordings are simulator recordings at 13 m/s (seeds 5001.., every
# second one cracked), taken every 4th sample (10051 samples, the evaluation
# grid's configuration, which the built-in calibration matches), or whole
# (40201 samples, the paper's scale) for BENCH_PAPER. Each run goes into a
# fresh --out (no resumption), without figures. The binary is
# $GEARSCOPE (default: target/release/gearscope under $CARGO_TARGET_DIR).
# The machine's load average is printed before and after every run: on a
# shared machine the numbers mean little without it.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
target_dir="${CARGO_TARGET_DIR:-$root/target}"
bin="${GEARSCOPE:-$target_dir/release/gearscope}"
runs="${BENCH_RUNS:-2}"
paper="${BENCH_PAPER:-0}"
small="${BENCH_SMALL:-8}"
[ -x "$bin" ] || { echo "no gearscope binary at $bin; cargo build --release -p gearscope --bins" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

make_set() { # DIR COUNT STEP
  local dir="$1" count="$2" step="$3"
  mkdir -p "$dir"
  for i in $(seq 1 "$count"); do
    local seed=$((5000 + i)) crack=()
    [ $((i % 2)) -eq 0 ] && crack=(--crack)
    "$bin" simulate --wind 13 --seed "$seed" "${crack[@]}" --out "$work/full.csv" >/dev/null
    awk -v s="$step" 'NR == 1 || (NR - 2) % s == 0' "$work/full.csv" >"$dir/r$i.csv"
  done
  rm -f "$work/full.csv"
}

median() { sort -g | awk '{a[NR] = $1} END {if (NR % 2) print a[(NR + 1) / 2]; else printf "%.2f\n", (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }

bench_set() { # NAME DIR COUNT
  local name="$1" dir="$2" count="$3"
  for jobs in 1 2; do
    local walls=() loads=()
    for r in $(seq 1 "$runs"); do
      local out="$work/out-$name-$jobs-$r" before after t0 t1
      before="$(cut -d' ' -f1 /proc/loadavg)"
      t0="$(date +%s.%N)"
      "$bin" batch "$dir" --no-figures --jobs "$jobs" --out "$out" 2>"$work/err" || {
        echo "batch failed:" >&2; cat "$work/err" >&2; exit 1; }
      t1="$(date +%s.%N)"
      after="$(cut -d' ' -f1 /proc/loadavg)"
      walls+=("$(echo "$t1 - $t0" | bc -l)")
      loads+=("$before→$after")
      rss="$(python3 -c 'import json,sys; print(round(json.load(open(sys.argv[1]))["process_peak_rss_bytes"] / 2**20))' "$out/batch.json" 2>/dev/null || echo -)"
      rm -rf "$out"
    done
    local med
    med="$(printf '%s\n' "${walls[@]}" | median)"
    printf '| %s | %d | %d | %s | %s | %.2f | %.1f | %s | %s |\n' \
      "$name" "$count" "$jobs" "$runs" "$(printf '%.1f ' "${walls[@]}")" "$med" \
      "$(echo "60 * $count / $med" | bc -l)" "$rss" "${loads[*]}"
  done
}

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GB; $(date -u '+%Y-%m-%d %H:%M UTC'); gearscope $("$bin" --version | cut -d' ' -f2)"
echo
echo "| set | recordings | --jobs | runs | wall per run (s) | median wall (s) | recordings per minute | peak RSS of the last run (MiB) | load average before→after each run |"
echo "|---|---|---|---|---|---|---|---|---|"
make_set "$work/small" "$small" 4
bench_set "every 4th sample (10051)" "$work/small" "$small"
if [ "$paper" -gt 0 ]; then
  make_set "$work/paper" "$paper" 1
  bench_set "paper scale (40201)" "$work/paper" "$paper"
fi
