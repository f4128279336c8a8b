#!/usr/bin/env bash
# Runs every libFuzzer target (or those named) for a bounded time and fails if any
# crashed. Usage: scripts/fuzz.sh [--seconds N] [--jobs J] [--build DIR] [TARGET...]
#   --seconds N  time per target (default 20)
#   --jobs J     targets run side by side (default: the number of cores)
#   --build DIR  the tree configured with -DOCTVOL_FUZZ=ON (default build-san)
# Seeds are made fresh from real files into DIR/fuzz/seeds; what a run learns stays
# in DIR/fuzz/corpus, crash inputs land in DIR/fuzz/crashes/<target>/, logs in
# DIR/fuzz/logs/. Prints executions per target (libFuzzer's final stats).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=20
jobs="$(nproc)"
build="$root/build-san"
targets=()
while (($#)); do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --build) build="$(cd "$2" && pwd)"; shift 2 ;;
    -h|--help) sed -n '2,9p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "fuzz.sh: unknown option $1 (see --help)" >&2; exit 1 ;;
    *) targets+=("$1"); shift ;;
  esac
done
if ((${#targets[@]} == 0)); then
  targets=(fuzz_octv_open fuzz_block_extract fuzz_render fuzz_raw_import fuzz_nifti_import
           fuzz_nrrd_import fuzz_tiff_import fuzz_dicom_import fuzz_transfer_function)
fi
for t in "${targets[@]}"; do
  if [ ! -x "$build/fuzz/$t" ]; then
    echo "fuzz.sh: $build/fuzz/$t is not built; configure with clang and -DOCTVOL_FUZZ=ON" >&2
    exit 1
  fi
done

"$root/fuzz/make_seeds.sh" "$build/bin" "$build/fuzz/seeds"
export LSAN_OPTIONS="suppressions=$root/tests/sanitizer/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1"

# One target: its own corpus first (written to), then the seeds (read only).
run_target() {
  local t="$1" corpus="$build/fuzz/corpus/$1" crashes="$build/fuzz/crashes/$1/"
  rm -rf "$crashes"  # only this run's crashes
  mkdir -p "$corpus" "$crashes"
  local seeds=("$build/fuzz/seeds/$t")
  [ -d "$root/fuzz/seeds/$t" ] && seeds+=("$root/fuzz/seeds/$t")
  "$build/fuzz/$t" -max_total_time="$seconds" -print_final_stats=1 -timeout=10 \
      -rss_limit_mb=2048 -artifact_prefix="$crashes" "$corpus" "${seeds[@]}" \
      >"$build/fuzz/logs/$t.log" 2>&1
}

mkdir -p "$build/fuzz/logs"
echo "fuzz.sh: ${#targets[@]} targets, ${seconds} s each, $jobs at a time"
declare -A status
# Targets run in batches of $jobs; all get the same time, so batches end together.
for ((i = 0; i < ${#targets[@]}; i += jobs)); do
  batch=("${targets[@]:i:jobs}")
  pids=()
  for t in "${batch[@]}"; do
    run_target "$t" &
    pids+=("$!")
  done
  for k in "${!batch[@]}"; do
    if wait "${pids[k]}"; then status[${batch[k]}]=0; else status[${batch[k]}]=$?; fi
  done
done

failed=0
printf '%-24s %14s  %s\n' target executions result
for t in "${targets[@]}"; do
  log="$build/fuzz/logs/$t.log"
  execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  if [ "${status[$t]}" -eq 0 ]; then
    result=ok
  else
    failed=1
    result="CRASH (exit ${status[$t]}): $(ls "$build/fuzz/crashes/$t" | head -3 | tr '\n' ' ')see $log"
  fi
  printf '%-24s %14s  %s\n' "$t" "${execs:-?}" "$result"
done
exit "$failed"
