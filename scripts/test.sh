#!/usr/bin/env bash
# Set up, build, and run every test (GoogleTest through ctest); then the same suite
# under ASan + UBSan, and a short run of every fuzz target.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
"$root/scripts/check_format.sh"
(cd "$root/build" && ctest --output-on-failure -j"$(nproc)" --timeout 600)

# Sanitized tree (clang, ASan + UBSan + fuzzer coverage): it serves both the suite
# and the fuzz targets. OCTVOL_FUZZ_SECONDS sets the time per target (default 20).
cmake -S "$root" -B "$root/build-san" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DOCTVOL_FUZZ=ON >/dev/null
cmake --build "$root/build-san" -j"$(nproc)"
(cd "$root/build-san" && ctest --output-on-failure -j"$(nproc)" --timeout 600)
"$root/scripts/fuzz.sh" --build "$root/build-san" --seconds "${OCTVOL_FUZZ_SECONDS:-20}"
