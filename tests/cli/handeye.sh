#!/usr/bin/env bash
# graspvision calibrate handeye (issue 6): exact simulated poses, the convention warning, bad input.
set -u
GV="$1"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

# Simulated eye-in-hand stations (pure Python, no numpy): X = gripper_from_cam, Z = base_from_target,
# cam_from_target = X^-1 A^-1 Z. Writes poses.csv (A = base_from_gripper), targets.csv, and
# inverted.csv (A^-1, the classic convention mistake).
python3 - "$tmp" <<'PY'
import math, random, sys
d = sys.argv[1]
def qmul(a, b):
    ax, ay, az, aw = a; bx, by, bz, bw = b
    return (aw*bx + ax*bw + ay*bz - az*by, aw*by - ax*bz + ay*bw + az*bx,
            aw*bz + ax*by - ay*bx + az*bw, aw*bw - ax*bx - ay*by - az*bz)
def qconj(q): return (-q[0], -q[1], -q[2], q[3])
def rot(q, v):
    p = qmul(qmul(q, (v[0], v[1], v[2], 0.0)), qconj(q)); return p[:3]
def mul(a, b):  # (q, t) * (q, t)
    t = rot(a[0], b[1]); return (qmul(a[0], b[0]), tuple(a[1][i] + t[i] for i in range(3)))
def inv(a):
    qi = qconj(a[0]); t = rot(qi, a[1]); return (qi, tuple(-x for x in t))
def aa(axis, ang):
    n = math.sqrt(sum(x*x for x in axis)); s = math.sin(ang/2)
    return tuple(x/n*s for x in axis) + (math.cos(ang/2),)
random.seed(4)
X = (aa((1, 0.2, -0.4), 1.7), (-112.92, -10.67, 48.92))
Z = (aa((0.3, 1, 0.2), 0.4), (500.0, 50.0, -100.0))
rows = []
for i in range(12):
    A = (aa((random.uniform(-1,1), random.uniform(-1,1), random.uniform(-1,1)), random.uniform(0.2, 0.7)),
         (400 + random.uniform(-150,150), random.uniform(-150,150), 300 + random.uniform(-150,150)))
    rows.append((A, mul(mul(inv(X), inv(A)), Z)))
def write(name, poses):
    with open(f"{d}/{name}", "w") as f:
        f.write("x_mm,y_mm,z_mm,qx,qy,qz,qw\n")
        for q, t in poses: f.write(",".join(repr(v) for v in (*t, *q)) + "\n")
write("poses.csv", [r[0] for r in rows]); write("targets.csv", [r[1] for r in rows])
write("inverted.csv", [inv(r[0]) for r in rows]); write("three.csv", [r[0] for r in rows[:2]])
PY
[ -s "$tmp/poses.csv" ] || fail "python did not write the CSVs"

"$GV" calibrate handeye --setup eye-in-hand --robot-poses "$tmp/poses.csv" --target-poses "$tmp/targets.csv" \
  -o "$tmp/he.yaml" --json > "$tmp/he.json" 2> "$tmp/he.err" || fail "handeye exit $?: $(cat "$tmp/he.err")"
jq -e '.setup == "eye-in-hand" and .rms_rotation_deg < 1e-6 and .rms_translation_mm < 1e-6
       and (.gripper_from_cam.t_mm[0] + 112.92 | fabs) < 1e-6 and (.gripper_from_cam.t_mm[2] - 48.92 | fabs) < 1e-6
       and (.methods | length) == 5 and (.residuals | length) == 12 and (.warnings | length) == 0' \
  "$tmp/he.json" > /dev/null || fail "handeye JSON: $(cat "$tmp/he.json")"
grep -q "gripper_from_cam" "$tmp/he.yaml" || fail "he.yaml has no gripper_from_cam"
grep -q "setup: eye-in-hand" "$tmp/he.yaml" || fail "he.yaml has no setup"
"$GV" calibrate handeye --robot-poses "$tmp/poses.csv" --target-poses "$tmp/targets.csv" -o "$tmp/he2.yaml" \
  > "$tmp/human.txt" 2> /dev/null || fail "human mode exit $?"
grep -q "residual RMS" "$tmp/human.txt" || fail "human summary: $(cat "$tmp/human.txt")"

# The convention mistake: gripper_from_base given. Still a result (exit 0), with the warning.
"$GV" calibrate handeye --robot-poses "$tmp/inverted.csv" --target-poses "$tmp/targets.csv" -o "$tmp/he3.yaml" \
  --json > "$tmp/inv.json" 2> "$tmp/inv.err" || fail "inverted exit $?"
grep -q "invert each pose" "$tmp/inv.err" || fail "no convention warning on stderr: $(cat "$tmp/inv.err")"
jq -e '(.warnings | length) == 1 and (.warnings[0] | test("gripper_from_base"))' "$tmp/inv.json" > /dev/null \
  || fail "no convention warning in JSON"
# ... which is the eye-to-hand problem: that setup fits it exactly.
"$GV" calibrate handeye --setup eye-to-hand --robot-poses "$tmp/inverted.csv" --target-poses "$tmp/targets.csv" \
  -o "$tmp/he4.yaml" --json > "$tmp/eth.json" 2> /dev/null || fail "eye-to-hand exit $?"
jq -e '.rms_translation_mm < 1e-6 and .base_from_cam != null' "$tmp/eth.json" > /dev/null || fail "eye-to-hand JSON"
grep -q "base_from_cam" "$tmp/he4.yaml" || fail "he4.yaml has no base_from_cam"

# Bad input: exit 3 with the file and line named; usage errors exit 2.
printf 'x_mm,y_mm,z_mm,qx,qy,qz,qw\n1,2,3,0,0,0,1\n1,2,3,0,0.5,0,0.5\n' > "$tmp/bad.csv"
"$GV" calibrate handeye --robot-poses "$tmp/bad.csv" --target-poses "$tmp/targets.csv" -o "$tmp/x.yaml" 2> "$tmp/e"; rc=$?
[ $rc -eq 3 ] || fail "non-unit quaternion: exit $rc, want 3"
grep -q "bad.csv line 3" "$tmp/e" || fail "error does not name the line: $(cat "$tmp/e")"
"$GV" calibrate handeye --robot-poses "$tmp/three.csv" --target-poses "$tmp/targets.csv" -o "$tmp/x.yaml" 2> "$tmp/e"; rc=$?
[ $rc -eq 3 ] || fail "count mismatch: exit $rc, want 3"
head -3 "$tmp/poses.csv" > "$tmp/p2.csv"; head -3 "$tmp/targets.csv" > "$tmp/t2.csv"
"$GV" calibrate handeye --robot-poses "$tmp/p2.csv" --target-poses "$tmp/t2.csv" -o "$tmp/x.yaml" 2> "$tmp/e"; rc=$?
[ $rc -eq 3 ] || fail "2 poses: exit $rc, want 3"
grep -q "at least 3" "$tmp/e" || fail "2 poses message: $(cat "$tmp/e")"
[ ! -e "$tmp/x.yaml" ] || fail "a failed run wrote its output"
"$GV" calibrate handeye --setup eye-on-hand --robot-poses "$tmp/poses.csv" --target-poses "$tmp/targets.csv" \
  -o "$tmp/x.yaml" 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "bad --setup: exit $rc, want 2"
"$GV" calibrate handeye --robot-poses "$tmp/poses.csv" -o "$tmp/x.yaml" 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "no targets: exit $rc, want 2"
echo "handeye CLI: ok"
