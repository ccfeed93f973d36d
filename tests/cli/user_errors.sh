#!/usr/bin/env bash
# A new user's slips (the session-10 trial): each gets exit 2 and one line naming the command and
# the file or option at fault, and nothing is written. build-db's checks run before the face kit
# loads; the checks that need a database use one built from one take (a few seconds).
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_user_errors"; rm -rf "$t"; mkdir -p "$t"
data="$src/data"; take="$data/LiveLinkFace-takes/apfel.csv.gz"
source "$src/tests/cli/lib.sh"
# Every refusal below (expect_bad, tests/cli/lib.sh) leaves keep.db as it was and writes no new.db.
echo "keep me" > "$t/keep.db"
EXPECT_BAD_KEEP=("$t/keep.db") EXPECT_BAD_ABSENT=("$t/new.db")

# build-db --pca-dims: out of range either way, not a number. 0 (the 95%-variance choice) is valid (below).
for k in -3 143 100000; do
  expect_bad "mien build-db:" "--pca-dims $k" "1..142" -- "$mien" build-db --takes "$take" --out "$t/keep.db" --pca-dims "$k"
done
expect_bad "mien build-db:" "--pca-dims" "abc" -- "$mien" build-db --takes "$take" --out "$t/new.db" --pca-dims abc
expect_bad "mien build-db:" "--pca-dims" -- "$mien" build-db --takes "$take" --out "$t/new.db" --pca-dims 1.5

# build-db: a layout given for the other, or the landmark layout for either.
lay="$src/layouts"
expect_bad "markers.csv" "not a portrait layout" -- "$mien" build-db --takes "$take" --out "$t/keep.db" --portrait-layout "$lay/markers.csv"
expect_bad "landmarks68.csv" "not a portrait layout" -- "$mien" build-db --takes "$take" --out "$t/keep.db" --portrait-layout "$lay/landmarks68.csv"
expect_bad "portrait.csv" "not a marker layout" -- "$mien" build-db --takes "$take" --out "$t/keep.db" --markers-layout "$lay/portrait.csv"
expect_bad "landmarks68.csv" "not a marker layout" -- "$mien" build-db --takes "$take" --out "$t/new.db" --markers-layout "$lay/landmarks68.csv"
# A portrait layout whose vertex is past the mesh (named by file and line, before the takes are read).
awk -F, -v OFS=, '!/^#/ && $1 == "5" { $3 = 99999 } { print }' "$lay/portrait.csv" > "$t/past.csv"
line=$(grep -n '^5,' "$t/past.csv" | cut -d: -f1)
expect_bad "past.csv:$line:" "vertex 99999" -- "$mien" build-db --takes "$take" --out "$t/keep.db" --portrait-layout "$t/past.csv"
awk -F, -v OFS=, '!/^#/ && $1 == "2" { $3 = 26719 } { print }' "$lay/markers.csv" > "$t/mpast.csv"
expect_bad "mpast.csv:" "vertex 26719" -- "$mien" build-db --takes "$take" --out "$t/keep.db" --markers-layout "$t/mpast.csv"
# A portrait layout of other regions than the propagation hierarchy's.
sed 's/,left_eye,/,left_eyes,/' "$lay/portrait.csv" > "$t/regions.csv"
expect_bad "regions.csv" "left_eye" -- "$mien" build-db --takes "$take" --out "$t/keep.db" --portrait-layout "$t/regions.csv"
# A folder where a file is expected, as input and as output.
expect_bad "mien build-db:" "is a directory" -- "$mien" build-db --takes "$data" --out "$t/new.db"
expect_bad "mien build-db:" "is a directory" -- "$mien" build-db --takes "$take" --out "$t/new.db" --portrait-layout "$lay"
mkdir -p "$t/adir"
expect_bad "mien build-db:" "--out" "is a directory" -- "$mien" build-db --takes "$take" --out "$t/adir"
expect_bad "mien info:" "is a directory" -- "$mien" info "$t/adir"
# A mesh that is a folder or an empty file: said so, not as assimp's "no suitable reader" or
# "Failed to read file: F: File is empty : F".
: > "$t/empty.glb"; mkdir -p "$t/adir.fbx"
expect_bad "mien rig:" "adir.fbx: is a directory" -- "$mien" rig --mesh "$t/adir.fbx" --out "$t/new.db.glb"
expect_bad "mien rig:" "empty.glb: empty file" -- "$mien" rig --mesh "$t/empty.glb" --out "$t/new.db.glb"
expect_bad "mien apply:" "adir.fbx: is a directory" -- "$mien" apply --face "$t/adir.fbx" --weights "$take" --out-vertices "$t/new.db"
# A folder no one can write in though access() says root may (/proc): refused before any work.
for args in "portrait --weights $take --out /proc/new.csv" "build-db --takes $take --out /proc/new.db" \
            "pose --db $t/keep.db --portrait $t/keep.db --out /proc/pose"; do
  expect_bad "--out /proc/" "cannot write in /proc" -- "$mien" $args
