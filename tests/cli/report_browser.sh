#!/usr/bin/env bash
# A bench report opened in headless Chromium (issue 8): screenshot taken, every plot decoded.
set -u
GV="$1"
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
"$GV" bench ik --quick --out "$tmp/ik" --json > "$tmp/ik.json" 2> /dev/null || fail "bench ik --quick exit $?"
plots=$(jq '.plots | length' "$tmp/ik.json")
[ "$plots" -ge 1 ] || fail "bench ik wrote no plots"
"$ROOT/scripts/check_report.sh" "$tmp/ik/report.html" "$tmp/shot.png" "$plots" || fail "browser check"
[ "$(head -c 4 "$tmp/shot.png" | tail -c 3)" = "PNG" ] || fail "screenshot is not a PNG"
[ "$(stat -c %s "$tmp/shot.png")" -gt 20000 ] || fail "screenshot is suspiciously small"
echo "report in chromium: ok ($plots plots)"
