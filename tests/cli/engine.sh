#!/usr/bin/env bash
# The engine's commands end to end on the default data: build-db, portrait, solve, pose, info,
# and bad input (exit 2, one line naming the file, nothing overwritten).
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_engine"; rm -rf "$t"; mkdir -p "$t"
data="$src/data"
source "$src/tests/cli/lib.sh"

"$mien" build-db --takes "$data/LiveLinkFace-takes/S07-001.csv.gz" "$data/LiveLinkFace-takes/alex_rom_3.csv.gz" \
  "$data/LiveLinkFace-takes/alex_rom_4.csv.gz" --out "$t/three.db"
"$mien" info "$t/three.db" | tee "$t/info.txt"
grep -q "frames: 9867 from 3 takes" "$t/info.txt" || fail "info does not report 9867 frames"

"$mien" portrait --weights "$data/LiveLinkFace-takes/apfel.csv.gz" --out "$t/apfel.csv"
rows=$(($(wc -l < "$t/apfel.csv") - 1))
[ "$rows" -eq 1891 ] || fail "portrait wrote $rows rows, expected 1891 valid frames"
head -c 12 "$t/apfel.csv" | grep "^x0,y0,x1,y1" || fail "portrait header"
head -n 51 "$t/apfel.csv" > "$t/apfel50.csv"

"$mien" solve --db "$t/three.db" --portraits "$t/apfel50.csv" --out-vertices "$t/v.f32" --out-weights "$t/w.csv" > "$t/out.txt"
grep -qx "solved 50 portraits (.* far from the database); wrote $t/v.f32 and $t/w.csv" "$t/out.txt" ||
  fail "solve does not say what it wrote: $(cat "$t/out.txt")"
size=$(stat -c %s "$t/v.f32")
[ "$size" -eq $((50 * 26719 * 3 * 4)) ] || fail "vertices file has $size bytes"
[ "$(($(wc -l < "$t/w.csv") - 1))" -eq 50 ] || fail "weights rows"
head -n1 "$t/w.csv" | grep "^Timecode,BlendShapeCount,EyeBlinkLeft" || fail "weights header"
"$mien" solve --db "$t/three.db" --portraits "$t/apfel50.csv" --out-vertices "$t/vm.f32" --deformer markers
[ "$(stat -c %s "$t/vm.f32")" -eq "$size" ] || fail "marker deformer output size"

"$mien" pose --db "$t/three.db" --portrait "$t/apfel50.csv" --row 10 --out "$t/pose" --faces 3
for f in face0 face1 face2; do
  [ "$(grep -c '^v ' "$t/pose/$f.obj")" -eq 26719 ] || fail "$f.obj vertex count"
  grep -q '^vt ' "$t/pose/$f.obj" || fail "$f.obj has no UVs"
  grep -q '^usemtl ' "$t/pose/$f.obj" || fail "$f.obj has no materials"
done
[ -f "$t/pose/mien_face.mtl" ] || fail "material file not written"
grep -q '^mtllib mien_face.mtl' "$t/pose/face0.obj" || fail "face0.obj does not use mien_face.mtl"
# No overlay shell over the eyes (opaque in Blender, they hide them); the iris and pupil painted.
if grep -q '^usemtl M_Eye\(Occlusion\|Blend\|Lashes\)\|^usemtl M_LacrimalFluid' "$t/pose/face0.obj"; then fail "face0.obj covers its eyes"; fi
grep -q '^usemtl M_EyePupil' "$t/pose/face0.obj" && grep -q '^newmtl M_EyePupil' "$t/pose/mien_face.mtl" || fail "no pupil"
"$mien" pose --db "$t/three.db" --portrait "$t/apfel50.csv" --out "$t/pose2" --identity 0.5,-1 --identity 1

# Bad input: exit 2, one line naming the file, the existing output untouched.
cp "$t/v.f32" "$t/v.before"
head -c 100000 "$t/three.db" > "$t/trunc.db"
expect_bad "trunc.db" -- "$mien" solve --db "$t/trunc.db" --portraits "$t/apfel50.csv" --out-vertices "$t/v.f32"
cmp -s "$t/v.f32" "$t/v.before" || fail "a failed solve changed the output"
printf 'x0,y0\n1,2\n' > "$t/small.csv"
expect_bad "small.csv" -- "$mien" solve --db "$t/three.db" --portraits "$t/small.csv" --out-vertices "$t/v.f32"
cmp -s "$t/v.f32" "$t/v.before" || fail "a failed solve changed the output"
echo "not,a,take" > "$t/bad.csv"
expect_bad "bad.csv" -- "$mien" portrait --weights "$t/bad.csv" --out "$t/p.csv"
printf 'v 0 0 0\nf 1 2 3\n' > "$t/data_bad_obj.txt"
expect_bad "nope.db" -- "$mien" info "$t/nope.db"
expect_bad "deformer" -- "$mien" solve --db "$t/three.db" --portraits "$t/apfel50.csv" --out-vertices "$t/x.f32" --deformer rbf
"$mien" --help | grep build-db > /dev/null || fail "--help"
for c in build-db portrait solve pose info demo eval; do "$mien" $c --help > /dev/null || fail "$c --help"; done
echo "engine CLI: all checks passed"
