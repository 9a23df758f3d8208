#!/bin/sh
# The live monitor's replay speed and memory (docs/benchmarks.md, "heed monitor"): simulates a
# one-hour drive (`heed simulate --hours 1`), replays it as fast as possible and prints the ratio
# of data time to wall time (x real time) and the peak RSS; then does the same for a ten-hour
# drive (the one-hour drive's rows repeated ten times, shifted by its length, so that only the
# replay's memory differs) to show that the memory stays flat.
#   bench/monitor_bench.sh [HEED_BINARY] [WORK_DIR]
set -eu
HEED=${1:-build/release/heed}
WORK=${2:-/tmp/heed_monitor_bench}
mkdir -p "$WORK"
if [ ! -d "$WORK/h1/drive_L" ]; then
  "$HEED" simulate --quiet --hours 1 --seed 1 --out "$WORK/h1"
fi
D1="$WORK/h1/drive_L"
D10="$WORK/h10"
if [ ! -f "$D10/head.csv" ]; then
  mkdir -p "$D10"
  # Ten copies, each shifted by the span of the one-hour drive (plus a second).
  for f in head objects ego; do
    /usr/bin/awk -F, -v OFS=, -v reps=10 '
      NR == FNR {
        if (FNR > 1) { if (min == "" || $1 < min) min = $1; if ($1 > max) max = $1 }
        next
      }
      FNR == 1 { print; span = max - min + 1; next }
      { rows[++n] = $0 }
      END {
        for (r = 0; r < reps; r++) for (i = 1; i <= n; i++) {
          split(rows[i], a, ","); a[1] = sprintf("%.4f", a[1] + r * span)
          line = a[1]; for (j = 2; j <= length(a); j++) line = line "," a[j]; print line
        }
      }' "$D1/$f.csv" "$D1/$f.csv" > "$D10/$f.csv"
  done
  printf 'drive: drive_L10\ndriver: L\neye_point_m: [1.2, -0.35]\n' > "$D10/drive.yaml"
fi
run() {
  # $1 label, $2 drive
  /usr/bin/time -f '%M %e' -o "$WORK/time.txt" "$HEED" monitor "$2" --quiet \
    --sites "$WORK/h1/sites.geojson" --events "$WORK/events_$1.csv" --stats "$WORK/stats_$1.json"
  rss_kb=$(cut -d' ' -f1 "$WORK/time.txt")
  /usr/bin/python3 - "$1" "$WORK/stats_$1.json" "$rss_kb" <<'EOF'
import json, sys
label, stats, rss = sys.argv[1], json.load(open(sys.argv[2])), int(sys.argv[3])
ratio = stats["data_s"] / stats["wall_s"]
print(f"{label}: {stats['messages']} messages, {stats['data_s'] / 3600:.2f} h of data in "
      f"{stats['wall_s']:.2f} s = {ratio:.0f}x real time; latency p50 "
      f"{stats['latency_ms']['p50'] * 1000:.1f} us, p99 {stats['latency_ms']['p99'] * 1000:.1f} us;"
      f" peak RSS {rss / 1024:.1f} MiB; {stats['events']} events")
EOF
}
run 1h "$D1"
run 10h "$D10"
