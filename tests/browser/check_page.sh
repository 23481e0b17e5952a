#!/usr/bin/env bash
# Headless-Chromium check of the `gearscope demo` report.
#
# Usage: tests/browser/check_page.sh PAGE.html [SCREENSHOT.png]
#
# Opens PAGE.html (a local file, no network) in Debian's chromium
# (`apt-get install -y chromium`; path from $CHROMIUM, default /usr/bin/chromium),
# and checks that
#   1. the browser reports no console error or failed resource load
#      (--enable-logging=stderr --v=0 prints "CONSOLE" lines and net errors);
#   2. every <img> of the DOM as chromium parsed it (--dump-dom) names a file
#      next to the page that exists and is a PNG (file:// pages give no
#      naturalWidth without a script, and the report has no scripts);
#   3. a screenshot (window 1280 x 4000) is written and is a non-trivial PNG
#      (> 20 kB).
# The screenshot is kept (default: next to the page, screenshot.png) as a test artefact.
# Exit status 0 on success; 77 ("skipped") when chromium is not installed.
set -euo pipefail

page=${1:?usage: check_page.sh PAGE.html [SCREENSHOT.png]}
page=$(realpath "$page")
dir=$(dirname "$page")
shot=${2:-$dir/screenshot.png}
chromium=${CHROMIUM:-/usr/bin/chromium}

if [[ ! -x $chromium ]]; then
    echo "SKIP: $chromium not found (apt-get install -y chromium)" >&2
    exit 77
fi

profile=$(mktemp -d)
log=$(mktemp)
trap 'rm -rf "$profile" "$log" "$log.dom"' EXIT
flags=(--headless --no-sandbox --disable-gpu --disable-background-networking
       --disable-component-update --disable-sync --no-first-run --disable-extensions
       --disable-default-apps --user-data-dir="$profile" --enable-logging=stderr --v=0
       --window-size=1280,4000)

rm -f "$shot"
timeout 120 "$chromium" "${flags[@]}" --screenshot="$shot" "file://$page" 2>"$log" >/dev/null || {
    echo "FAIL: chromium exited with an error" >&2; cat "$log" >&2; exit 1; }

# 1. console errors / failed loads
if grep -E 'CONSOLE|Uncaught|ERR_FILE_NOT_FOUND|net::ERR_|Failed to load resource' "$log" >&2; then
    echo "FAIL: console errors or failed loads while rendering $page" >&2
    exit 1
fi

# 2. every image the browser sees in the DOM exists on disk and is a PNG
timeout 120 "$chromium" "${flags[@]}" --dump-dom "file://$page" 2>>"$log" >"$log.dom"
n_img=0
while IFS= read -r src; do
    [[ -z $src ]] && continue
    n_img=$((n_img + 1))
    f="$dir/$src"
    if [[ ! -s $f ]] || [[ $(head -c 8 "$f" | od -An -tx1 | tr -d ' \n') != 89504e470d0a1a0a ]]; then
        echo "FAIL: image $src referenced by the page is missing or not a PNG" >&2
        exit 1
    fi
done < <(grep -o '<img src="[^"]*"' "$log.dom" | sed 's/<img src="//; s/"$//')
if (( n_img == 0 )); then
    echo "FAIL: the rendered page has no images" >&2
    exit 1
fi

# 3. the screenshot
if [[ ! -s $shot ]]; then
    echo "FAIL: no screenshot written" >&2; exit 1
fi
size=$(stat -c %s "$shot")
if (( size < 20000 )); then
    echo "FAIL: screenshot is only $size bytes (blank page?)" >&2; exit 1
fi
echo "OK: $page rendered, $n_img images, no console errors; screenshot $shot ($size bytes)"
