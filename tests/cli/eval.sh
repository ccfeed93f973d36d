#!/usr/bin/env bash
# mien eval on a small subset of the default data: the paper's K=3 blend beats the neutral face,
# the refine solver beats the blend, and the JSON and Markdown outputs are written.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_eval"; rm -rf "$t"; mkdir -p "$t"
source "$src/tests/cli/lib.sh"
# Bad lists: one line naming the option, before the kit and the takes load (a minute's work).
for sweep in 3:x 3 5:2; do
  expect_bad "mien eval: --sweep-k" -- "$mien" eval --sweep-k "$sweep" --markdown "$t/never.md"
  ! grep -q "take " "$t/bad.err" || fail "--sweep-k $sweep: the takes were read first"
done
expect_bad "--methods" "'knn,,refine'" --absent "$t/never.md" -- "$mien" eval --methods knn,,refine --markdown "$t/never.md"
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
