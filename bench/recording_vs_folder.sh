#!/bin/sh
# heed analyze on a recording vs on the same drive as a folder (docs/benchmarks.md, "heed analyze
# on a recording"): a one-hour simulated drive (head 30 Hz, objects 10 Hz, odometry EGO_HZ,
# default 50 Hz as the issue names) written as a
# folder and as a ROS 1 bag / ROS 2 MCAP file, each analysed RUNS times in this one script run;
# prints the best wall time of each and the ratio recording / folder (target: within 2x).
# Usage: bench/recording_vs_folder.sh [HEED_BINARY] [HOURS] [RUNS] [EGO_HZ]
set -eu
HEED=${1:-build/release/heed}
HOURS=${2:-1}
RUNS=${3:-3}
EGO_HZ=${4:-50}
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
"$HEED" simulate -q --hours "$HOURS" --seed 1 --ego-hz "$EGO_HZ" --out "$W/folder"
"$HEED" simulate -q --hours "$HOURS" --seed 1 --ego-hz "$EGO_HZ" --format bag --out "$W/bag"
"$HEED" simulate -q --hours "$HOURS" --seed 1 --ego-hz "$EGO_HZ" --format mcap --out "$W/mcap"
best() {  # best wall time of RUNS runs of the command, seconds
  b=""
  i=0
  while [ "$i" -lt "$RUNS" ]; do
    s=$(date +%s.%N)
    "$@" >/dev/null
    e=$(date +%s.%N)
    t=$(echo "$e - $s" | bc -l)
    if [ -z "$b" ] || [ "$(echo "$t < $b" | bc -l)" = 1 ]; then b=$t; fi
    i=$((i + 1))
  done
  echo "$b"
}
F=$(best "$HEED" analyze -q "$W/folder/drive_L" --out "$W/out_folder")
B=$(best "$HEED" analyze -q "$W/bag/drive_L.bag" --topics "$W/bag/topics.yaml" --out "$W/out_bag")
M=$(best "$HEED" analyze -q "$W/mcap/drive_L.mcap" --topics "$W/mcap/topics.yaml" --out "$W/out_mcap")
cmp -s "$W/out_folder/cases.csv" "$W/out_bag/cases.csv" && SAME_B=yes || SAME_B=NO
cmp -s "$W/out_folder/cases.csv" "$W/out_mcap/cases.csv" && SAME_M=yes || SAME_M=NO
sizes() { du -sm "$1" | cut -f1; }
printf 'drive: %s h, odometry %s Hz; folder %s MiB, bag %s MiB, mcap %s MiB; best of %s runs\n' "$HOURS" "$EGO_HZ" \
  "$(sizes "$W/folder/drive_L")" "$(sizes "$W/bag/drive_L.bag")" "$(sizes "$W/mcap/drive_L.mcap")" "$RUNS"
printf 'folder  %7.3f s\n' "$F"
printf 'bag     %7.3f s  ratio %.2f  same cases.csv: %s\n' "$B" "$(echo "$B / $F" | bc -l)" "$SAME_B"
printf 'mcap    %7.3f s  ratio %.2f  same cases.csv: %s\n' "$M" "$(echo "$M / $F" | bc -l)" "$SAME_M"
