#!/usr/bin/env bash
# graspvision locate, positive path (issue 5): a textured planar tool (OpenCV's box.png printed
# 130 mm wide) rendered 450 mm in front of the default stereo rig, tilted 25 deg, under the
# sunlit level 4. The library entry is the image itself with two key points given; locate must
# find it and put the grasp point within 1.5 mm of the ground truth.
set -u
GV="$1"
D="$GRASPVISION_DATA"
BOX="$GV_OPENCV_SAMPLES/box.png"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/scene.yaml" <<YAML
%YAML:1.0
---
stereo: "$D/rigs/stereo_800x600.yaml"
objects:
  - image: "$BOX"
    size_mm: 130.0
    keypoints_px: [80, 110, 250, 110]
    position_mm: [10.0, -5.0, 450.0]
    euler_zyx_deg: [15.0, 25.0, -10.0]
conditions:
  illumination_level: 4
  noise_sigma: 1.5
  seed: 11
YAML
"$GV" sim --scene "$tmp/scene.yaml" --out "$tmp/s" > /dev/null 2>&1 || fail "sim exit $?"
"$GV" library add --library "$tmp/lib" --name box --image "$BOX" --keypoints-px 80,110,250,110 \
  --size-mm 130,89.51 > /dev/null 2>&1 || fail "library add exit $?"
"$GV" locate --library "$tmp/lib" --tool box --stereo "$D/rigs/stereo_800x600.yaml" --left "$tmp/s/left.png" \
  --right "$tmp/s/right.png" --draw "$tmp/draw.png" --json > "$tmp/loc.json" 2> "$tmp/err"; rc=$?
[ $rc -eq 0 ] || fail "locate exit $rc: $(cat "$tmp/err") $(jq -c '{found, reason}' "$tmp/loc.json" 2>/dev/null)"
[ -s "$tmp/draw.png" ] || fail "--draw wrote nothing"
# Ground truth: the key points' texture pixels through cam_from_object (texel = 130 mm / width).
python3 - "$tmp/loc.json" "$tmp/s/truth.json" <<'PY' || fail "grasp point vs truth"
import json, math, sys
loc = json.load(open(sys.argv[1])); truth = json.load(open(sys.argv[2]))
o = truth["left"]["objects"][0]
R = o["cam_from_object"]["R"]; t = o["cam_from_object"]["t_mm"]
w_px, h_px = 324, 223                      # box.png
s = 130.0 / w_px; W, H = 130.0, h_px * s
def cam(u, v):
    p = [(u + 0.5) * s - W / 2, (v + 0.5) * s - H / 2, 0.0]
    return [sum(R[i][j] * p[j] for j in range(3)) + t[i] for i in range(3)]
k1, k2 = cam(80, 110), cam(250, 110)
g = [(a + b) / 2 for a, b in zip(k1, k2)]
err = math.dist(g, loc["grasp_point_mm"])
print("grasp point error %.3f mm, sigma %.3f mm" % (err, loc["sigma"]["position_mm"]))
assert loc["found"] and err < 1.5, err
assert math.dist(k1, loc["k1_mm"]) < 2.0 and math.dist(k2, loc["k2_mm"]) < 2.0
# box.png has no coloured markers: the key points stay transferred; |K2'K1'| = 170 texels.
assert loc["keypoints_on_markers"] == [False, False], loc["keypoints_on_markers"]
assert loc["transfer_refit_on_markers"] == [False, False], loc["transfer_refit_on_markers"]
assert abs(loc["expected_keypoint_distance_mm"] - 170 * s) < 1e-6, loc["expected_keypoint_distance_mm"]
assert abs(loc["keypoint_distance_mm"] / loc["expected_keypoint_distance_mm"] - 1) < 0.05
# No key point on a marker: K1', K2' from the rigid pose of both views (docs/localization.md step 5).
assert loc["keypoints_from_rigid_pose"] is True and 0 < loc["rigid_rms_px"] <= 1.5, loc["rigid_rms_px"]
# Located by its recognitions, not by the one-marker step (box.png has no markers anyway).
assert "one_marker" in loc and loc["one_marker"] is None, loc.get("one_marker")
PY
# --no-rigid-pose: each image's own transfer, as the paper (and both one-marker steps off: no change).
"$GV" locate --library "$tmp/lib" --tool box --stereo "$D/rigs/stereo_800x600.yaml" --left "$tmp/s/left.png" \
  --right "$tmp/s/right.png" --no-rigid-pose --no-one-marker --no-one-marker-edges --json > "$tmp/loc2.json" 2> "$tmp/err"; rc=$?
[ $rc -eq 0 ] || fail "locate --no-rigid-pose exit $rc: $(cat "$tmp/err")"
python3 - "$tmp/loc.json" "$tmp/loc2.json" <<'PY' || fail "--no-rigid-pose"
import json, math, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert b["found"] and b["keypoints_from_rigid_pose"] is False and b["rigid_rms_px"] is None
d = math.dist(a["grasp_point_mm"], b["grasp_point_mm"])
print("rigid pose vs transfers: grasp points %.3f mm apart" % d)
assert 0 < d < 1.5, d
PY
# --no-jackknife: the rigid pose's covariance as its residuals give it. The jackknife widens the
# covariance only, so the grasp point is the same and its sigma no larger.
"$GV" locate --library "$tmp/lib" --tool box --stereo "$D/rigs/stereo_800x600.yaml" --left "$tmp/s/left.png" \
  --right "$tmp/s/right.png" --no-jackknife --json > "$tmp/loc3.json" 2> "$tmp/err"; rc=$?
[ $rc -eq 0 ] || fail "locate --no-jackknife exit $rc: $(cat "$tmp/err")"
python3 - "$tmp/loc.json" "$tmp/loc3.json" <<'PY' || fail "--no-jackknife"
import json, math, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert b["found"] and b["keypoints_from_rigid_pose"] is True
d = math.dist(a["grasp_point_mm"], b["grasp_point_mm"])
sa, sb = a["sigma"]["position_mm"], b["sigma"]["position_mm"]
print("jackknife on / off: grasp points %.2e mm apart, sigma %.4f / %.4f mm" % (d, sa, sb))
assert d < 1e-9, d
assert sb <= sa + 1e-12, (sa, sb)
PY
echo "locate found: ok"
