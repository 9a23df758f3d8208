#!/usr/bin/env bash
# Sets up and runs every test: the release build's suite, then the same suite under
# AddressSanitizer + UndefinedBehaviorSanitizer (skip that with HEED_SKIP_ASAN=1).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
jobs=$(nproc)
echo "== release build" >&2
cmake --preset release >/dev/null
cmake --build --preset release -j "$jobs"
ctest --preset release -j "$jobs"
if [ "${HEED_SKIP_ASAN:-0}" != "1" ]; then
  echo "== AddressSanitizer + UBSan build" >&2
  cmake --preset asan >/dev/null
  cmake --build --preset asan -j "$jobs"
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --preset asan -j "$jobs"
fi
