#!/usr/bin/env bash
# mien probes / mien study: the solver options the docs' figures use reach the solver from the command line
# (--unplaced-pairs, --guessed-gaze-rest), and a bad pair is one line naming it.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_probes"; rm -rf "$t"; mkdir -p "$t"
source "$src/tests/cli/lib.sh"
for cmd in probes study; do
  expect_bad "mien $cmd: --unplaced-pairs" "'mouthPucker'" --absent "$t/never.md" -- \
    "$mien" $cmd --unplaced-pairs mouthPucker --markdown "$t/never.md"
  ! grep -q "take " "$t/bad.err" || fail "$cmd --unplaced-pairs mouthPucker: the takes were read first"
  expect_bad "mien $cmd: --unplaced-pairs" "no kit shape 'mouthPuckr'" --absent "$t/never.md" -- \
    "$mien" $cmd --unplaced-pairs mouthStretch:mouthPuckr --markdown "$t/never.md"
done
# From the neutral only: the pair changes what the corner probes solve to (ACCURACY.md, probes' thirteenth round).
"$mien" probes --frames 0 --json "$t/off.json" > /dev/null 2>&1
"$mien" probes --frames 0 --unplaced-pairs mouthPucker:mouthStretch --json "$t/on.json" > /dev/null 2>&1
! cmp -s "$t/off.json" "$t/on.json" || fail "--unplaced-pairs changed no probe"
