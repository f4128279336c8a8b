#!/usr/bin/env bash
# Long fuzz campaign: every target for --seconds each (default 600), in the tree
# scripts/test.sh builds (build-san, or --build DIR). Prints executions per target
# and the crash inputs found (kept in DIR/fuzz/crashes/<target>/; turn each into a
# regression input under tests/fuzz_regressions/<target>/). Never run by ctest.
# Usage: bench/fuzz_long.sh [--seconds N] [--jobs J] [--build DIR] [TARGET...]
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
args=(--seconds 600)
build="$root/build-san"
while (($#)); do
  case "$1" in
    --build) build="$(cd "$2" && pwd)"; args+=("$1" "$build"); shift 2 ;;
    *) args+=("$1"); shift ;;
  esac
done
"$root/scripts/fuzz.sh" "${args[@]}"
rc=$?
echo
echo "crash inputs found:"
found=0
for d in "$build"/fuzz/crashes/*/; do
  n=$(find "$d" -type f | wc -l)
  ((n)) && echo "  $(basename "$d"): $n" && found=$((found + n))
done
((found)) || echo "  none"
exit "$rc"
