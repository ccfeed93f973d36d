#!/usr/bin/env bash
# mien bench on the default data: the per-stage table, and a small --scale run whose JSON says
# the KD-tree is exact (recall 1) and faster than brute force, mien's IVF finds ≥ 95% at its
# default 8 probes; bad input exits 2.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_bench"; rm -rf "$t"; mkdir -p "$t"
fail() { echo "FAIL: $*" >&2; exit 1; }

"$mien" bench --help | grep -- "--scale" > /dev/null || fail "bench --help does not document --scale"
"$mien" bench --repeat 20 > "$t/stages.txt"
for s in "PCA projection" "kNN, K=3" "refine" "deform 1 face" "deform 4 faces"; do
  grep -q "$s" "$t/stages.txt" || fail "stage '$s' missing from mien bench"
done

"$mien" bench --scale --sizes 2000,20000 --queries 100 --json "$t/scale.json" --markdown "$t/scale.md" > "$t/scale.txt"
python3 - "$t/scale.json" <<'PY' || fail "scale JSON"
import json, sys
j = json.load(open(sys.argv[1]))
assert [s["frames"] for s in j["sizes"]] == [2000, 20000], j["sizes"]
for s in j["sizes"]:
    ix = {x["name"]: x for x in s["index"]}
    kd, bf = ix["KD-tree (nanoflann)"], ix["brute force (Eigen)"]
    assert kd["recall"] == 1.0, kd
    assert bf["recall"] == 1.0, bf
    assert s["build_database_s"] > 0 and s["peak_rss_mb"] > 0, s
for x in j["sizes"][1]["index"]:
    if x["name"].startswith("FAISS IndexIVF"): assert x["recall"] >= 0.95, x
ivf = {x["name"]: x for x in j["sizes"][1]["index"] if x["name"].startswith("IVF (mien)")}
assert sorted(ivf) == ["IVF (mien), probes %d" % p for p in (16, 32, 4, 8)], sorted(ivf)
assert ivf["IVF (mien), probes 8"]["recall"] >= 0.95, ivf
assert ivf["IVF (mien), probes 32"]["recall"] >= ivf["IVF (mien), probes 4"]["recall"], ivf
assert j["sizes"][1]["index"][1]["speedup"] > 2, j["sizes"][1]["index"][1]
PY
grep -q "^| 20000 | KD-tree" "$t/scale.md" || fail "markdown has no KD-tree row"
grep -q "^Machine: " "$t/scale.md" || fail "markdown does not name the machine"

set +e
"$mien" bench --scale --sizes 1000,abc > /dev/null 2> "$t/err.txt"; rc=$?
set -e
[ "$rc" -eq 2 ] || fail "bad --sizes exited $rc, not 2"
grep -q -- "--sizes" "$t/err.txt" || fail "bad --sizes message does not name the option"
set +e
"$mien" bench --scale --sizes 1000 --mien-ivf-probes 4,0.5 > /dev/null 2> "$t/err.txt"; rc=$?
set -e
[ "$rc" -eq 2 ] || fail "bad --mien-ivf-probes exited $rc, not 2"
grep -q -- "--mien-ivf-probes: '0.5'" "$t/err.txt" || fail "bad --mien-ivf-probes message does not name the value"
echo "cli bench: ok"
