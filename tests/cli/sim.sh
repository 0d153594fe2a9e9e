#!/usr/bin/env bash
# graspvision sim (issue 3): renders the sample scenes, checks images and truth.json, bad scenes
# exit 3 naming the field, the tool export writes reference images with their key points.
set -u
GV="$1"
D="${GRASPVISION_DATA:?GRASPVISION_DATA must point to data/}"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

# Stereo sample scene: two 800x600 images and truth for both cameras.
"$GV" sim --scene "$D/scenes/stereo_wrench.yaml" --out "$tmp/st" --json > "$tmp/st.json" 2> /dev/null \
  || fail "stereo scene exit $?"
for f in left.png right.png truth.json; do [ -s "$tmp/st/$f" ] || fail "stereo: $f missing"; done
file "$tmp/st/left.png" | grep -q "800 x 600" || fail "left.png is not 800x600: $(file "$tmp/st/left.png")"
jq -e '.kind == "stereo" and (.left.objects | length) == 2 and (.right.objects | length) == 2
       and .left.objects[0].name == "wrench" and (.left.objects[0].keypoints_px | length) == 2
       and (.left.objects[0].visible_fraction > 0.82 and .left.objects[0].visible_fraction < 0.88)
       and (.left.occluders | length) == 1 and (.left.objects[0].image_from_reference | length) == 3
       and .conditions.illumination_lux == 355.61' "$tmp/st/truth.json" > /dev/null \
  || fail "stereo truth.json: $(head -c 600 "$tmp/st/truth.json")"
cmp -s "$tmp/st.json" "$tmp/st/truth.json" || fail "--json output differs from truth.json"
# Same scene again: identical bytes; another seed: different image.
"$GV" sim --scene "$D/scenes/stereo_wrench.yaml" --out "$tmp/st2" > /dev/null 2>&1 || fail "rerun exit $?"
cmp -s "$tmp/st/left.png" "$tmp/st2/left.png" || fail "same seed, different left.png"
"$GV" sim --scene "$D/scenes/stereo_wrench.yaml" --out "$tmp/st3" --seed 8 > /dev/null 2>&1 || fail "seed 8 exit $?"
cmp -s "$tmp/st/left.png" "$tmp/st3/left.png" && fail "seed 8 gave the same left.png"

# Mono tag scene: one 640x480 image; the tag's four corners are its key points.
"$GV" sim --scene "$D/scenes/mono_tag.yaml" --out "$tmp/mo" > "$tmp/mo.txt" 2> /dev/null || fail "mono scene exit $?"
grep -q "image.png" "$tmp/mo.txt" || fail "mono human summary: $(cat "$tmp/mo.txt")"
file "$tmp/mo/image.png" | grep -q "640 x 480" || fail "image.png is not 640x480"
jq -e '.kind == "mono" and .image.objects[0].name == "tag:tag36h11:0" and (.image.objects[0].keypoints_px | length) == 4
       and (.image.objects[0].cam_from_object.t_mm[2] == 300)' "$tmp/mo/truth.json" > /dev/null \
  || fail "mono truth.json: $(head -c 600 "$tmp/mo/truth.json")"
# --camera overrides the scene's camera: the stereo scene rendered mono.
"$GV" sim --scene "$D/scenes/stereo_wrench.yaml" --camera "$D/cameras/mono_640x480.yaml" --out "$tmp/ov" > /dev/null 2>&1 \
  || fail "--camera override exit $?"
[ -s "$tmp/ov/image.png" ] && [ ! -e "$tmp/ov/left.png" ] || fail "--camera override did not render mono"

