#!/usr/bin/env bash
# graspvision locate: bad input gives a clear error or a negative result, never a 3D point (issue 5).
set -u
GV="$1"
S="${GV_OPENCV_SAMPLES:-/usr/share/doc/opencv-doc/examples/data}"
RIG="${GRASPVISION_DATA:-$(dirname "$0")/../../data}/rigs/stereo_800x600.yaml"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

"$GV" library add --library "$tmp/lib" --name box --image "$S/box.png" --keypoints-px 262,118,64,104 \
  --size-mm 130,89.5 > /dev/null 2>&1 || fail "library add exit $?"
# 800x600 images without the tool (the box sample scaled; the tool is another picture).
python3 - "$tmp" <<'PY' || fail "could not make test images"
import sys, zlib, struct
def png(path, w, h, v):
    raw = b''.join(b'\x00' + bytes([(x * 7 + y * 3 + v) % 256 for x in range(w)]) for y in range(h))
    def chunk(t, d): return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
    open(path, 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 0, 0, 0, 0))
                           + chunk(b'IDAT', zlib.compress(raw)) + chunk(b'IEND', b''))
png(sys.argv[1] + '/l.png', 800, 600, 0); png(sys.argv[1] + '/r.png', 800, 600, 9)
png(sys.argv[1] + '/small.png', 640, 480, 0)
PY

# Not in the images: negative result, exit 1, JSON with found=false and no 3D point.
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --json \
  --draw "$tmp/draw.png" > "$tmp/out.json" 2> /dev/null; rc=$?
[ $rc -eq 1 ] || fail "tool absent: exit $rc, want 1"
jq -e '.found == false and .grasp_point_mm == null and .k1_mm == null and (.reason | length) > 0
       and .keypoints_on_markers == [false, false] and .transfer_refit_on_markers == [false, false]
       and .keypoint_distance_mm == null' "$tmp/out.json" \
  > /dev/null || fail "tool absent JSON: $(head -c 400 "$tmp/out.json")"
[ -s "$tmp/draw.png" ] || fail "--draw wrote nothing"
# No retry by default; --retry matches both missed views a second time, reference-to-scene, and
# still finds nothing.
jq -e '.retried_reference_to_scene == {"left": false, "right": false}' "$tmp/out.json" > /dev/null \
  || fail "retry flags: $(jq -c '.retried_reference_to_scene' "$tmp/out.json")"
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --json --retry \
  > "$tmp/retry.json" 2> /dev/null; rc=$?
[ $rc -eq 1 ] || fail "--retry, tool absent: exit $rc, want 1"
jq -e '.found == false and .grasp_point_mm == null and .retried_reference_to_scene == {"left": true, "right": true}' \
  "$tmp/retry.json" > /dev/null || fail "--retry JSON: $(jq -c '{found, retried_reference_to_scene}' "$tmp/retry.json")"
# The recognition's second pass runs on both views (nothing found by the first); --no-second-pass
# leaves it out.
jq -e '.left.second_pass == true and .right.second_pass == true' "$tmp/out.json" > /dev/null \
  || fail "second pass flags: $(jq -c '{l: .left.second_pass, r: .right.second_pass}' "$tmp/out.json")"
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --json --no-second-pass \
  > "$tmp/single.json" 2> /dev/null; rc=$?
[ $rc -eq 1 ] || fail "--no-second-pass, tool absent: exit $rc, want 1"
jq -e '.found == false and .left.second_pass == false and .right.second_pass == false' "$tmp/single.json" \
  > /dev/null || fail "--no-second-pass JSON: $(jq -c '{found, l: .left.second_pass}' "$tmp/single.json")"
# The box has no markers: no marker pass on either view, with or without --no-marker-pass.
jq -e '.left.marker_pass == false and .right.marker_pass == false' "$tmp/out.json" > /dev/null \
  || fail "marker pass flags: $(jq -c '{l: .left.marker_pass, r: .right.marker_pass}' "$tmp/out.json")"
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --json --no-marker-pass \
  > /dev/null 2>&1; rc=$?
