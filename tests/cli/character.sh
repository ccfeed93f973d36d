#!/usr/bin/env bash
# Characters end to end: a head with ARKit shape keys made by Blender (FBX and glTF), rigged by
# `mien rig`, loaded back by Blender's glTF importer, driven by `mien apply`, posed by
# `mien solve/pose --face`; bad input (exit 2, one line naming the file, nothing written).
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_character"; rm -rf "$t"; mkdir -p "$t"
data="$src/data"
source "$src/tests/cli/lib.sh"
blender_run() { blender -b --factory-startup --python "$@" 2>&1; }

command -v blender >/dev/null || fail "blender is not installed (scripts/setup installs it)"
blender_run "$src/tests/cli/blender/make_arkit_head.py" -- "$t" | grep -q "^made " || fail "Blender did not make the fixture"

# A take: frame 0 neutral, frame 1 JawOpen = 1.
jaw_take "$data/LiveLinkFace-takes/apfel.csv.gz" "$t/jaw.csv"

# max displacement between frame 0 and 1 of a float32 [2][V][3] file, and V.
disp() { python3 - "$1" <<'PY'
import struct, sys
b = open(sys.argv[1], "rb").read(); n = len(b) // 24
a = struct.unpack("<%df" % (6 * n), b)
m = max(sum((a[3 * n * 1 + 3 * i + k] - a[3 * i + k]) ** 2 for k in range(3)) ** 0.5 for i in range(n))
print(n, "%.5f" % m)
PY
}

for kind in fbx glb; do
  "$mien" rig --mesh "$t/head.$kind" --out "$t/head-$kind.rig.glb" 2> "$t/rig-$kind.err" | tee "$t/rig-$kind.txt"
  grep -q "52 ARKit morph targets (blendshapes)" "$t/rig-$kind.txt" || fail "$kind: not rigged from its own shapes"
  grep -q "part Eyeball_L (eye)" "$t/rig-$kind.err" || fail "$kind: the eyeball object is not tagged"
  out=$(blender_run "$src/tests/cli/blender/check_rig.py" -- "$t/head-$kind.rig.glb" | grep BLENDER_OK) ||
    fail "$kind: Blender's glTF importer rejects the rig"
  echo "$out"
  # Blender sees metres: the lowest ring off the pole drops 2 cm × cos(π/16) = 1.9616 cm.
  python3 -c "import sys; m=float('$out'.split()[-2]); sys.exit(0 if abs(m-0.019616)<2e-4 else 1)" || fail "$kind: $out"
  "$mien" apply --face "$t/head-$kind.rig.glb" --weights "$t/jaw.csv" --out-vertices "$t/$kind.f32"
  read -r n m <<< "$(disp "$t/$kind.f32")"
  verts=$(grep -o "[0-9]* vertices" "$t/rig-$kind.txt" | head -1 | cut -d' ' -f1)
  [ "$n" -eq "$verts" ] || fail "$kind: apply wrote $n vertices, the file has $verts"
  # In the file's own units: assimp reads Blender's FBX in cm, glTF is metres.
  want=$([ $kind = fbx ] && echo 1.9616 || echo 0.019616)
  python3 -c "import sys; sys.exit(0 if abs($m-$want)<0.01*$want else 1)" || fail "$kind: jaw drop $m, expected $want"
done
# Animated, a character stands where its own file has the head (1.6 m up, Blender's): Blender
# imports the source file and mien animate's .glb of its rig into one scene, and their world
# bounding boxes agree at rest and at jawOpen = 1 (the file's key, the animation's last frame).
# Before, the animation's head sat at the origin in the kit's frame (1.6 m off).
printf '{"keys": [{"time": 0, "weights": {}}, {"time": 1, "weights": {"jawOpen": 1}}]}\n' > "$t/jaw_keys.json"
for kind in fbx glb; do
  "$mien" animate --keys "$t/jaw_keys.json" --fps 30 --face "$t/head-$kind.rig.glb" --out "$t/anim-$kind.glb" > /dev/null
  out=$(blender_run "$src/tests/cli/blender/check_placed.py" -- "$t/head.$kind" "$t/anim-$kind.glb" 30 | grep "^PLACED") ||
    fail "$kind: Blender did not compare the animation with its source"
  echo "$kind: $out"
  read -r _ _ rest _ jaw _ drop _ <<< "$out"
  python3 -c "import sys; sys.exit(0 if $rest < 1e-4 and $jaw < 1e-4 and $drop > 0.01 else 1)" ||
    fail "$kind: the animated character is not where its file has the head: $out"
