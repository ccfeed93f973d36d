#!/usr/bin/env bash
# mien rig on a head that does not face +z with Y up and does not say so: MediaPipe's face turned
# to look down -z, stood Z-up (Blender's frame) and laid face up in an OBJ, which has no frame
# metadata. With no --up / --facing the other facings and up axes (24 orientations) are tried
# (first face found wins, the reason line
# says so), as with --facing auto (the ICT head, whose geometric guess is its back); an explicit
# --facing is obeyed; --facing -z parses as its --help writes it; a mesh with
# no face anywhere is one line naming it, nothing written.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_orientation"; rm -rf "$t"; mkdir -p "$t"
source "$src/tests/cli/lib.sh"
face="$src/data/mediapipe-face-geometry/canonical_face_model.obj"
[ -f "$face" ] || fail "no $face (scripts/fetch-data)"
awk '/^v /{print "v", -$2, $3, -$4; next} {print}' "$face" > "$t/back.obj"   # looks down -z
awk '/^v /{print "v", $2, -$4, $3; next} {print}' "$face" > "$t/zup.obj"     # Z up, looks down -y

"$mien" rig --mesh "$t/back.obj" --out "$t/back.rig.glb" > "$t/back.out" 2> "$t/back.err" \
  || fail "a head facing -z is not rigged: $(grep -v '^loading' "$t/back.err" | tail -1)"
grep -q "facing -z (where a face was found)" "$t/back.err" || fail "the reason line: $(grep vertices "$t/back.err")"
[ -s "$t/back.rig.glb" ] || fail "no rig written"

"$mien" rig --mesh "$t/zup.obj" --out "$t/zup.rig.glb" > "$t/zup.out" 2> "$t/zup.err" \
  || fail "a Z-up head is not rigged: $(grep -v '^loading' "$t/zup.err" | tail -1)"
grep -q "up z (where a face was found)" "$t/zup.err" || fail "the reason line: $(grep vertices "$t/zup.err")"

# Lying on its back (turned -90° about x: the face looks up along +y, the crown along -z), which
# none of the usual 8 orientations showed ("no face found"): found among the 24 axis-aligned ones.
awk '/^v /{print "v", $2, $4, -$3; next} {print}' "$face" > "$t/faceup.obj"
"$mien" rig --mesh "$t/faceup.obj" --out "$t/faceup.rig.glb" > "$t/faceup.out" 2> "$t/faceup.err" \
  || fail "a head lying face up is not rigged: $(grep -v '^loading' "$t/faceup.err" | tail -1)"
grep -q "up -z (where a face was found)" "$t/faceup.err" || fail "the reason line: $(grep vertices "$t/faceup.err")"
# … and as --help writes the up axis it was found with, with a space: obeyed, no search.
"$mien" rig --mesh "$t/faceup.obj" --up -z --out "$t/faceup2.rig.glb" > /dev/null 2> "$t/faceup2.err" \
  || fail "--up -z: $(grep -v '^loading' "$t/faceup2.err" | tail -1)"
grep -q "up -z (given)" "$t/faceup2.err" || fail "--up -z, the reason line: $(grep vertices "$t/faceup2.err")"

# Mirrored in x with its polygons as they were (a negative scale left in Blender): wound inward,
# its render showed the inside of the skull and no face was found; the fit takes it turned outward.
awk '/^v /{print "v", -$2, $3, $4; next} {print}' "$face" > "$t/mirror.obj"
"$mien" rig --mesh "$t/mirror.obj" --out "$t/mirror.rig.glb" > "$t/mirror.out" 2> "$t/mirror.err" \
  || fail "a mirrored head is not rigged: $(grep -v '^loading' "$t/mirror.err" | tail -1)"
grep -q "polygons wound inward (turned outward for the fit)" "$t/mirror.err" || fail "the reason line: $(grep vertices "$t/mirror.err")"

# As --help writes it, with a space: parsed (the next check, the .glb name, is reached), not
# "unknown option '-z'".
set +e; "$mien" rig --mesh "$t/back.obj" --facing -z --up y --out "$t/given.obj" 2> "$t/given.err"; set -e
grep -q "give a .glb name" "$t/given.err" || fail "--facing -z: $(cat "$t/given.err")"

# --facing auto guesses from the geometry, then looks: the ICT head's guess is its back (its
# dense face and mouth pull the centroid forward), and the render that finds the face decides.
ict="$src/data/ICT-FaceKit/FaceXModel/generic_neutral_mesh.obj.gz"
"$mien" rig --mesh "$ict" --facing auto --out "$t/ict.rig.glb" > "$t/ict.out" 2> "$t/ict.err" \
  || fail "--facing auto on the ICT head: $(grep -av '^loading\|rigging (' "$t/ict.err" | tail -1)"
grep -aq "facing +z (where a face was found)" "$t/ict.err" || fail "--facing auto, the reason line: $(grep -a vertices "$t/ict.err")"

# A facing given is obeyed: no search behind the user's back.
expect_bad --absent "$t/plus.rig.glb" "back.obj: no face found on the mesh's frontal render" -- \
  "$mien" rig --mesh "$t/back.obj" --facing +z --out "$t/plus.rig.glb"
# A box has no face on any side.
printf 'v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n' > "$t/box.obj"
printf 'f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n' >> "$t/box.obj"
expect_bad --absent "$t/box.rig.glb" "box.obj: no face found on the mesh's renders in any of its 24 axis-aligned orientations" -- \
  "$mien" rig --mesh "$t/box.obj" --out "$t/box.rig.glb"
echo "cli_orientation: ok"