# Bad scene files: exit 3, message naming the field.
printf '%%YAML:1.0\n---\nobjects:\n  - name: wrench\n    position_mm: [0, 0]\n' > "$tmp/bad1.yaml"
"$GV" sim --scene "$tmp/bad1.yaml" --out "$tmp/b" 2> "$tmp/err1"; rc=$?
[ $rc -eq 3 ] || fail "bad position: exit $rc, want 3"
grep -q "objects\[0\].position_mm" "$tmp/err1" || fail "bad position message: $(cat "$tmp/err1")"
printf '%%YAML:1.0\n---\nobjects:\n  - name: hammer\n    position_mm: [0, 0, 400]\n' > "$tmp/bad2.yaml"
"$GV" sim --scene "$tmp/bad2.yaml" --out "$tmp/b" 2> "$tmp/err2"; rc=$?
[ $rc -eq 3 ] || fail "unknown object: exit $rc, want 3"
grep -q "objects\[0\].name" "$tmp/err2" || fail "unknown object message: $(cat "$tmp/err2")"
printf '%%YAML:1.0\n---\nobjects:\n  - name: wrench\n    position_mm: [0, 0, 400]\nconditions:\n  illumination_level: 9\n' > "$tmp/bad3.yaml"
"$GV" sim --scene "$tmp/bad3.yaml" --out "$tmp/b" 2> "$tmp/err3"; rc=$?
[ $rc -eq 3 ] || fail "bad level: exit $rc, want 3"
grep -q "illumination_level" "$tmp/err3" || fail "bad level message: $(cat "$tmp/err3")"
# texture_filter: each filter renders a tilted tool differently; a bad name and the replaced key
# anisotropic_filtering are refused, naming the field.
for a in area mip anisotropic; do
  printf '%%YAML:1.0\n---\nobjects:\n  - name: wrench\n    position_mm: [0, 0, 300]\n    euler_zyx_deg: [0, 0, 70]\nconditions:\n  texture_filter: %s\n' "$a" > "$tmp/tf_$a.yaml"
  "$GV" sim --scene "$tmp/tf_$a.yaml" --camera "$D/cameras/mono_640x480.yaml" --out "$tmp/tf_$a" > /dev/null 2>&1 \
    || fail "texture_filter $a: exit $?"
done
cmp -s "$tmp/tf_area/image.png" "$tmp/tf_mip/image.png" && fail "texture_filter area rendered the same image as mip"
cmp -s "$tmp/tf_anisotropic/image.png" "$tmp/tf_mip/image.png" && fail "texture_filter anisotropic rendered the same image as mip"
printf '%%YAML:1.0\n---\nobjects:\n  - name: wrench\n    position_mm: [0, 0, 300]\n    euler_zyx_deg: [0, 0, 70]\n' > "$tmp/tf_default.yaml"
"$GV" sim --scene "$tmp/tf_default.yaml" --camera "$D/cameras/mono_640x480.yaml" --out "$tmp/tf_default" > /dev/null 2>&1 \
  || fail "texture_filter default: exit $?"
cmp -s "$tmp/tf_area/image.png" "$tmp/tf_default/image.png" || fail "the default texture filter is not area"
printf '%%YAML:1.0\n---\nobjects:\n  - name: wrench\n    position_mm: [0, 0, 400]\nconditions:\n  texture_filter: box\n' > "$tmp/bad4.yaml"
"$GV" sim --scene "$tmp/bad4.yaml" --out "$tmp/b" 2> "$tmp/err4"; rc=$?
[ $rc -eq 3 ] || fail "bad texture_filter: exit $rc, want 3"
grep -q "texture_filter" "$tmp/err4" || fail "bad texture_filter message: $(cat "$tmp/err4")"
printf '%%YAML:1.0\n---\nobjects:\n  - name: wrench\n    position_mm: [0, 0, 400]\nconditions:\n  anisotropic_filtering: 1\n' > "$tmp/bad5.yaml"
"$GV" sim --scene "$tmp/bad5.yaml" --out "$tmp/b" 2> "$tmp/err5"; rc=$?
[ $rc -eq 3 ] || fail "replaced anisotropic_filtering: exit $rc, want 3"
grep -q "texture_filter" "$tmp/err5" || fail "replaced anisotropic_filtering message: $(cat "$tmp/err5")"
"$GV" sim --scene "$tmp/none.yaml" --out "$tmp/b" 2> /dev/null; rc=$?
[ $rc -eq 3 ] || fail "missing scene: exit $rc, want 3"
"$GV" sim --out "$tmp/b" 2> /dev/null; rc=$?
[ $rc -eq 2 ] || fail "no --scene: exit $rc, want 2"

# Tool export: reference images and key points for `graspvision library add`.
"$GV" sim --export-tools "$tmp/tools" > /dev/null 2>&1 || fail "export-tools exit $?"
for f in wrench.png wrench_mask.png pliers.png pliers_mask.png tag_tag36h11_0.png tools.json; do
  [ -s "$tmp/tools/$f" ] || fail "export: $f missing"
done
jq -e '.wrench.size_mm == [270, 52] and (.wrench.keypoints_px | length) == 2 and .wrench.marker_radius_mm == 7.5
       and .pliers.mm_per_px == 0.25' "$tmp/tools/tools.json" > /dev/null || fail "tools.json: $(cat "$tmp/tools/tools.json")"
echo "sim CLI: ok"
