#!/usr/bin/env bash
# End-to-end tests of mien-studio: the real binary under a virtual X server (Mesa llvmpipe),
# driven by a script of real input events; checks the state files and compares screenshots.
#   e2e.sh drag|library|smile|smirk|camera|dialog|moved_build|character MIEN_STUDIO SOURCE_DIR OUT_DIR [MIEN]
# (MIEN, the CLI: the library test checks the studio's clicks against mien assemble and mien library --fit.)
set -euo pipefail
name=$1 studio=$2 src=$3 out=$4 mien=${5:-}
mkdir -p "$out"
rm -rf "$out/$name"-* "$out/full/$name"-* "$out/xdg-$name"
# The studio's own files (Ctrl+S's session) go to a folder of this test, never the user's.
export XDG_DATA_HOME="$out/xdg-$name"
# A database older than the binary may be from another format: the studio rebuilds a missing one.
# Tests run in parallel share it: the first builds it under a lock, the others wait.
exec 9>"$out/mien.db.lock"
flock 9
if [ -f "$out/mien.db" ] && [ "$out/mien.db" -ot "$studio" ]; then rm -f "$out/mien.db"; fi
command -v xvfb-run >/dev/null || { echo "FAIL: xvfb-run is not installed (apt-get install xvfb)"; exit 1; }
if [ ! -f "$out/mien.db" ]; then
  # (its screenshots and states go to a folder of their own, not the current directory)
  mkdir -p "$out/db-build"
  xvfb-run -a -s "-screen 0 1280x800x24" "$studio" --script "$src/apps/studio/scripts/e2e_drag.json" \
    --db "$out/mien.db" --width 1280 --height 800 --screenshot-dir "$out/db-build" >/dev/null
