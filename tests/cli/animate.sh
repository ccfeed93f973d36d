#!/usr/bin/env bash
# mien animate end to end: keys → glTF (one and several faces) and Live Link CSV at 24/60 fps,
# a single pose, a real take, and bad input (exit 2, one line naming the key, nothing written).
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_animate"; rm -rf "$t"; mkdir -p "$t"
data="$src/data"
source "$src/tests/cli/lib.sh"
json_chunk() { python3 -c "import json,struct,sys; b=open(sys.argv[1],'rb').read(); n=struct.unpack('<I',b[12:16])[0]; print(json.dumps(json.loads(b[20:20+n])))" "$1"; }

cat > "$t/keys.json" <<'K'
{"keys": [{"time": 0.0, "weights": {"jawOpen": 0.0}},
          {"time": 0.5, "weights": {"jawOpen": 0.8, "EyeBlinkLeft": 1}},
          {"time": 1.0, "weights": {"jawOpen": 0.2}, "interp": "step"},
          {"time": 1.5, "weights": {"mouthSmileLeft": 1, "mouthSmileRight": 1}}]}
K
"$mien" animate --keys "$t/keys.json" --fps 24 --out "$t/anim.glb" --faces 2 > "$t/out.txt"
[ -f "$t/anim.glb" ] && [ -f "$t/anim_face1.glb" ] || fail "two faces not written"
[ "$(head -c 4 "$t/anim.glb")" = "glTF" ] || fail "not a glb"
# The report gives the animation's length apart from the time the export took.
grep -q "^wrote 2 faces (.*MB each): 37 frames at 24 fps (1.50 s); took [0-9.]* s$" "$t/out.txt" || fail "report: $(cat "$t/out.txt")"
json_chunk "$t/anim.glb" > "$t/anim.json"
python3 - "$t/anim.json" <<'P' || fail "glb content"
import json, sys
d = json.load(open(sys.argv[1]))
names = d["meshes"][0]["extras"]["targetNames"]
assert len(names) == 52 and names[17] == "jawOpen" and names[0] == "eyeBlinkLeft", names[:3]
acc = d["accessors"]; s = d["animations"][0]["samplers"][0]
assert acc[s["input"]]["count"] == 37, acc[s["input"]]   # 0..1.5 s at 24 fps
assert acc[s["output"]]["count"] == 37 * 52
assert d["animations"][0]["channels"][0]["target"]["path"] == "weights"
P

"$mien" animate --keys "$t/keys.json" --fps 60 --out "$t/anim.csv" > "$t/out.txt"
grep -qx "wrote $t/anim.csv: 91 frames at 60 fps (1.50 s)" "$t/out.txt" || fail "csv report: $(cat "$t/out.txt")"
[ "$(($(wc -l < "$t/anim.csv") - 1))" -eq 91 ] || fail "csv rows at 60 fps"
[ "$(head -n1 "$t/anim.csv")" = "$(zcat "$data/LiveLinkFace-takes/apfel.csv.gz" | head -n1)" ] || fail "csv header differs from a real take's"
sed -n 3p "$t/anim.csv" | grep -q "^00:00:00:01.000,61," || fail "timecode of frame 1 at 60 fps"

# One pose: weights set, no animation.
echo '{"keys": [{"time": 0, "weights": {"jawOpen": 0.7}}]}' > "$t/pose.json"
"$mien" animate --keys "$t/pose.json" --out "$t/pose.glb" > "$t/out.txt"
grep -q "^wrote 1 face ($t/pose.glb, [0-9.]* MB): 1 frame at 30 fps (one pose, no animation); took" "$t/out.txt" ||
  fail "one pose report: $(cat "$t/out.txt")"
json_chunk "$t/pose.glb" | python3 -c "import json,sys; d=json.load(sys.stdin); assert 'animations' not in d; w=d['meshes'][0]['weights']; assert abs(w[17]-0.7)<1e-12 and sum(w)==w[17], w" \
  || fail "single pose"

# A real take: to CSV at 30 fps (the take's own rate), its frame values come back.
"$mien" animate --weights "$data/LiveLinkFace-takes/apfel.csv.gz" --fps 30 --out "$t/take.csv" > /dev/null
rows=$(($(wc -l < "$t/take.csv") - 1))
[ "$rows" -gt 1800 ] && [ "$rows" -lt 2200 ] || fail "take resampled to $rows rows"