done

# Unknown commands and options: named, with the command, and a suggestion when one is near.
expect_bad "unknown command 'sovle'" "did you mean 'solve'?" -- "$mien" sovle --db x
expect_bad "unknown command 'buld-db'" "did you mean 'build-db'?" -- "$mien" buld-db
expect_bad "unknown command 'frobnicate'" "mien --help" -- "$mien" frobnicate
expect_bad "mien solve:" "unknown option '--neighbours'" "did you mean '--neighbors'?" -- \
  "$mien" solve --db x --portraits y --out-weights "$t/new.db" --neighbours 3
expect_bad "mien build-db:" "unknown option '--pca'" -- "$mien" build-db --takes "$take" --out "$t/new.db" --pca=3
expect_bad "mien solve:" "--db is required" -- "$mien" solve --portraits y
# photo: a missing IMAGE is said first (was '--db is required'), then a missing --db.
expect_bad "mien photo:" "give one IMAGE or --frames DIR" -- "$mien" photo
expect_bad "mien photo:" "give one IMAGE or --frames DIR" -- "$mien" photo --db x
expect_bad "mien photo:" "--db is required" -- "$mien" photo face.jpg
expect_bad "mien photo:" "--db is required" -- "$mien" photo --frames "$t"
expect_bad "give a command" -- "$mien"
# A negative number as a value is not an unknown option.
set +e; "$mien" draw --db "$t/none.db" --neutral --row -1 --out "$t/x.svg" 2> "$t/err.txt"; set -e
grep -q "unknown option" "$t/err.txt" && fail "a negative value read as an option: $(cat "$t/err.txt")"
# ... nor a list starting with one (identity coefficients are often negative).
set +e; "$mien" pose --db "$t/none.db" --portrait "$t/none.csv" --identity -0.5,0.2 --out "$t/pose" 2> "$t/err.txt"; set -e
grep -q "unknown option" "$t/err.txt" && fail "a negative list read as an option: $(cat "$t/err.txt")"

# The valid edge: --pca-dims 0 builds, and says how many dims it chose.
"$mien" build-db --takes "$take" --out "$t/one.db" --pca-dims 0 > "$t/out.txt"
grep -q "pca-dims 0" "$t/out.txt" || fail "build-db --pca-dims 0 does not say what it chose: $(cat "$t/out.txt")"
grep -q "from 1 take, " "$t/out.txt" || fail "build-db of one take: $(cat "$t/out.txt")"
# A row past the portraits' (two here): says which rows there are.
{ zcat "$take" || true; } | head -n 3 > "$t/take2.csv"  # zcat: SIGPIPE
"$mien" portrait --weights "$t/take2.csv" --out "$t/two.csv" > /dev/null
expect_bad "mien pose:" "two.csv: no row 2" "0 to 1" -- "$mien" pose --db "$t/one.db" --portrait "$t/two.csv" --row 2 --out "$t/newpose"
expect_bad "mien draw:" "two.csv: no row -1" "0 to 1" -- "$mien" draw --db "$t/one.db" --portrait "$t/two.csv" --row -1 --out "$t/new.svg"

# A take whose MouthSmileLeft column is misspelt: read (its smile as 0) with a one-line warning
# naming the file, the missing and the unknown column; every shape column renamed: refused.
zcat "$take" | sed -n "1,200p" | sed '1s/MouthSmileLeft/MouthSmilLeft/' > "$t/smil.csv"
"$mien" portrait --weights "$t/smil.csv" --out "$t/smil_p.csv" > /dev/null 2> "$t/err.txt" ||
  fail "a take with one renamed column is refused: $(cat "$t/err.txt")"
warn=$(grep "warning" "$t/err.txt" || true)
[ "$(printf '%s\n' "$warn" | grep -c .)" -eq 1 ] || fail "not one warning line: $(cat "$t/err.txt")"
for w in "smil.csv" "MouthSmileLeft" "read as 0" "MouthSmilLeft"; do
  printf '%s' "$warn" | grep -qF "$w" || fail "the warning lacks '$w': $warn"
