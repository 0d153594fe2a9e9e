#!/usr/bin/env bash
# issue #4 end to end: library add/list/remove, recognize on real images (box in box_in_scene,
# graf1 -> graf3 homography vs H1to3p), negative scene, bad inputs -> exit 3 with one line.
set -u
GV="$1"
S="${GV_OPENCV_SAMPLES:-/usr/share/doc/opencv-doc/examples/data}"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
lib="$tmp/lib"

# --- library ---
"$GV" library add --library "$lib" --name box --image "$S/box.png" --keypoints-px 60,50,260,170 --size-mm 81,56 \
  --json > "$tmp/add.json" 2> /dev/null || fail "library add exit $?"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['name']=='box' and d['views']==43 and d['features']>5000, d" \
  "$tmp/add.json" || fail "library add --json"
"$GV" library add --library "$lib" --name box --image "$S/box.png" --keypoints-px 60,50,260,170 2> "$tmp/err"; rc=$?
[ $rc -eq 2 ] || fail "duplicate name exit $rc, want 2"
# box.png has no coloured markers: refused with a message, library unchanged.
before=$(ls "$lib" | sort | md5sum)
"$GV" library add --library "$lib" --name nomarkers --image "$S/box.png" 2> "$tmp/err"; rc=$?
[ $rc -eq 3 ] || fail "no markers exit $rc, want 3"
grep -q "marker" "$tmp/err" || fail "no-markers message does not say markers: $(cat "$tmp/err")"
[ "$(ls "$lib" | sort | md5sum)" = "$before" ] || fail "failed add changed the library"
# A featureless reference is refused too, and a missing library folder is not created by a failed add.
python3 -c "
import zlib,struct,sys
w,h=64,64; raw=b''.join(b'\x00'+b'\x80'*w for _ in range(h))
def ch(t,d): return struct.pack('>I',len(d))+t+d+struct.pack('>I',zlib.crc32(t+d)&0xffffffff)
open(sys.argv[1],'wb').write(b'\x89PNG\r\n\x1a\n'+ch(b'IHDR',struct.pack('>IIBBBBB',w,h,8,0,0,0,0))+ch(b'IDAT',zlib.compress(raw))+ch(b'IEND',b''))
" "$tmp/blank.png"
"$GV" library add --library "$tmp/newlib" --name blank --image "$tmp/blank.png" --keypoints-px 1,1,5,5 2> "$tmp/err"; rc=$?
[ $rc -eq 3 ] || fail "featureless reference exit $rc, want 3"
[ ! -e "$tmp/newlib" ] || fail "failed add created the library folder"
"$GV" library list --library "$lib" --json > "$tmp/list.json" || fail "library list exit $?"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert [t['name'] for t in d['tools']]==['box'], d" "$tmp/list.json" \
  || fail "library list --json"

# --- recognize: box in box_in_scene (a real photo, clutter and occlusion) ---
"$GV" recognize --library "$lib" --image "$S/box_in_scene.png" --draw "$tmp/fig12.png" --json > "$tmp/r.json" 2> /dev/null
rc=$?; [ $rc -eq 0 ] || fail "recognize box exit $rc"
python3 - "$tmp/r.json" <<'PY' || fail "recognize box JSON"
import json, sys
d = json.load(open(sys.argv[1]))
t = d["tools"][0]
for k in ["tool", "found", "model", "transform", "matches", "inliers", "inlier_ratio", "rmse_px", "keypoints_px", "corners_px", "time_ms"]:
    assert k in t, k
# A real photo of a tilted box: the affine consensus shows perspective (F-test), so the transform
# is the homography fitted to it.
assert t["found"] and t["model"] == "homography" and len(t["transform"]) == 3 and len(t["transform"][0]) == 3
assert t["inliers"] >= 20 and t["rmse_px"] < 4, t
# The box sits in the lower left of box_in_scene (corners known to a few px from OpenCV's sample).
c = t["corners_px"]
assert 100 < c[0][0] < 150 and 150 < c[0][1] < 200, c
for k in ["detect", "match", "estimate", "total"]:
    assert t["time_ms"][k] >= 0
PY
[ -s "$tmp/fig12.png" ] || fail "--draw wrote nothing"
# The paper's method keeps the affine transform; its corners agree with the homography's to a few px.
"$GV" recognize --library "$lib" --image "$S/box_in_scene.png" --no-perspective-upgrade --json > "$tmp/ra.json" \
  2> /dev/null || fail "recognize box --no-perspective-upgrade exit $?"
