#!/usr/bin/env bash
# graspvision tag (issue 6): a simulated 25 mm tag36h11 at 300 mm, JSON shape, --draw, no tag, errors.
set -u
GV="$1"
D="${GRASPVISION_DATA:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

"$GV" sim --scene "$D/scenes/mono_tag.yaml" --out "$tmp/sim" > /dev/null 2>&1 || fail "sim exit $?"
"$GV" tag --image "$tmp/sim/image.png" --camera "$D/cameras/mono_640x480.yaml" --family tag36h11 --size-mm 25 \
  --clahe --draw "$tmp/draw.png" --json > "$tmp/tag.json" 2> "$tmp/err" || fail "tag exit $?: $(cat "$tmp/err")"
# The scene puts the tag at (12, -8, 300) mm. The camera file declares the simulator's gamma 2.2
# response, so the corners are refined in linear light (without that the blurred, gamma-encoded
# edges sit ~0.5 px inside the true corners and the tag reads ~5.5 mm farther); measured z 299.95.
jq -e --slurpfile truth "$tmp/sim/truth.json" '
  (.tags | length) == 1 and .tags[0].id == 0 and .tags[0].family == "tag36h11" and .tags[0].hamming == 0
  and (.tags[0].corners_px | length) == 4 and .tags[0].reprojection_rmse_px < 0.2
  and .tags[0].ambiguity_ratio < 0.5 and .tags[0].alternative.reprojection_rmse_px > .tags[0].reprojection_rmse_px
  and ((.tags[0].cam_from_tag.t_mm[0] - 12) | fabs) < 1 and ((.tags[0].cam_from_tag.t_mm[1] + 8) | fabs) < 1
  and ((.tags[0].cam_from_tag.t_mm[2] - 300) | fabs) < 1
  and ((.tags[0].cam_from_tag.R[0][0] - $truth[0].image.objects[0].cam_from_object.R[0][0]) | fabs) < 0.01
  and ((.tags[0].cam_from_tag.R[2][2] - $truth[0].image.objects[0].cam_from_object.R[2][2]) | fabs) < 0.01
  and (.tags[0].cam_from_tag.quaternion_xyzw | length) == 4 and .time_ms > 0' "$tmp/tag.json" > /dev/null \
  || fail "tag JSON: $(cat "$tmp/tag.json")"
[ -s "$tmp/draw.png" ] || fail "--draw wrote nothing"
"$GV" tag --image "$tmp/sim/image.png" --camera "$D/cameras/mono_640x480.yaml" --size-mm 25 --denoise \
  > "$tmp/human.txt" 2> /dev/null || fail "human mode exit $?"
grep -q "tag36h11 id 0" "$tmp/human.txt" || fail "human summary: $(cat "$tmp/human.txt")"

# No tag of that family: tags [] and exit 1.
"$GV" tag --image "$tmp/sim/image.png" --camera "$D/cameras/mono_640x480.yaml" --family tag16h5 --size-mm 25 \
  --json > "$tmp/none.json" 2> /dev/null; rc=$?
[ $rc -eq 1 ] || fail "no tag: exit $rc, want 1"
jq -e '.tags == []' "$tmp/none.json" > /dev/null || fail "no tag JSON: $(cat "$tmp/none.json")"
# Errors: unknown family and bad size are usage (2); a missing image is bad input (3).
"$GV" tag --image "$tmp/sim/image.png" --camera "$D/cameras/mono_640x480.yaml" --family tag99 --size-mm 25 \
  2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "unknown family: exit $rc, want 2"
"$GV" tag --image "$tmp/sim/image.png" --camera "$D/cameras/mono_640x480.yaml" --size-mm -1 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "negative size: exit $rc, want 2"
"$GV" tag --image "$tmp/nothing.png" --camera "$D/cameras/mono_640x480.yaml" --size-mm 25 2> /dev/null; rc=$?
[ $rc -eq 3 ] || fail "missing image: exit $rc, want 3"
echo "tag CLI: ok"