done
zcat "$take" | sed -n "1,200p" > "$t/whole.csv"
"$mien" portrait --weights "$t/whole.csv" --out "$t/whole_p.csv" > /dev/null 2> "$t/err.txt"
if grep -q warning "$t/err.txt"; then fail "a whole take warns: $(cat "$t/err.txt")"; fi
zcat "$take" | sed -n "1,200p" | awk -F, -v OFS=, 'NR == 1 { for (i = 3; i <= 54; i++) $i = "Shape" i } { print }' > "$t/renamed.csv"
expect_bad "mien portrait:" "renamed.csv" "no ARKit blendshape columns" "Shape3" -- \
  "$mien" portrait --weights "$t/renamed.csv" --out "$t/new.db"
# build-db warns too (its own reader path), and animate.
"$mien" build-db --takes "$t/smil.csv" --out "$t/smil.db" > /dev/null 2> "$t/err.txt"
grep -q "smil.csv: warning: 1 of 52 ARKit columns missing" "$t/err.txt" || fail "build-db: no warning: $(cat "$t/err.txt")"

# draw --max-weight takes ARKit names (both forms) as well as the face kit's, the same frame for
# a one-sided shape either way; an unknown name says where the names are, with a suggestion.
"$mien" draw --db "$t/one.db" --max-weight mouthSmile_L --no-silhouettes --out "$t/kit.svg" > "$t/kit.txt"
"$mien" draw --db "$t/one.db" --max-weight MouthSmileLeft --no-silhouettes --out "$t/arkit.svg" > "$t/arkit.txt"
"$mien" draw --db "$t/one.db" --max-weight mouthSmileLeft --no-silhouettes --out "$t/camel.svg" > "$t/camel.txt"
f_kit=$(grep -o 'frame [0-9]*' "$t/kit.txt"); f_ark=$(grep -o 'frame [0-9]*' "$t/arkit.txt")
[ -n "$f_kit" ] && [ "$f_kit" = "$f_ark" ] || fail "MouthSmileLeft drew $f_ark, mouthSmile_L $f_kit"
cmp -s "$t/kit.svg" "$t/arkit.svg" && cmp -s "$t/arkit.svg" "$t/camel.svg" || fail "the same frame drawn differently"
"$mien" draw --db "$t/one.db" --max-weight JawOpen --no-silhouettes --out "$t/jaw.svg" > /dev/null
expect_bad "mien draw:" "'MouthSmilLeft'" "did you mean 'MouthSmileLeft'?" "Live Link Face CSV" -- \
  "$mien" draw --db "$t/one.db" --max-weight MouthSmilLeft --out "$t/new.svg"
expect_bad "mien draw:" "'happy'" "ARKit name" -- "$mien" draw --db "$t/one.db" --max-weight happy --out "$t/new.svg"
expect_bad "mien draw:" "TongueOut" -- "$mien" draw --db "$t/one.db" --max-weight TongueOut --out "$t/new.svg"

# mien-studio's outputs, refused before the face kit loads or the database builds (no display
# needed): a file where a folder must be, in one line naming the option and the path.
studio="$build/apps/studio/mien-studio"
if [ -x "$studio" ]; then
  echo "x" > "$t/afile"
  echo '[{"wait_frames": 1}]' > "$t/one.json"
  for args in "--db $t/afile/new.db" "--script $t/one.json --screenshot-dir $t/afile/shots" \
              "--script $t/one.json --screenshot-dir $t/afile" "--script $t/one.json --state-out $t/afile/s.json"; do
    opt=${args%% *}; [ "$opt" = --script ] && opt=$(echo "$args" | awk '{print $3}')
    set +e; env -u DISPLAY -u WAYLAND_DISPLAY "$studio" $args > "$t/out.txt" 2> "$t/err.txt"; rc=$?; set -e
    [ $rc -eq 2 ] || fail "mien-studio $args: exit $rc (expected 2): $(cat "$t/err.txt")"
    [ "$(grep -c . "$t/err.txt")" -eq 1 ] || fail "mien-studio $args: not one line: $(cat "$t/err.txt")"
    grep -qF -- "$opt $t/afile" "$t/err.txt" || fail "mien-studio $args: does not name $opt: $(cat "$t/err.txt")"
    grep -q "not a folder\|a file, not a folder" "$t/err.txt" || fail "mien-studio $args: $(cat "$t/err.txt")"
  done
  [ "$(cat "$t/afile")" = x ] || fail "mien-studio overwrote $t/afile"
  # A data folder without the face kit, and CLI11's slips: one line saying whose, before any display is needed.
  expect_bad "mien-studio:" "$t/nodata/ICT-FaceKit/FaceXModel: no such folder" "scripts/fetch-data" -- \
    env -u DISPLAY -u WAYLAND_DISPLAY "$studio" --data "$t/nodata"
  expect_bad "mien-studio: --faces: Value 9 not in range 1 to 8" "mien-studio --help" -- "$studio" --faces 9
  expect_bad "mien-studio:" "--sesion" -- "$studio" --sesion x
