#!/usr/bin/env bash
# mien photo on the test photos: every output written and well-formed, the smiling astronaut
# reads as a smile, a folder of frames gives one take row a frame, and an image with no face
# is a one-line error naming the file, exit 2, nothing overwritten.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_photo"; rm -rf "$t"; mkdir -p "$t"
fail() { echo "FAIL: $*" >&2; exit 1; }
data="${MIEN_DATA:-$src/data}"

# photo-layout: --out is required (no default: the shipped layout in the source tree is not
# rewritten by a bare run), and a layout whose eye or mouth landmark sits outside the kit's face
# region (which has no mirror map) is a one-line error naming the file and the landmark, exit 2,
# the file untouched (--renders 0: nothing rendered, the --eyes-from / --average steps only).
"$mien" photo-layout --help | grep -q -- "--out TEXT REQUIRED" || fail "photo-layout --help: --out not required"
# photo: --db is checked by the command after IMAGE / --frames, its help still says REQUIRED, and a
# --db given no value is CLI11's own error about a TEXT (its type), not "TEXT REQUIRED".
"$mien" photo --help | grep -q -- "--db TEXT REQUIRED" || fail "photo --help: --db not shown required"
set +e; "$mien" photo x.jpg --db > /dev/null 2> "$t/err.txt"; set -e
grep -q -- "--db: 1 required TEXT missing" "$t/err.txt" || fail "photo --db with no value: $(cat "$t/err.txt")"
cp "$src/layouts/landmarks68.csv" "$t/layout0.csv"
set +e; "$mien" photo-layout --data "$data" --renders 0 > /dev/null 2>&1; rc=$?; set -e
[ "$rc" -ne 0 ] || fail "photo-layout without --out ran"
cmp -s "$src/layouts/landmarks68.csv" "$t/layout0.csv" || fail "photo-layout without --out rewrote the source layout"
if [ -d "$data/ICT-FaceKit" ]; then
  for args in "36 2245 --eyes-from right" "45 4436 --eyes-from left" "54 6211 --average mouth"; do
    set -- $args; lm=$1; v=$2; shift 2
    sed "s/^$lm,\([a-z_0-9]*\),$v,/$lm,\1,20000,/" "$src/layouts/landmarks68.csv" > "$t/bad_layout.csv"
    grep -q "^$lm,[a-z_0-9]*,20000," "$t/bad_layout.csv" || fail "test setup: landmark $lm is not on vertex $v"
    cp "$t/bad_layout.csv" "$t/bad_layout0.csv"
    set +e
    "$mien" photo-layout --data "$data" --out "$t/bad_layout.csv" --renders 0 "$@" > /dev/null 2> "$t/err.txt"
    rc=$?
    set -e
    [ "$rc" -eq 2 ] || fail "photo-layout $*: landmark $lm outside the face region: exit $rc"
    grep -v "^loading" "$t/err.txt" > "$t/err1.txt" || true
    [ "$(wc -l < "$t/err1.txt")" -eq 1 ] && grep -q "bad_layout.csv: landmark $lm's vertex 20000 is outside" "$t/err1.txt" \
      || fail "photo-layout $*: $(cat "$t/err.txt")"
    cmp -s "$t/bad_layout.csv" "$t/bad_layout0.csv" || fail "photo-layout $*: bad layout rewritten"
  done
fi

astronaut=/usr/lib/python3/dist-packages/skimage/data/astronaut.png
hopper=/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg
[ -f "$astronaut" ] && [ -f "$hopper" ] || { echo "SKIP: test photos missing (python3-skimage, python-matplotlib-data)"; exit 0; }

"$mien" photo --help | grep -- "--frames" > /dev/null || fail "photo --help does not document --frames"
"$mien" build-db --takes "$data/LiveLinkFace-takes/apfel.csv.gz" --out "$t/apfel.db" > /dev/null 2>&1

"$mien" photo "$astronaut" --db "$t/apfel.db" --out-weights "$t/w.csv" --out-portrait "$t/p.csv" \
  --out-fit "$t/fit.csv" --out-obj "$t/obj" --out-overlay "$t/overlay.png" > "$t/out.txt" 2> /dev/null
