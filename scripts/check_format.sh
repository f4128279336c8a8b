#!/usr/bin/env bash
# Fails (and names the files) when a tracked C or C++ source differs from what
# clang-format makes of it with the committed .clang-format. Fix with:
#   git ls-files '*.c' '*.cpp' '*.h' | xargs clang-format-14 -i
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
fmt="$(command -v clang-format-14 || command -v clang-format || true)"
if [ -z "$fmt" ]; then
  echo "check_format: clang-format-14 is not installed (scripts/setup.sh installs it)" >&2
  exit 1
fi
bad=()
while IFS= read -r f; do
  if ! "$fmt" --dry-run --Werror "$f" >/dev/null 2>&1; then bad+=("$f"); fi
done < <(git ls-files '*.c' '*.cpp' '*.h')
if ((${#bad[@]})); then
  echo "check_format: ${#bad[@]} file(s) are not clang-formatted:" >&2
  printf '  %s\n' "${bad[@]}" >&2
  echo "fix: git ls-files '*.c' '*.cpp' '*.h' | xargs $fmt -i" >&2
  exit 1
fi
echo "check_format: every C/C++ source is clang-formatted"
