#!/usr/bin/env bash
# End-to-end check of `graspvision bench ik`: the report files, the --json document and its numbers;
# and the usage errors of `bench ik` / `bench tag`. $1: the graspvision executable. Needs python3.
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
exists() {  # exists FILE
  if [ -s "$1" ]; then echo "ok   $1 written"; else echo "FAIL $1 missing or empty"; fail=1; fi
}

# bench ik --quick (1,000 targets per arm) with a JSON summary on stdout, progress on stderr.
"$GV" bench ik --quick --out "$TMP/ik" --json > "$TMP/ik.json" 2> "$TMP/ik.err"; check "bench ik --quick" 0 $?
pyjson "bench ik json is one document" "$TMP/ik.json" "d['title'].startswith('graspvision bench ik')"
pyjson "bench ik closed form solves all" "$TMP/ik.json" \
  "d['summary']['targets_per_arm'] == 1000 and d['summary']['closed_form_success_percent'] == 100"
pyjson "bench ik closed form faster than LMA" "$TMP/ik.json" \
  "d['summary']['speedup_vs_lma_from_zero'] > 1 and d['summary']['speedup_vs_lma_warm'] > 1"
pyjson "bench ik rows" "$TMP/ik.json" \
  "len(d['summary']['rows']) == 10 and all(0 <= r['success_percent'] <= 100 and r['mean_time_us'] > 0 for r in d['summary']['rows'])"
pyjson "bench ik plots listed" "$TMP/ik.json" "len(d['plots']) == 2"
for f in report.html report.json ik_solvers.csv ik_success_vs_reach.csv ik_success_vs_reach.png \
         ik_time_histogram.csv ik_time_histogram.png; do
  exists "$TMP/ik/$f"
done
pyjson "bench ik report.json has the table" "$TMP/ik/report.json" \
  "any(t['id'] == 'ik_solvers' and len(t['rows']) == 10 for t in d['tables'])"
if grep -q 'data:image/png;base64' "$TMP/ik/report.html"; then echo "ok   html embeds the plots"; else
  echo "FAIL html has no embedded plot"; fail=1; fi
# Human output: the table and where the report is.
"$GV" bench ik --targets 50 --out "$TMP/ik2" > "$TMP/ik2.txt" 2>/dev/null; check "bench ik human" 0 $?
if grep -q "closed form" "$TMP/ik2.txt" && grep -q "report: " "$TMP/ik2.txt"; then echo "ok   human summary"; else
  echo "FAIL human summary"; cat "$TMP/ik2.txt"; fail=1; fi

# Usage errors: exit 2.
"$GV" bench ik --targets -3 --out "$TMP/bad" > /dev/null 2>&1; check "bench ik negative targets" 2 $?
"$GV" bench tag --repeats x > /dev/null 2>&1; check "bench tag bad repeats" 2 $?
"$GV" bench tag --help > /dev/null 2>&1; check "bench tag --help" 0 $?
exit $fail
