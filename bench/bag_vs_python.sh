#!/bin/sh
# python3-rosbag's read_messages (every message deserialized by genpy) against heed reading and
# decoding (Decode() into a Value tree, schemas from the bag's definitions) every message of the
# same bags; prints wall and CPU seconds and the ratio of CPU times (the 2 cores are shared, so
# wall time varies with the neighbours). Python: one run; heed: best of 3 processes.
#   bench/bag_vs_python.sh [BUILD_DIR] [BAG_DIR]
# BUILD_DIR holds heed_bag_bench (default build/release); BAG_DIR receives the generated big
# bags (default /tmp/heed_bag_bench; written once by `heed_bag_bench --make`).
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build/release}
bags=${2:-/tmp/heed_bag_bench}
"$build/heed_bag_bench" --make "$bags"
printf '%-30s %8s %17s %15s %8s\n' bag messages "python wall/cpu" "heed wall/cpu" ratio
for bag in "$bags/big_none.bag" "$bags/big_lz4.bag" \
           "$here/../shared/data/rosbags/robot_localization_test1.bag"; do
  py=$(/usr/bin/python3 - "$bag" <<'PY'
import sys, time
import rosbag
t0, c0 = time.perf_counter(), time.process_time()
n = 0
with rosbag.Bag(sys.argv[1]) as bag:
    for _topic, msg, _t in bag.read_messages():
        n += msg is not None
print("%.6f %.6f %d" % (time.perf_counter() - t0, time.process_time() - c0, n))
PY
)
  best=""
  for _ in 1 2 3; do
    h=$("$build/heed_bag_bench" --heed-decode "$bag")
    best=$(printf '%s\n%s\n' "$best" "$h" | awk 'NF { if (b == "" || $2 < b) { b = $2; l = $0 } } END { print l }')
  done
  printf '%s %s %s\n' "$(basename "$bag")" "$py" "$best" | awk '{
    if ($4 != $7) { print $1 ": message counts differ: python " $4 ", heed " $7; exit 1 }
    printf "%-30s %8d %8.2f/%8.2f %7.3f/%7.3f %7.1fx\n", $1, $4, $2, $3, $5, $6, $3 / $6 }'
done
