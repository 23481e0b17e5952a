#!/usr/bin/env bash
# scripts/gfd_figures.sh: the GFD residual-envelope figures of docs/detection.md
# ("The GFD recordings through the front door"), made by the command line
# alone with the real-data protocol (--preset gfd-30hz, paper Algorithm 2's
# residual r_0 and its envelope |H(r_0)|):
#   1. `gearscope inspect` and `gearscope detect --preset gfd-30hz --channels
#      all --dry-run` on every recording in the data directory (gzip CSV,
#      columns a1..a4, read as published; the plan of every channel);
#   2. `gearscope detect --preset gfd-30hz --channels all` on one healthy and
#      one broken-tooth recording (default: the 40 % load), every window;
#   3. the envelope figure of the first window of each channel reduced to a
#      16-colour PNG (Pillow, under $PYTHON, default the test venv's) as
#      docs/figures/gfd-{healthy,broken}-load<L>-<channel>.png, each checked
#      to be under 200 kB; the runs and their logs stay in $OUT.
#   4. a per-channel table of each recording (damage index and level-0 rank
#      per window, windows whose once-per-revolution test passed, verdict,
#      run time) from the channels' summary.json, printed and written to
#      $OUT/<stem>-channels.md.
# Usage: scripts/gfd_figures.sh [DATA_DIR] [LOAD]
#   DATA_DIR defaults to /work/shared/data/gfd, LOAD to 40.
#   GEARSCOPE (default: release/gearscope under $CARGO_TARGET_DIR, else target/) and OUT (default: a
#   temporary directory) may be set in the environment; also JOBS=2 (run the
#   healthy and the broken recording's detect at the same time; default 1,
#   one after the other) and REUSE=1 (keep a recording's finished run, i.e.
#   an existing $OUT/<stem>/summary.json, and only redo the figures and the
#   table).
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
data="${1:-/work/shared/data/gfd}"
load="${2:-40}"
gs="${GEARSCOPE:-${CARGO_TARGET_DIR:-$here/target}/release/gearscope}"
out="${OUT:-$(mktemp -d)}"
figs="$here/docs/figures"
python="${PYTHON:-$here/.venv/bin/python}"
[ -x "$python" ] || python=python3
jobs="${JOBS:-1}"
reuse="${REUSE:-0}"
if ! "$python" -c 'import PIL' 2>/dev/null; then
    echo "$python has no Pillow (needed for the 16-colour figures); set PYTHON to one that has" >&2
    exit 1
fi
mkdir -p "$figs" "$out"

if [ ! -x "$gs" ]; then
    echo "no gearscope binary at $gs; build it with cargo build --release or set GEARSCOPE" >&2
    exit 1
fi

echo "== inspect every recording in $data"
n=0
for f in "$data"/*.csv.gz; do
    "$gs" inspect "$f" | tee "$out/inspect-$(basename "$f" .csv.gz).txt"
    # every channel's protocol and window plan, without the mrDMD
    "$gs" detect "$f" --preset gfd-30hz --channels all --dry-run --out "$out/plan-$(basename "$f" .csv.gz)"
    n=$((n + 1))
done
if [ "$n" -eq 0 ]; then
    echo "no .csv.gz recordings in $data" >&2
    exit 1
fi

pairs=("healthy:h30hz$load" "broken:b30hz$load")
for pair in "${pairs[@]}"; do
    stem="${pair#*:}"
    [ -f "$data/$stem.csv.gz" ] || { echo "no recording $data/$stem.csv.gz" >&2; exit 1; }
done

# every channel's mrDMD of one recording, its log and time in $out/<stem>.log
run_detect() {
    local stem="$1"
    local rec="$data/$stem.csv.gz"
    if [ "$reuse" = 1 ] && [ -f "$out/$stem/summary.json" ]; then
        echo "== reusing the finished run $out/$stem"
        return 0
    fi
    echo "== detect --preset gfd-30hz --channels all on $rec"
    /usr/bin/time -v "$gs" detect "$rec" --preset gfd-30hz --channels all --out "$out/$stem" \
        2> >(tee "$out/$stem.log" >&2)
}

if [ "$jobs" -ge 2 ]; then
    pids=()
    for pair in "${pairs[@]}"; do
        run_detect "${pair#*:}" &
        pids+=("$!")
    done
    for pid in "${pids[@]}"; do
        wait "$pid"
    done
else
    for pair in "${pairs[@]}"; do
        run_detect "${pair#*:}"
    done
fi

for pair in "${pairs[@]}"; do
    label="${pair%%:*}"
    stem="${pair#*:}"
    [ -f "$out/$stem/summary.json" ] || { echo "the run $out/$stem did not finish" >&2; exit 1; }
    for dir in "$out/$stem"/*/; do
        ch="$(basename "$dir")"
        src="$dir/window-000/amplitude.png"
        [ -f "$src" ] || src="$dir/amplitude.png"
        dst="$figs/gfd-$label-load$load-$ch.png"
        # 16-colour palette PNG: the figure's few colours, a tenth of the bytes
        "$python" -c 'import sys; from PIL import Image; Image.open(sys.argv[1]).convert("RGB").quantize(colors=16).save(sys.argv[2], optimize=True)' "$src" "$dst"
        size=$(stat -c %s "$dst")
        if [ "$size" -ge 200000 ]; then
            echo "$dst is $size bytes, over the 200 kB the docs allow" >&2
            exit 1
        fi
        echo "wrote $dst ($size bytes)"
    done
    # the per-channel table, as the run wrote it
    "$python" - "$out/$stem" "$stem" <<'PY' | tee "$out/$stem-channels.md"
import json, pathlib, sys
root, stem = pathlib.Path(sys.argv[1]), sys.argv[2]
top = json.loads((root / "summary.json").read_text())
print(f"| `{stem}` channel | damage index per window | level-0 rank per window | once-per-revolution test passed | channel verdict | run time (wall) |")
print("|---|---|---|---|---|---|")
for d in sorted(p for p in root.iterdir() if p.is_dir()):
    s = json.loads((d / "summary.json").read_text())
    w = s["windows"]
    idx = ", ".join(f"{x['damage_index']:.1f}" for x in w)
    rank = ", ".join(str(x["levels"][0]["rank"]) for x in w)
    per = sum(1 for x in w if x["detection"].get("periodic"))
    t = s.get("run_time_seconds_total")
    t = f"{t:.0f} s" if isinstance(t, (int, float)) else "?"
    print(f"| `{d.name}` | {idx} | {rank} | {per} of {len(w)} windows | {s['verdict']} | {t} |")
print(f"\ncombined verdict of `{stem}`: {top.get('verdict')}")
PY
done
echo "runs and logs in $out"
