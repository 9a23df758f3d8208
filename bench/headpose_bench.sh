#!/usr/bin/env bash
# Whole-process throughput of heed headpose on ../shared/data/aflw2000_dev: crop mode on the
# 120x120 crops and detect mode on the 450x450 photos, each folder repeated (symlinks) so that
# the one-off model loading (about 1 s) does not dominate. Prints frames per second.
# Usage: bench/headpose_bench.sh [build/release/heed] [repeats]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
heed="${1:-$here/build/release/heed}"
reps="${2:-10}"
data="$here/../shared/data/aflw2000_dev"
[ -d "$data" ] || { echo "headpose_bench: $data is missing" >&2; exit 1; }
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/crops" "$tmp/images"
for k in $(seq 1 "$reps"); do
  for f in "$data"/crops/*.jpg; do ln -s "$f" "$tmp/crops/${k}_$(basename "$f")"; done
  for f in "$data"/images/*.jpg; do ln -s "$f" "$tmp/images/${k}_$(basename "$f")"; done
done
run() {  # name, folder, args...
  local name="$1" dir="$2"
  shift 2
  local n start end
  n=$(ls "$dir" | wc -l)
  start=$(date +%s.%N)
  /usr/bin/time -f "%M" -o "$tmp/rss" "$heed" headpose -q "$dir" --out "$tmp/head.csv" "$@"
  end=$(date +%s.%N)
  awk -v n="$n" -v s="$start" -v e="$end" -v name="$name" -v rss="$(cat "$tmp/rss")" \
    'BEGIN { printf "%-34s %6d frames %7.2f s %7.1f frames/s  peak RSS %d MiB\n", name, n, e - s, n / (e - s), rss / 1024 }'
}
run "crop, full solver" "$tmp/crops" --mode crop --solver full
run "crop, ippe4 solver" "$tmp/crops" --mode crop --solver ippe4
run "crop, full solver, 1 thread" "$tmp/crops" --mode crop --solver full --threads 1
run "detect (BlazeFace), full solver" "$tmp/images" --mode detect --solver full
run "detect (dlib HOG), full solver" "$tmp/images" --mode detect --detector hog --solver full