grep -q "reprojection error" "$t/out.txt" || fail "no reprojection error reported"
[ -s "$t/obj/person.obj" ] && [ -s "$t/obj/default.obj" ] && [ -s "$t/overlay.png" ] || fail "OBJs or overlay missing"
python3 - "$t" <<'PY' || fail "outputs"
import csv, sys
t = sys.argv[1]
rows = list(csv.reader(open(t + "/fit.csv")))
assert rows[0] == ["i", "x_detected", "y_detected", "x_fit", "y_fit"], rows[0]
assert len(rows) == 69, len(rows)
pts = [[float(v) for v in r[1:]] for r in rows[1:]]
iod = ((pts[36][0] - pts[45][0]) ** 2 + (pts[36][1] - pts[45][1]) ** 2) ** 0.5
err = sum(((p[0] - p[2]) ** 2 + (p[1] - p[3]) ** 2) ** 0.5 for p in pts) / 68 / iod
assert err <= 0.05, err
w = list(csv.DictReader(open(t + "/w.csv")))
assert len(w) == 1
assert float(w[0]["MouthSmileLeft"]) > 0.5 and float(w[0]["MouthSmileRight"]) > 0.5, w[0]
p = list(csv.reader(open(t + "/p.csv")))
assert len(p) == 2 and len(p[1]) == 142, (len(p), len(p[1]))
PY

# A phone's JPEG: Grace Hopper with an EXIF Orientation 6 tag written in (no tool needed), so it
# is shown turned 90° clockwise (600×512, the face lying): read as shown, the face found with the
# image turned 270° (it has no face as shown), and every coordinate in the image as shown: the
# points are the upright photo's, (x, y) → (599 − y, x); the overlay is the shown image's height.
python3 - "$hopper" "$t/hopper-exif6.jpg" <<'PY'
import struct, sys
d = open(sys.argv[1], "rb").read()
assert d[:2] == b"\xff\xd8"
tiff = b"II" + struct.pack("<HIH", 42, 8, 1) + struct.pack("<HHIHH", 0x0112, 3, 1, 6, 0) + struct.pack("<I", 0)
body = b"Exif\0\0" + tiff
open(sys.argv[2], "wb").write(d[:2] + b"\xff\xe1" + struct.pack(">H", len(body) + 2) + body + d[2:])
PY
"$mien" photo "$hopper" --db "$t/apfel.db" --out-fit "$t/fit_up.csv" > /dev/null 2>&1
"$mien" photo "$t/hopper-exif6.jpg" --db "$t/apfel.db" --out-fit "$t/fit6.csv" --out-overlay "$t/overlay6.png" > "$t/out6.txt" 2> /dev/null
grep -q "600×512 as shown (EXIF orientation 6" "$t/out6.txt" || fail "EXIF orientation not reported: $(head -1 "$t/out6.txt")"
grep -q "found with the image turned 270° clockwise" "$t/out6.txt" || fail "turn not reported: $(head -1 "$t/out6.txt")"
python3 - "$t" <<'PY' || fail "EXIF-turned photo: coordinates not in the image as shown"
import csv, struct, sys
t = sys.argv[1]
up = [[float(v) for v in r[1:]] for r in list(csv.reader(open(t + "/fit_up.csv")))[1:]]
s6 = [[float(v) for v in r[1:]] for r in list(csv.reader(open(t + "/fit6.csv")))[1:]]
d = max(abs(599 - a[1] - b[0]) + abs(a[0] - b[1]) for a, b in zip(up, s6))
assert d < 0.01, d
d = max(abs(599 - a[3] - b[2]) + abs(a[2] - b[3]) for a, b in zip(up, s6))
assert d < 0.01, ("fitted", d)
w, h = struct.unpack(">II", open(t + "/overlay6.png", "rb").read()[16:24])
assert h == 512 and w > 600, (w, h)
PY

# --neutral: the photo read against itself as the person's rest face holds no expression (its
# face shape and landmark offsets explain every landmark), though alone it smiles.
"$mien" photo "$astronaut" --neutral "$astronaut" --db "$t/apfel.db" --out-weights "$t/wn.csv" > /dev/null 2> /dev/null \
  || fail "photo --neutral failed"
python3 - "$t/wn.csv" <<'PY' || fail "--neutral: the photo against itself still reads as an expression"
import csv, sys
w = list(csv.DictReader(open(sys.argv[1])))[0]
top = max((float(v), k) for k, v in w.items() if k not in ("Timecode", "BlendShapeCount"))
assert top[0] < 0.05, top
PY

