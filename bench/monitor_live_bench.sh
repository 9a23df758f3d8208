#!/bin/sh
# The live node's latency (docs/benchmarks.md, "heed monitor --ros"): a real rosmaster on a free
# loopback port, `heed monitor --ros` subscribed to a simulated drive's topics, the drive played
# with `rosbag play` at RATE x real time; prints the node's --stats: messages, late ones, and the
# latency from receipt (callback entry) to decision, p50 / p99, with and without the reorder
# window (REORDER_S, default the node's 0.02 s), plus roscpp's transport receipt to decision.
#   bench/monitor_live_bench.sh [HEED_BINARY] [WORK_DIR] [RATE] [REORDER_S]
set -eu
HEED=${1:-build/release/heed}
WORK=${2:-/tmp/heed_monitor_live_bench}
RATE=${3:-1}
REORDER=${4:-0.02}
PY=/usr/bin/python3
mkdir -p "$WORK"
if [ ! -f "$WORK/sim/drive_L.bag" ]; then
  "$HEED" simulate --quiet --hours 0.06 --seed 2 --format bag --out "$WORK/sim"
fi
port=$($PY -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_IP=127.0.0.1 ROS_HOSTNAME=localhost
export ROS_HOME="$WORK/ros_home" ROS_LOG_DIR="$WORK/ros_log"
master=""
node=""
cleanup() {
  if [ -n "$node" ]; then kill "$node" 2>/dev/null || true; fi
  if [ -n "$master" ]; then kill "$master" 2>/dev/null || true; fi
  wait 2>/dev/null || true
}
trap cleanup EXIT INT TERM
/usr/bin/rosmaster --core -p "$port" >"$WORK/master.log" 2>&1 &
master=$!
# Waits (at most 15 s) for the master, or for the node's subscription when $1 is "node".
wait_master() {
  $PY - "$ROS_MASTER_URI" "$1" <<'PYEOF'
import sys, time, xmlrpc.client
uri, what = sys.argv[1], sys.argv[2]
t0 = time.monotonic()
while time.monotonic() - t0 < 15:
    try:
        code, _, state = xmlrpc.client.ServerProxy(uri).getSystemState("/bench")
        if what == "master" or any("/heed_monitor" in n for _, n in state[1]):
            sys.exit(0)
    except OSError:
        pass
    time.sleep(0.1)
sys.exit(f"timed out waiting for the {what}")
PYEOF
}
wait_master master
eye=$(sed -n 's/^eye_point_m: *//p' "$WORK/sim/drive_L.yaml")
{ cat "$WORK/sim/topics.yaml"; echo "defaults: {eye_point_m: $eye}"; } >"$WORK/topics_live.yaml"
"$HEED" monitor --ros --quiet --topics "$WORK/topics_live.yaml" --sites "$WORK/sim/sites.geojson" \
  --events "$WORK/events.csv" --stats "$WORK/stats.json" --reorder-s "$REORDER" &
node=$!
wait_master node
timeout 900 /usr/bin/rosbag play -q --wait-for-subscribers -r "$RATE" "$WORK/sim/drive_L.bag" \
  >"$WORK/play.log" 2>&1
sleep 1
kill -INT "$node"
wait "$node"
node=""
$PY - "$WORK/stats.json" "$RATE" "$REORDER" <<'PYEOF'
import json, os, sys
s, rate, reorder = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3]
print(f"rate {rate}x, reorder {reorder} s: {s['messages']} messages ({s['late']} late), "
      f"{s['data_s']:.0f} s of data in {s['wall_s']:.0f} s; receipt->decision p50 "
      f"{s['latency_ms']['p50']:.3f} ms, p99 {s['latency_ms']['p99']:.3f} ms; transport->decision "
      f"p50 {s['transport_latency_ms']['p50']:.3f} ms, p99 {s['transport_latency_ms']['p99']:.3f} ms;"
      f" {s['events']} events; {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
PYEOF
