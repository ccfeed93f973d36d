#!/usr/bin/env bash
# Consumer test: the assimp command-line tool (Debian's 5.2, the importer behind many engines'
# and converters' glTF support) loads the .glb mien animate writes: the default face, whose kit
# has an all-zero target (tongueOut), with its animation. assimp refuses a whole file over one
# accessor with neither a view nor sparse values, so this fails on such a file.
# Skips (exit 77) only when assimp is not installed.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/consumer_assimp"; rm -rf "$t"; mkdir -p "$t"
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v assimp > /dev/null || { echo "SKIP: assimp is not installed (apt-get install assimp-utils)"; exit 77; }
cat > "$t/keys.json" <<'K'
{"keys": [{"time": 0.0, "weights": {}}, {"time": 0.5, "weights": {"jawOpen": 0.8, "mouthSmileLeft": 0.5}}]}
K
"$mien" animate --keys "$t/keys.json" --fps 30 --out "$t/anim.glb" > /dev/null 2>&1
assimp info "$t/anim.glb" > "$t/info.txt" 2>&1 || { grep -v '%' "$t/info.txt" | tail -5; fail "assimp cannot load anim.glb"; }
grep -q '^Animations: *1$' "$t/info.txt" || fail "assimp sees no animation: $(grep Animations "$t/info.txt")"
meshes=$(sed -n 's/^Meshes: *\([0-9]*\)$/\1/p' "$t/info.txt")
[ "${meshes:-0}" -ge 5 ] || fail "assimp sees $meshes meshes"
# And converts it (what a pipeline does with it): an OBJ with the face's vertices.
assimp export "$t/anim.glb" "$t/anim.obj" > "$t/export.txt" 2>&1 || { tail -5 "$t/export.txt"; fail "assimp export failed"; }
v=$(grep -c '^v ' "$t/anim.obj")
[ "$v" -ge 20000 ] || fail "assimp's OBJ has $v vertices"
echo "assimp: anim.glb loads ($meshes meshes, 1 animation), converts to an OBJ of $v vertices"
