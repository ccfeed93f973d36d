#!/usr/bin/env bash
# Consumer test: three.js (npm) GLTFLoader + AnimationMixer in headless Chromium (Debian's)
# load the .glb mien animate writes; the morph weights at sample times equal mien's (the Live
# Link CSV of the same keys) and, between samples, their linear blend, to 1e-3. Renders the
# face at t=0.8 s (both eyes open, a smile) to consumer_threejs/face.png (docs/images/export-threejs.png); the eyes come in
# as the studio shows them (opaque iris and pupil materials, no overlay shell or eyelashes).
# Skips (exit 77) only when Chromium or Node.js/npm are not installed.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/consumer_threejs"; mkdir -p "$t"; rm -f "$t"/*.glb "$t"/*.csv "$t"/*.json "$t"/*.png
fail() { echo "FAIL: $*" >&2; exit 1; }
chromium="${CHROMIUM:-/usr/bin/chromium}"
[ -x "$chromium" ] || { echo "SKIP: chromium is not installed (apt-get install chromium)"; exit 77; }
command -v node > /dev/null && command -v npm > /dev/null || { echo "SKIP: node/npm are not installed"; exit 77; }

# The npm packages, pinned by the lock, installed beside the build (never in the source tree).
cp "$src/tests/consumers/threejs/package.json" "$src/tests/consumers/threejs/package-lock.json" \
   "$src/tests/consumers/threejs/check.mjs" "$t/"
if ! cmp -s "$t/package-lock.json" "$t/node_modules/.mien-lock" 2> /dev/null; then
  (cd "$t" && npm ci --no-audit --no-fund --loglevel=error) || fail "npm ci failed"
  cp "$t/package-lock.json" "$t/node_modules/.mien-lock"
fi

cat > "$t/keys.json" <<'K'
{"keys": [{"time": 0.0, "weights": {}},
          {"time": 0.4, "weights": {"jawOpen": 0.9, "eyeBlinkLeft": 1, "browInnerUp": 0.3}},
          {"time": 0.8, "weights": {"jawOpen": 0.35, "mouthSmileLeft": 0.6}, "interp": "linear"},
          {"time": 1.2, "weights": {"jawOpen": 0.6}, "interp": "step"},
          {"time": 1.5, "weights": {"mouthSmileLeft": 1, "mouthSmileRight": 1, "eyeBlinkLeft": 0.5}}]}
K
fps=30
"$mien" animate --keys "$t/keys.json" --fps $fps --out "$t/anim.glb" > /dev/null
"$mien" animate --keys "$t/keys.json" --fps $fps --out "$t/anim.csv" > /dev/null
times="0,0.1,0.2,0.35,0.4,0.55,0.7,0.9,1.0,1.25,1.4,1.5,0.0166666,0.45,0.8166666,1.2166666"
CHROMIUM="$chromium" node "$t/check.mjs" "$t/anim.glb" "$times" "$t/face.png" 0.8 > "$t/three.json" 2> "$t/three.err" \
  || { cat "$t/three.err"; fail "three.js check did not run"; }
python3 - "$t/three.json" "$t/anim.csv" $fps <<'P' || fail "three.js does not see what mien wrote"
import csv, json, math, sys
rep = json.load(open(sys.argv[1]))
rows = list(csv.DictReader(open(sys.argv[2])))
fps = int(sys.argv[3])
assert len(rep["names"]) == 52 and rep["names"][17] == "jawOpen", rep["names"][:3]
assert len(rep["clips"]) == 1 and abs(rep["clips"][0]["duration"] - (len(rows) - 1) / fps) < 1e-6, rep["clips"]
def mien(name, t):  # the CSV's samples, linear in between (the file's LINEAR sampler)
    col = name[0].upper() + name[1:]
    x = t * fps; f = min(int(math.floor(x + 1e-9)), len(rows) - 1); s = x - f
    a = float(rows[f][col]); b = float(rows[min(f + 1, len(rows) - 1)][col])
    return a + (b - a) * s
worst = 0.0
for t, vals in rep["at"].items():
    for name, v in vals.items():
        worst = max(worst, abs(v - mien(name, float(t))))
