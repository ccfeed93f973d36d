#!/usr/bin/env bash
# A character file as Blender makes it (docs/CHARACTERS.md, "Files from other tools"): the ICT head
# imported from its OBJ (flat-shaded: both exporters split every corner, 26,719 → 104,988 vertices)
# with its object turned and the turn left on (20° about x, 30° about z), as glTF and FBX. `mien rig`
# fits it with the turn undone (it was refused: "the landmarks do not look like a face") and the rig
# maps back to the file's own frame; the rig writes each split corner once. The same head with its
# rotation typed in as (20°, 0, 30°), replacing the importer's 90° about x, lies face up in the file
# once the turn is undone: refused until the search took the 24 axis-aligned orientations (Session 17).
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_blender_files"; rm -rf "$t"; mkdir -p "$t"
source "$src/tests/cli/lib.sh"
command -v blender >/dev/null || fail "blender is not installed (scripts/setup installs it)"
kit="$src/data/ICT-FaceKit/FaceXModel"
zcat "$kit/generic_neutral_mesh.obj.gz" > "$t/ict.obj"
cp "$kit/ICTFaceModelMaterial.mtl" "$t/"
[ "$(blender -b --factory-startup --python "$src/tests/cli/blender/make_turned_ict.py" -- "$t" 2>&1 | grep -c '^made ')" -eq 4 ] ||
  fail "Blender did not make the fixtures"

# A take: frame 0 neutral, frame 1 JawOpen = 1.
jaw_take "$src/data/LiveLinkFace-takes/apfel.csv.gz" "$t/jaw.csv"

# The vertices of a .glb as mien reads a file (node transforms applied; an accessor several
# primitives share read once), float32 [V][3] to stdout's file; and its glTF vertex count.
glb_vertices() { python3 - "$@" <<'PY'
import json, struct, sys
b = open(sys.argv[1], "rb").read()
n = struct.unpack_from("<I", b, 12)[0]
j = json.loads(b[20:20 + n])
binary = b[20 + n + 8:]
def accessor(i):
    a = j["accessors"][i]; v = j["bufferViews"][a["bufferView"]]
    assert a["componentType"] == 5126 and a["type"] == "VEC3" and v.get("byteStride", 12) == 12
    f = struct.unpack_from("<%df" % (3 * a["count"]), binary, v.get("byteOffset", 0) + a.get("byteOffset", 0))
    return [f[3 * i:3 * i + 3] for i in range(a["count"])]
def mul(A, B): return [[sum(A[r][k] * B[k][c] for k in range(4)) for c in range(4)] for r in range(4)]
def trs(node):
    if "matrix" in node: return [[node["matrix"][4 * c + r] for c in range(4)] for r in range(4)]
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    R = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    s, t = node.get("scale", [1, 1, 1]), node.get("translation", [0, 0, 0])
    return [[R[r][c] * s[c] for c in range(3)] + [t[r]] for r in range(3)] + [[0, 0, 0, 1]]
out = []
def walk(i, parent):
    node = j["nodes"][i]; M = mul(parent, trs(node))
    if "mesh" in node:
        seen = set()
        for p in j["meshes"][node["mesh"]]["primitives"]:
            key = (p["attributes"]["POSITION"], p["attributes"].get("TEXCOORD_0", -1))
            if key in seen: continue
            seen.add(key)
            for q in accessor(key[0]):
                out.append([sum(M[r][k] * q[k] for k in range(3)) + M[r][3] for r in range(3)])
    for c in node.get("children", []): walk(c, M)
I = [[float(r == c) for c in range(4)] for r in range(4)]
for i in j["scenes"][j.get("scene", 0)]["nodes"]: walk(i, I)
if len(sys.argv) > 2: open(sys.argv[2], "wb").write(struct.pack("<%df" % (3 * len(out)), *[x for v in out for x in v]))
print(len(out))
PY
}

for head in turned lying; do
  for ext in glb fbx; do
    kind=$ext; [ "$head" = turned ] || kind="$head-$ext"
    "$mien" rig --mesh "$t/ict_$head.$ext" --out "$t/$kind.rig.glb" > "$t/$kind.out" 2> "$t/$kind.err" ||
      fail "$kind: the $head head is not rigged: $(grep -av '^loading\|rigging (' "$t/$kind.err" | tail -1)"
    grep -aq "its object's turn (36° about .*) undone" "$t/$kind.err" || fail "$kind: the reason line: $(grep -a vertices "$t/$kind.err")"
    [ "$head" = turned ] || grep -aq "up -z (where a face was found)" "$t/$kind.err" ||
      fail "$kind: lying face up, the reason line: $(grep -a vertices "$t/$kind.err")"
    "$mien" apply --face "$t/$kind.rig.glb" --weights "$t/jaw.csv" --out-vertices "$t/$kind.f32"
    # Each split corner once: the head's distinct (position, UV) pairs, not the file's 104,988.
    n=$(glb_vertices "$t/$kind.rig.glb")
    [ "$n" -lt 30000 ] || fail "$kind: the rig has $n vertices"
  done
done
# In the file's own frame: at rest, apply gives the glTF's vertices (node transform applied), and
# the jaw drops by what it drops in the kit (4.0 cm at the chin) in the file's metres.
for head in turned lying; do
pre=""; [ "$head" = turned ] || pre="$head-"
[ "$(glb_vertices "$t/ict_$head.glb" "$t/file-$head.f32")" -eq 104988 ] || fail "the glTF is not Blender's split head"
python3 - "$t/${pre}glb.f32" "$t/file-$head.f32" "$t/${pre}fbx.f32" <<'PY' || fail "the rig of the $head head is not in the file's frame"
import math, struct, sys
def frames(path, k):
    b = open(path, "rb").read(); f = struct.unpack("<%df" % (len(b) // 4), b); n = len(f) // (3 * k)
    return [[f[3 * (m * n + i):3 * (m * n + i) + 3] for i in range(n)] for m in range(k)]
A, (F,), B = frames(sys.argv[1], 2), frames(sys.argv[2], 1), frames(sys.argv[3], 2)
assert len(A[0]) == len(F), (len(A[0]), len(F))
rest = max(abs(a - f) for p, q in zip(A[0], F) for a, f in zip(p, q))
drop = lambda X: max(math.dist(p, q) for p, q in zip(X[0], X[1]))
jaw, fjaw = drop(A), drop(B)
print("rest %.2g m from the file's vertices, jaw drop %.4f m; FBX: %d vertices, jaw drop %.2f units" %
      (rest, jaw, len(B[0]), fjaw))
# assimp's FBX: its own vertex order, in Blender's FBX units (cm of the metres it read): the same
# jaw drop, 100 times the number.
assert rest < 1e-5 and 0.035 < jaw < 0.045 and abs(fjaw / 100 - jaw) < 0.05 * jaw, (rest, jaw, fjaw)
PY
done
echo "cli_blender_files: ok"