done
# Any mesh with ARKit shapes is a face for apply as it is (no rig step needed).
"$mien" apply --face "$t/head.glb" --weights "$t/jaw.csv" --out-vertices "$t/direct.f32" > "$t/apply.txt"
grep -q "^wrote $t/direct.f32: 2 frames of [0-9]* vertices$" "$t/apply.txt" || fail "apply's report: $(cat "$t/apply.txt")"
head -n 2 "$t/jaw.csv" > "$t/jaw1.csv"  # one frame: "1 frame", not "1 frames"
"$mien" apply --face "$t/head.glb" --weights "$t/jaw1.csv" --out-vertices "$t/one.f32" > "$t/apply.txt"
grep -q "^wrote $t/one.f32: 1 frame of [0-9]* vertices$" "$t/apply.txt" || fail "apply's report: $(cat "$t/apply.txt")"
# --out-png: one frontal picture per frame, of the width asked for.
"$mien" apply --face "$t/head.glb" --weights "$t/jaw.csv" --out-vertices "$t/png.f32" --out-png "$t/png" --png-width 200
[ "$(ls "$t/png" | wc -l)" -eq 2 ] || fail "--out-png wrote $(ls "$t/png" | wc -l) images for the take's 2 frames"
cmp -s "$t/png/frame_00000.png" "$t/png/frame_00001.png" && fail "--out-png: the jaw drop does not show"
[ "$(identify -format %w "$t/png/frame_00000.png")" = 200 ] || fail "--png-width 200 not honoured"
python3 - "$t/direct.f32" "$t/glb.f32" <<'PY' || fail "apply on the source glb differs from apply on its rig"
import struct, sys
a, b = (open(p, "rb").read() for p in sys.argv[1:])
assert len(a) == len(b)
x, y = (struct.unpack("<%df" % (len(a) // 4), s) for s in (a, b))
sys.exit(0 if max(abs(p - q) for p, q in zip(x, y)) < 1e-5 else 1)  # float32 round trips, metres
PY

# Posing from portraits: solve and pose take --face.
"$mien" build-db --takes "$data/LiveLinkFace-takes/alex_rom_3.csv.gz" --out "$t/one.db" > /dev/null
"$mien" portrait --weights "$data/LiveLinkFace-takes/apfel.csv.gz" --out "$t/apfel.csv" > /dev/null
head -n 4 "$t/apfel.csv" > "$t/apfel3.csv"
"$mien" solve --db "$t/one.db" --portraits "$t/apfel3.csv" --face "$t/head-fbx.rig.glb" --out-vertices "$t/solve.f32"
[ "$(stat -c %s "$t/solve.f32")" -eq $((3 * 2344 * 12)) ] || fail "solve --face: wrong size"
"$mien" pose --db "$t/one.db" --portrait "$t/apfel3.csv" --row 1 --face "$t/head-fbx.rig.glb" --out "$t/pose"
[ "$(grep -c '^v ' "$t/pose/head-fbx.rig.obj")" -eq 2344 ] || fail "pose --face: character OBJ vertex count"
[ "$(grep -c '^v ' "$t/pose/face0.obj")" -eq 26719 ] || fail "pose --face: default face still posed"
# The character's material groups have no .mtl of their own: pose writes one beside its OBJ, and
# assimp reads its materials from it (the file's grey 0.8, not the 0.6 assimp gives a usemtl no
# .mtl defines).
if command -v assimp > /dev/null; then
  assimp dump "$t/pose/head-fbx.rig.obj" "$t/pose/assimp.xml" -r > /dev/null 2>&1 || fail "assimp cannot load pose/head-fbx.rig.obj"
  python3 - "$t/pose/assimp.xml" <<'PY2' || fail "assimp does not read pose/head-fbx.rig.obj's materials from its .mtl"
import re, sys
x = open(sys.argv[1]).read()
mats = re.findall(r'"(\w+)"\s*</MatProperty>.*?clr\.diffuse.*?>\s*([\d. ]+?)\s*</MatProperty>', x, re.S)
print("assimp materials:", mats)
sys.exit(0 if ("Skin", "0.800000 0.800000 0.800000") in mats else 1)
PY2
fi

# Bad input: exit 2, one line naming the file, nothing written or overwritten.
printf 'v 0 0 0\nv nan 1 0\nv 0 1 0\nf 1 2 3\n' > "$t/nan.obj"
expect_bad --absent "$t/nan.rig.glb" "nan.obj" -- "$mien" rig --mesh "$t/nan.obj" --out "$t/nan.rig.glb"
echo "not a mesh" > "$t/junk.fbx"
expect_bad --absent "$t/junk.rig.glb" "junk.fbx" -- "$mien" rig --mesh "$t/junk.fbx" --out "$t/junk.rig.glb"
expect_bad --absent "$t/m.rig.glb" "missing.glb" -- "$mien" rig --mesh "$t/missing.glb" --out "$t/m.rig.glb"
expect_bad --absent "$t/big.rig.glb" "more than 100 vertices" -- "$mien" rig --mesh "$t/head.glb" --out "$t/big.rig.glb" --max-vertices 100
expect_bad --absent "$t/x.obj" ".glb name" -- "$mien" rig --mesh "$t/head.glb" --out "$t/x.obj"
expect_bad --absent "$t/u.rig.glb" "furlongs" -- "$mien" rig --mesh "$t/head.glb" --out "$t/u.rig.glb" --units furlongs
cp "$t/glb.f32" "$t/keep.f32"
expect_bad "nan.obj" -- "$mien" apply --face "$t/nan.obj" --weights "$t/jaw.csv" --out-vertices "$t/keep.f32"
cmp -s "$t/keep.f32" "$t/glb.f32" || fail "a failed apply touched its output"
# An .mtl mien did not write where pose would write the character's: left as it is, exit 2.
mkdir -p "$t/theirs"; printf 'newmtl Skin\nKd 1 0 0\n' > "$t/theirs/head-fbx.rig.mtl"; cp "$t/theirs/head-fbx.rig.mtl" "$t/theirs.mtl"
# Nor anything else: the check comes before the kit's face0.obj and its mien_face.mtl are written.
expect_bad --absent "$t/theirs/head-fbx.rig.obj" --absent "$t/theirs/face0.obj" --absent "$t/theirs/mien_face.mtl" \
  "theirs/head-fbx.rig.mtl" -- "$mien" pose --db "$t/one.db" --portrait "$t/apfel3.csv" \
  --row 1 --face "$t/head-fbx.rig.glb" --out "$t/theirs"
cmp -s "$t/theirs.mtl" "$t/theirs/head-fbx.rig.mtl" || fail "pose replaced an .mtl it did not write"
# The kit's own mien_face.mtl, when someone else's file has that name: kept, nothing written.
mkdir -p "$t/theirs2"; printf 'newmtl skin\nKd 1 0 0\n' > "$t/theirs2/mien_face.mtl"
expect_bad --keep "$t/theirs2/mien_face.mtl" --absent "$t/theirs2/face0.obj" "theirs2/mien_face.mtl" "not written by mien" -- \
  "$mien" pose --db "$t/one.db" --portrait "$t/apfel3.csv" --out "$t/theirs2"
# A character whose file is named like a kit face (face0.glb): its OBJ would replace face0.obj.
mkdir -p "$t/clash"; cp "$t/head-fbx.rig.glb" "$t/clash/face0.glb"
expect_bad --absent "$t/clash/out" "face0.glb" "rename" -- "$mien" pose --db "$t/one.db" --portrait "$t/apfel3.csv" \
  --face "$t/clash/face0.glb" --out "$t/clash/out"
# One named like the kit's material file (mien_face.glb): its .mtl would replace the kit faces'.
cp "$t/head-fbx.rig.glb" "$t/clash/mien_face.glb"
expect_bad --absent "$t/clash/out" "mien_face.glb" "rename" -- "$mien" pose --db "$t/one.db" --portrait "$t/apfel3.csv" \
  --face "$t/clash/mien_face.glb" --out "$t/clash/out"
echo "cli_character: ok"
