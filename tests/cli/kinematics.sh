#!/usr/bin/env bash
# End-to-end checks of `graspvision fk` and `graspvision ik`: exit codes and JSON values.
# $1: the graspvision executable. Needs python3 for JSON checks.
set -u
GV="$1"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
fail=0
check() {  # check NAME EXPECTED_RC ACTUAL_RC
  if [ "$2" != "$3" ]; then echo "FAIL $1: exit $3, expected $2"; fail=1; else echo "ok   $1"; fi
}
pyjson() {  # pyjson NAME FILE PYTHON_EXPR (d = the document); the expression must be True
  if python3 -c "import json,sys,math; d=json.load(open('$2')); sys.exit(0 if ($3) else 1)"; then
    echo "ok   $1"
  else
    echo "FAIL $1: $3"; head -c 2000 "$2"; fail=1
  fi
}

# fk of the paper arm at q = 0: ee at (361, 0, -171), gripper down.
"$GV" fk --arm paper_5dof --joints-deg 0,0,0,0,0 --json > "$TMP/fk0.json"; check "fk paper zero" 0 $?
pyjson "fk paper zero pose" "$TMP/fk0.json" \
  "max(abs(a-b) for a,b in zip(d['base_from_ee']['t_mm'], [361,0,-171])) < 1e-9 and abs(d['base_from_ee']['R'][2][2]+1) < 1e-12 and d['within_limits']"
# UR5 zero pose (UR's published numbers).
"$GV" fk --arm ur5 --joints-deg 0,0,0,0,0,0 --json > "$TMP/fkur.json"; check "fk ur5 zero" 0 $?
pyjson "fk ur5 zero pose" "$TMP/fkur.json" \
  "max(abs(a-b) for a,b in zip(d['base_from_ee']['t_mm'], [-817.25,-191.45,-5.491])) < 1e-9"
# A path works as well as a name; the URDF arm gives the same pose as the YAML one.
"$GV" fk --arm "$GRASPVISION_DATA/arms/paper_5dof.urdf" --joints-deg 10,-40,60,20,5 --json > "$TMP/fku.json"
check "fk urdf" 0 $?
"$GV" fk --arm paper_5dof --joints-deg 10,-40,60,20,5 --json > "$TMP/fky.json"
python3 - "$TMP/fku.json" "$TMP/fky.json" <<'PY' && echo "ok   fk urdf == yaml" || { echo "FAIL fk urdf == yaml"; fail=1; }
import json, sys
a = json.load(open(sys.argv[1]))["base_from_ee"]["t_mm"]; b = json.load(open(sys.argv[2]))["base_from_ee"]["t_mm"]
sys.exit(0 if max(abs(x - y) for x, y in zip(a, b)) < 1e-9 else 1)
PY
"$GV" fk --arm paper_5dof --joints-deg 0,0,0,0,0 > "$TMP/fk_human.txt"; check "fk human" 0 $?
grep -q "ee at (361.000, 0.000, -171.000) mm" "$TMP/fk_human.txt" && echo "ok   fk human text" || { echo "FAIL fk human text"; fail=1; }

# ik round trip: the fk pose of (10,-40,60,20,5) with its pitch = -90 - (q2+q3+q4) = -130 deg, roll 5.
"$GV" ik --arm paper_5dof --position-mm "$(python3 -c "import json; print(','.join(map(str, json.load(open('$TMP/fky.json'))['base_from_ee']['t_mm'])))")" \
  --pitch-deg -130 --roll-deg 5 --current-deg 10,-40,60,20,5 --json > "$TMP/ik.json"; check "ik reachable" 0 $?
pyjson "ik first solution is the generator" "$TMP/ik.json" \
  "d['reachable'] and d['solver']=='closed_form' and max(abs(a-b) for a,b in zip(d['solutions'][0]['joints_deg'],[10,-40,60,20,5])) < 1e-6 and d['solutions'][0]['position_error_mm'] < 1e-6 and d['solutions'][0]['within_limits'] and len(d['solutions']) >= 2 and d['time_us'] > 0"
