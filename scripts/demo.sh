#!/usr/bin/env bash
# The end-to-end demo on the embedded default data (make demo). Argument 1: the graspvision binary.
#   A. renders a stereo scene with the wrench under sunlight and an occluding awl, builds the tool
#      library from a frontal reference capture, locates the wrench and prints its grasp pose next
#      to the simulator's ground truth;
#   B. renders a tag scene and prints the joint angles of the paper's 5-DOF arm for grasping it.
# Pictures, JSON and a short report are written to demo-out/ (or $DEMO_OUT).
set -euo pipefail
GV="$(realpath "${1:-build/graspvision}")"
cd "$(dirname "$0")/.."
export GRASPVISION_DATA="$PWD/data"
OUT="${DEMO_OUT:-demo-out}"
rm -rf "$OUT"; mkdir -p "$OUT"
report="$OUT/report.md"
echo "# graspvision demo" > "$report"

echo "== A. stereo tool localization (paper A)"
"$GV" sim --export-tools "$OUT/tools" > /dev/null  # the embedded tools' sizes and key points (tools.json)
"$GV" sim --scene data/scenes/reference_wrench.yaml --camera data/cameras/reference_600x160.yaml --out "$OUT/reference"
"$GV" library add --library "$OUT/library" --name wrench --image "$OUT/reference/image.png" --size-mm 300,80
"$GV" sim --scene data/scenes/stereo_wrench.yaml --stereo data/rigs/stereo_800x600.yaml --out "$OUT/stereo"
set +e
"$GV" locate --library "$OUT/library" --tool wrench --stereo data/rigs/stereo_800x600.yaml \
  --left "$OUT/stereo/left.png" --right "$OUT/stereo/right.png" --scene-tilts 1 --draw "$OUT/locate.png" --json > "$OUT/locate.json"
rc=$?
set -e
python3 - "$OUT/locate.json" "$OUT/stereo/truth.json" "$OUT/tools/tools.json" "$rc" <<'PY' | tee -a "$report"
import json, sys, math
loc = json.load(open(sys.argv[1])); truth = json.load(open(sys.argv[2])); tools = json.load(open(sys.argv[3]))
w = tools["wrench"]; s = w["mm_per_px"]; W, H = w["size_mm"]
obj = next(o for o in truth["left"]["objects"] if o["name"] == "wrench")
R = obj["cam_from_object"]["R"]; t = obj["cam_from_object"]["t_mm"]
def to_cam(u, v):
    p = [(u + 0.5) * s - W / 2, (v + 0.5) * s - H / 2, 0.0]
    return [sum(R[i][j] * p[j] for j in range(3)) + t[i] for i in range(3)]
k1, k2 = (to_cam(*k) for k in w["keypoints_px"])
true_grasp = [(a + b) / 2 for a, b in zip(k1, k2)]
fmt = lambda v: "(" + ", ".join("%.2f" % x for x in v) + ")"
print("\n## A. Wrench located in the stereo pair\n")
if not loc.get("found"):
    print("not located (exit %s): %s" % (sys.argv[4], loc.get("reason")))
else:
    g = loc["grasp_point_mm"]
    err = math.dist(g, true_grasp)
    print("grasp point   %s mm (left camera)" % fmt(g))
    print("ground truth  %s mm, error %.2f mm" % (fmt(true_grasp), err))
    print("orientation   Euler Z-Y-X %s deg, sigma %.2f mm / %.2f deg" % (fmt(loc["euler_zyx_deg"]),
          loc["sigma"]["position_mm"], loc["sigma"]["rotation_deg"]))
    print("grasp scope   radius %.1f mm, height %.1f mm" % (loc["scope"]["radius_mm"], loc["scope"]["height_mm"]))
PY

echo "== B. monocular tag grasp (paper B)"
"$GV" sim --scene data/scenes/mono_tag.yaml --camera data/cameras/mono_640x480.yaml --out "$OUT/tag"
"$GV" tag --image "$OUT/tag/image.png" --camera data/cameras/mono_640x480.yaml --size-mm 25 --draw "$OUT/tag.png" \
  --json > "$OUT/tag.json"
"$GV" grasp tag --image "$OUT/tag/image.png" --camera data/cameras/mono_640x480.yaml --size-mm 25 \
  --handeye data/handeye/demo_eye_to_hand.yaml --arm paper_5dof --json > "$OUT/grasp.json"
python3 - "$OUT/grasp.json" <<'PY' | tee -a "$report"
import json, sys
g = json.load(open(sys.argv[1]))
print("\n## B. Tag grasp with the paper's 5-DOF arm\n")
print("tag in base   (%s) mm (the demo's hand-eye puts the true tag at (240, 60, 40))" %
      ", ".join("%.2f" % x for x in g["base_from_target"]["t_mm"]))
if g["reachable"]:
    print("joints        %s deg, %s joint limits" % (", ".join("%.2f" % x for x in g["joints_deg"]),
          "within" if g["within_limits"] else "OUTSIDE"))
    print("gripper at    (%s) mm = FK(joints)" % ", ".join("%.2f" % x for x in g["base_from_grasp"]["t_mm"]))
else:
    print("unreachable: " + g["reason"])
PY
cat >> "$report" <<EOF

## Files

- reference/image.png: the wrench's frontal reference capture; library/: the tool library
- stereo/left.png, stereo/right.png, stereo/truth.json: the rendered stereo pair and its ground truth
- locate.png: key points, epipolar lines and the grasp cylinder in both images; locate.json: the result
- tag/image.png, tag.png: the tag scene and the detected tag with its axes; grasp.json: every frame of the chain
EOF
echo
echo "demo outputs in $OUT/: report.md, locate.png, tag.png, and the JSON of every step"
