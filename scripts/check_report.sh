#!/usr/bin/env bash
# Renders a `wmr report` page in headless Chromium and checks what a reader would see:
# a screenshot of non-trivial size, no console errors, and exactly the expected sections
# in the DOM: by default those of a sweep's report; SECTIONS lists them otherwise (a
# worst-case table's report: overview,worst-case,parameters,heatmaps).
#
#   scripts/check_report.sh REPORT.html [SCREENSHOT.png] [SECTIONS]
#
# Installs Debian's chromium when it is missing (needs root, as in CI).
set -euo pipefail

report=${1:?usage: scripts/check_report.sh REPORT.html [SCREENSHOT.png] [SECTIONS]}
shot=${2:-${report%.html}.png}
IFS=, read -r -a sections <<<"${3:-overview,paper-table,paper-table-post,parameters,heatmaps,fault-response,runs}"

browser=""
for name in chromium chromium-browser; do
    if command -v "$name" >/dev/null 2>&1; then
        browser=$name
        break
    fi
done
if [[ -z $browser ]]; then
    echo "chromium is missing; installing it with apt-get"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq chromium >/dev/null
    browser=chromium
fi
"$browser" --version

url="file://$(realpath "$report")"
profile=$(mktemp -d)
log=$(mktemp)
dom=$(mktemp)
trap 'rm -rf "$profile" "$log" "$dom"' EXIT
flags=(--headless --no-sandbox --disable-gpu --disable-background-networking --disable-component-update
    --disable-sync --no-first-run --hide-scrollbars --user-data-dir="$profile")

rm -f "$shot"
timeout 120 "$browser" "${flags[@]}" --screenshot="$shot" --window-size=1400,4000 "$url" >/dev/null 2>&1 || true
timeout 120 "$browser" "${flags[@]}" --enable-logging=stderr --v=0 --dump-dom "$url" >"$dom" 2>"$log" || true

failed=0
if [[ ! -s $shot ]]; then
    echo "FAIL: no screenshot"
    failed=1
else
    size=$(stat -c %s "$shot")
    if ((size < 50000)); then
        echo "FAIL: screenshot $shot is only $size bytes"
        failed=1
    else
        echo "ok: screenshot $shot ($size bytes)"
    fi
fi
if grep -E 'INFO:CONSOLE|Uncaught|ERR_FILE_NOT_FOUND' "$log" >/dev/null; then
    echo "FAIL: console errors:"
    grep -E 'INFO:CONSOLE|Uncaught|ERR_FILE_NOT_FOUND' "$log" | head -20
    failed=1
else
    echo "ok: no console errors"
fi
for id in "${sections[@]}"; do
    if ! grep -q "<section id=\"$id\"" "$dom"; then
        echo "FAIL: section #$id missing from the rendered DOM"
        failed=1
    fi
done
for id in $(grep -o '<section id="[^"]*"' "$dom" | cut -d'"' -f2); do
    if [[ " ${sections[*]} " != *" $id "* ]]; then
        echo "FAIL: section #$id in the rendered DOM is not one of: ${sections[*]}"
        failed=1
    fi
done
svgs=$(grep -o '<svg' "$dom" | wc -l)
if ((svgs < 1)); then
    echo "FAIL: no figure in the rendered DOM"
    failed=1
fi
if ((failed)); then
    exit 1
fi
echo "ok: all ${#sections[@]} sections and $svgs figures in the rendered DOM"
