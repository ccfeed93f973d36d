#!/usr/bin/env bash
# End-to-end test of the studio's timeline (issue 11): the real binary under a virtual X server
# sets keys at 0 s and 1 s from real drags, plays, scrubs to the middle and exports the
# animation (File > Export animation, Ctrl+E). Checks: the keys, playback frames and looping,
# the weights at the middle frame against `mien animate` on the same keys (src/mien/anim's
# sampling), the exported .glb's animation (parsed here, and loaded by mien's glTF reader via
# `mien animate --face`), and the pixels (the faces move during playback).
#   e2e_timeline.sh MIEN_STUDIO MIEN SOURCE_DIR OUT_DIR
set -euo pipefail
studio=$1 mien=$2 src=$3 out=$4
mkdir -p "$out"
rm -f "$out"/timeline-*
if [ -f "$out/mien.db" ] && [ "$out/mien.db" -ot "$studio" ]; then rm -f "$out/mien.db"; fi
command -v xvfb-run >/dev/null || { echo "FAIL: xvfb-run is not installed (apt-get install xvfb)"; exit 1; }
cd "$out"  # the export dialog's path is typed relative to here
xvfb-run -a -s "-screen 0 1280x800x24" "$studio" --script "$src/apps/studio/scripts/e2e_timeline.json" \
  --screenshot-dir "$out" --state-out "$out/timeline-final.json" --db "$out/mien.db" --width 1280 --height 800 \
  --data "$src/data"
python3 - "$studio" "$mien" "$out" "$src/data" <<'PY'
import json, struct, subprocess, sys
studio, mien, out, data = sys.argv[1:5]
failures = []
def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok: failures.append(what)
def state(f): return json.load(open(f"{out}/{f}"))
def compare(a, b, r, threshold=8):
    x, y, w, h = [int(round(v)) for v in r]
    res = subprocess.run([studio, "--compare", f"{out}/{a}", f"{out}/{b}", "--region", f"{x},{y},{w},{h}",
                          "--threshold", str(threshold)], capture_output=True, text=True, check=True)
    return json.loads(res.stdout)

s0, s1, s2, s3, s4, s5 = (state(f) for f in ["timeline-0.json", "timeline-1.json", "timeline-2.json", "timeline-3.json",
                                              "timeline-4-mid.json", "timeline-5.json"])
t1 = s1["timeline"]
check(s0["timeline"]["key_times"] == [0.0], f"K keyed the neutral pose at 0 s: {s0['timeline']['key_times']}")
check(t1["key_times"] == [0.0, 1.0], f"a click on the lane at 1 s, a drag, K: keys at {t1['key_times']}")
keys = s1["animation"]["keys"]
check(keys[1]["portrait"] == s1["portrait"], "the key at 1 s holds the portrait as dragged")
check(max(abs(a - b) for a, b in zip(keys[0]["weights"], keys[1]["weights"])) > 0.05, "the two keys' poses differ")
check(s2["timeline"]["playing"] and s2["timeline"]["frame"] == 10,
      f"Space plays, a frame per rendered frame: frame {s2['timeline']['frame']} after 10 frames")
check(s2["pose_version"] >= s1["pose_version"] + 10, "every played frame re-posed the faces")
# The frames shown run 0, 1, ..., 30, 0, 1, ...: 26 rendered frames (a screenshot, 24 waits, the
# state) after frame 10 comes frame 5.
check(s3["timeline"]["playing"] and s3["timeline"]["frame"] == 5,
      f"playback loops past the last key (frame 30) to 0: frame {s3['timeline']['frame']} 26 frames later")
t4 = s4["timeline"]
check(not t4["playing"] and t4["frame"] == 15 and abs(t4["playhead"] - 0.5) < 1e-12,
      f"scrubbed to the middle: frame {t4['frame']}, {t4['playhead']} s, playing {t4['playing']}")

# The reference: `mien animate` on the same keys (the studio's keys in ARKit form, cli_keys).
json.dump(t4["cli_keys"], open(f"{out}/timeline-keys.json", "w"))
subprocess.run([mien, "animate", "--data", data, "--keys", f"{out}/timeline-keys.json", "--fps", "30",
                "--out", f"{out}/timeline-ref.csv"], check=True, capture_output=True)
