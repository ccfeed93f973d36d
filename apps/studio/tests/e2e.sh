#!/usr/bin/env bash
# End-to-end tests of mien-studio: the real binary under a virtual X server (Mesa llvmpipe),
# driven by a script of real input events; checks the state files and compares screenshots.
#   e2e.sh drag|library MIEN_STUDIO SOURCE_DIR OUT_DIR
set -euo pipefail
name=$1 studio=$2 src=$3 out=$4
mkdir -p "$out"
rm -f "$out/$name"-* "$out/full/$name"-*
# A database older than the binary may be from another format: the studio rebuilds a missing one.
if [ -f "$out/mien.db" ] && [ "$out/mien.db" -ot "$studio" ]; then rm -f "$out/mien.db"; fi
command -v xvfb-run >/dev/null || { echo "FAIL: xvfb-run is not installed (apt-get install xvfb)"; exit 1; }
xvfb-run -a -s "-screen 0 1280x800x24" "$studio" --script "$src/apps/studio/scripts/e2e_$name.json" \
  --screenshot-dir "$out" --state-out "$out/$name-final.json" --db "$out/mien.db" --width 1280 --height 800
if [ "$name" = drag ]; then  # the same script, the whole window redrawn every frame: same pixels?
  mkdir -p "$out/full"
  xvfb-run -a -s "-screen 0 1280x800x24" "$studio" --script "$src/apps/studio/scripts/e2e_$name.json" \
    --screenshot-dir "$out/full" --db "$out/mien.db" --width 1280 --height 800 --full-redraw
fi
echo "screenshots and states in $out"
python3 - "$name" "$studio" "$out" <<'PY'
import json, subprocess, sys
name, studio, out = sys.argv[1:4]
failures = []
def state(f): return json.load(open(f"{out}/{f}"))
def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok: failures.append(what)
def compare(a, b, r, threshold=8):
    x, y, w, h = [int(round(v)) for v in r]
    res = subprocess.run([studio, "--compare", f"{out}/{a}", f"{out}/{b}", "--region", f"{x},{y},{w},{h}",
                          "--threshold", str(threshold)], capture_output=True, text=True, check=True)
    return json.loads(res.stdout)
def box(points, pad):
    xs = [p[0] for p in points]; ys = [p[1] for p in points]
    return [min(xs) - pad, min(ys) - pad, max(xs) - min(xs) + 2 * pad, max(ys) - min(ys) + 2 * pad]

if name == "drag":
    s0, s1, s2, s3 = (state(f"drag-{i}.json") for i in range(4))
    P = 53  # lip_outer_corner_left
    y0, y2 = s0["portrait"][2 * P + 1], s2["portrait"][2 * P + 1]
    check(y2 - y0 > 0.5, f"the mouth corner moved up in the portrait: {y0:.3f} -> {y2:.3f} cm")
    check(s2["selection"] == [P], f"the dragged point is selected: {s2['selection']}")
    check(s1["pose_version"] > s0["pose_version"] + 5, "the faces were re-posed during the drag, before the release")
    check(s3["portrait"] == s0["portrait"], "undo restores the portrait exactly")
    f = s0["faces_screen"][0]
    mouth = box([f["mouth_left"], f["mouth_right"], f["lip_upper"], f["lip_lower"]], 25)
    vp = f["viewport"]
    far = [vp[0], vp[1], vp[2], max(10, f["brow_left"][1] - 70 - vp[1])]  # the top of the head and background
    d_mouth = compare("drag-0-before.png", "drag-1-during.png", mouth)
    d_far = compare("drag-0-before.png", "drag-1-during.png", far)
    check(d_mouth["changed_fraction"] > 0.05, f"3D pixels around the mouth changed mid-drag: {d_mouth}")
    check(d_far["changed_fraction"] < 0.005, f"3D pixels far from the mouth (top of the head) stayed: {d_far}")
    side = [vp[0], vp[1], 30, vp[3] - 60]  # background beside the head
    d_side = compare("drag-0-before.png", "drag-1-during.png", side, threshold=0)
    check(d_side["changed"] == 0, f"the background beside the head did not change at all: {d_side}")
    d_undo = compare("drag-0-before.png", "drag-3-undone.png", s0["faces_rect"], threshold=0)
    check(d_undo["changed"] == 0, f"undo brings the first 3D view back exactly: {d_undo}")
    for shot in ["drag-0-before.png", "drag-1-during.png", "drag-2-after.png", "drag-3-undone.png"]:
        d_full = compare(shot, "full/" + shot, [0, 0, 1280, 770], threshold=0)  # not the status line's timings
        check(d_full["changed"] == 0, f"{shot}: redrawing only what changed gives the whole redraw's pixels (above the status line): {d_full}")
elif name == "library":
    s0, s1 = state("library-0.json"), state("library-1.json")
    mouth = set(range(45, 71))  # upper_lip + lower_lip
    moved = [i for i in range(71) if s0["portrait"][2*i:2*i+2] != s1["portrait"][2*i:2*i+2]]
    check(len(moved) > 10 and set(moved) <= mouth, f"the click swapped the mouth's points only: {len(moved)} moved {moved[:6]}...")
    check(s1["undo_depth"] == s0["undo_depth"] + 1, "one undo step")
    f = s0["faces_screen"][0]
    d = compare("library-0-before.png", "library-1-after.png",
                box([f["mouth_left"], f["mouth_right"], f["lip_upper"], f["lip_lower"]], 25))
    check(d["changed_fraction"] > 0.02, f"the 3D mouth changed: {d}")
sys.exit(1 if failures else 0)
PY
