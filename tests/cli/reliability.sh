#!/usr/bin/env bash
# Issue 12, finding 5 and 11: an output that is one of the command's inputs is refused (exit 2,
# one line, the input untouched) in every command, through any spelling or link; endless
# inputs (/dev/zero, a folder) are refused at once. Quick: nothing here loads the face kit.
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

# Endless or non-file inputs: refused at once, naming the file.
set +e; timeout 20 "$mien" info /dev/zero 2> "$t/err.txt"; rc=$?; set -e
[ $rc -eq 2 ] || fail "info /dev/zero: exit $rc"
grep -q "/dev/zero: not a regular file" "$t/err.txt" || fail "info /dev/zero: $(cat "$t/err.txt")"
set +e; timeout 20 "$mien" info "$t/sub" 2> "$t/err.txt"; rc=$?; set -e
[ $rc -eq 2 ] || fail "info on a folder: exit $rc"
echo "reliability CLI: all checks passed"
