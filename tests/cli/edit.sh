#!/usr/bin/env bash
# Portrait editing end to end on the default data: propagate (on/off), propagate-eval, library,
# assemble, and bad input (exit 2, one line naming what is wrong).
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_edit"; rm -rf "$t"; mkdir -p "$t"
data="$src/data"
source "$src/tests/cli/lib.sh"

# A database without the apfel take, so apfel's frames are held out.
"$mien" build-db --takes "$data/LiveLinkFace-takes/S07-001.csv.gz" "$data/LiveLinkFace-takes/alex_rom_3.csv.gz" \
  "$data/LiveLinkFace-takes/alex_rom_4.csv.gz" --out "$t/three.db"
"$mien" info "$t/three.db" > "$t/info.txt"
[ "$(grep -c '^  propagation node' "$t/info.txt")" -eq 10 ] || fail "info does not list 10 propagation nodes"
[ "$(grep -c '^  library' "$t/info.txt")" -eq 3 ] || fail "info does not list 3 library categories"

"$mien" portrait --weights "$data/LiveLinkFace-takes/apfel.csv.gz" --out "$t/apfel.csv"
head -n 2 "$t/apfel.csv" > "$t/from.csv"                          # start: the take's first frame
{ head -n 1 "$t/apfel.csv"; sed -n '2~40p' "$t/apfel.csv"; } > "$t/to.csv"  # targets: every 40th frame
brow="8,9,10,11,12,13,14,15"                                       # left_brow in layouts/portrait.csv

# A database an older mien wrote (propagation format 5: no junctions) is used as it is, with one
# warning saying what it lacks and how to rebuild it; this mien's own gives none.
"$mien" info "$t/three.db" 2> "$t/info.err" > /dev/null
! grep -q "older mien" "$t/info.err" || fail "info warns on this mien's database: $(cat "$t/info.err")"
python3 - "$t/three.db" "$t/old.db" <<'PY' || fail "could not write a format-5 database"
# The database file (database.cpp: magic, version, payload size, CRC; sections as name, bytes) with
# its propagation section rewritten as format 5 wrote it (propagation.cpp: no junctions per node).
import struct, sys, zlib
b = open(sys.argv[1], "rb").read()
head, payload = b[:24], b[24:]
assert len(payload) == struct.unpack_from("<Q", head, 12)[0]
def take(buf, at, n): return buf[at:at + n], at + n
def u64(buf, at): return struct.unpack_from("<Q", buf, at)[0], at + 8
def blob(buf, at):
    n, at = u64(buf, at)
    return take(buf, at, n)
out, at = b"", 0
while at < len(payload):
    name, at = blob(payload, at)
    body, at = blob(payload, at)
    if name == b"propagation":
        m, end = blob(body, 0)
        assert end == len(body) and struct.unpack_from("<I", m, 0)[0] == 6
        nodes, i = u64(m, 4 + 8 + 8 + 12)  # format, free_weight, prior, relative, scope, one_sided
        new, junctions = bytearray(struct.pack("<I", 5) + m[4:i]), 0
        def ints(i):  # count, then int32s: (its bytes, where it ends, count)
            n, _ = u64(m, i)
            return m[i:i + 8 + 4 * n], i + 8 + 4 * n, n
        def matrix(i):  # rows, cols, then doubles
            r, _ = u64(m, i); c, _ = u64(m, i + 8)
            return m[i:i + 16 + 8 * r * c], i + 16 + 8 * r * c
        for _ in range(nodes):
            _s, j = blob(m, i); new += m[i:j]; i = j  # name
            x, i, _n = ints(i); new += x              # points
            new += m[i:i + 4]; i += 4                 # parent
            for _ in range(2):
                x, i, _n = ints(i); new += x          # children, linked
            _x, i, n = ints(i); junctions += n        # junctions: not in format 5
            for _ in range(6):
                x, i = matrix(i); new += x            # PCA mean, basis, variance, spectrum; captured extent
        assert i == len(m) and junctions > 0, (i, len(m), junctions)
        body = struct.pack("<Q", len(new)) + bytes(new)
    out += struct.pack("<Q", len(name)) + name + struct.pack("<Q", len(body)) + body
open(sys.argv[2], "wb").write(head[:12] + struct.pack("<QI", len(out), zlib.crc32(out)) + out)
PY
"$mien" info "$t/old.db" 2> "$t/old_info.err" > "$t/old_info.txt"
grep -q "^  propagation format 5 (this mien writes 6)" "$t/old_info.txt" || fail "info: $(cat "$t/old_info.txt")"
"$mien" propagate --db "$t/old.db" --portraits "$t/from.csv" --targets "$t/to.csv" --fixed "$brow" --out "$t/old.csv" \
  2> "$t/old.err" > /dev/null