python3 - "$tmp/r.json" "$tmp/ra.json" <<'PY' || fail "recognize box --no-perspective-upgrade JSON"
import json, sys
h = json.load(open(sys.argv[1]))["tools"][0]
a = json.load(open(sys.argv[2]))["tools"][0]
assert a["found"] and a["model"] == "affine" and len(a["transform"]) == 2, a
assert h["inliers"] >= a["inliers"], (h["inliers"], a["inliers"])
d = max(((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2) ** 0.5 for p, q in zip(h["corners_px"], a["corners_px"]))
assert d < 15, d
print("box: homography", h["inliers"], "inliers, affine", a["inliers"], "; corners differ by up to %.1f px" % d)
PY
# The box is found by the first pass with far more than 20 inliers: the second pass does not run,
# and --no-second-pass gives the same record.
"$GV" recognize --library "$lib" --image "$S/box_in_scene.png" --no-second-pass --json > "$tmp/r1.json" \
  2> /dev/null || fail "recognize box --no-second-pass exit $?"
python3 - "$tmp/r.json" "$tmp/r1.json" <<'PY' || fail "recognize box --no-second-pass JSON"
import json, sys
d = json.load(open(sys.argv[1]))["tools"][0]
s = json.load(open(sys.argv[2]))["tools"][0]
assert d["second_pass"] is False and s["second_pass"] is False, (d["second_pass"], s["second_pass"])
assert d["inliers"] == s["inliers"] and d["transform"] == s["transform"], (d["inliers"], s["inliers"])
# Found by the first pass: no marker pass either (the box has no markers anyway).
assert d["marker_pass"] is False and d["anchored_on_markers"] is False, d
PY
"$GV" recognize --library "$lib" --image "$S/box_in_scene.png" --no-marker-pass --json > "$tmp/r2.json" \
  2> /dev/null || fail "recognize box --no-marker-pass exit $?"
jq -e --slurpfile d "$tmp/r.json" '.tools[0].inliers == $d[0].tools[0].inliers and .tools[0].marker_pass == false' \
  "$tmp/r2.json" > /dev/null || fail "recognize box --no-marker-pass JSON"

# --- graf1 -> graf3 with the homography model, against H1to3p at the image corners ---
"$GV" recognize --reference "$S/graf1.png" --image "$S/graf3.png" --model homography --json > "$tmp/g.json" 2> /dev/null
rc=$?; [ $rc -eq 0 ] || fail "graf homography exit $rc"
python3 - "$tmp/g.json" "$S/H1to3p.xml" <<'PY' || fail "graf homography vs H1to3p"
import json, re, sys
t = json.load(open(sys.argv[1]))["tools"][0]
H = t["transform"]
nums = [float(x) for x in re.search(r"<data>(.*)</data>", open(sys.argv[2]).read(), re.S).group(1).split()]
G = [nums[0:3], nums[3:6], nums[6:9]]
def ap(M, x, y):
    u = M[0][0]*x + M[0][1]*y + M[0][2]; v = M[1][0]*x + M[1][1]*y + M[1][2]; w = M[2][0]*x + M[2][1]*y + M[2][2]
    return u / w, v / w
worst = max(((ap(H, x, y)[0] - ap(G, x, y)[0])**2 + (ap(H, x, y)[1] - ap(G, x, y)[1])**2) ** 0.5
            for x, y in [(0, 0), (799, 0), (799, 639), (0, 639)])
assert worst < 2.0, worst
print("graf corner error px", round(worst, 3))
PY

# --- a scene without the tool: not found, exit 1 ---
"$GV" recognize --library "$lib" --image "$S/graf3.png" --json > "$tmp/n.json" 2> /dev/null; rc=$?
[ $rc -eq 1 ] || fail "negative scene exit $rc, want 1"
python3 -c "import json,sys; t=json.load(open(sys.argv[1]))['tools'][0]; assert not t['found'] and t['reason'], t" "$tmp/n.json" \
  || fail "negative scene JSON"

# --- bad input: exit 3 and one line ---
printf 'not a png' > "$tmp/bad.png"
head -c 2000 "$S/box_in_scene.png" > "$tmp/trunc.png"
for img in "$tmp/bad.png" "$tmp/trunc.png" "$tmp/missing.png"; do
  "$GV" recognize --library "$lib" --image "$img" 2> "$tmp/err"; rc=$?
  [ $rc -eq 3 ] || fail "bad image $img exit $rc, want 3"
  # One graspvision message (libpng itself may print a diagnostic line of its own before it).
  [ "$(grep -c '^graspvision' "$tmp/err")" -eq 1 ] || fail "bad image $img: not one error line: $(cat "$tmp/err")"
  grep -q "$(basename "$img")" "$tmp/err" || fail "bad image $img: message does not name the file"
done
cp -r "$lib" "$tmp/corrupt"
python3 -c "
import sys; p=sys.argv[1]; b=bytearray(open(p,'rb').read()); b[len(b)//2]^=0xff; open(p,'wb').write(b)" "$tmp/corrupt/box.gvtool"
"$GV" recognize --library "$tmp/corrupt" --image "$S/box_in_scene.png" 2> "$tmp/err"; rc=$?
[ $rc -eq 3 ] || fail "corrupt library exit $rc, want 3"
grep -q "box.gvtool" "$tmp/err" || fail "corrupt library message does not name the file"
"$GV" recognize --library "$lib" --image "$S/box_in_scene.png" --method nope 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "bad method exit $rc, want 2"

"$GV" library remove --library "$lib" --name box > /dev/null || fail "library remove exit $?"
[ ! -e "$lib/box.gvtool" ] || fail "library remove left the file"
echo "recognize CLI: ok"
