#!/usr/bin/env bash
# Consumer test: Blender (Debian's package, headless) imports the .glb mien animate writes,
# finds the 52 ARKit shape keys and an action with their curves, and every shape key's value
# at every frame equals mien's (the Live Link CSV of the same keys at the same fps) to 1e-3; the
# eyes come in as the studio shows them: iris and pupil materials, dark in the Solid view, and no
# overlay shell (eye occlusion, eye blend, lacrimal fluid) or eyelash material.
# Skips (exit 77) only when Blender is not installed.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/consumer_blender"; rm -rf "$t"; mkdir -p "$t"
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v blender > /dev/null || { echo "SKIP: blender is not installed (apt-get install blender)"; exit 77; }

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
blender -b --factory-startup --python "$src/tests/consumers/blender_check.py" -- "$t/anim.glb" $fps "$t/blender.json" \
  > "$t/blender.log" 2>&1 || { tail -20 "$t/blender.log"; fail "blender exited with an error"; }
[ -s "$t/blender.json" ] || { tail -20 "$t/blender.log"; fail "blender wrote no report"; }
python3 - "$t/blender.json" "$t/anim.csv" $fps <<'P' || fail "Blender does not see what mien wrote"
import csv, json, sys
rep = json.load(open(sys.argv[1]))
rows = list(csv.DictReader(open(sys.argv[2])))
fps = int(sys.argv[3])
keys = [k for k in rep["shape_keys"] if k != "Basis"]
assert len(keys) == 52, ("shape keys", len(keys))
assert "jawOpen" in keys and "eyeBlinkLeft" in keys and "tongueOut" in keys
assert rep["action"], "no action"
curves = [c for c in rep["curves"] if c.startswith("key_blocks")]
assert len(curves) == 52 and 'key_blocks["jawOpen"].value' in curves, curves[:3]
# Frame f of Blender's timeline is t = f/fps; mien's CSV row r is at r/fps.
first, last = rep["frame_range"]
assert first == 0 and last == len(rows) - 1, (first, last, len(rows))
worst = 0.0
for f, vals in rep["values"].items():
    row = rows[int(f)]
    for name, v in vals.items():
        want = float(row[name[0].upper() + name[1:]])
        worst = max(worst, abs(v - want))
assert worst < 1e-3, ("largest difference", worst)
jaw = [rep["values"][str(f)]["jawOpen"] for f in (6, 12, 18)]
assert max(jaw) > 0.3, jaw  # the keys really moved it
mats = rep["materials"]
for m in ("M_EyeOcclusion", "M_EyeBlend", "M_LacrimalFluid", "M_EyeLashes"):
    assert not any(n.startswith(m) for n in mats), ("an overlay is imported", m, sorted(mats))
def lum(c): return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
for m in ("M_EyeIris", "M_EyePupil", "M_ScleraLeft", "M_Teeth"):
    assert m in mats and mats[m]["polygons"] > 0, (m, sorted(mats))
assert lum(mats["M_EyePupil"]["viewport"]) < lum(mats["M_EyeIris"]["viewport"]) < 0.1 < 0.5 < lum(mats["M_ScleraLeft"]["viewport"]), mats
print("blender: materials %s; pupil %.3f, iris %.3f, sclera %.3f (viewport luminance)"
      % (", ".join(sorted(mats)), lum(mats["M_EyePupil"]["viewport"]), lum(mats["M_EyeIris"]["viewport"]),
         lum(mats["M_ScleraLeft"]["viewport"])))
print("blender: %d shape keys, %d curves, %d frames, largest |Blender - mien| = %.2e; jawOpen at frames 6,12,18 = %s"
      % (len(keys), len(curves), len(rows), worst, ", ".join("%.4f" % j for j in jaw)))
P
