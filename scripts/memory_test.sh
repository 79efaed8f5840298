#!/usr/bin/env bash
# Memory test: every command under `ulimit -v` at the budget it is given (--max-memory), on the
# bench inset (synth --preset bench) or a given input. Each must end normally: exit 0, or exit 1
# with a one-line error (a budget it cannot fit) — never killed by a signal, never an abort.
# Usage: scripts/memory_test.sh [budget e.g. 2G] [input production folder]
# The address-space limit is the budget plus 2 GiB: thread stacks, libraries and allocator
# arenas take address space without taking memory.
set -uo pipefail
cd "$(dirname "$0")/.."
B=${OWT_BINARY:-build/apps/owtbuild/owtbuild}
BUDGET=${1:-2G}
WORK=$(mktemp -d /tmp/owt_memtest.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
INPUT=${2:-}
if [ -z "$INPUT" ]; then
  "$B" synth --seed 1 --preset bench -o "$WORK/inset" --quiet || exit 1
  INPUT="$WORK/inset/production"
fi
budget_kib=$(python3 -c "
import re,sys
m=re.fullmatch(r'([0-9.]+)([KMGT]?)B?', sys.argv[1].upper())
v=float(m.group(1))*1024**' KMGT'.index(m.group(2) or ' ')
print(int(v/1024))" "$BUDGET")
limit_kib=$((budget_kib + 2 * 1024 * 1024))
status=0
run() {
  local name=$1; shift
  local t0=$(date +%s.%N)
  (ulimit -v "$limit_kib"; exec "$B" "$@" --max-memory "$BUDGET" --quiet) >"$WORK/$name.out" 2>"$WORK/$name.err"
  local code=$?
  local secs=$(python3 -c "import time,sys; print(f'{time.time()-float(sys.argv[1]):.1f}')" "$t0")
  local lines=$(wc -l <"$WORK/$name.err")
  if [ $code -eq 0 ]; then
    echo "$name: ok (${secs} s)"
  elif [ $code -eq 1 ] && [ "$lines" -le 1 ]; then
    echo "$name: refused within the budget: $(cat "$WORK/$name.err")"
  else
    echo "$name: FAILED (exit $code, $lines lines on stderr)"; tail -5 "$WORK/$name.err"; status=1
  fi
}
run info info "$INPUT" --no-self-intersections
run remesh remesh "$INPUT" -o "$WORK/r.ply"
run remesh_fine remesh "$INPUT" -o "$WORK/r2.ply" --voxel 0.01
[ -f "$WORK/r.ply" ] && run segment segment "$WORK/r.ply" -o "$WORK/s.ply"
[ -f "$WORK/r.ply" ] && run texture texture "$WORK/r.ply" --source "$INPUT" -o "$WORK/t"
run run run "$INPUT" -o "$WORK/out"
echo "memory test (budget $BUDGET, ulimit -v $limit_kib KiB): $([ $status -eq 0 ] && echo ok || echo FAILED)"
exit $status
