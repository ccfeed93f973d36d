#!/usr/bin/env bash
# Issue 12, finding 5 and 11: an output that is one of the command's inputs is refused (exit 2,
# one line, the input untouched) in every command that writes, through any spelling or link;
# endless inputs (/dev/zero, a folder) are refused at once. The check is the one guard_outputs
# (apps/cli/common.cpp) installs from each command's declared options, so it runs before
# anything is loaded: quick. Only the last check (solve streams its poses) loads the face kit.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_reliability"; rm -rf "$t"; mkdir -p "$t"
fail() { echo "FAIL: $*" >&2; exit 1; }
expect_refused() {  # file-that-must-survive command...
  local keep="$1"; shift
  local before; before=$(sha256sum < "$keep")
  set +e; timeout 60 "$@" > "$t/out.txt" 2> "$t/err.txt"; local rc=$?; set -e
  [ $rc -eq 2 ] || fail "exit $rc (expected 2) for: $*  ($(cat "$t/err.txt"))"
  grep -q "is also the" "$t/err.txt" || fail "message does not say why: $(cat "$t/err.txt")"
  [ "$(grep -c . "$t/err.txt")" -eq 1 ] || fail "error is not one line: $(cat "$t/err.txt")"
  [ "$(sha256sum < "$keep")" = "$before" ] || fail "$keep was changed by: $*"
}
echo "a database" > "$t/my.db"
printf 'x0,y0\n1,2\n' > "$t/p.csv"
echo "a take" > "$t/take.csv"
ln -s my.db "$t/link.db"
ln "$t/my.db" "$t/hard.db"
mkdir -p "$t/sub"

expect_refused "$t/my.db" "$mien" solve --db "$t/my.db" --portraits "$t/p.csv" --out-weights "$t/my.db"
expect_refused "$t/my.db" "$mien" solve --db "$t/my.db" --portraits "$t/p.csv" --out-vertices "$t/sub/../my.db"
expect_refused "$t/my.db" "$mien" solve --db "$t/link.db" --portraits "$t/p.csv" --out-weights "$t/hard.db"
expect_refused "$t/p.csv" "$mien" solve --db "$t/my.db" --portraits "$t/p.csv" --out-weights "$t/p.csv"
expect_refused "$t/p.csv" "$mien" solve --db "$t/my.db" --portraits "$t/p.csv" --out-weights "$t/w.csv" --out-vertices "$t/w.csv"
expect_refused "$t/take.csv" "$mien" portrait --weights "$t/take.csv" --out "$t/take.csv"
expect_refused "$t/take.csv" "$mien" build-db --takes "$t/take.csv" --out "$t/take.csv"
expect_refused "$t/my.db" "$mien" build-db --takes "$t/take.csv" --out "$t/my.db" --portrait-layout "$t/my.db"
expect_refused "$t/my.db" "$mien" draw --db "$t/my.db" --neutral --out "$t/my.db"
expect_refused "$t/p.csv" "$mien" draw --db "$t/my.db" --portrait "$t/p.csv" --out "$t/x.svg" --png "$t/p.csv"
expect_refused "$t/p.csv" "$mien" propagate --db "$t/my.db" --targets "$t/p.csv" --fixed 0 --out "$t/p.csv"
expect_refused "$t/my.db" "$mien" propagate-eval --db "$t/my.db" --markdown "$t/link.db"
cp "$t/my.db" "$t/library.json"
expect_refused "$t/library.json" "$mien" library --db "$t/library.json" --out "$t/sub/.."
expect_refused "$t/p.csv" "$mien" assemble --db "$t/my.db" --portraits "$t/p.csv" --pick mouth=1 --out "$t/p.csv"
expect_refused "$t/take.csv" "$mien" eval --takes "$t/take.csv" --json "$t/take.csv"
expect_refused "$t/my.db" "$mien" bench --db "$t/my.db" --json "$t/my.db"

