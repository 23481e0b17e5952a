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
# Usage: scripts/gfd_figures.sh [DATA_DIR] [LOAD]
#   DATA_DIR defaults to /work/shared/data/gfd, LOAD to 40.
#   GEARSCOPE (default: release/gearscope under $CARGO_TARGET_DIR, else target/) and OUT (default: a
#   temporary directory) may be set in the environment.
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
data="${1:-/work/shared/data/gfd}"
load="${2:-40}"
gs="${GEARSCOPE:-${CARGO_TARGET_DIR:-$here/target}/release/gearscope}"
out="${OUT:-$(mktemp -d)}"
figs="$here/docs/figures"
python="${PYTHON:-$here/.venv/bin/python}"
[ -x "$python" ] || python=python3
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

for pair in "healthy:h30hz$load" "broken:b30hz$load"; do
    label="${pair%%:*}"
    stem="${pair#*:}"
    rec="$data/$stem.csv.gz"
    echo "== detect --preset gfd-30hz --channels all on $rec"
    /usr/bin/time -v "$gs" detect "$rec" --preset gfd-30hz --channels all --out "$out/$stem" \
        2> >(tee "$out/$stem.log" >&2)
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
done
echo "runs and logs in $out"
