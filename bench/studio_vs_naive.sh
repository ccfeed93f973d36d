#!/usr/bin/env bash
# The studio's drag-to-update against the naive reference frame, measured in the same run
# (issue 14): R rounds, each runs mien_naive_frame, then mien-studio on bench_drag.json with the
# whole window redrawn every frame, no culling and the 3D view at full resolution during the drag
# (--full-redraw --no-cull --interactive-scale 1 --interactive-lod 1 --interactive-strokes 0: the studio's old rendering), then mien-studio as it is, under xvfb-run (llvmpipe, 1280×800), for 1 and 4 faces;
# prints the medians over rounds, the studio's stages and the ratios studio / naive. The machine
# may be shared: the load average is printed.
# Usage: bench/studio_vs_naive.sh [build-dir] [rounds] [faces...]
set -euo pipefail
build=${1:-build}
rounds=${2:-3}
shift 2 2>/dev/null || shift $#
faces=("$@")
[ ${#faces[@]} -gt 0 ] || faces=(1 4)
here=$(cd "$(dirname "$0")/.." && pwd)
studio=$build/apps/studio/mien-studio
naive=$build/apps/studio/mien_naive_frame
for exe in "$studio" "$naive"; do
  [ -x "$exe" ] || { echo "studio_vs_naive: $exe not built (ninja mien-studio mien_naive_frame)" >&2; exit 2; }
done
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
xvfb() { xvfb-run -a -s "-screen 0 1280x800x24" "$@"; }
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq "$rounds"); do
  for f in "${faces[@]}"; do
    xvfb "$naive" --faces "$f" > "$out/naive_${f}_$r.json" 2>/dev/null
    xvfb "$studio" --script "$here/apps/studio/scripts/bench_drag.json" --faces "$f" --report-timing --no-autosave \
      --full-redraw --no-cull --interactive-scale 1 --interactive-lod 1 --interactive-strokes 0 > "$out/old_${f}_$r.json" 2>/dev/null
    xvfb "$studio" --script "$here/apps/studio/scripts/bench_drag.json" --faces "$f" --report-timing --no-autosave \
      > "$out/studio_${f}_$r.json" 2>/dev/null
  done
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$out" "$rounds" "${faces[@]}" <<'EOF'
import json, statistics, sys
out, rounds, faces = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
med = statistics.median
for f in faces:
    n = [json.load(open(f"{out}/naive_{f}_{r}.json")) for r in range(1, rounds + 1)]
    nf = [x["frame_ms_median"] for x in n]
    print(f"\n{f} face(s), {rounds} rounds (median of the run medians; per-run values in brackets)")
    print(f"  naive frame           {med(nf):7.2f} ms  {[round(x, 1) for x in nf]}")
    for k in ["positions_normals_ms_median", "upload_ms_median", "raster_3d_ms_median", "ui_ms_median", "swap_ms_median"]:
        print(f"    {k[:-10]:<19} {med(x[k] for x in n):7.2f}")
    for name, label in [("old", "studio, --full-redraw --no-cull --interactive-scale 1 --interactive-lod 1 --interactive-strokes 0"), ("studio", "studio")]:
        s = [json.load(open(f"{out}/{name}_{f}_{r}.json")) for r in range(1, rounds + 1)]
        sd = [x["drag_to_update_ms_median"] for x in s]
        print(f"  {label}: drag-to-update {med(sd):7.2f} ms  {[round(x, 1) for x in sd]}")
        for k in s[0]["drag_stage_ms_median"]:
            print(f"    {k:<19} {med(x['drag_stage_ms_median'][k] for x in s):7.2f}")
        print(f"    all frames' median  {med(x['frame_ms_median'] for x in s):7.2f}")
        print(f"    ratio to naive      {med(sd) / med(nf):.2f} (per round {[round(a / b, 2) for a, b in zip(sd, nf)]})")
EOF
