#!/usr/bin/env bash
# Whole-process throughput of heed headpose against the minimal same-library pipeline
# (bench/headpose_minimal.cc: read the JPEG, dlib's predictor once, solvePnP on six points) on
# ../shared/data/aflw2000_dev: crop mode on the 120x120 crops, detect mode (BlazeFace) on the
# 450x450 photos, each folder repeated (symlinks) so that model loading (about 1 s) does not
# dominate. Per configuration the two programs run alternately, ROUNDS times each, in this one
# script run; the best (shortest) run of each is printed with frames/s by wall clock and by CPU
# time (user + system: less sensitive to other processes on a shared machine), the ratio
# heed / minimal and the peak RSS.
# Usage: bench/headpose_bench.sh [build/release] [repeats] [rounds] [extra heed args...]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$here/build/release}"
reps="${2:-5}"
rounds="${3:-3}"
shift $(( $# < 3 ? $# : 3 ))
extra=("$@")
heed="$build/heed"
minimal="$build/heed_headpose_minimal"
data="$here/../shared/data/aflw2000_dev"
onnx="${HEED_BLAZEFACE_MODEL:-$here/tools/models/blazeface/face_detection_front_128x128_barracuda.onnx}"
[ -d "$data" ] || { echo "headpose_bench: $data is missing" >&2; exit 1; }
for p in "$heed" "$minimal" "$onnx"; do
  [ -e "$p" ] || { echo "headpose_bench: $p is missing" >&2; exit 1; }
done
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/crops" "$tmp/images"
for k in $(seq 1 "$reps"); do
  for f in "$data"/crops/*.jpg; do ln -s "$f" "$tmp/crops/${k}_$(basename "$f")"; done
  for f in "$data"/images/*.jpg; do ln -s "$f" "$tmp/images/${k}_$(basename "$f")"; done
done
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs);" \
  "load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "heed args: ${extra[*]:-(defaults)}; $reps x 416 frames per run; best of $rounds alternating runs"
# One timed run: prints "wall cpu rss_kib".
timed() {
  /usr/bin/time -f "%e %U %S %M" -o "$tmp/time" "$@" >/dev/null 2>"$tmp/err" ||
    { cat "$tmp/err" >&2; exit 1; }
  awk '{ printf "%s %.2f %s\n", $1, $2 + $3, $4 }' "$tmp/time"
}
compare() {  # name, folder, mode, threads
  local name="$1" dir="$2" mode="$3" threads="$4" n
  n=$(ls "$dir" | wc -l)
  local hw=1e9 hc=1e9 hr=0 mw=1e9 mc=1e9 mr=0 w c r
  for _ in $(seq 1 "$rounds"); do
    read -r w c r < <(timed "$heed" headpose -q "$dir" --out "$tmp/head.csv" --mode "$mode" \
      --threads "$threads" "${extra[@]}")
    hw=$(awk -v a="$hw" -v b="$w" 'BEGIN { print (b < a) ? b : a }')
    hc=$(awk -v a="$hc" -v b="$c" 'BEGIN { print (b < a) ? b : a }')
    hr=$(( r > hr ? r : hr ))
    read -r w c r < <(timed "$minimal" "$mode" "$dir" "$tmp/minimal.csv" "$threads" "$onnx")
    mw=$(awk -v a="$mw" -v b="$w" 'BEGIN { print (b < a) ? b : a }')
    mc=$(awk -v a="$mc" -v b="$c" 'BEGIN { print (b < a) ? b : a }')
    mr=$(( r > mr ? r : mr ))
  done
  awk -v name="$name" -v n="$n" -v hw="$hw" -v hc="$hc" -v hr="$hr" -v mw="$mw" -v mc="$mc" \
    -v mr="$mr" 'BEGIN {
      printf "%-22s %5d frames | heed %6.1f/s wall %6.1f/s cpu %4d MiB | minimal %6.1f/s wall %6.1f/s cpu %4d MiB | ratio wall %.2f cpu %.2f\n",
        name, n, n / hw, n / hc, hr / 1024, n / mw, n / mc, mr / 1024, mw / hw, mc / hc }'
}
compare "crop, 1 thread" "$tmp/crops" crop 1
compare "crop, $(nproc) threads" "$tmp/crops" crop "$(nproc)"
compare "detect, 1 thread" "$tmp/images" detect 1
compare "detect, $(nproc) threads" "$tmp/images" detect "$(nproc)"
echo "load average at end: $(cut -d' ' -f1-3 /proc/loadavg)"
