#!/usr/bin/env bash
# kill -9 at random points of a write: `mien build-db`, `mien solve --out-vertices` and a studio
# autosave (SIGTERM starts the exit autosave, SIGKILL lands somewhere in it). After every kill
# the output must be the old file or a complete new one, byte for byte; no temporary may stay.
#   tests/fault/kill9.sh BUILD_DIR [RUNS] [PARTS]     (a measurement, not in ctest: ~40 minutes)
# PARTS: any of build-db solve studio (default all three). MIEN_STUDIO: the studio binary to
# use (default BUILD_DIR/apps/studio/mien-studio). Results: docs/RELIABILITY.md.
set -euo pipefail
build="$(cd "$1" && pwd)"; runs="${2:-50}"; parts="${3:-build-db solve studio}"
want() { [[ " $parts " == *" $1 "* ]]; }
src="$(cd "$(dirname "$0")/../.." && pwd)"
mien="$build/mien"; studio="${MIEN_STUDIO:-$build/apps/studio/mien-studio}"
data="$src/data/LiveLinkFace-takes"
t="$build/fault-kill9"; mkdir -p "$t"
rand_ms() { python3 -c "import random; print(random.randint(0, $1))"; }
verdict() {  # name out old new : prints old/new/BROKEN (a file equal to neither must still load)
  local out="$2" old="$3" new="$4"
  if cmp -s "$out" "$old"; then echo old; elif cmp -s "$out" "$new"; then echo new
  elif [ "$1" = build-db ] && "$mien" info "$out" >/dev/null 2>&1 && [ "$(stat -c %s "$out")" = "$(stat -c %s "$new")" ]; then echo new
  else echo BROKEN; fi
}
report() {  # name olds news broken leftovers
  echo "$1: $runs kills: $2 old, $3 new, $4 broken, $5 temporaries left"
  [ "$4" -eq 0 ] && [ "$5" -eq 0 ]
}
leftovers() { find "$1" -name '.*.tmp-*' | wc -l; }

# --- build-db: old = one take, new = another; kill at 0..T ms where T is a full run's time.
[ -f "$t/old.db" ] || "$mien" build-db --takes "$data/S07-001.csv.gz" --out "$t/old.db" >/dev/null 2>&1
s0=$(date +%s%N)
[ -f "$t/new.db" ] && ! want build-db || "$mien" build-db --takes "$data/alex_rom_3.csv.gz" --out "$t/new.db" >/dev/null 2>&1
T=$(( ($(date +%s%N) - s0) / 1000000 ))
if want build-db; then
echo "build-db: a full run takes $T ms"
mkdir -p "$t/db"
olds=0 news=0 broken=0 during=0
for i in $(seq "$runs"); do
  cp "$t/old.db" "$t/db/out.db"
  "$mien" build-db --takes "$data/alex_rom_3.csv.gz" --out "$t/db/out.db" >/dev/null 2>&1 &
  pid=$!
  if [ $((i % 2)) -eq 0 ]; then
    # Every other run: wait for the temporary to appear, then kill 0..20 ms into the write.
    for _ in $(seq 20000); do ls "$t/db"/.out.db.tmp-* >/dev/null 2>&1 && break; kill -0 $pid 2>/dev/null || break; sleep 0.001; done
    sleep "$(python3 -c "import random; print(random.randint(0, 20) / 1000)")"
    ls "$t/db"/.out.db.tmp-* >/dev/null 2>&1 && during=$((during+1))
  else
    sleep "$(python3 -c "print($(rand_ms $((T * 11 / 10))) / 1000)")"
  fi
  kill -9 $pid 2>/dev/null || true
  wait $pid 2>/dev/null || true
  case $(verdict build-db "$t/db/out.db" "$t/old.db" "$t/new.db") in old) olds=$((olds+1));; new) news=$((news+1));; *) broken=$((broken+1));; esac
done
echo "build-db: $during kills landed while the temporary existed"
# A later write cleans the dead writers' temporaries (they are counted after it).
"$mien" build-db --takes "$data/alex_rom_3.csv.gz" --out "$t/db/out.db" >/dev/null 2>&1
report build-db $olds $news $broken "$(leftovers "$t/db")" || fail=1
fi