for e in "$t/old_info.err" "$t/old.err"; do
  [ "$(grep -c "older mien" "$e")" -eq 1 ] || fail "not one warning for a format-5 database: $(cat "$e")"
  for want in "warning: $t/old.db was written by an older mien (propagation format 5 of 6)" "upper lip's junctions" \
    "rebuild it with mien build-db --out $t/old.db" "its takes: S07-001, alex_rom_3, alex_rom_4"; do
    grep -qF "$want" "$e" || fail "the warning lacks '$want': $(cat "$e")"
  done
done
[ "$(wc -l < "$t/old.csv")" -eq "$(wc -l < "$t/to.csv")" ] || fail "propagate on a format-5 database wrote no rows"
# --scope face: the paper's Algorithm 1 (how well one region predicts the rest); the default
# (region) moves nothing else when a whole region is moved.
"$mien" propagate --db "$t/three.db" --portraits "$t/from.csv" --targets "$t/to.csv" --fixed "$brow" --out "$t/on.csv" --scope face
"$mien" propagate --db "$t/three.db" --portraits "$t/from.csv" --targets "$t/to.csv" --fixed "$brow" --out "$t/pin.csv" \
  --scope face --pinned lower_lip,45,53
python3 - "$t/from.csv" "$t/pin.csv" "$t/on.csv" <<'PY' || fail "propagate --pinned: pinned points moved"
import csv, sys
rows = lambda f: [list(map(float, r)) for r in list(csv.reader(open(f)))[1:]]
start, pin, on = rows(sys.argv[1])[0], rows(sys.argv[2]), rows(sys.argv[3])
pinned = [45, 53, 54, 55, 56, 57, 58, 66, 67, 68, 69, 70]
for r in pin:
    for p in pinned:
        assert r[2 * p] == start[2 * p] and r[2 * p + 1] == start[2 * p + 1], p
# Without the pins the lower lip does follow the brow (the check can fail).
assert any(abs(r[2 * 56 + 1] - start[2 * 56 + 1]) > 1e-4 for r in on)
print("pinned points held")
PY
"$mien" propagate --db "$t/three.db" --portraits "$t/from.csv" --targets "$t/to.csv" --fixed "$brow" --out "$t/off.csv" --off
[ "$(wc -l < "$t/on.csv")" -eq "$(wc -l < "$t/to.csv")" ] || fail "propagate wrote the wrong number of rows"

# Moved points sit on the targets exactly (both modes); off leaves every other point at FROM;
# on brings the other points closer to the target than off does.
awk -F, -v brow="$brow" '
  BEGIN { n = split(brow, b, ","); for (i = 1; i <= n; i++) moved[b[i]] = 1 }
  FNR == 1 { file++; next }
  file == 1 { for (i = 1; i <= NF; i++) from[i] = $i; next }
  file == 2 { for (i = 1; i <= NF; i++) to[FNR, i] = $i; next }
  file == 3 { for (i = 1; i <= NF; i++) on[FNR, i] = $i; next }
  file == 4 {
    for (p = 0; p < NF / 2; p++) {
      x = 2 * p + 1; y = x + 1
      if (p in moved) {
        if ($x != to[FNR, x] || $y != to[FNR, y] || on[FNR, x] != to[FNR, x] || on[FNR, y] != to[FNR, y]) {
          print "moved point " p " not on its target, row " FNR > "/dev/stderr"; exit 1 }
      } else {
        if ($x != from[x] || $y != from[y]) { print "off moved point " p > "/dev/stderr"; exit 1 }
        eon += sqrt((on[FNR, x] - to[FNR, x])^2 + (on[FNR, y] - to[FNR, y])^2)
        eoff += sqrt(($x - to[FNR, x])^2 + ($y - to[FNR, y])^2)
      }
    }
  }
  END { printf "other points: on %.3f cm, off %.3f cm (sums)\n", eon, eoff; if (!(eon < 0.9 * eoff)) exit 1 }
' "$t/from.csv" "$t/to.csv" "$t/on.csv" "$t/off.csv" || fail "propagation checks"

# Default start (the neutral portrait) and the comparison drawing.
"$mien" propagate --db "$t/three.db" --targets "$t/to.csv" --fixed lower_lip --out "$t/lips.csv" \
  --svg "$t/lips.svg" --svg-row 3
"$mien" propagate --db "$t/three.db" --targets "$t/to.csv" --fixed 54,55,56,57,58,66,67,68,69,70 --out "$t/lips2.csv"
cmp -s "$t/lips.csv" "$t/lips2.csv" || fail "--fixed lower_lip differs from its indices"
[ "$(grep -c '<text' "$t/lips.svg")" -eq 4 ] || fail "propagate --svg: expected 4 captioned panels"
expect_rows=$(($(wc -l < "$t/to.csv")))
[ "$(wc -l < "$t/lips.csv")" -eq "$expect_rows" ] || fail "propagate from the neutral portrait: row count"

