#!/usr/bin/env bash
# mien draw end to end on the default data: neutral, a database frame, the strongest jawOpen
# frame and a portrait CSV row, with and without detail; PNG through rsvg-convert; bad input.
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_draw"; rm -rf "$t"; mkdir -p "$t"
data="$src/data"
fail() { echo "FAIL: $*" >&2; exit 1; }

"$mien" build-db --takes "$data/LiveLinkFace-takes/apfel.csv.gz" --out "$t/apfel.db"
"$mien" draw --help | grep -- "--detail" > /dev/null || fail "draw --help does not document --detail"

# Every drawing: a well-formed SVG (balanced tags) with feature, silhouette and nose strokes.
check_svg() {
  local f="$1"
  [ -s "$f" ] || fail "$f missing"
  grep -q '^<svg ' "$f" || fail "$f has no <svg> element"
  [ "$(grep -c '<g class=' "$f")" -eq "$(grep -c '</g>' "$f")" ] || fail "$f: unbalanced <g>"
  [ "$(tail -n 1 "$f")" = "</svg>" ] || fail "$f does not end with </svg>"
  for kind in feature silhouette nose; do grep -q "<g class=\"$kind\">" "$f" || fail "$f has no $kind strokes"; done
  if grep -q 'nan\|inf' "$f"; then fail "$f has non-finite coordinates"; fi
  if command -v xmllint > /dev/null; then xmllint --noout "$f" || fail "$f is not well-formed XML"; fi
}

"$mien" draw --db "$t/apfel.db" --neutral --out "$t/neutral.svg" > "$t/neutral.txt"
check_svg "$t/neutral.svg"
grep -q "the neutral portrait, 10 feature" "$t/neutral.txt" || fail "neutral: unexpected summary: $(cat "$t/neutral.txt")"
"$mien" draw --db "$t/apfel.db" --frame 100 --out "$t/frame.svg" > /dev/null
check_svg "$t/frame.svg"
"$mien" draw --db "$t/apfel.db" --max-weight jawOpen --detail 0.4 --out "$t/jaw.svg" > "$t/jaw.txt"
check_svg "$t/jaw.svg"
grep -q "max jawOpen" "$t/jaw.txt" || fail "jaw: summary does not name the frame"
grep -q '<g class="detail">' "$t/jaw.svg" || fail "detail 0.4 drew no detail strokes"
# More detail never draws fewer detail strokes.
n4=$(grep -o '[0-9]* detail strokes' "$t/jaw.txt" | cut -d' ' -f1)
"$mien" draw --db "$t/apfel.db" --max-weight jawOpen --detail 0.8 --out "$t/jaw8.svg" > "$t/jaw8.txt"
n8=$(grep -o '[0-9]* detail strokes' "$t/jaw8.txt" | cut -d' ' -f1)
[ "$n8" -ge "$n4" ] || fail "detail 0.8 drew $n8 strokes, fewer than $n4 at 0.4"
# Features only: no mesh lines at all.
"$mien" draw --db "$t/apfel.db" --neutral --no-silhouettes --out "$t/features.svg" > /dev/null
if grep -q '<g class="silhouette">' "$t/features.svg"; then fail "--no-silhouettes drew silhouettes"; fi

# A portrait CSV row (a real frame of the take) and the PNG.
"$mien" portrait --weights "$data/LiveLinkFace-takes/apfel.csv.gz" --out "$t/apfel.csv" > /dev/null
if command -v rsvg-convert > /dev/null; then
  "$mien" draw --db "$t/apfel.db" --portrait "$t/apfel.csv" --row 30 --out "$t/row.svg" --png "$t/row.png" > /dev/null
  [ "$(head -c 8 "$t/row.png" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ] || fail "row.png is not a PNG"
else
  "$mien" draw --db "$t/apfel.db" --portrait "$t/apfel.csv" --row 30 --out "$t/row.svg" > /dev/null
fi
check_svg "$t/row.svg"

# Bad input: exit 2 and one line naming what is wrong.
expect_fail() {
  local what="$1"; shift
  set +e; "$@" > /dev/null 2> "$t/err.txt"; local rc=$?; set -e
  [ "$rc" -eq 2 ] || fail "$what: exit $rc, expected 2"
  grep -qi "$what" "$t/err.txt" || fail "$what: message does not say so: $(cat "$t/err.txt")"
}
expect_fail "no frame" "$mien" draw --db "$t/apfel.db" --frame 99999999 --out "$t/x.svg"
expect_fail "no expression weight" "$mien" draw --db "$t/apfel.db" --max-weight noSuchShape --out "$t/x.svg"
expect_fail "no row" "$mien" draw --db "$t/apfel.db" --portrait "$t/apfel.csv" --row 99999999 --out "$t/x.svg"
expect_fail "give --portrait" "$mien" draw --db "$t/apfel.db" --out "$t/x.svg"
expect_fail "detail" "$mien" draw --db "$t/apfel.db" --neutral --detail 2 --out "$t/x.svg"
[ ! -e "$t/x.svg" ] || fail "a failed draw left $t/x.svg"
echo "cli draw: ok"