# Outputs a different file: not refused (the command fails later, on the fake inputs).
expect_not_refused() {
  set +e; timeout 120 "$@" > "$t/out.txt" 2> "$t/err.txt"; local rc=$?; set -e
  [ $rc -ne 0 ] || fail "exit 0 on fake inputs: $*"
  if grep -q "is also the" "$t/err.txt"; then fail "refused a distinct output: $* ($(cat "$t/err.txt"))"; fi
  return 0
}
# A data folder of one fake take, and a face kit folder with a material file.
mkdir -p "$t/dd/LiveLinkFace-takes" "$t/dd/ICT-FaceKit/FaceXModel" "$t/frames" "$t/objs" "$t/demo"
echo "a take" > "$t/dd/LiveLinkFace-takes/a.csv"
echo "newmtl skin" > "$t/dd/ICT-FaceKit/FaceXModel/face.mtl"
echo "an image" > "$t/img.png"; echo "a frame" > "$t/frames/0001.png"
echo "a mesh" > "$t/face.glb"; echo '{"keys": []}' > "$t/k.json"; echo "v 0 0 0" > "$t/ch.obj"

# The commands session 2 did not cover, and the implicit inputs and folder outputs.
expect_refused "$t/face.glb" "$mien" rig --mesh "$t/face.glb" --out "$t/./face.glb"
ln "$t/take.csv" "$t/hard-take.csv"
expect_refused "$t/take.csv" "$mien" apply --face "$t/face.glb" --weights "$t/take.csv" --out-vertices "$t/hard-take.csv"
expect_refused "$t/face.glb" "$mien" apply --face "$t/face.glb" --weights "$t/take.csv" --out-vertices "$t/face.glb"
expect_refused "$t/take.csv" "$mien" animate --weights "$t/take.csv" --out "$t/take.csv"
expect_refused "$t/k.json" "$mien" animate --keys "$t/k.json" --out "$t/sub/../k.json"
ln -s take.csv "$t/x_face1.glb"  # animate --faces 2 writes OUT_face1.glb: here a link to the take
expect_refused "$t/take.csv" "$mien" animate --weights "$t/take.csv" --faces 2 --out "$t/x.glb"
expect_refused "$t/img.png" "$mien" photo "$t/img.png" --db "$t/my.db" --out-overlay "$t/img.png"
expect_refused "$t/my.db" "$mien" photo "$t/img.png" --db "$t/my.db" --out-fit "$t/w.csv" --out-portrait "$t/link.db"
expect_refused "$t/frames/0001.png" "$mien" photo --frames "$t/frames" --db "$t/my.db" --out-weights "$t/frames/0001.png"
ln "$t/my.db" "$t/objs/person.obj"  # photo --out-obj writes person.obj there: a hard link to the database
expect_refused "$t/my.db" "$mien" photo "$t/img.png" --db "$t/my.db" --out-obj "$t/objs"
expect_refused "$t/ch.obj" "$mien" fit-eval --character "$t/ch" --write-landmarks "$t/ch.obj"
expect_refused "$t/p.csv" "$mien" fit-eval --landmarks "$t/p.csv" --write-landmarks "$t/p.csv"
expect_refused "$t/dd/LiveLinkFace-takes/a.csv" "$mien" probes --data "$t/dd" --json "$t/dd/LiveLinkFace-takes/a.csv"
expect_refused "$t/p.csv" "$mien" probes --data "$t/dd" --json "$t/p.csv" --markdown "$t/p.csv"
expect_refused "$t/dd/LiveLinkFace-takes/a.csv" "$mien" study --data "$t/dd" --plot-drags "$t/dd/LiveLinkFace-takes/a.csv"
expect_refused "$t/dd/LiveLinkFace-takes/a.csv" "$mien" eval --data "$t/dd" --markdown "$t/dd/LiveLinkFace-takes/a.csv"
expect_refused "$t/dd/LiveLinkFace-takes/a.csv" "$mien" build-db --data "$t/dd" --out "$t/dd/LiveLinkFace-takes/a.csv"
expect_refused "$src/layouts/portrait.csv" "$mien" build-db --takes "$t/take.csv" --out "$src/layouts/portrait.csv"
expect_refused "$src/layouts/markers.csv" "$mien" build-db --takes "$t/take.csv" --out "$src/layouts/./markers.csv"
expect_refused "$src/layouts/portrait.csv" "$mien" portrait --weights "$t/take.csv" --out "$src/layouts/portrait.csv"
expect_refused "$t/dd/ICT-FaceKit/FaceXModel/face.mtl" "$mien" pose --data "$t/dd" --db "$t/my.db" --portrait "$t/p.csv" \
  --out "$t/dd/ICT-FaceKit/FaceXModel"