[ $rc -eq 1 ] || fail "--no-marker-pass, tool absent: exit $rc, want 1"
# Not located by the images' own recognitions: each borrowed the other's carried matches (none
# found the tool), no one-view result; --no-shared-matches and --no-one-view leave both out.
jq -e '.shared_matches == true and .one_view == null and .left.borrowed_matches == 0' "$tmp/out.json" > /dev/null \
  || fail "shared matches: $(jq -c '{shared_matches, one_view, b: .left.borrowed_matches}' "$tmp/out.json")"
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --json \
  --no-shared-matches --no-one-view > "$tmp/own.json" 2> /dev/null; rc=$?
[ $rc -eq 1 ] || fail "--no-shared-matches, tool absent: exit $rc, want 1"
jq -e '.found == false and .shared_matches == false and .one_view == null' "$tmp/own.json" > /dev/null \
  || fail "--no-shared-matches JSON: $(jq -c '{found, shared_matches, one_view}' "$tmp/own.json")"
# The box has no markers: the steps from both images' markers alone and from one marker and the
# matches run and say why they cannot; --no-markers-alone leaves the first out.
jq -e '.markers_alone == false and .marker_edge_support == null and .marker_background_support == null and
       has("marker_background_support") and .one_marker == null and
       (.reason | contains("from both images\u0027 markers alone: the reference has no marker under k1")) and
       (.reason | contains("from one marker and the matches: the reference has no marker under either key point"))' \
  "$tmp/out.json" > /dev/null || fail "markers alone: $(jq -c '{markers_alone, reason}' "$tmp/out.json")"
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --json \
  --no-markers-alone > "$tmp/nm.json" 2> /dev/null; rc=$?
[ $rc -eq 1 ] || fail "--no-markers-alone, tool absent: exit $rc, want 1"
jq -e '.found == false and .markers_alone == false and (.reason | contains("markers alone") | not)' "$tmp/nm.json" \
  > /dev/null || fail "--no-markers-alone JSON: $(jq -c '{found, reason}' "$tmp/nm.json")"
# Image size not matching the rig: bad input, exit 3, message names the file.
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/small.png" --right "$tmp/r.png" 2> "$tmp/err"; rc=$?
[ $rc -eq 3 ] || fail "size mismatch: exit $rc, want 3"
grep -q "small.png" "$tmp/err" || fail "size mismatch message does not name the file: $(cat "$tmp/err")"
# Tool not in the library: usage error, exit 2.
"$GV" locate --library "$tmp/lib" --tool hammer --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" \
  2> "$tmp/err"; rc=$?
[ $rc -eq 2 ] || fail "unknown tool: exit $rc, want 2"
# A rig with a non-finite field: exit 3 naming the field.
sed 's/-1.1986758083580247e+02/.nan/' "$RIG" > "$tmp/bad_rig.yaml"
"$GV" locate --library "$tmp/lib" --stereo "$tmp/bad_rig.yaml" --left "$tmp/l.png" --right "$tmp/r.png" \
  2> "$tmp/err"; rc=$?
[ $rc -eq 3 ] || fail "bad rig: exit $rc, want 3"
grep -q "T" "$tmp/err" || fail "bad rig message: $(cat "$tmp/err")"
# Bad transfer model name.
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --transfer-model x \
  2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "bad --transfer-model: exit $rc, want 2"
# A length tolerance outside [0, 1): usage error naming the option's field.
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --max-length-error 1.5 \
  2> "$tmp/err"; rc=$?
[ $rc -eq 2 ] || fail "bad --max-length-error: exit $rc, want 2"
grep -q "max_length_error" "$tmp/err" || fail "bad --max-length-error message: $(cat "$tmp/err")"
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --min-scope-confidence 1 \
  2> "$tmp/err"; rc=$?
[ $rc -eq 2 ] || fail "bad --min-scope-confidence: exit $rc, want 2"
grep -q "min_scope_confidence" "$tmp/err" || fail "bad --min-scope-confidence message: $(cat "$tmp/err")"
"$GV" locate --library "$tmp/lib" --stereo "$RIG" --left "$tmp/l.png" --right "$tmp/r.png" --marker-partner-radii -1 \
  2> "$tmp/err"; rc=$?
[ $rc -eq 2 ] || fail "bad --marker-partner-radii: exit $rc, want 2"
grep -q "marker_partner_radii" "$tmp/err" || fail "bad --marker-partner-radii message: $(cat "$tmp/err")"
echo "locate CLI: ok"
