#!/usr/bin/env bash
# Sets up (packages, release build) and runs `heed demo` on the built-in simulated study.
# Extra arguments go to `heed demo` (e.g. --out DIR --seed N).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cmake --preset release >/dev/null
cmake --build --preset release --target heed
exec build/release/heed demo "$@"
