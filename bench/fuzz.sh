#!/usr/bin/env bash
# Builds the libFuzzer targets (preset `fuzz`) and runs each for SECONDS on its seed corpus
# (fuzz/make_seeds.py: ../shared/data + fuzz/corpus/NAME) with its dictionary fuzz/NAME.dict,
# after replaying its regression inputs fuzz/regressions/NAME/*. Prints executions per target;
# exits 1 when any target crashed, leaked, timed out or ran out of memory (inputs kept in
# BUILD/fuzz-artifacts/NAME/).
#
# usage: bench/fuzz.sh [--no-build] [--build-dir DIR] [--only NAME,...] [--runs N --seed S] SECONDS
# --runs N --seed S: N inputs per target from a fresh corpus with a fixed random seed instead of
# SECONDS of fuzzing — the same inputs on every machine (the CI smoke test: a failure there is
# reproducible, never a chance find of a slower or faster machine).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
build=build/fuzz
do_build=1
only=""
runs=""
seed=1
while [ $# -gt 1 ]; do
  case "$1" in
    --no-build) do_build=0; shift ;;
    --build-dir) build=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    *) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
seconds=${1:?usage: bench/fuzz.sh [--no-build] [--build-dir DIR] [--only NAME,...] SECONDS}
targets=$(sed -n '/^set(HEED_FUZZ_TARGETS/,/)/p' fuzz/CMakeLists.txt | tr -d '()' |
          sed "s/setHEED_FUZZ_TARGETS//" | tr -s ' \n' '\n' | grep -v '^$')
[ -n "$only" ] && targets=$(tr ',' '\n' <<<"$only")
if [ "$do_build" = 1 ]; then
  CMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER:-ccache} cmake --preset fuzz >/dev/null
  cmake --build --preset fuzz -j "$(nproc)" -t $(sed 's/$/_fuzz/' <<<"$targets")
fi
seeds=$build/fuzz-seeds
/usr/bin/python3 fuzz/make_seeds.py "$seeds"
tmp=$(mktemp -d /dev/shm/heed_fuzz.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
export HEED_FUZZ_TMP=$tmp
# Memory: 2 GB RSS per target (the parsers' bound on these inputs is far lower); a run
# over 10 s is a hang. UBSan aborts; ASan looks for leaks at exit.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:allocator_may_return_null=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
failed=0
printf '%-16s %12s %10s %8s %s\n' target executions exec/s corpus result
for t in $targets; do
  bin=$build/fuzz/${t}_fuzz
  [ -x "$bin" ] || { echo "fuzz.sh: $bin is not built" >&2; exit 1; }
  art=$build/fuzz-artifacts/$t
  work=$build/fuzz-corpus/$t
  budget=(-max_total_time="$seconds")
  if [ -n "$runs" ]; then
    work=$tmp/corpus-$t  # fresh: the run depends on the seeds and the seed only
    budget=(-runs="$runs" -seed="$seed")
  fi
  mkdir -p "$art" "$work" "$seeds/$t"
  dict=()
  [ -f "fuzz/$t.dict" ] && dict=(-dict="fuzz/$t.dict")
  log=$build/fuzz-logs/$t.log
  mkdir -p "$(dirname "$log")"
  result=ok
  regressions=(fuzz/regressions/$t/*)
  if [ -e "${regressions[0]}" ]; then
    if ! "$bin" -rss_limit_mb=2048 -timeout=10 "${regressions[@]}" >"$log.regressions" 2>&1; then
      result="REGRESSION (see $log.regressions)"
      failed=1
    fi
  fi
  if ! "$bin" "${budget[@]}" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
       -artifact_prefix="$art/" "${dict[@]}" "$work" "$seeds/$t" >"$log" 2>&1; then
    result="CRASH (see $log, inputs in $art)"
    failed=1
  fi
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  corpus=$(ls "$work" | wc -l)
  printf '%-16s %12s %10s %8s %s\n' "$t" "${execs:-?}" "${rate:-?}" "$corpus" "$result"
done
exit $failed