# Position only: top-down reachable, pitch -90 kept.
"$GV" ik --arm paper_5dof --position-mm 250,100,-150 --json > "$TMP/ikpos.json"; check "ik position only" 0 $?
pyjson "ik position-only pitch" "$TMP/ikpos.json" "abs(d['pitch_deg'] + 90) < 1e-9 and d['target']['pitch_deg'] is None"
# Out of reach: exit 1, reason, nearest pose 68 mm away (the arm reaches 532 mm along x).
"$GV" ik --arm paper_5dof --position-mm 600,0,0 --json > "$TMP/ikfar.json"; check "ik unreachable" 1 $?
pyjson "ik unreachable fields" "$TMP/ikfar.json" \
  "not d['reachable'] and d['failure']=='out_of_reach' and d['reason'].startswith('out of reach') and abs(d['nearest']['position_error_mm'] - 68) < 1e-2"
"$GV" ik --arm paper_5dof --position-mm 600,0,0 > "$TMP/ikfar.txt"; check "ik unreachable human" 1 $?
grep -q "unreachable: out of reach" "$TMP/ikfar.txt" && echo "ok   ik unreachable text" || { echo "FAIL ik unreachable text"; fail=1; }
# UR5 goes through the numeric IK: FK of a configuration, position + pitch/roll of its pose.
"$GV" ik --arm ur5 --position-mm 400,-200,300 --pitch-deg -90 --json > "$TMP/ikur.json"; check "ik ur5" 0 $?
pyjson "ik ur5 numeric" "$TMP/ikur.json" "d['solver']=='numeric' and d['solutions'][0]['position_error_mm'] < 1e-3 and d['solutions'][0]['orientation_error_deg'] < 1e-3"

# Usage errors: exit 2.
"$GV" fk --arm paper_5dof --joints-deg 0,0,0,0 > /dev/null 2> "$TMP/err.txt"; check "fk wrong joint count" 2 $?
grep -q "arm 'paper_5dof' has 5 joints, got 4" "$TMP/err.txt" && echo "ok   wrong count message" || { echo "FAIL wrong count message"; cat "$TMP/err.txt"; fail=1; }
"$GV" ik --arm paper_5dof --position-mm 200,0,0 --current-deg 0,0 > /dev/null 2>&1; check "ik wrong current count" 2 $?
"$GV" ik --arm paper_5dof --position-mm 200,0 > /dev/null 2>&1; check "ik two coordinates" 2 $?
# Bad arm files: exit 3 naming joint and field.
printf 'name: bad\nconvention: modified\njoints:\n  - {a_mm: 0, alpha_deg: 0, theta_offset_deg: 0, min_deg: -1, max_deg: 1}\n' > "$TMP/bad.yaml"
"$GV" fk --arm "$TMP/bad.yaml" --joints-deg 0 > /dev/null 2> "$TMP/err.txt"; check "bad arm file" 3 $?
grep -q "joints\[0\].d_mm: missing field" "$TMP/err.txt" && echo "ok   bad file message" || { echo "FAIL bad file message"; cat "$TMP/err.txt"; fail=1; }
printf 'name: bad\nconvention: craig\njoints:\n  - {a_mm: 0}\n' > "$TMP/conv.yaml"
"$GV" ik --arm "$TMP/conv.yaml" --position-mm 1,2,3 > /dev/null 2>&1; check "unknown convention" 3 $?
printf 'name: bad\nconvention: standard\njoints:\n  - {a_mm: 0, alpha_deg: 0, d_mm: 0, theta_offset_deg: 0, min_deg: 5, max_deg: -5}\n' > "$TMP/mm.yaml"
"$GV" fk --arm "$TMP/mm.yaml" --joints-deg 0 > /dev/null 2>&1; check "min > max" 3 $?
"$GV" fk --arm no_such_arm --joints-deg 0 > /dev/null 2>&1; check "unknown arm" 3 $?

exit $fail