ln "$t/p.csv" "$t/objs/face0.obj"  # pose writes face0.obj into --out
expect_refused "$t/p.csv" "$mien" pose --db "$t/my.db" --portrait "$t/p.csv" --out "$t/objs"
ln -s ../dd/LiveLinkFace-takes/a.csv "$t/demo/portraits.csv"  # demo writes portraits.csv: a link to its take
expect_refused "$t/dd/LiveLinkFace-takes/a.csv" "$mien" demo --data "$t/dd" --out "$t/demo"
expect_refused "$t/p.csv" "$mien" propagate --db "$t/my.db" --targets "$t/t.csv" --portraits "$t/p.csv" --fixed 0 \
  --out "$t/o.csv" --svg "$t/p.csv"
expect_refused "$t/p.csv" "$mien" bench --scale --json "$t/j.json" --markdown "$t/p.csv" --plot "$t/p.csv"
mkdir -p "$t/lib"; ln -s ../my.db "$t/lib/mouth.json"
expect_refused "$t/my.db" "$mien" library --db "$t/my.db" --out "$t/lib"

# Not refused: outputs beside the inputs, a folder that holds an input under a name the command
# does not write, photo-layout's --out (read, then rewritten on purpose).
expect_not_refused "$mien" solve --db "$t/my.db" --portraits "$t/p.csv" --out-weights "$t/w2.csv"
expect_not_refused "$mien" pose --db "$t/objs/../my.db" --portrait "$t/p.csv" --out "$t"
expect_not_refused "$mien" rig --mesh "$t/face.glb" --out "$t/face2.glb"
expect_not_refused "$mien" photo-layout --data "$t/dd" --out "$t/p.csv"
expect_not_refused "$mien" animate --keys "$t/k.json" --out "$t/k.glb"
echo "an old database" > "$t/dd/mien.db"; echo "old weights" > "$t/frames/w.csv"
expect_not_refused "$mien" build-db --data "$t/dd" --out "$t/dd/mien.db"  # --data's own files are not inputs
expect_not_refused "$mien" photo --frames "$t/frames" --db "$t/my.db" --out-weights "$t/frames/w.csv"  # nor a frame folder's CSVs