# A mouth corner is one handle (poser/handles.h): --fixed 53 (lip_outer_corner_left) moves its inner
# point (65) by the same displacement, and the summary counts both.
"$mien" propagate --db "$t/three.db" --targets "$t/to.csv" --fixed 53 --out "$t/corner.csv" --off > "$t/corner.txt"
"$mien" propagate --db "$t/three.db" --targets "$t/to.csv" --fixed 0 --out "$t/rest.csv" --off > /dev/null  # 53 and 65 at the neutral
grep -q "2 points moved (with the mouth corners' other points)" "$t/corner.txt" || fail "propagate --fixed 53: $(cat "$t/corner.txt")"
python3 - "$t/rest.csv" "$t/corner.csv" "$t/to.csv" <<'PY' || fail "propagate --fixed 53: the inner corner does not follow"
import csv, sys
rows = lambda f: [list(map(float, r)) for r in list(csv.reader(open(f)))[1:]]
rest, corner, to = rows(sys.argv[1]), rows(sys.argv[2]), rows(sys.argv[3])
for n, c, t in zip(rest, corner, to):
    for k in (0, 1):
        assert c[2 * 53 + k] == t[2 * 53 + k]
        assert abs((c[2 * 65 + k] - n[2 * 65 + k]) - (t[2 * 53 + k] - n[2 * 53 + k])) < 1e-6, (c[2 * 65 + k], n[2 * 65 + k])
print("the inner corner follows the outer")
PY

"$mien" propagate-eval --db "$t/three.db" --stride 50 --markdown "$t/eval.md" > "$t/eval.txt"
grep -q '^| all |' "$t/eval.md" || fail "propagate-eval table lacks the 'all' row"
# Rows of the first table: | region | trials | off | on | on/off | …: on/off below 0.9 in all 8.
[ "$(awk -F'|' 'NF == 9 && $3 ~ /^ [0-9]+ $/ && $6 + 0 < 0.9 { n++ } END { print n + 0 }' "$t/eval.md")" -eq 8 ] ||
  fail "propagate-eval: on/off not below 0.9 in every row"

"$mien" library --db "$t/three.db" --out "$t/lib"
[ "$(ls "$t/lib" | grep -c '_[0-9][0-9]\.json$')" -eq 30 ] || fail "library wrote $(ls "$t/lib" | grep -c json) JSON files"
[ "$(ls "$t/lib" | grep -c '_[0-9][0-9]\.svg$')" -eq 30 ] || fail "library SVG thumbnails"
grep -q '<svg' "$t/lib/library.svg" || fail "no contact sheet"
python3 - "$t/lib" <<'EOF' || fail "library JSON"
import json, sys, os
d = sys.argv[1]
idx = json.load(open(os.path.join(d, "library.json")))
assert len(idx) == 30, len(idx)
for e in idx:
    c = json.load(open(os.path.join(d, e["json"])))
    n = {"left_eye_area": 18, "right_eye_area": 18, "mouth": 26}[c["category"]]
    assert len(c["points"]) == n, (e, len(c["points"]))
    cx = sum(p["x"] for p in c["points"]) / n
    assert abs(cx) < 1e-9, cx  # centred
    assert c["frames"] > 0
# Numbered from 1 everywhere a user sees it (the studio's tooltips say "mouth #1".."#10").
for cat in ("left_eye_area", "right_eye_area", "mouth"):
    nums = sorted(e["component"] for e in idx if e["category"] == cat)
    assert nums == list(range(1, 11)), (cat, nums)
    for e in idx:
        if e["category"] == cat:
            assert e["json"] == "%s_%02d.json" % (cat, e["component"]), e
EOF

"$mien" assemble --db "$t/three.db" --portraits "$t/from.csv" --pick mouth=3 --pick right_eye_area=1 --out "$t/asm.csv"
awk -F, 'FNR == 1 { file++; next } file == 1 { for (i = 1; i <= NF; i++) a[i] = $i; next }
  { for (p = 0; p < NF / 2; p++) { x = 2 * p + 1
      keep = !((p >= 0 && p <= 7) || (p >= 16 && p <= 25) || p >= 45)   # right brow, right eye, lips
      if (keep && ($x != a[x] || $(x + 1) != a[x + 1])) { print "assemble moved point " p > "/dev/stderr"; exit 1 }
      if (!keep && $x != a[x]) changed++ } }
  END { if (changed < 10) exit 1 }' "$t/from.csv" "$t/asm.csv" || fail "assemble kept the wrong points"