# Bad input: exit 2, one line naming the key, no output, an existing output untouched.
echo keep > "$t/keep.glb"
bad_keys() {  # name expected-substring json: animate refuses the keys, keep.glb untouched
  printf '%s' "$3" > "$t/$1.json"
  expect_bad --keep "$t/keep.glb" --absent "$t/keep.glb.tmp" --absent "$t/keep_face1.glb" "$2" -- \
    "$mien" animate --keys "$t/$1.json" --out "$t/keep.glb"
}
bad_keys unknown "key 1 (t=0.5): unknown ARKit name 'jawOpn'" '{"keys":[{"time":0,"weights":{}},{"time":0.5,"weights":{"jawOpn":1}}]}'
bad_keys order "key 2 (t=0.5.*out of order" '{"keys":[{"time":0,"weights":{}},{"time":1,"weights":{}},{"time":0.5,"weights":{}}]}'
bad_keys nan "key 1 (t=1): jawOpen is not a finite number" '{"keys":[{"time":0,"weights":{}},{"time":1,"weights":{"jawOpen":NaN}}]}'
bad_keys range "key 0 (t=0): jawOpen = 1.5 is outside" '{"keys":[{"time":0,"weights":{"jawOpen":1.5}}]}'
bad_keys negative "key 0 (t=0): eyeBlinkLeft = -0.1 is outside" '{"keys":[{"time":0,"weights":{"eyeBlinkLeft":-0.1}}]}'
bad_keys empty "key list is empty" '{"keys":[]}'
bad_keys interp "key 0 (t=0): interpolation 'bezier'" '{"keys":[{"time":0,"weights":{},"interp":"bezier"}]}'
bad_keys portrait "give --db" '{"keys":[{"time":0,"portrait":[0,1]}]}'
bad_keys notjson "keep\|not JSON" '{"keys": ['
bad_keys infinity "key 0 (t=0): jawOpen is not a finite number" '{"keys":[{"time":0,"weights":{"jawOpen":Infinity}}]}'
bad_keys nan_time "key 1: time is not a finite number" '{"keys":[{"time":0,"weights":{}},{"time":NaN,"weights":{}}]}'
bad_keys negative_time "key 0: time is negative" '{"keys":[{"time":-0.5,"weights":{}}]}'
bad_keys same_time "key 1 (t=0.5.*out of order" '{"keys":[{"time":0.5,"weights":{}},{"time":0.5,"weights":{}}]}'
bad_keys camel_typo "key 0 (t=0): unknown ARKit name 'JawOpen '" '{"keys":[{"time":0,"weights":{"JawOpen ":1}}]}'
bad_keys field "key 0: unknown field 'weight'" '{"keys":[{"time":0,"weight":{"jawOpen":1}}]}'
bad_keys both "key 0 (t=0): give either" '{"keys":[{"time":0,"weights":{},"portrait":[0,1]}]}'
bad_keys string_weight "key 0 (t=0): jawOpen is not a number" '{"keys":[{"time":0,"weights":{"jawOpen":"0.5"}}]}'
bad_keys portrait_nan "key 0 (t=0): portrait value 1 is not a finite number" '{"keys":[{"time":0,"portrait":[0,NaN]}]}'
bad_keys no_keys "needs {\"keys\"" '{"frames":[]}'
# --face writes that one character: --faces or --seed beside it is refused, not ignored.
for extra in "--faces 3" "--seed 7"; do
  set +e; "$mien" animate --keys "$t/unknown.json" --face "$t/keep.glb" $extra --out "$t/keep.glb" > /dev/null 2> "$t/ex.err"; rc=$?; set -e
  [ "$rc" -eq 2 ] && [ "$(wc -l < "$t/ex.err")" -eq 1 ] || fail "--face with $extra: exit $rc: $(cat "$t/ex.err")"
  grep -q -- "--face" "$t/ex.err" && grep -q -- "${extra%% *}" "$t/ex.err" || fail "--face with $extra: $(cat "$t/ex.err")"
  [ "$(cat "$t/keep.glb")" = keep ] || fail "--face with $extra: output overwritten"
done
# The same refusals leave a CSV output untouched too.
echo keep > "$t/keep.csv"
for bad in unknown nan range empty; do
  set +e; "$mien" animate --keys "$t/$bad.json" --out "$t/keep.csv" > /dev/null 2> "$t/$bad.csv.err"; rc=$?; set -e
  [ "$rc" -eq 2 ] && [ "$(wc -l < "$t/$bad.csv.err")" -eq 1 ] || fail "$bad (csv): exit $rc, $(cat "$t/$bad.csv.err")"
  [ "$(cat "$t/keep.csv")" = keep ] || fail "$bad (csv): output overwritten"
done
# A .glb of another tool's, its node placed (translated and scaled): --face keeps the mesh in its own
# frame, as before placements were written (mien reads a node's rigid part only; passing on the
# translation without the scale would put the mesh half-way). Only mien's own rigs are placed.
python3 - "$t/pose.glb" "$t/placed.glb" <<'P'
import json, struct, sys
b = open(sys.argv[1], 'rb').read()
n = struct.unpack('<I', b[12:16])[0]
d = json.loads(b[20:20 + n]); rest = b[20 + n:]
d["nodes"][0].update({"translation": [0, 1.6, 0], "scale": [0.5, 0.5, 0.5]})
j = json.dumps(d).encode(); j += b' ' * (-len(j) % 4)
out = struct.pack('<4sII', b'glTF', 2, 12 + 8 + len(j) + len(rest)) + struct.pack('<I4s', len(j), b'JSON') + j + rest
open(sys.argv[2], 'wb').write(out)
P
"$mien" animate --keys "$t/pose.json" --face "$t/placed.glb" --out "$t/placed-anim.glb" > /dev/null
json_chunk "$t/placed-anim.glb" | python3 -c "import json,sys; n=json.load(sys.stdin)['nodes'][0]; assert not ({'translation','rotation','scale','matrix'} & n.keys()), n" \
  || fail "another tool's placed .glb: a part of its node's placement passed on"
set +e; "$mien" animate --keys "$t/keys.json" --out "$t/x.obj" 2> "$t/ext.err"; rc=$?; set -e
[ "$rc" -eq 2 ] && grep -q "must end in .glb or .csv" "$t/ext.err" || fail "bad extension"
# An extension is read ignoring case (has_extension): OUT.CSV is a CSV, OUT.GLB a glTF binary.
"$mien" animate --keys "$t/keys.json" --fps 24 --out "$t/upper.CSV" > /dev/null
[ "$(head -n1 "$t/upper.CSV")" = "$(head -n1 "$t/anim.csv")" ] || fail ".CSV not written as a Live Link CSV"
"$mien" animate --keys "$t/keys.json" --fps 24 --out "$t/upper.GLB" > /dev/null
[ "$(head -c 4 "$t/upper.GLB")" = "glTF" ] || fail ".GLB not written as a glb"
echo "animate: ok"
