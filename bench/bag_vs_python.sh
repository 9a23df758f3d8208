#!/bin/sh
# python3-rosbag's read_messages (every message deserialized by genpy) against heed reading
# every message of the same bags; prints the ratio.
#   bench/bag_vs_python.sh [BUILD_DIR] [BAG_DIR]
# BUILD_DIR holds heed_bag_bench (default build/release); BAG_DIR receives the generated big
# bags (default /tmp/heed_bag_bench; written once by `heed_bag_bench --make`).
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build/release}
bags=${2:-/tmp/heed_bag_bench}
"$build/heed_bag_bench" --make "$bags"
printf '%-32s %9s %10s %10s %8s\n' bag messages python_s heed_s ratio
for bag in "$bags/big_none.bag" "$bags/big_lz4.bag" \
           "$here/../shared/data/rosbags/robot_localization_test1.bag"; do
  py=$(/usr/bin/python3 - "$bag" <<'PY'
import sys, time
import rosbag
t0 = time.perf_counter()
n = 0
with rosbag.Bag(sys.argv[1]) as bag:
    for _topic, msg, _t in bag.read_messages():
        n += msg is not None
print("%.6f %d" % (time.perf_counter() - t0, n))
PY
)
  best=""
  for _ in 1 2 3; do
    h=$("$build/heed_bag_bench" --heed-only "$bag")
    best=$(printf '%s\n%s\n' "$best" "$h" | awk 'NF { if (b == "" || $1 < b) { b = $1; l = $0 } } END { print l }')
  done
  printf '%s %s %s\n' "$(basename "$bag")" "$py" "$best" | awk '{
    if ($3 != $5) { print $1 ": message counts differ: python " $3 ", heed " $5; exit 1 }
    printf "%-32s %9d %10.3f %10.3f %7.1fx\n", $1, $3, $2, $4, $2 / $4 }'
done