# --pick mouth=K places the component mien library wrote as mouth_K (same numbers), as the studio's
# click places it (ComponentLibrary::place, by the part's anchors): the placed points are that
# file's points scaled to this face (a least-squares scale, nothing left over), the corners'
# midpoint under the nose base's centre. Both ends (1 and 10) are valid. The centroid placement
# assemble used before (the studio's click used the anchors) fails the nose check.
for k in 1 10; do
  "$mien" assemble --db "$t/three.db" --portraits "$t/from.csv" --pick mouth=$k --out "$t/asm$k.csv"
  python3 - "$t/from.csv" "$t/asm$k.csv" "$t/lib/$(printf 'mouth_%02d.json' $k)" <<'EOF' || fail "assemble --pick mouth=$k is not library's mouth_$k placed by its anchors"
import csv, json, sys
row = lambda f: [float(v) for v in list(csv.reader(open(f)))[1]]
start, out, c = row(sys.argv[1]), row(sys.argv[2]), json.load(open(sys.argv[3]))
pts = [(out[2 * p["index"]], out[2 * p["index"] + 1]) for p in c["points"]]
n = len(pts)
mx = sum(x for x, _ in pts) / n; my = sum(y for _, y in pts) / n
num = sum((x - mx) * p["x"] + (y - my) * p["y"] for (x, y), p in zip(pts, c["points"]))
den = sum(p["x"] ** 2 + p["y"] ** 2 for p in c["points"])
s = num / den
err = max(max(abs(x - mx - s * p["x"]), abs(y - my - s * p["y"])) for (x, y), p in zip(pts, c["points"]))
assert 0.8 < s < 1.25 and err < 1e-6, (s, err)
nose_x = sum(start[2 * i] for i in range(40, 45)) / 5  # nose_base_0..4
mid_x = 0.5 * (out[2 * 45] + out[2 * 53])               # lip_outer_corner_right, _left
assert abs(mid_x - nose_x) < 1e-6, (mid_x, nose_x)
print(f"{sys.argv[3].split('/')[-1]}: scale {s:.4f}, centred under the nose")
EOF
done

# The issue's figure (issue 9): after a click the posed face's own portrait is within 1 mm (mean)
# of the assembled one, for every component.
"$mien" library --db "$t/three.db" --out "$t/libfit" --fit > "$t/libfit.txt"
[ "$(grep -c '^| [a-z_]*_[0-9][0-9] | ' "$t/libfit.txt")" -eq 30 ] || fail "library --fit: not 30 rows: $(cat "$t/libfit.txt")"
python3 - "$t/libfit/library.json" <<'EOF' || fail "library --fit: a component misses 1 mm"
import json, sys
idx = json.load(open(sys.argv[1]))
assert len(idx) == 30
for e in idx:
    assert 0 < e["posed_mean_mm"] <= e["posed_max_mm"], e
    assert e["posed_mean_mm"] < 1.0, e
EOF

# Bad input: exit 2 and a one-line message.
cut -d, -f1-10 "$t/to.csv" > "$t/narrow.csv"
expect_bad "narrow.csv" -- "$mien" propagate --db "$t/three.db" --portraits "$t/from.csv" --targets "$t/narrow.csv" --fixed 1 --out "$t/x.csv"
expect_bad "--fixed" -- "$mien" propagate --db "$t/three.db" --portraits "$t/from.csv" --targets "$t/to.csv" --fixed 71 --out "$t/x.csv"
expect_bad "--fixed" -- "$mien" propagate --db "$t/three.db" --portraits "$t/from.csv" --targets "$t/to.csv" --fixed 1,cheek --out "$t/x.csv"
expect_bad "--fixed" -- "$mien" propagate --db "$t/three.db" --portraits "$t/from.csv" --targets "$t/to.csv" --fixed 1,,2 --out "$t/x.csv"
expect_bad "--fixed" -- "$mien" propagate --db "$t/three.db" --portraits "$t/from.csv" --targets "$t/to.csv" --fixed 1.5 --out "$t/x.csv"
# A bad --svg-row leaves --out as it was (it was checked after --out was written).
expect_bad "--svg-row" "has no row 9999" --keep "$t/lips.csv" --absent "$t/x.svg" -- \
  "$mien" propagate --db "$t/three.db" --targets "$t/to.csv" --fixed lower_lip --out "$t/lips.csv" --svg "$t/x.svg" --svg-row 9999
expect_bad "nothing.db" -- "$mien" library --db "$t/nothing.db" --out "$t/lib2"
expect_bad "'nose=1' is not CATEGORY=J with a category of this database (left_eye_area, right_eye_area, mouth)" -- \
  "$mien" assemble --db "$t/three.db" --pick nose=1 --out "$t/x.csv"
expect_bad "numbered 1..10" -- "$mien" assemble --db "$t/three.db" --pick mouth=11 --out "$t/x.csv"
expect_bad "numbered 1..10" -- "$mien" assemble --db "$t/three.db" --pick mouth=0 --out "$t/x.csv"
[ ! -e "$t/x.csv" ] || fail "a failed command wrote its output"
echo "edit CLI: OK"
