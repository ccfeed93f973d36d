#!/usr/bin/env bash
# A newcomer's first look: `mien --help` lists every subcommand, each subcommand's --help exits 0
# with a usage line, and every command ends with an example whose options all are that command's
# own (an example that names a renamed or removed option fails here).
set -euo pipefail
mien="$1"; src="$2"; build="$3"
t="$build/cli_help"; rm -rf "$t"; mkdir -p "$t"
source "$src/tests/cli/lib.sh"
"$mien" --help > "$t/top.txt" || fail "mien --help: exit $?"
cmds=$(sed -n '/^Subcommands:/,$p' "$t/top.txt" | sed -n 's/^  \([a-z][a-z-]*\)  .*/\1/p')
[ "$(echo "$cmds" | grep -c .)" -ge 20 ] || fail "mien --help lists $(echo "$cmds" | grep -c .) commands: $cmds"
# One line a command, a summary that fits a terminal: no line of the list wraps or runs on.
sed -n '/^Subcommands:/,$p' "$t/top.txt" | tail -n +2 | grep . > "$t/list.txt"
while IFS= read -r line; do
  [[ "$line" =~ ^\ \ [a-z][a-z-]*\ \ +[^\ ] ]] || fail "mien --help: a line that is not a command and its summary: '$line'"
  [ ${#line} -le 110 ] || fail "mien --help: a summary over 110 characters: '$line'"
done < "$t/list.txt"
[ "$(grep -c . "$t/list.txt")" -eq "$(echo "$cmds" | grep -c .)" ] || fail "mien --help: more lines than commands"
for c in $cmds; do
  "$mien" "$c" --help > "$t/$c.txt" 2>&1 || fail "mien $c --help: exit $?"
  # Its own help begins with the summary the list gives (and goes on with the detail).
  summary=$(sed -n "s/^  $c  *//p" "$t/list.txt")
  [ "$(head -n 1 "$t/$c.txt")" = "$summary" ] || fail "mien $c --help does not begin with its summary '$summary'"
  grep -q "^Usage: .* $c " "$t/$c.txt" || fail "mien $c --help has no usage line"
  sed -n '/^Examples\{0,1\}:$/,$p' "$t/$c.txt" | grep '^  mien ' > "$t/$c.ex" || fail "mien $c --help has no example"
  opts=$(sed -n 's/^  \(-[A-Za-z],\)\{0,1\}\(--[a-z][a-z-]*\).*/\2/p' "$t/$c.txt")
  while read -r line; do
    # The first word after mien is a command; its options must be in that command's help.
    ec=$(echo "$line" | awk '{print $2}')
    grep -qx -- "$ec" <<< "$cmds" || fail "mien $c --help: the example's '$ec' is not a command: $line"
    eopts=$opts
    [ "$ec" = "$c" ] || eopts=$("$mien" "$ec" --help | sed -n 's/^  \(-[A-Za-z],\)\{0,1\}\(--[a-z][a-z-]*\).*/\2/p')
    for o in $(echo "$line" | grep -o -- ' --[a-z][a-z-]*' || true); do
      grep -qx -- "$o" <<< "$eopts" || fail "mien $c --help: the example's $o is not an option of mien $ec: $line"
    done
  done < "$t/$c.ex"
done
# The README's table of commands names every one of them, with the summary the list gives.
for c in $cmds; do
  grep -q "\`mien $c[ \`]" "$src/README.md" || fail "README.md does not name mien $c"
  summary=$(sed -n "s/^  $c  *//p" "$t/list.txt")
  grep "^| \`mien $c[ \`]" "$src/README.md" | grep -qF -- "| $summary" ||
    fail "README.md's row of mien $c does not say its summary: '$summary'"
done
echo "cli_help: ok"
