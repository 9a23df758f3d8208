#!/usr/bin/env bash
# The outputs of heed analyze / ingest / monitor / report on simulated drives (folders, bags,
# MCAP) and on the shared real bags, one "sha256  name" line each, sorted. The scratch folder's
# path is replaced by @ before hashing (analysis.json names its inputs absolutely), so the list
# depends on heed's behaviour only. ctest `golden_outputs_unchanged` compares it with
# data/golden/outputs.sha256: a refactor must leave it byte for byte as it was.
#
#   tools/golden/outputs.sh HEED_BINARY SHARED_DATA_DIR            # print the list
#   tools/golden/outputs.sh HEED_BINARY SHARED_DATA_DIR --update   # rewrite data/golden/outputs.sha256
set -euo pipefail
heed=$(realpath "$1")
shared=$(realpath "$2")
here=$(cd "$(dirname "$0")/../.." && pwd)
bags="$shared/rosbags"
for f in robot_localization_test1.bag evo_tf_example.bag; do
  [[ -f "$bags/$f" ]] || { echo "golden: $bags/$f is missing (../shared/data)" >&2; exit 2; }
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
run() { "$heed" "$@" >/dev/null 2>"$tmp/err" || { echo "golden: heed $* failed:" >&2; cat "$tmp/err" >&2; exit 1; }; }

run simulate -q --out S --seed 7
run simulate -q --out B --seed 8 --format bag
run simulate -q --out M --seed 9 --format mcap
run simulate -q --out W --seed 10 --world roundabout --hard
run analyze -q S/drive_* --sites S/sites.geojson --out A_paper
run analyze -q S/drive_* --sites S/sites.geojson --out A_heed --method heed --detections
run analyze -q W/drive_* --out A_world --method heed
run analyze -q B/*.bag --topics B/topics.yaml --sites B/sites.geojson --out A_bag
run analyze -q M/*.mcap --topics M/topics.yaml --out A_mcap --method heed
run ingest -q M/*.mcap --topics M/topics.yaml --out I_mcap
run ingest -q B/drive_A.bag --topics B/topics.yaml --out I_bag
printf 'ego: {fix: /fix, imu: /imu/data, imu_mount_rpy_deg: [90, 0, -72.6]}\n' >fix.yaml
printf 'ego: {pose: /husky_velocity_controller/odom}\n' >odom.yaml
printf 'ego: {pose: /tf, parent: odom, child: base_link}\n' >tf.yaml
run ingest -q "$bags/robot_localization_test1.bag" --topics fix.yaml --out I_fix
run ingest -q "$bags/robot_localization_test1.bag" --topics odom.yaml --out I_odom
run ingest -q "$bags/evo_tf_example.bag" --topics tf.yaml --out I_tf
run monitor -q S/drive_A --events E_folder.csv --stats E_folder_stats.json --sites S/sites.geojson
run monitor -q B/drive_B.bag --topics B/topics.yaml --events E_bag.csv --stats E_bag_stats.json
run monitor -q M/drive_C.mcap --topics M/topics.yaml --events E_mcap.csv --policy head-only
run report -q A_paper --out R_paper.html
run report -q A_heed --out R_heed.html

list=$(find A_* I_* E_* R_* -type f | LC_ALL=C sort | while read -r f; do
  # The monitor's stats carry wall-clock figures (wall_s, latency_ms): those lines are left out.
  printf '%s  %s\n' "$(sed -e "s#$tmp#@#g" -e '/"wall_s"\|"p50"\|"p99"/d' "$f" | sha256sum | cut -d' ' -f1)" "$f"
done)
if [[ "${3:-}" == "--update" ]]; then
  mkdir -p "$here/data/golden"
  printf '%s\n' "$list" >"$here/data/golden/outputs.sha256"
  echo "golden: wrote $(printf '%s\n' "$list" | wc -l) hashes to data/golden/outputs.sha256" >&2
else
  printf '%s\n' "$list"
fi