fi
flock -u 9
run_studio=("$studio")
if [ "$name" = moved_build ]; then
  # A build moved to another folder: the binary alone, the layouts and the data beside it (as an
  # install puts them); nothing may come from the build or source tree baked into it.
  moved="$out/$name-tree"
  mkdir -p "$moved/bin"
  cp "$studio" "$moved/bin/mien-studio"
  cp -r "$src/layouts" "$moved/layouts"
  mkdir -p "$moved/bin/data"  # a folder of its own (links inside), so its path shows in the log
  for d in "$src/data"/*; do ln -s "$(realpath "$d")" "$moved/bin/data/$(basename "$d")"; done
  run_studio=(env -u MIEN_DATA -u MIEN_DATA_DIR -u MIEN_LAYOUT_DIR "$moved/bin/mien-studio")
fi
# The character script drops a file by its path in the source tree.
if [ "$name" = character ]; then cd "$src"; rm -rf "$out/character-cached"; fi
xvfb-run -a -s "-screen 0 1280x800x24" "${run_studio[@]}" --script "$src/apps/studio/scripts/e2e_$name.json" \
  --screenshot-dir "$out" --state-out "$out/$name-final.json" --db "$out/mien.db" --width 1280 --height 800 \
  2> >(tee "$out/$name-stderr.txt" >&2)
if [ "$name" = drag ]; then
  # The same script, the whole window redrawn every frame, the 3D view at full resolution with
  # the full meshes and the portrait's lines whole during the drag too: the same pixels at rest?
  # (During the drag the portrait's lines go through fewer points: compared apart below.)
  mkdir -p "$out/full"
  xvfb-run -a -s "-screen 0 1280x800x24" "$studio" --script "$src/apps/studio/scripts/e2e_$name.json" \
    --screenshot-dir "$out/full" --db "$out/mien.db" --width 1280 --height 800 --full-redraw --interactive-scale 1 \
    --interactive-lod 1 --interactive-strokes 0
fi
if [ "$name" = character ]; then  # the same file again: its cached rig, no fit
  mkdir -p "$out/character-cached"
  xvfb-run -a -s "-screen 0 1280x800x24" "$studio" --script "$src/apps/studio/scripts/e2e_$name.json" \
    --screenshot-dir "$out/character-cached" --db "$out/mien.db" --width 1280 --height 800
fi
if [ "$name" = library ]; then
  # The same placements headless: every component from the neutral portrait, one at a time.
  [ -n "$mien" ] || { echo "FAIL: the library test needs the mien CLI (5th argument)"; exit 1; }
  for cat in left_eye_area right_eye_area mouth; do
    for k in 1 2 3 4 5 6 7 8 9 10; do
      "$mien" assemble --db "$out/mien.db" --pick "$cat=$k" --out "$out/library-cli-$cat-$(printf %02d $k).csv" >/dev/null
    done
  done
  rm -rf "$out/library-cli"
  "$mien" library --db "$out/mien.db" --out "$out/library-cli" --fit >/dev/null
fi
echo "screenshots and states in $out"
python3 - "$name" "$studio" "$out" <<'PY'
import json, os, subprocess, sys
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
    check(d_mouth["changed_fraction"] > 0.05, f"3D pixels around the mouth changed mid-drag: {d_mouth}")
    # Mid-drag the 3D view is drawn at half resolution (shown stretched), decimated heads: the
    # same head, softer.
    d_far_mid = compare("drag-0-before.png", "drag-1-during.png", far)
    check(d_far_mid["mean_abs"] < 2, f"mid-drag, the top of the head is the same picture at a lower resolution: {d_far_mid}")
    # Released: full resolution again, and only the mouth's surroundings differ from before.
    d_far = compare("drag-0-before.png", "drag-2-after.png", far)
    check(d_far["changed_fraction"] < 0.005, f"3D pixels far from the mouth (top of the head) stayed: {d_far}")
    # background beside the head, above the mouth (after the release the hovered point's
    # tooltip reaches into the view there)
    side = [vp[0], vp[1], 30, mouth[1] - vp[1]]
    d_side = compare("drag-0-before.png", "drag-2-after.png", side, threshold=0)
    check(d_side["changed"] == 0, f"the background beside the head did not change at all: {d_side}")
    d_undo = compare("drag-0-before.png", "drag-3-undone.png", s0["faces_rect"], threshold=0)
    check(d_undo["changed"] == 0, f"undo brings the first 3D view back exactly: {d_undo}")
    top = int(s0["widgets"]["status/line"][1])  # not the status line's timings
    for shot in ["drag-0-before.png", "drag-2-after.png", "drag-3-undone.png"]:
        d_full = compare(shot, "full/" + shot, [0, 0, 1280, top], threshold=0)
        check(d_full["changed"] == 0, f"{shot}: redrawing only what changed, after a drag at half resolution of decimated heads, gives the whole redraw's pixels at full resolution (above the status line): {d_full}")
    fr = s0["faces_rect"]  # during the drag: equal outside the 3D view, the same picture softer inside
    cx, cy, cw, ch = [int(round(v)) for v in s1["widgets"]["portrait/canvas"]]
    for part in [[0, 0, cx, top], [cx, 0, cw, cy], [cx, cy + ch, cw, top - cy - ch], [cx + cw, 0, int(fr[0]) - cx - cw, top]]:
        d_left = compare("drag-1-during.png", "full/drag-1-during.png", part, threshold=0)
        check(d_left["changed"] == 0, f"drag-1-during.png: redrawing only what changed gives the whole redraw's pixels left of the 3D view, around the portrait {part}: {d_left}")
    # The moving portrait's lines through fewer points, none of the others 0.25 px from them: the same drawing.
    d_canvas = compare("drag-1-during.png", "full/drag-1-during.png", [cx, cy, cw, ch])
    check(d_canvas["mean_abs"] < 1 and d_canvas["changed_fraction"] < 0.02,
          f"drag-1-during.png: the moving portrait's simplified lines draw the whole ones: {d_canvas}")
    d_view = compare("drag-1-during.png", "full/drag-1-during.png", fr)
    check(d_view["mean_abs"] < 2 and d_view["changed_fraction"] < 0.1,
          f"drag-1-during.png: the half-resolution 3D view of decimated heads is the full one, softer: {d_view}")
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
    # Parts that fit (issue 9): the mouth under the nose, each eye under its brow, the part pinned.
    p = s1["portrait"]
    y = lambda i: p[2 * i + 1]
    nose_base = min(y(i) for i in range(36, 45))
    check(max(y(i) for i in mouth) < nose_base, f"the placed mouth is below the nose: top {max(y(i) for i in mouth):.2f} < {nose_base:.2f} cm")
    for eye, brow, side in [(range(26, 36), range(8, 16), "left"), (range(16, 26), range(0, 8), "right")]:
        check(max(y(i) for i in eye) < min(y(i) for i in brow), f"the {side} eye does not overlap its brow")
    check(s1["pinned"] == sorted(mouth), f"the placed mouth is pinned: {s1['pinned'][:4]}...")
    check(0 <= s1["query"]["own_distance_mm"] < 5, f"the ghost's distance is reported: {s1['query']['own_distance_mm']:.2f} mm")
    # One placement (issue 9): every component clicked in the studio from the neutral portrait is
    # the portrait mien assemble writes for it, and the face it poses is the one mien library
    # --fit measures (the posed face's own portrait within 1 mm, mean, of the assembled one).
    import csv
    fits = {e["json"][:-5]: e for e in json.load(open(f"{out}/library-cli/library.json"))}
    regions = {"left_eye_area": list(range(8, 16)) + list(range(26, 36)),
               "right_eye_area": list(range(0, 8)) + list(range(16, 26)), "mouth": sorted(mouth)}
    worst_xy, worst_ghost, worst_mm, pins_ok = 0.0, 0.0, 0.0, True
    for cat, pts in regions.items():
        for k in range(1, 11):
            key = f"{cat}_{k:02d}"
            st = state(f"library-{cat}-{k:02d}.json")
            cli = [float(v) for v in list(csv.reader(open(f"{out}/library-cli-{cat}-{k:02d}.csv")))[1]]
            worst_xy = max(worst_xy, max(abs(a - b) for a, b in zip(st["portrait"], cli)))
            pins_ok = pins_ok and st["pinned"] == sorted(pts)
            worst_ghost = max(worst_ghost, abs(st["query"]["own_distance_mm"] - fits[key]["posed_mean_mm"]))
            worst_mm = max(worst_mm, st["query"]["own_distance_mm"])
    check(worst_xy < 1e-6, f"the studio's click and mien assemble place all 30 components alike: {worst_xy:.2g} cm apart at most")
    check(pins_ok, "each clicked component's points, and only they, are pinned")
    check(worst_ghost < 1e-6, f"the studio's ghost distance is mien library --fit's for all 30: {worst_ghost:.2g} mm apart at most")
    check(worst_mm < 1.0, f"after every click the posed face's own portrait is within 1 mm (mean) of the assembled one: worst {worst_mm:.2f} mm")
elif name == "smile":
    s1, s2 = state("smile-1.json"), state("smile-2.json")
    w1, w2 = s1["arkit_weights"], s2["arkit_weights"]
    print(f"      smile: mouthSmileLeft {w1['mouthSmileLeft']:.3f} -> {w2['mouthSmileLeft']:.3f}, "
          f"mouthSmileRight {w1['mouthSmileRight']:.3f} -> {w2['mouthSmileRight']:.3f}")
    check(min(w1["mouthSmileLeft"], w1["mouthSmileRight"]) > 0.2, "a symmetric smile on both sides")
    check(s2["portrait"][2 * 14 + 1] > s1["portrait"][2 * 14 + 1], "the brow point moved up")
    # 0.1 of a weight: the issue's failure took a 0.9 smile to 0; a brow edit may shift the
    # balance of the solve a little, never by a tenth of the range.
    for k in ["mouthSmileLeft", "mouthSmileRight"]:
        check(abs(w2[k] - w1[k]) < 0.1, f"the brow nudge keeps {k}: |{w2[k]:.3f} - {w1[k]:.3f}| < 0.1")
    check(s2["portrait"][2 * 53:2 * 53 + 2] == s1["portrait"][2 * 53:2 * 53 + 2], "the smile's corner stayed pinned")
    bl, br = w2["browOuterUpLeft"], w2["browOuterUpRight"]
    check(bl > 0.1 and br < 0.5 * bl, f"the nudge raised that brow only (Symmetric off): browOuterUp {bl:.3f} / {br:.3f}")
elif name == "smirk":
    s0, s1, s2 = state("smirk-0.json"), state("smirk-1.json"), state("smirk-2.json")
    L, R = s1["arkit_weights"]["mouthSmileLeft"], s1["arkit_weights"]["mouthSmileRight"]
    print(f"      smirk: mouthSmileLeft {L:.3f}, mouthSmileRight {R:.3f}")
    check(L > 0.15, f"the smirk smiles on its own side: mouthSmileLeft {L:.3f} > 0.15")
    check(R < 0.5 * L, f"and at most half as much on the other (Symmetric off): mouthSmileRight {R:.3f} < {0.5 * L:.3f}")
    m = 2 * 45  # the right corner, the left one's mirror
    check(s1["portrait"][m:m + 2] == s0["portrait"][m:m + 2], "the mirror corner did not move")
    check(s2["portrait"] == s0["portrait"], "a quick Ctrl+Z (pressed and released within one frame) undid the drag")
elif name == "camera":
    c = [state(f"camera-{i}.json")["camera"] for i in range(4)]
    check(c[1]["yaw"] == c[0]["yaw"] and c[1]["pitch"] == c[0]["pitch"],
          f"no jump when the drag starts as the cursor enters the view: yaw {c[0]['yaw']:.3f} -> {c[1]['yaw']:.3f}, pitch {c[0]['pitch']:.3f} -> {c[1]['pitch']:.3f}")
    check(abs(c[2]["yaw"] - (c[0]["yaw"] - 0.08)) < 1e-4, f"a 10-pixel orbit turns the camera by 0.08 rad: {c[2]['yaw']:.4f}")
    check(c[3]["yaw"] == 0 and c[3]["pitch"] == 0, f"Front looks straight on: yaw {c[3]['yaw']}, pitch {c[3]['pitch']}")
elif name == "dialog":
    s0, s1, s2 = state("dialog-0.json"), state("dialog-1.json"), state("dialog-2.json")
    check(s1["portrait"] != s0["portrait"], "the drag changed the portrait")
    check(s2["portrait"] == s0["portrait"], f"Enter in the Open dialog opened the saved session: {s2['notice']!r} {s2['error']!r}")
    check(s2["notice"].startswith("opened"), f"the status says so: {s2['notice']!r}")
elif name == "moved_build":
    s1 = state("moved_build-1.json")
    err = open(f"{out}/moved_build-stderr.txt").read()
    check(f"{out}/moved_build-tree/bin/data/ICT-FaceKit" in err, "the moved build found the data beside itself")
    saved = f"{out}/xdg-moved_build/mien/session.json"
    check(os.path.exists(saved), f"Ctrl+S saved the session to the XDG data folder: {saved}")
    if os.path.exists(saved):
        j = json.load(open(saved))
        check(j["format"] == "mien-studio-session" and j["portrait"] == s1["portrait"], "the saved session holds the dragged portrait")
        check(s1["notice"].startswith("saved"), f"the status says so: {s1['notice']!r}")
elif name == "photo":
    s0, s1, s2 = state("photo-0.json"), state("photo-1.json"), state("photo-2.json")
    sr = state("photo-reading.json")
    check(sr.get("photo_job", "").endswith("astronaut.png") and "photo" not in sr,
          "the dropped photo is read on a worker thread while frames go on (dlib's model loads there)")
    check("photo" not in s0 and "photo" in s1, "the dropped photo is open")
    if "photo" in s1:
        p = s1["photo"]
        print(f"      photo {p['width']}x{p['height']}, reprojection {p['reprojection']:.4f}")
        check(p["texture"] and p["reprojection"] < 0.05, "its texture is up and the fit reprojects within 0.05")
    check(s1["portrait"] == s0["portrait"], "opening the photo leaves the portrait as it was")
    canvas = s1["widgets"]["portrait/canvas"]
    d = compare("photo-0.png", "photo-1.png", canvas)
    check(d["changed_fraction"] > 0.2, f"the photo shows under the portrait ({d['changed_fraction']:.2f} of the canvas changed)")
    w = s2["arkit_weights"]
    print(f"      fitted: mouthSmileLeft {w['mouthSmileLeft']:.2f}, mouthSmileRight {w['mouthSmileRight']:.2f}")
    check(min(w["mouthSmileLeft"], w["mouthSmileRight"]) > 0.5, "Fit to photo poses the astronaut's smile")
    check(s2["portrait"] != s1["portrait"] and s2["undo_depth"] == s1["undo_depth"] + 1, "the portrait changed, one undo step")
elif name == "character":
    s0, s1, s2 = (state(f"character-{i}-{n}.json") for i, n in enumerate(["fitting", "fitted", "jaw"]))
    mesh = "data/mediapipe-face-geometry/canonical_face_model.obj"
    jobs = s0["characters"]["jobs"]
    check(len(jobs) == 1 and jobs[0]["file"].endswith(mesh) and jobs[0]["stage"] != "",
          f"the dropped mesh is being fitted in the background while frames go on: {jobs}")
    check(len(s0["faces"]) == 1, "the UI ran during the fit (a state was saved) with the face not yet added")
    ch = s1["characters"]["faces"]
    check(len(ch) == 1 and ch[0]["vertices"] == 468 and ch[0].get("method") == "fit",
          f"the fitted character joined the faces: {[(c['name'], c['vertices'], c.get('method')) for c in ch]}")
    check(s1["error"] == "", f"no error: {s1['error']!r}")
    if ch:
        check(os.path.exists(ch[0].get("cache_file", "")), f"its rig is cached: {ch[0].get('cache_file')}")
        c2 = s2["characters"]["faces"][0]
        P = 56  # lip_outer_lower_3, on the midline
        y1, y2 = ch[0]["portrait_posed"][2 * P + 1], c2["portrait_posed"][2 * P + 1]
        check(s2["portrait"][2 * P + 1] < s1["portrait"][2 * P + 1] - 0.5, "the portrait's lower lip was dragged down")
        check(y1 - y2 > 0.5, f"the character's lower lip went down with it (jaw open): {y1:.2f} -> {y2:.2f} cm")
        check(c2["max_displacement_cm"] > ch[0]["max_displacement_cm"] + 0.5,
              f"its vertices moved: {ch[0]['max_displacement_cm']:.2f} -> {c2['max_displacement_cm']:.2f} cm")
        f = s1["faces_screen"][1]
        mouth = box([f["mouth_left"], f["mouth_right"], f["lip_upper"], f["lip_lower"]], 20)
        d = compare("character-1-fitted.png", "character-2-jaw.png", mouth)
        check(d["changed_fraction"] > 0.05, f"the character's mouth changed on screen: {d}")
        vp = f["viewport"]
        side = [vp[0] + 4, vp[1] + vp[3] - 60, 30, 40]  # background in a corner of its viewport
        inner = box([f["mouth_left"], f["mouth_right"], f["brow_left"], f["nose_tip"]], 5)
        d_face = compare("character-1-fitted.png", "character-0-fitting.png", inner)
        check(d_face["changed_fraction"] > 0.5, f"the character is drawn where its face is: {d_face}")
    c0 = json.load(open(f"{out}/character-cached/character-0-fitting.json"))
    check(c0["characters"]["jobs"] == [] and len(c0["characters"]["faces"]) == 1 and "cached" in c0["notice"],
          f"reopened, the cached rig loads at once (no fit): {c0['notice']!r}")
sys.exit(1 if failures else 0)
PY