fi
# The CLI too: a --data without the face kit is said so, not as the kit's first missing file.
expect_bad "mien portrait:" "$t/nodata/ICT-FaceKit/FaceXModel: no such folder" "the face kit of --data" -- \
  "$mien" portrait --weights "$take" --out "$t/new.db" --data "$t/nodata"
# A face kit with one expression's file missing: that file, and what it is in the kit.
mkdir -p "$t/partdata/ICT-FaceKit/FaceXModel"
for f in "$data"/*; do [ "$(basename "$f")" = ICT-FaceKit ] || ln -s "$f" "$t/partdata/"; done
for f in "$data"/ICT-FaceKit/FaceXModel/*; do
  case "$(basename "$f")" in browDown_L.obj|browDown_L.obj.gz) ;; *) ln -s "$f" "$t/partdata/ICT-FaceKit/FaceXModel/" ;; esac
done
expect_bad "mien portrait:" "$t/partdata/ICT-FaceKit/FaceXModel/browDown_L.obj: no such file (nor .gz)" \
  "the face kit's expression browDown_L, listed in vertex_indices.json" -- \
  "$mien" portrait --weights "$take" --out "$t/new.db" --data "$t/partdata"
# Session 19's trial: slips that wrote the wrong thing or said it in another program's words.
# draw --out a.png wrote an SVG named a.png (a viewer showed nothing): refused, saying how to get a PNG.
expect_bad --absent "$t/new.png" "mien draw:" "new.png: --out is the SVG drawing" "--png $t/new.png" -- \
  "$mien" draw --db "$t/one.db" --neutral --out "$t/new.png"
expect_bad --absent "$t/new.svg" "mien draw:" "x.svg: --png's name must end in .png" -- \
  "$mien" draw --db "$t/one.db" --neutral --out "$t/new.svg" --png "$t/x.svg"
# A real-valued range in numbers as they are ("1 to 240", not "1.000000 to 240.000000").
echo '{"keys": [{"time": 0, "weights": {}}]}' > "$t/k.json"
expect_bad --absent "$t/new.glb" "mien animate:" "--fps: Value 0 not in range 1 to 240" -- \
  "$mien" animate --keys "$t/k.json" --fps 0 --out "$t/new.glb"
expect_bad "mien draw:" "--detail: Value 2 not in range 0 to 1" -- "$mien" draw --db "$t/one.db" --neutral --detail 2 --out "$t/new.svg"
# animate --face with the user's own mesh: said how to rig it (before, "not a binary glTF (.glb) file").
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n' > "$t/head.obj"
expect_bad --absent "$t/new.glb" "mien animate:" "head.obj: --face takes a .glb" "mien rig --mesh $t/head.obj --out $t/head.rig.glb" -- \
  "$mien" animate --keys "$t/k.json" --face "$t/head.obj" --out "$t/new.glb"
# A file no mesh reader knows: what mien reads, not assimp's "No suitable reader found".
expect_bad --absent "$t/new.rig.glb" "mien rig:" "two.csv: not a mesh file mien reads (OBJ, glTF/GLB, FBX" -- \
  "$mien" rig --mesh "$t/two.csv" --out "$t/new.rig.glb"
# pose --identity with a typo: said before the face kit loads (it took seconds to be told).
set +e; "$mien" pose --db "$t/one.db" --portrait "$t/two.csv" --identity 0.5,x --out "$t/newpose" 2> "$t/err.txt"; rc=$?; set -e
{ [ $rc -eq 2 ] && grep -q "mien pose: --identity: bad number 'x'" "$t/err.txt" && ! grep -q "loading face kit" "$t/err.txt"; } ||
  fail "pose --identity 0.5,x: exit $rc: $(cat "$t/err.txt")"
# info with no database: named as its help writes it.
expect_bad "mien info:" "DB is required" -- "$mien" info
echo "user errors: OK"
