#!/usr/bin/env bash
# graspvision recognize, the edge pass and the edge check (docs/recognition.md step 8) on rendered
# scenes of the embedded wrench through the 640x480 camera (f = 600 px): the library entry is made
# as the demo makes it (a frontal `sim` capture, key points from the markers).
#   - 520 mm away, tilted 62 deg, dim lamp: the passes before find nothing; from the two markers
#     and the edges the key points land on the truth. --no-edge-pass: not found (exit 1).
#   - tilted 55 deg: the passes before report the wrench with its key points ~27 px off (a weak
#     consensus under strong perspective); the edge check replaces that result. --no-edge-check
#     keeps the wrong one.
# The scenes were chosen on the mip texture filter (the simulator's default until 2026-12-18); on
# the sharper area filter the passes before do better on them, and the steps tested have no work.
set -u
GV="$1"
D="$GRASPVISION_DATA"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
# The demo's reference scene (data/scenes/reference_wrench.yaml), on the mip filter.
cat > "$tmp/reference.yaml" <<YAML
%YAML:1.0
---
camera: "$D/cameras/reference_600x160.yaml"
background: "$D/backdrops/plain_grey.png"
objects:
  - name: "wrench"
    position_mm: [0.0, 0.0, 500.0]
    euler_zyx_deg: [0.0, 0.0, 0.0]
conditions:
  illumination_level: 3
  noise_sigma: 0.0
  seed: 7
  texture_filter: mip
YAML
"$GV" sim --scene "$tmp/reference.yaml" --camera "$D/cameras/reference_600x160.yaml" --out "$tmp/ref" \
  > /dev/null 2>&1 || fail "sim reference exit $?"
"$GV" library add --library "$tmp/lib" --name wrench --image "$tmp/ref/image.png" --size-mm 300,80 > /dev/null 2>&1 \
  || fail "library add exit $?"
scene() {  # tilt_deg -> $tmp/s<tilt>/image.png and truth.json
  cat > "$tmp/s$1.yaml" <<YAML
%YAML:1.0
---
camera: "$D/cameras/mono_640x480.yaml"
objects:
  - name: "wrench"
    position_mm: [0.0, 0.0, 520.0]
    euler_zyx_deg: [20.0, $1.0, 0.0]
conditions:
  illumination_level: 1
  noise_sigma: 2.0
  seed: 5
  texture_filter: mip
YAML
  "$GV" sim --scene "$tmp/s$1.yaml" --camera "$D/cameras/mono_640x480.yaml" --out "$tmp/s$1" > /dev/null 2>&1 \
    || fail "sim tilt $1 exit $?"
}
# Prints the larger key-point distance from the truth (px); asserts the given JSON fields.
check() {  # json truth python-assertion
  python3 - "$1" "$2" "$3" <<'PY'
import json, math, sys
r = json.load(open(sys.argv[1]))["tools"][0]
t = json.load(open(sys.argv[2]))["image"]["objects"][0]["keypoints_px"]
err = max(math.dist(a, b) for a, b in zip(t, r["keypoints_px"])) if r["found"] else float("nan")
assert eval(sys.argv[3]), (sys.argv[3], {k: r[k] for k in ("found", "reason", "inliers", "model", "edge_pass",
                                                             "edge_verified", "edge_check", "edge_support")}, err)
print("%.2f" % err)
PY
}

scene 62
"$GV" recognize --library "$tmp/lib" --image "$tmp/s62/image.png" --json > "$tmp/a.json" 2> /dev/null; rc=$?
[ $rc -eq 0 ] || fail "tilt 62: exit $rc, want 0"
e=$(check "$tmp/a.json" "$tmp/s62/truth.json" \
  'r["found"] and r["edge_pass"] and r["edge_verified"] and r["anchored_on_markers"] and r["one_marker"] is None and r["edge_support"] >= 0.6 and r["model"] == "homography" and err < 1.0') \
  || fail "tilt 62 edge pass"
"$GV" recognize --library "$tmp/lib" --image "$tmp/s62/image.png" | grep -q "from the markers and edges" \
  || fail "tilt 62: the summary does not say how it was found"
"$GV" recognize --library "$tmp/lib" --image "$tmp/s62/image.png" --no-edge-pass --json > "$tmp/b.json" 2> /dev/null; rc=$?
[ $rc -eq 1 ] || fail "tilt 62 --no-edge-pass: exit $rc, want 1 (not found)"
check "$tmp/b.json" "$tmp/s62/truth.json" 'not r["found"] and not r["edge_pass"]' > /dev/null \
  || fail "tilt 62 --no-edge-pass JSON"
echo "tilt 62: edge pass, key points $e px from the truth; not found without it"

scene 55
"$GV" recognize --library "$tmp/lib" --image "$tmp/s55/image.png" --json > "$tmp/c.json" 2> /dev/null; rc=$?
[ $rc -eq 0 ] || fail "tilt 55: exit $rc, want 0"
e=$(check "$tmp/c.json" "$tmp/s55/truth.json" 'r["found"] and r["edge_check"] and r["edge_verified"] and err < 1.0') \
  || fail "tilt 55 edge check"
"$GV" recognize --library "$tmp/lib" --image "$tmp/s55/image.png" --no-edge-check --json > "$tmp/d.json" \
  2> /dev/null || fail "tilt 55 --no-edge-check exit $?"
w=$(check "$tmp/d.json" "$tmp/s55/truth.json" 'r["found"] and not r["edge_check"] and not r["edge_verified"] and r["inliers"] < 20 and err > 10') \
  || fail "tilt 55 --no-edge-check: the weak result was expected to be off"
# That weak result's key points move by less than 15 px when one inlier is left out, so the
# decision's leave-one-out check keeps it too; --no-leave-one-out gives the same record.
"$GV" recognize --library "$tmp/lib" --image "$tmp/s55/image.png" --no-edge-check --no-leave-one-out --json \
  > "$tmp/e.json" 2> /dev/null || fail "tilt 55 --no-leave-one-out exit $?"
python3 -c 'import json,sys; a,b=(json.load(open(f))["tools"][0] for f in sys.argv[1:]); a.pop("time_ms"); b.pop("time_ms"); sys.exit(a != b)' \
  "$tmp/d.json" "$tmp/e.json" || fail "tilt 55 --no-leave-one-out: the record differs"
echo "tilt 55: the weak result ($w px off) replaced by the edge check ($e px)"
