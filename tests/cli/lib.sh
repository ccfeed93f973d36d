# Shared by the tests/cli scripts (sourced): fail, and expect_bad for the house rule on bad input:
# exit 2, one line on stderr naming the file or option at fault, nothing written or overwritten.
# A script sets t (its scratch folder) before using them.

fail() { echo "FAIL: $*" >&2; exit 1; }

# Files every expect_bad call checks: left byte for byte as they were / never created. A script
# that refuses everything into the same output sets them once.
EXPECT_BAD_KEEP=()
EXPECT_BAD_ABSENT=()

# expect_bad [--absent FILE]... [--keep FILE]... WANT... -- COMMAND...
# Runs COMMAND; fails unless it exits 2 with one line on stderr (progress and the mesh/character
# info lines aside) matching every WANT (grep basic regular expressions), FILE of --absent (and
# EXPECT_BAD_ABSENT) does not exist afterwards, FILE of --keep (and EXPECT_BAD_KEEP) is unchanged.
expect_bad() {
  local absent=("${EXPECT_BAD_ABSENT[@]}") keep=("${EXPECT_BAD_KEEP[@]}") wants=()
  while [ $# -gt 0 ] && [ "$1" != "--" ]; do
    case "$1" in
      --absent) absent+=("$2"); shift 2 ;;
      --keep) keep+=("$2"); shift 2 ;;
      *) wants+=("$1"); shift ;;
    esac
  done
  [ $# -gt 1 ] || fail "expect_bad: no command after --"
  shift
  local sums=() f
  for f in "${keep[@]}"; do sums+=("$(sha256sum < "$f")"); done
  set +e; "$@" > "$t/bad.out" 2> "$t/bad.err"; local rc=$?; set -e
  [ $rc -eq 2 ] || fail "exit $rc (expected 2) for: $*  ($(cat "$t/bad.err"))"
  grep -av "^loading \|^rigging\|^  \|vertices, .* faces\| vertices, .* character (" "$t/bad.err" > "$t/bad.msg" || true
  [ "$(grep -c . "$t/bad.msg")" -eq 1 ] || fail "not one line for: $*: $(cat "$t/bad.err")"
  for f in "${wants[@]}"; do grep -q -- "$f" "$t/bad.msg" || fail "message lacks '$f' for: $*: $(cat "$t/bad.msg")"; done
  local i=0
  for f in "${keep[@]}"; do
    [ "$(sha256sum < "$f")" = "${sums[$i]}" ] || fail "$f was changed by: $*"
    i=$((i + 1))
  done
  for f in "${absent[@]}"; do [ ! -e "$f" ] || fail "$f was written by: $*"; done
}

# jaw_take TAKE.csv.gz OUT.csv: a two-frame Live Link take with TAKE's columns, frame 0 neutral,
# frame 1 JawOpen = 1 (what the character scripts pose their rigs with).
jaw_take() { python3 - "$1" "$2" <<'PY'
import gzip, sys
header = gzip.open(sys.argv[1], "rt").readline().strip().split(",")
rows = []
for f in range(2):
    v = ["0"] * (len(header) - 2)
    if f == 1: v[header.index("JawOpen") - 2] = "1"
    rows.append(["00:00:00:%02d.000" % f, "61"] + v)
open(sys.argv[2], "w").write("\n".join(",".join(r) for r in [header] + rows) + "\n")
PY
}
