#!/usr/bin/env bash
# A character face in the studio costs what a built-in face costs (issue 10): R rounds, each runs
# apps/studio/scripts/bench_drag.json (120 drag steps of the left mouth corner) under xvfb-run
# (llvmpipe, 1280×800) with two faces:
#   built-in:  --faces 2 (the default face and a random identity);
#   character: --faces 1, then the default face written as a glTF with its 52 ARKit morph targets
#              (mien animate) dropped on the window: a character driven by its own blendshapes,
#              the same mesh size as a built-in face.
# Prints the medians over rounds of drag-to-update, the engine's update and the 3D view, and the
# ratios character / built-in. The machine may be shared: the load average is printed.
# Usage: bench/studio_character_drag.sh [build-dir] [rounds]
set -euo pipefail
build=${1:-build}
rounds=${2:-3}
here=$(cd "$(dirname "$0")/.." && pwd)
studio=$build/apps/studio/mien-studio
mien=$build/mien
for exe in "$studio" "$mien"; do
  [ -x "$exe" ] || { echo "studio_character_drag: $exe not built (ninja mien mien-studio)" >&2; exit 2; }
done
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo '{"keys": [{"time": 0, "weights": {}}]}' > "$out/keys.json"
"$mien" animate --keys "$out/keys.json" --out "$out/character.glb" > /dev/null 2>&1
python3 - "$here/apps/studio/scripts/bench_drag.json" "$out" <<'PY'
import json, sys
src, out = sys.argv[1], sys.argv[2]
events = json.load(open(src))["events"]
json.dump({"events": [{"drop": out + "/character.glb"}, {"wait_jobs": 120}] + events},
          open(out + "/with_character.json", "w"))
PY
xvfb() { xvfb-run -a -s "-screen 0 1280x800x24" "$@"; }
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq "$rounds"); do
  xvfb "$studio" --script "$here/apps/studio/scripts/bench_drag.json" --faces 2 --report-timing --no-autosave \
    > "$out/builtin_$r.json" 2>/dev/null
  xvfb "$studio" --script "$out/with_character.json" --faces 1 --report-timing --no-autosave \
    > "$out/character_$r.json" 2>/dev/null
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$out" "$rounds" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
med = statistics.median
runs = {k: [json.load(open(f"{out}/{k}_{r}.json")) for r in range(1, rounds + 1)] for k in ("builtin", "character")}
for k, rs in runs.items():
    if any(j["faces"] != 2 for j in rs):
        sys.exit(f"studio_character_drag: the {k} run did not pose 2 faces")
rows = [("drag-to-update", lambda j: j["drag_to_update_ms_median"]),
        ("engine update", lambda j: j["engine_update_ms_median"]),
        ("3D view (raster)", lambda j: j["drag_stage_ms_median"]["raster_3d"]),
        ("CPU per frame", lambda j: j["cpu_ms_per_frame_median"])]
print(f"2 faces, {rounds} rounds (median of the run medians; per-run values in brackets)")
for name, get in rows:
    b = [get(j) for j in runs["builtin"]]
    c = [get(j) for j in runs["character"]]
    print(f"  {name:18s} built-in {med(b):7.2f} ms {[round(x, 1) for x in b]}   character {med(c):7.2f} ms "
          f"{[round(x, 1) for x in c]}   ratio {med(c) / med(b):.2f}")
PY
