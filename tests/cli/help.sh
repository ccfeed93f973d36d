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
for c in $cmds; do
  "$mien" "$c" --help > "$t/$c.txt" 2>&1 || fail "mien $c --help: exit $?"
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
# The README's table of commands names every one of them.
for c in $cmds; do grep -q "\`mien $c[ \`]" "$src/README.md" || fail "README.md does not name mien $c"; done
echo "cli_help: ok"
