#!/usr/bin/env bash
# mien eval on a small subset of the default data: the paper's K=3 blend beats the neutral face,
# the refine solver beats the blend, and the JSON and Markdown outputs are written.
set -euo pipefail
mien="$1"; build="$3"
t="$build/cli_eval"; rm -rf "$t"; mkdir -p "$t"
"$mien" eval --stride 60 --noise 0.05 --methods neutral,knn,refine --json "$t/r.json" --markdown "$t/r.md"
grep -q "| knn | 0.05 |" "$t/r.md" || { echo "FAIL: no knn row"; exit 1; }
python3 - "$t/r.json" <<'PY'
import json, sys
r = {x["method"]: x["face"]["mean_mm"] for x in json.load(open(sys.argv[1]))}
print("face mean (mm):", r)
assert r["knn"] < 0.5 * r["neutral"], "K=3 blend not clearly better than neutral"
assert r["refine"] < r["knn"], "refine not better than the K=3 blend"
PY
echo "eval CLI: ordering holds"
