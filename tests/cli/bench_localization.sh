#!/usr/bin/env bash
# End-to-end check of `graspvision bench localization --quick` (issue 5's measures in issue 8's
# report): the --json document, Table 2 and the grasp-error table per method, consistent with
# each other; the report's files. $1: the graspvision executable. Needs python3.
set -u
GV="$1"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
fail=0
pyjson() {  # pyjson NAME FILE PYTHON_EXPR (d = the document); the expression must be True
  if python3 -c "import json,sys,math; d=json.load(open('$2')); sys.exit(0 if ($3) else 1)"; then
    echo "ok   $1"
  else
    echo "FAIL $1: $3"; head -c 3000 "$2"; fail=1
  fi
}

"$GV" bench localization --quick --out "$TMP/loc" --json > "$TMP/loc.json" 2> "$TMP/loc.err"
rc=$?
if [ "$rc" != 0 ]; then echo "FAIL bench localization --quick: exit $rc"; tail -5 "$TMP/loc.err"; exit 1; fi
echo "ok   bench localization --quick"
J="$TMP/loc.json"
pyjson "one document" "$J" "d['title'].startswith('graspvision bench localization')"
METHODS="['asift-ransac', 'asift', 'sift-ransac', 'opencv-affinefeature']"
pyjson "grasp errors for every method" "$J" "sorted(d['summary']['grasp_errors']) == sorted($METHODS)"
# Every method ran on the same 15 quick frames; located ones are ordered median <= p90 <= worst.
pyjson "grasp errors consistent" "$J" "all(g['frames'] == 15 and 0 < g['located'] <= 15 and \
  g['median_grasp_error_mm'] <= g['p90_grasp_error_mm'] <= g['worst_grasp_error_mm'] and \
  0 <= g['sigma_covers_percent'] <= 100 for g in d['summary']['grasp_errors'].values())"
# The sigma's calibration: a covariance's expected coverage of its own sigma lies between the
# isotropic 60.8 % and the one-axis 68.3 %; the ellipsoid's share is a share.
pyjson "sigma calibration reported" "$J" "all(60.8 <= g['sigma_covers_expected_percent'] <= 68.3 and \
  0 <= g['ellipsoid_covers_percent'] <= 100 for g in d['summary']['grasp_errors'].values())"
# asift-ransac: no frame located at a wrong place, the worst grasp error under issue 5's 1.5 mm,
# and its located count as table2_paths' (frames minus not located).
G="d['summary']['grasp_errors']['asift-ransac']"
pyjson "asift-ransac located none wrong" "$J" "$G['located_but_wrong'] == 0"
pyjson "asift-ransac worst under 1.5 mm" "$J" "$G['worst_grasp_error_mm'] < 1.5"
pyjson "located as the paths table" "$J" \
  "$G['located'] == sum(sum(v.values()) for v in d['summary']['located_by'].values())"
for f in report.html report.json table2.csv table2_grasp_errors.csv table2_paths.csv; do
  if [ -s "$TMP/loc/$f" ]; then echo "ok   $f written"; else echo "FAIL $f missing or empty"; fail=1; fi
done
if grep -q "Grasp-point error over the located frames" "$TMP/loc/report.html"; then
  echo "ok   report.html shows the grasp-error table"
else
  echo "FAIL report.html lacks the grasp-error table"; fail=1
fi
# The report names its texture filter; an unknown filter is a usage error (exit 2).
if grep -q "texture filter area" "$TMP/loc/report.html"; then
  echo "ok   report.html names the texture filter"
else
  echo "FAIL report.html does not name the texture filter (area)"; fail=1
fi
"$GV" bench localization --quick --texture-filter box --out "$TMP/bad" > /dev/null 2> "$TMP/bad.err"
rc=$?
if [ "$rc" = 2 ] && grep -q "texture-filter" "$TMP/bad.err"; then
  echo "ok   --texture-filter box refused (exit 2)"
else
  echo "FAIL --texture-filter box: exit $rc, $(cat "$TMP/bad.err")"; fail=1
fi
exit $fail
