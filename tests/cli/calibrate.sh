#!/usr/bin/env bash
# graspvision calibrate camera / stereo on OpenCV's 13 real chessboard pairs (issue 5).
set -u
GV="$1"
S="${GV_OPENCV_SAMPLES:-/usr/share/doc/opencv-doc/examples/data}"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

"$GV" calibrate camera --images "$S/left[01]*.jpg" --board 9x6 --square-mm 25 -o "$tmp/cam.yaml" --json \
  > "$tmp/cam.json" 2> "$tmp/cam.err" || fail "calibrate camera exit $?"
[ "$(grep -c '^\[' "$tmp/cam.err")" -eq 13 ] || fail "expected 13 progress lines on stderr"
jq -e '.success and .rms_px < 0.25 and .rms_px > 0.15 and .views_used == 13 and (.K | length) == 3' \
  "$tmp/cam.json" > /dev/null || fail "calibrate camera JSON: $(cat "$tmp/cam.json")"
"$GV" inspect --json "$tmp/cam.yaml" | jq -e '.kind == "camera"' > /dev/null || fail "cam.yaml does not load"
grep -q "rms_px" "$tmp/cam.yaml" || fail "cam.yaml has no rms_px"

"$GV" calibrate stereo --left "$S/left[01]*.jpg" --right "$S/right[01]*.jpg" --board 9x6 --square-mm 25 \
  -o "$tmp/rig.yaml" --json > "$tmp/rig.json" 2> /dev/null || fail "calibrate stereo exit $?"
jq -e '.success and .rms_px < 0.25 and .views_used == 13 and .baseline_mm > 75 and .baseline_mm < 90' \
  "$tmp/rig.json" > /dev/null || fail "calibrate stereo JSON: $(cat "$tmp/rig.json")"
"$GV" inspect --json "$tmp/rig.yaml" | jq -e '.kind == "stereo_rig"' > /dev/null || fail "rig.yaml does not load"
"$GV" calibrate stereo --left "$S/left[01]*.jpg" --right "$S/right[01]*.jpg" -o "$tmp/rig2.yaml" \
  --drop-outliers > "$tmp/human.txt" 2> /dev/null || fail "calibrate stereo (human) exit $?"
grep -q "baseline" "$tmp/human.txt" || fail "human summary has no baseline"

# A board image set where the board is never found: a negative result, nothing written.
"$GV" calibrate camera --images "$S/aero*.jpg" -o "$tmp/none.yaml" > /dev/null 2>&1; rc=$?
[ $rc -eq 1 ] || fail "no boards: exit $rc, want 1"
[ ! -e "$tmp/none.yaml" ] || fail "no boards: a file was written"
# Usage errors.
"$GV" calibrate camera --images "$tmp/nothing*.png" -o "$tmp/x.yaml" 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "empty glob: exit $rc, want 2"
"$GV" calibrate camera --images "$S/left0*.jpg" --board 9by6 -o "$tmp/x.yaml" 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "bad --board: exit $rc, want 2"
"$GV" calibrate stereo --left "$S/left0*.jpg" --right "$S/right1*.jpg" -o "$tmp/x.yaml" 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "unpaired lists: exit $rc, want 2"
echo "calibrate CLI: ok"
