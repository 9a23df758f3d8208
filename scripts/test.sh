#!/usr/bin/env bash
# Sets up and runs every test: the release build's suite, then the same suite under
# AddressSanitizer + UndefinedBehaviorSanitizer (skip that with HEED_SKIP_ASAN=1), then the
# ThreadSanitizer and libFuzzer builds (below).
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
# ThreadSanitizer on the parallel paths (the CSV readers in parts, drive folders, analyze and
# track end to end): only the library, CLI and heed_tsan_tests are built. Skip: HEED_SKIP_TSAN=1.
if [ "${HEED_SKIP_TSAN:-0}" != "1" ]; then
  echo "== ThreadSanitizer build (parallel paths)" >&2
  cmake --preset tsan >/dev/null
  cmake --build --preset tsan -j "$jobs"
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 ctest --preset tsan -j "$jobs"
fi
# Every parser's libFuzzer target for ~10 s on its seeds and regressions (fuzz_smoke; clang-14,
# ASan + UBSan). Skip: HEED_SKIP_FUZZ=1.
if [ "${HEED_SKIP_FUZZ:-0}" != "1" ]; then
  echo "== libFuzzer build (fuzz_smoke)" >&2
  cmake --preset fuzz >/dev/null
  cmake --build --preset fuzz -j "$jobs"
  ctest --preset fuzz
fi
