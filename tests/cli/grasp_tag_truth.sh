#!/usr/bin/env bash
# graspvision grasp tag against the simulator's ground truth (issue 7): the demo scene
# (data/scenes/mono_tag.yaml, a 25 mm tag36h11 at 300 mm) and the demo eye-to-hand calibration.
# Truth: the tag's cam_from_object from truth.json composed with base_from_cam read from the
# hand-eye file here (not from graspvision's output). Checked: the tag in base and the gripper
# position FK(joints) within 0.5 mm of it (measured 0.026 mm; issue 7 asks for 2 mm), also with an
# approach offset (then the gripper must stop that far before the true tag, along its true
# normal); --response linear brings back the gamma bias (measured 1.97 mm with the simulator's area
# texture filter, 5.53 mm with the blurrier mip filter before 2026-12-18: the bias grows with the
# edges' blur; the camera file says gamma 2.2, as the simulator encodes). Needs python3 and jq.
set -u
GV="$1"
D="${GRASPVISION_DATA:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
HE="$D/handeye/demo_eye_to_hand.yaml"
CAM="$D/cameras/mono_640x480.yaml"

"$GV" sim --scene "$D/scenes/mono_tag.yaml" --camera "$CAM" --out "$tmp/sim" > /dev/null 2>&1 || fail "sim exit $?"
grasp() {  # grasp <json out> [extra options...]
  local out="$1"; shift
  "$GV" grasp tag --image "$tmp/sim/image.png" --camera "$CAM" --size-mm 25 --handeye "$HE" --arm paper_5dof \
    --json "$@" > "$out" 2> "$tmp/err" || fail "grasp tag $* exit $?: $(cat "$tmp/err")"
}
grasp "$tmp/g.json"
grasp "$tmp/g_approach.json" --approach-mm 30
grasp "$tmp/g_linear.json" --response linear
grasp "$tmp/g_gamma.json" --gamma 2.2

# check <grasp json> <approach mm> <max tag error mm> <min tag error mm>: prints the errors.
check() {
  python3 - "$HE" "$tmp/sim/truth.json" "$@" <<'PY'
import json, math, re, sys
he_path, truth_path, grasp_path = sys.argv[1:4]
approach, max_err, min_err = map(float, sys.argv[4:7])
text = open(he_path).read()
m = re.search(r"base_from_cam:.*?data:\s*\[([^\]]*)\]", text, re.S)
v = [float(x) for x in m.group(1).replace("\n", " ").split(",")]
R_bc = [v[0:3], v[4:7], v[8:11]]
t_bc = [v[3], v[7], v[11]]
obj = json.load(open(truth_path))["image"]["objects"][0]
assert obj["name"] == "tag:tag36h11:0", obj["name"]
R_ct, t_ct = obj["cam_from_object"]["R"], obj["cam_from_object"]["t_mm"]
mul = lambda A, x: [sum(A[i][j] * x[j] for j in range(3)) for i in range(3)]
tag_in_base = [a + b for a, b in zip(mul(R_bc, t_ct), t_bc)]
normal_in_base = mul(R_bc, [R_ct[i][2] for i in range(3)])  # tag z: into the tag, away from the camera
want_gripper = [p - approach * n for p, n in zip(tag_in_base, normal_in_base)]
g = json.load(open(grasp_path))
errors = []
if not (g["found"] and g["reachable"]):
    errors.append("not found/reachable: %s" % g.get("reason"))
# graspvision read the same hand-eye file.
bc = g["base_from_cam"]
if max(abs(bc["t_mm"][i] - t_bc[i]) for i in range(3)) > 1e-6 or \
   max(abs(bc["R"][i][j] - R_bc[i][j]) for i in range(3) for j in range(3)) > 1e-9:
    errors.append("base_from_cam differs from %s" % he_path)
e_tag = math.dist(g["base_from_target"]["t_mm"], tag_in_base)
e_fk = math.dist(g["base_from_grasp"]["t_mm"], want_gripper)  # FK(joints)
e_ik = math.dist(g["base_from_grasp"]["t_mm"], g["grasp_in_base_mm"])
print("approach %.0f mm, response %s: tag in base error %.3f mm, gripper FK(joints) error %.3f mm (IK %.4f mm)"
      % (approach, g["tag"]["response"], e_tag, e_fk, e_ik))
if e_ik > 0.05: errors.append("FK(joints) is %.3f mm from the IK target" % e_ik)
if not e_tag < max_err: errors.append("tag in base %.3f mm from the truth, want < %g" % (e_tag, max_err))
if not e_fk < max_err: errors.append("gripper %.3f mm from where it should be, want < %g" % (e_fk, max_err))
if not e_tag > min_err: errors.append("tag in base %.3f mm from the truth, want > %g" % (e_tag, min_err))
if errors:
    print("; ".join(errors), file=sys.stderr)
    sys.exit(1)
PY
}
check "$tmp/g.json" 0 0.5 0 || fail "grasp tag vs truth: $(cat "$tmp/g.json")"
check "$tmp/g_approach.json" 30 0.5 0 || fail "grasp tag --approach-mm 30 vs truth"
check "$tmp/g_gamma.json" 0 0.5 0 || fail "grasp tag --gamma 2.2 vs truth"
# Read as linear, the encoded edges shrink the tag (1.97 mm too far, measured).
check "$tmp/g_linear.json" 0 100 1 || fail "grasp tag --response linear: the gamma bias is gone?"
jq -e '.tag.response == "gamma 2.2"' "$tmp/g.json" > /dev/null || fail "response not reported"
jq -e '.tag.response == "linear"' "$tmp/g_linear.json" > /dev/null || fail "--response linear not reported"

# graspvision tag takes the same override; bad values are usage errors (exit 2).
"$GV" tag --image "$tmp/sim/image.png" --camera "$CAM" --size-mm 25 --response srgb --json > "$tmp/t.json" \
  2> /dev/null || fail "tag --response srgb exit $?"
jq -e '.response == "srgb" and (.tags | length) == 1' "$tmp/t.json" > /dev/null || fail "tag --response srgb JSON"
"$GV" tag --image "$tmp/sim/image.png" --camera "$CAM" --size-mm 25 --response log 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "--response log: exit $rc, want 2"
"$GV" tag --image "$tmp/sim/image.png" --camera "$CAM" --size-mm 25 --response srgb --gamma 2 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "--response srgb --gamma 2: exit $rc, want 2"
"$GV" grasp tag --image "$tmp/sim/image.png" --camera "$CAM" --size-mm 25 --handeye "$HE" --gamma 0 \
  2> /dev/null > /dev/null; rc=$?
[ $rc -eq 2 ] || fail "grasp tag --gamma 0: exit $rc, want 2"
echo "grasp tag vs truth: ok"
