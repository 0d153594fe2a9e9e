#!/usr/bin/env bash
# The CLI contract of issue #2: help table, version, exit codes, one-line errors, --json.
set -u
GV="$1"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

"$GV" --help > "$tmp/help" || fail "--help exit $?"
grep -q "inspect" "$tmp/help" || fail "--help does not list inspect"
grep -q "Exit codes" "$tmp/help" || fail "--help does not document exit codes"
"$GV" --version | grep -qE '^graspvision [0-9]+\.[0-9]+\.[0-9]+$' || fail "--version"

"$GV" no-such-command 2> "$tmp/err"; rc=$?
[ $rc -eq 2 ] || fail "unknown command exit $rc, want 2"
[ "$(wc -l < "$tmp/err")" -eq 1 ] || fail "unknown command: error is not one line"

"$GV" inspect --no-such-flag x 2> "$tmp/err"; rc=$?
[ $rc -eq 2 ] || fail "unknown flag exit $rc, want 2"

"$GV" inspect "$tmp/missing.yaml" 2> "$tmp/err"; rc=$?
[ $rc -eq 3 ] || fail "missing file exit $rc, want 3"
[ "$(wc -l < "$tmp/err")" -eq 1 ] || fail "missing file: error is not one line"
grep -q "missing.yaml" "$tmp/err" || fail "missing file: message does not name the file"

printf '%%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n' > "$tmp/cam.yaml"
"$GV" inspect "$tmp/cam.yaml" 2> "$tmp/err"; rc=$?
[ $rc -eq 3 ] || fail "camera without camera_matrix exit $rc, want 3"
grep -q "camera_matrix" "$tmp/err" || fail "message does not name the missing field"

for f in "$GRASPVISION_DATA"/cameras/*.yaml "$GRASPVISION_DATA"/rigs/*.yaml; do
  [ -f "$f" ] || continue
  "$GV" inspect --json "$f" > "$tmp/out.json" || fail "inspect $f exit $?"
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['kind'] in ('camera','stereo_rig')" "$tmp/out.json" \
    || fail "inspect --json $f is not one JSON document"
done
echo "foundation CLI: ok"