# --- solve --out-vertices: old = 40 portraits of one take, new = 40 of another (streamed rows).
if want solve; then
"$mien" portrait --weights "$data/apfel.csv.gz" --out "$t/a.csv" >/dev/null 2>&1
head -n 41 "$t/a.csv" > "$t/a40.csv"; { head -n1 "$t/a.csv"; sed -n 1000,1039p "$t/a.csv"; } > "$t/b40.csv"
"$mien" solve --db "$t/new.db" --portraits "$t/a40.csv" --out-vertices "$t/old.f32" >/dev/null 2>&1
s0=$(date +%s%N)
"$mien" solve --db "$t/new.db" --portraits "$t/b40.csv" --out-vertices "$t/new.f32" >/dev/null 2>&1
T=$(( ($(date +%s%N) - s0) / 1000000 ))
echo "solve: a full run takes $T ms"
mkdir -p "$t/solve"
olds=0 news=0 broken=0
for i in $(seq "$runs"); do
  cp "$t/old.f32" "$t/solve/v.f32"
  "$mien" solve --db "$t/new.db" --portraits "$t/b40.csv" --out-vertices "$t/solve/v.f32" >/dev/null 2>&1 &
  pid=$!
  sleep "$(python3 -c "print($(rand_ms $((T * 11 / 10))) / 1000)")"
  kill -9 $pid 2>/dev/null || true
  wait $pid 2>/dev/null || true
  case $(verdict solve "$t/solve/v.f32" "$t/old.f32" "$t/new.f32") in old) olds=$((olds+1));; new) news=$((news+1));; *) broken=$((broken+1));; esac
done
"$mien" solve --db "$t/new.db" --portraits "$t/b40.csv" --out-vertices "$t/solve/v.f32" >/dev/null 2>&1
report solve $olds $news $broken "$(leftovers "$t/solve")" || fail=1
fi

# --- studio autosave: the old autosave is a session file; each run opens it, SIGTERM makes the
# studio autosave its (different: two faces) state and exit, SIGKILL comes 0..40 ms after it.
if ! want studio; then
  :
elif [ -x "$studio" ] && command -v xvfb-run >/dev/null; then
  mkdir -p "$t/studio"
  auto="$t/studio/autosave.json"
  run_studio() {  # extra args...: starts the studio in the background, sets $spid
    xvfb-run -a -s "-screen 0 1280x800x24" "$studio" --db "$t/new.db" --autosave "$auto" --faces 2 "$@" \
      >"$t/studio/log.txt" 2>&1 &
    spid=$!
  }
  wait_started() { for _ in $(seq 600); do grep -q "renderer" "$t/studio/log.txt" 2>/dev/null && return 0; sleep 0.1; done; return 1; }
  # The "new" content: what a clean SIGTERM exit autosaves.
  run_studio; wait_started; sleep 1
  pkill -TERM -P "$spid" -x mien-studio 2>/dev/null || true; wait $spid || true
  cp "$auto" "$t/new.json"
  python3 - "$t/new.json" "$t/old.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); s["faces"] = s["faces"][:1]; s["camera"]["yaw"] = 0.3
json.dump(s, open(sys.argv[2], "w"), indent=1)
PY
  olds=0 news=0 broken=0
  for i in $(seq "$runs"); do
    cp "$t/old.json" "$auto"; rm -f "$auto.bak"
    run_studio; wait_started; sleep 0.5
    s=$(pgrep -P "$(pgrep -P "$spid" | head -1)" -x mien-studio || pgrep -P "$spid" -x mien-studio || true)
    kill -TERM $s 2>/dev/null || true
    sleep "$(python3 -c "import random; print(random.randint(0, 40) / 1000)")"
    kill -9 $s 2>/dev/null || true
    wait $spid 2>/dev/null || true
    case $(verdict studio "$auto" "$t/old.json" "$t/new.json") in old) olds=$((olds+1));; new) news=$((news+1));; *) broken=$((broken+1)); cp "$auto" "$t/broken-$i.json";; esac
  done
  report "studio autosave" $olds $news $broken "$(leftovers "$t/studio")" || fail=1
else
  echo "studio autosave: skipped (no $studio or no xvfb-run)"
fi
exit ${fail:-0}