rows = [l.rstrip("\n").split(",") for l in open(f"{out}/timeline-ref.csv")]
header, frames = rows[0], rows[1:]
check(len(frames) == 31, f"mien animate: 31 frames (0..1 s at 30 fps): {len(frames)}")
ref = {header[c]: float(frames[15][c]) for c in range(2, 54)}
# The studio's 53 kit weights at frame 15 in ARKit form (xxx_L → XxxLeft; both-sided: the mean).
names, w = t4["weight_names"], t4["weights"]
arkit = {}
for n, v in zip(names, w):
    base, side = (n[:-2], n[-1]) if n.endswith(("_L", "_R")) else (n, "")
    a = base[0].upper() + base[1:]
    if a in ("BrowInnerUp", "CheekPuff"): arkit.setdefault(a, []).append(v)
    else: arkit[a + {"L": "Left", "R": "Right", "": ""}[side]] = [v]
studio_w = {k: sum(v) / len(v) for k, v in arkit.items()}
diff = max(abs(studio_w.get(k, 0.0) - ref[k]) for k in ref)
moving = [k for k in ref if abs(ref[k]) > 1e-3]
check(diff < 1e-9 and len(moving) > 3,
      f"the studio's weights at the middle frame equal src/mien/anim's (mien animate): max diff {diff:.2e} over 52, {len(moving)} moving")
k0 = {k: float(v) for k, v in zip(header[2:54], frames[0][2:54])}
k1 = {k: float(v) for k, v in zip(header[2:54], frames[30][2:54])}
between = all(min(k0[k], k1[k]) - 1e-12 <= ref[k] <= max(k0[k], k1[k]) + 1e-12 for k in ref)
check(between, "the middle frame lies between the two keys for every weight")

# The exported .glb: the animation parsed here.
import os
check(s5["error"] == "" and os.path.exists(f"{out}/timeline-anim.glb"), "Export animation wrote the file without an error")
b = open(f"{out}/timeline-anim.glb", "rb").read()
check(b[:4] == b"glTF", "the export is a glb")
n = struct.unpack("<I", b[12:16])[0]
g = json.loads(b[20:20 + n])
bin0 = 20 + n + 8
def accessor(i):
    a = g["accessors"][i]; v = g["bufferViews"][a["bufferView"]]
    off = bin0 + v.get("byteOffset", 0) + a.get("byteOffset", 0)
    comps = {"SCALAR": 1, "VEC3": 3}[a["type"]]
    return struct.unpack(f"<{a['count'] * comps}f", b[off:off + 4 * a["count"] * comps])
targets = g["meshes"][0]["extras"]["targetNames"]
check(len(targets) == 52 and targets[17] == "jawOpen", f"52 ARKit targets: {targets[:2]}...")
smp = g["animations"][0]["samplers"][0]
ch = g["animations"][0]["channels"][0]
times, vals = accessor(smp["input"]), accessor(smp["output"])
check(ch["target"]["path"] == "weights" and len(times) == 31 and len(vals) == 31 * 52,
      f"an animation of the weights, 31 frames: {len(times)} times, {len(vals)} values")
glb15 = {targets[t][0].upper() + targets[t][1:]: vals[15 * 52 + t] for t in range(52)}
d = max(abs(glb15[k] - ref[k]) for k in ref)
check(d < 1e-6, f"the glb's frame 15 equals mien's (float32): max diff {d:.2e}")
# mien's glTF reader loads it: mien animate plays the same keys on it (--face).
r = subprocess.run([mien, "animate", "--data", data, "--keys", f"{out}/timeline-keys.json", "--fps", "30",
                    "--face", f"{out}/timeline-anim.glb", "--out", f"{out}/timeline-reread.glb"], capture_output=True, text=True)
check(r.returncode == 0 and "wrote" in r.stdout, f"mien's glTF reader loads the export (mien animate --face): {r.stdout.strip()} {r.stderr.strip()}")
b2 = open(f"{out}/timeline-reread.glb", "rb").read()
check(len(b2) > 1000000, "and writes it again")

# Pixels: the faces move during playback (mouth), the timeline shows the keys.
f = s1["faces_screen"][0]
xs = [f[k][0] for k in ("mouth_left", "mouth_right", "lip_upper", "lip_lower")]
ys = [f[k][1] for k in ("mouth_left", "mouth_right", "lip_upper", "lip_lower")]
mouth = [min(xs) - 25, min(ys) - 25, max(xs) - min(xs) + 50, max(ys) - min(ys) + 50]
dm = compare("timeline-1-keys.png", "timeline-2-playing.png", mouth)
check(dm["changed_fraction"] > 0.05, f"the mouth moved between the key at 1 s and playback frame 10: {dm}")
track = s1["widgets"]["timeline/track"]
dt = compare("timeline-1-keys.png", "timeline-4-mid.png", track)
check(dt["changed"] > 0, f"the playhead moved on the track: {dt}")
sys.exit(1 if failures else 0)
PY
