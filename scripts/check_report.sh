#!/usr/bin/env bash
# Opens a graspvision HTML report in headless Chromium, takes a screenshot, and checks that every
# embedded plot and picture decoded in the browser (not just that the file exists).
# Usage: scripts/check_report.sh REPORT.html SCREENSHOT.png [MIN_PLOTS]
set -euo pipefail
html="$(realpath "$1")"; shot="$2"; min_plots="${3:-1}"
browser="$(command -v chromium || command -v chromium-browser)" || browser=""
[ -n "$browser" ] || { echo "check_report: chromium is not installed (scripts/setup.sh installs it)" >&2; exit 3; }
profile="$(mktemp -d)"; trap 'rm -rf "$profile"' EXIT
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking
       --disable-component-update --disable-sync --user-data-dir="$profile" --virtual-time-budget=5000)

expected_imgs=$(grep -o '<figure class="[a-z]*"[^>]*><img' "$html" | wc -l)
expected_plots=$(grep -o '<figure class="plot"' "$html" | wc -l)
dom="$("$browser" "${flags[@]}" --dump-dom "file://$html" 2>/dev/null)"
decoded=$(printf '%s' "$dom" | grep -o 'data-images-decoded="[0-9]*"' | grep -o '[0-9]*' || echo 0)
"$browser" "${flags[@]}" --window-size=1100,1400 --screenshot="$(realpath -m "$shot")" "file://$html" >/dev/null 2>&1
[ -s "$shot" ] || { echo "check_report: no screenshot written" >&2; exit 1; }
echo "check_report: $expected_plots plots, $expected_imgs images in page, $decoded decoded by chromium, screenshot $shot"
[ "$expected_plots" -ge "$min_plots" ] || { echo "check_report: page has $expected_plots plots, want >= $min_plots" >&2; exit 1; }
[ "$decoded" -eq "$expected_imgs" ] || { echo "check_report: only $decoded of $expected_imgs images decoded" >&2; exit 1; }
