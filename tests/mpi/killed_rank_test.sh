#!/usr/bin/env bash
# A rank killed (SIGKILL) in the middle of a turntable ends the whole job: mpirun
# exits non-zero within the time limit (no rank waits for ever on the dead one), and
# no temporary or partial image is left: every frame file there is whole.
# Usage: killed_rank_test.sh MPIEXEC BIN_DIR
set -u
mpiexec="$1"; bin="$2"
dir="$(mktemp -d)"; trap 'rm -rf "$dir"' EXIT
"$bin/octsample" knot --dims 96,96,96 -o "$dir/knot.raw" -q
"$bin/octbuild" "$dir/knot.raw" --dims 96,96,96 --type uint8 -o "$dir/knot.octv" -q --no-xdmf
"$mpiexec" --oversubscribe --bind-to none -np 3 "$bin/octrender-mpi" render "$dir/knot.octv" \
  -o "$dir/turn.png" --frames 2000 --size 256x256 -j1 -q &
job=$!
# Wait for the first frame, then kill rank 2 mid-run (found by the rank OpenMPI puts
# in each process's environment).
for _ in $(seq 600); do
  [ -e "$dir/turn_0000.png" ] && break
  sleep 0.1
done
[ -e "$dir/turn_0000.png" ] || { echo "FAIL: no frame written in 60 s"; kill -9 $job; exit 1; }
victim=""
for pid in $(pgrep -f "octrender-mpi render $dir"); do
  if tr '\0' '\n' < "/proc/$pid/environ" 2>/dev/null | grep -qx 'OMPI_COMM_WORLD_RANK=2'; then
    victim=$pid
  fi
done
[ -n "$victim" ] || { echo "FAIL: no rank to kill"; exit 1; }
kill -9 "$victim"
echo "killed rank process $victim"
# The job must end by itself, well within the limit.
for _ in $(seq 600); do
  kill -0 $job 2>/dev/null || break
  sleep 0.1
done
if kill -0 $job 2>/dev/null; then
  echo "FAIL: the job still runs 60 s after a rank was killed"
  pkill -9 -f "octrender-mpi render $dir"; kill -9 $job
  exit 1
fi
wait $job; code=$?
[ "$code" -ne 0 ] || { echo "FAIL: mpirun exited 0 after a rank was killed"; exit 1; }
frames=$(ls "$dir" | grep -c '^turn_[0-9]*\.png$')
[ "$frames" -lt 2000 ] || { echo "FAIL: every frame was written"; exit 1; }
leftover=$(ls -a "$dir" | grep -v -E '^(\.|\.\.|knot\.raw|knot\.octv|turn_[0-9]{4}\.png)$' || true)
[ -z "$leftover" ] || { echo "FAIL: left behind: $leftover"; exit 1; }
for f in "$dir"/turn_*.png; do
  "$bin/octrender" compare "$f" "$dir/turn_0000.png" >/dev/null 2>&1 || {
    echo "FAIL: $f is not a whole image"; exit 1; }
done
echo "ok: mpirun exited $code with $frames whole frames written and nothing else left"
