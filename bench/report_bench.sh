#!/usr/bin/env bash
# Benchmark of `heed report`: the 25-case demo study and a 10-hour drive (target: < 2 s and
# < 30 s); prints wall time, peak memory and the size of the HTML and its figures.
#   bench/report_bench.sh build/release/heed /tmp/heed-report-bench
set -euo pipefail
heed=${1:?path to heed}
work=${2:-/tmp/heed-report-bench}
mkdir -p "$work"
"$heed" demo -q --out "$work/demo" >/dev/null
if [ ! -f "$work/sim10h/sites.geojson" ]; then
  "$heed" simulate -q --hours 10 --seed 12 --out "$work/sim10h"
fi
"$heed" analyze -q "$work/sim10h/drive_L" --sites "$work/sim10h/sites.geojson" --out "$work/a10h"
for case in demo:"$work/demo/analysis" 10h:"$work/a10h"; do
  name=${case%%:*}
  dir=${case#*:}
  /usr/bin/time -f "$name: %e s wall, peak RSS %M KiB" "$heed" report -q "$dir" --out "$work/$name.html"
  echo "$name: $(stat -c %s "$work/$name.html") bytes HTML, $(du -sb "$work/${name}_figures" | cut -f1) bytes of SVG figures"
done