# A folder of frames: one take row a frame (the faceless frame holds the previous pose).
mkdir -p "$t/frames"
cp "$astronaut" "$t/frames/001.png"; cp "$hopper" "$t/frames/002.jpg"
python3 -c "
import struct, zlib
w, h = 64, 48
raw = b''.join(b'\x00' + bytes([128] * 3 * w) for _ in range(h))
def chunk(k, d): return struct.pack('>I', len(d)) + k + d + struct.pack('>I', zlib.crc32(k + d))
open('$t/frames/003.png', 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0)) + chunk(b'IDAT', zlib.compress(raw)) + chunk(b'IEND', b''))
"
cp "$t/frames/003.png" "$t/noface.png"
"$mien" photo --frames "$t/frames" --db "$t/apfel.db" --out-weights "$t/take.csv" > "$t/frames.txt" 2> /dev/null
python3 -c "
import csv; r = list(csv.DictReader(open('$t/take.csv'))); assert len(r) == 3, len(r)
assert r[2]['MouthSmileLeft'] == r[1]['MouthSmileLeft'], 'faceless frame does not hold the pose'
" || fail "take"
# --fps: the take's timecodes at the frames' rate (Live Link's are in 60ths of a second): the
# second row 2/60 s at the default 30, 1/60 s at 60; an --fps that is no rate is refused.
"$mien" photo --frames "$t/frames" --fps 60 --db "$t/apfel.db" --out-weights "$t/take60.csv" > /dev/null 2>&1 \
  || fail "--fps 60 refused"
[ "$(sed -n 3p "$t/take.csv" | cut -d, -f1)" = 00:00:00:02.000 ] && [ "$(sed -n 3p "$t/take60.csv" | cut -d, -f1)" = 00:00:00:01.000 ] \
  || fail "--fps: timecodes $(sed -n 3p "$t/take.csv" | cut -d, -f1) / $(sed -n 3p "$t/take60.csv" | cut -d, -f1)"
if "$mien" photo --frames "$t/frames" --fps 0 --db "$t/apfel.db" --out-weights "$t/take0.csv" > /dev/null 2>&1 \
   || [ -e "$t/take0.csv" ]; then fail "--fps 0 taken"; fi

# No face: one line naming the file, exit 2, the existing output untouched.
cp "$t/w.csv" "$t/keep.csv"
set +e
"$mien" photo "$t/noface.png" --db "$t/apfel.db" --out-weights "$t/w.csv" > /dev/null 2> "$t/err.txt"
rc=$?
set -e
[ "$rc" -eq 2 ] || fail "no face: exit $rc"
grep -v "^loading\|^landmark model" "$t/err.txt" > "$t/err1.txt" || true
[ "$(wc -l < "$t/err1.txt")" -eq 1 ] && grep -q "noface.png: no face found" "$t/err1.txt" || fail "no-face message: $(cat "$t/err.txt")"
cmp -s "$t/w.csv" "$t/keep.csv" || fail "weights overwritten on error"
# A damaged PNG (one bit flipped inside the astronaut's pixels: stb alone decoded it, the colours
# garbage past the damage, and it was fitted), a folder, and a video given to --frames: one line saying what is
# wrong, naming the file, exit 2, the output untouched.
python3 - "$astronaut" "$t/corrupt.png" <<'PY'
import sys
d = bytearray(open(sys.argv[1], "rb").read()); i = d.index(b"IDAT", 1000) + 500; d[i] ^= 0x10
open(sys.argv[2], "wb").write(d)
PY
: > "$t/clip.mp4"; mkdir -p "$t/adir"
# A folder of frames with one bad frame (a JPEG cut short, between two good ones): the take is
# refused naming that frame (Session 21's closure audit), not written with a hole in it.
mkdir -p "$t/badframes"; cp "$astronaut" "$t/badframes/001.png"; cp "$hopper" "$t/badframes/003.jpg"
head -c 30000 "$hopper" > "$t/badframes/002.jpg"
for args in "$t/corrupt.png|corrupt.png: the PNG's IDAT chunk fails its CRC" "$t/adir|adir: a folder, not an image" \
            "--frames $t/clip.mp4|clip.mp4: a file, not a folder of frames (a video: ffmpeg -i" \
            "--frames $t/badframes|badframes/002.jpg: not a readable image"; do
  set +e
  "$mien" photo ${args%%|*} --db "$t/apfel.db" --out-weights "$t/w.csv" > /dev/null 2> "$t/err.txt"
  rc=$?
  set -e
  grep -v "^loading\|^landmark model" "$t/err.txt" > "$t/err1.txt" || true
  [ "$rc" -eq 2 ] && [ "$(wc -l < "$t/err1.txt")" -eq 1 ] && grep -qF "${args#*|}" "$t/err1.txt" \
    || fail "${args%%|*}: exit $rc: $(cat "$t/err.txt")"
  cmp -s "$t/w.csv" "$t/keep.csv" || fail "${args%%|*}: weights overwritten on error"
done
echo "photo CLI: ok"