assert worst < 1e-3, ("largest difference", worst)
assert rep["at"]["0.4"]["jawOpen"] > 0.85, rep["at"]["0.4"]["jawOpen"]
assert rep["rendered"], rep.get("renderError")
mats = rep["materials"]
assert not any(m in mats for m in ("M_EyeOcclusion", "M_EyeBlend", "M_LacrimalFluid", "M_EyeLashes")), sorted(mats)
def lum(c): return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
for m in ("M_EyeIris", "M_EyePupil", "M_ScleraLeft", "M_Teeth"):
    assert m in mats and mats[m]["triangles"] > 0 and mats[m]["opacity"] == 1 and not mats[m]["transparent"], (m, mats.get(m))
assert lum(mats["M_EyePupil"]["color"]) < lum(mats["M_EyeIris"]["color"]) < 0.1 < 0.5 < lum(mats["M_ScleraLeft"]["color"]), mats
print("three.js: %d targets, clip of %.3f s, %d times, largest |three.js - mien| = %.2e"
      % (len(rep["names"]), rep["clips"][0]["duration"], len(rep["at"]), worst))
P
[ -s "$t/face.png" ] || fail "no screenshot"

# Rig files (mien rig's output) load as they are: 52 ARKit targets by name, and jawOpen moves the
# mesh as far in three.js as mien apply moves the source (metres in the glb; apply answers in
# the source file's units). Two rigs: one from a file's own ARKit shapes, one fitted (MediaPipe's
# canonical face, an OBJ in cm, rigged with no hint).
data="${MIEN_DATA:-$src/data}"
printf '{"keys": [{"time": 0, "weights": {}, "interp": "step"}, {"time": 1, "weights": {"jawOpen": 1}}]}' > "$t/jaw.json"
printf '{"keys": [{"time": 0, "weights": {"mouthSmileLeft": 0.5}}]}' > "$t/one.json"
"$mien" animate --keys "$t/jaw.json" --fps 1 --out "$t/jaw.csv" > /dev/null
"$mien" animate --keys "$t/one.json" --out "$t/kit.glb" > /dev/null
"$mien" rig --mesh "$t/kit.glb" --out "$t/kit.rig.glb" > /dev/null 2> "$t/rig-kit.err" || { cat "$t/rig-kit.err"; fail "rig of kit.glb"; }
if [ -f "$data/mediapipe-face-geometry/canonical_face_model.obj" ]; then
  "$mien" rig --mesh "$data/mediapipe-face-geometry/canonical_face_model.obj" --out "$t/mp.rig.glb" > /dev/null 2> "$t/rig-mp.err" \
    || { cat "$t/rig-mp.err"; fail "rig of the MediaPipe face"; }
fi
for r in kit mp; do
  [ -f "$t/$r.rig.glb" ] || continue
  "$mien" apply --face "$t/$r.rig.glb" --weights "$t/jaw.csv" --out-vertices "$t/$r.f32" > /dev/null 2>&1 || fail "apply $r"
  CHROMIUM="$chromium" node "$t/check.mjs" "$t/$r.rig.glb" "0" "" 0 > "$t/$r.json" 2> "$t/$r.err" \
    || { cat "$t/$r.err"; fail "three.js did not load $r.rig.glb"; }
  to_m=$([ $r = mp ] && echo 0.01 || echo 1)
  python3 - "$t/$r.json" "$t/$r.f32" "$to_m" "$r" <<'P' || fail "three.js does not see $r.rig.glb as mien wrote it"
import json, struct, sys
rep = json.load(open(sys.argv[1]))
b = open(sys.argv[2], "rb").read(); n = len(b) // 24
a = struct.unpack("<%df" % (6 * n), b)
apply_max = max(sum((a[3 * n + 3 * i + k] - a[3 * i + k]) ** 2 for k in range(3)) ** 0.5 for i in range(n)) * float(sys.argv[3])
names = rep["names"]
assert len(names) == 52 and "jawOpen" in names and "eyeBlinkLeft" in names and "mouthSmileRight" in names, names[:5]
three_max = rep["maxDisplacement"]["jawOpen"]
assert apply_max > 0.005, ("jawOpen barely moves the mesh", apply_max)
assert abs(three_max - apply_max) < 1e-4 + 1e-3 * apply_max, (three_max, apply_max)
print("three.js loads %s.rig.glb: %d targets, jawOpen moves %.4f m (mien apply: %.4f m)" % (sys.argv[4], len(names), three_max, apply_max))
P
done