# Endless or non-file inputs: refused at once, naming the file.
set +e; timeout 20 "$mien" info /dev/zero 2> "$t/err.txt"; rc=$?; set -e
[ $rc -eq 2 ] || fail "info /dev/zero: exit $rc"
grep -q "/dev/zero: not a regular file" "$t/err.txt" || fail "info /dev/zero: $(cat "$t/err.txt")"
set +e; timeout 20 "$mien" info "$t/sub" 2> "$t/err.txt"; rc=$?; set -e
[ $rc -eq 2 ] || fail "info on a folder: exit $rc"
# Mesh files that once hung or broke the import (tests/data/bad/import: a PLY on which Debian's
# assimp 5.2 spun for ever, a GLB that threw std::out_of_range): `mien rig` ends at once with
# one line naming the file (timeout: a hang fails).
for f in "$src"/tests/data/bad/import/*; do
  set +e; timeout 30 "$mien" rig --mesh "$f" --out "$t/hang.rig.glb" 2> "$t/err.txt"; rc=$?; set -e
  [ $rc -eq 2 ] || fail "rig --mesh $f: exit $rc (124: it hung)"
  grep -qF "$f: " "$t/err.txt" && [ "$(grep -c . "$t/err.txt")" -eq 1 ] || fail "rig --mesh $f: $(cat "$t/err.txt")"
  [ ! -e "$t/hang.rig.glb" ] || fail "rig --mesh $f wrote an output"
done
# Finding 11: solve streams each pose into --out-vertices instead of holding them all (1,891
# poses once took 1.24 GB). 400 poses held would be 260 MB more than 1; streamed, the peak
# memory does not grow with the rows. A small database of 40 frames keeps this quick.
{ zcat "$src/data/LiveLinkFace-takes/apfel.csv.gz" || true; } | head -n 41 > "$t/take40.csv"  # zcat: SIGPIPE
"$mien" build-db --takes "$t/take40.csv" --out "$t/small.db" > /dev/null
"$mien" portrait --weights "$t/take40.csv" --out "$t/p40.csv" > /dev/null
head -n 2 "$t/p40.csv" > "$t/p1.csv"
{ head -n 1 "$t/p40.csv"; for i in $(seq 10); do tail -n +2 "$t/p40.csv"; done; } > "$t/p400.csv"
peak_kb() {  # peak resident KB of `mien solve` on portraits $1; ASan must not hold freed poses
  ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}quarantine_size_mb=0" python3 -c '
import resource, subprocess, sys
subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)' \
    "$mien" solve --db "$t/small.db" --portraits "$1" --out-vertices "$t/v.f32"
}
one=$(peak_kb "$t/p1.csv"); many=$(peak_kb "$t/p400.csv")
[ "$(stat -c %s "$t/v.f32")" -eq $((400 * 26719 * 3 * 4)) ] || fail "solve wrote $(stat -c %s "$t/v.f32") bytes for 400 poses"
echo "solve peak memory: 1 pose $one KB, 400 poses $many KB"
[ $((many - one)) -lt 102400 ] || fail "solve of 400 poses peaks $((many - one)) KB above 1 pose: the poses are held, not streamed"
# A new user's `photo … --out-weights k1.csv --out-portrait k2.csv --out-overlay nodir/o.png` wrote
# k1 and k2 and then failed: every output's folder is checked before any work.
expect_unwritable() {  # file-that-must-survive words-the-message-has command...
  local keep="$1" says="$2"; shift 2
  local before; before=$(sha256sum < "$keep")
  set +e; timeout 60 "$@" > "$t/out.txt" 2> "$t/err.txt"; local rc=$?; set -e
  [ $rc -eq 2 ] || fail "exit $rc (expected 2) for: $*  ($(cat "$t/err.txt"))"
  grep -q -- "$says" "$t/err.txt" || fail "message does not say '$says': $(cat "$t/err.txt")"
  [ "$(grep -c . "$t/err.txt")" -eq 1 ] || fail "error is not one line: $(cat "$t/err.txt")"
  [ "$(sha256sum < "$keep")" = "$before" ] || fail "$keep was changed by: $*"
}
echo "keep" > "$t/keep.csv"
expect_unwritable "$t/keep.csv" "does not exist" "$mien" solve --db "$t/my.db" --portraits "$t/p.csv" \
  --out-weights "$t/keep.csv" --out-vertices "$t/nodir/sub/v.f32"
expect_unwritable "$t/keep.csv" "is a directory, not a file" "$mien" solve --db "$t/my.db" --portraits "$t/p.csv" \
  --out-vertices "$t/keep.csv" --out-weights "$t/sub"
expect_unwritable "$t/keep.csv" "is a file, not a folder" "$mien" pose --db "$t/my.db" --portrait "$t/p.csv" --out "$t/keep.csv"

echo "reliability CLI: all checks passed"
