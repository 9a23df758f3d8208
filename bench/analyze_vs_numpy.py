#!/usr/bin/python3
"""Benchmark: `heed analyze` end to end (parsing included) against the numpy/pandas reference
implementation of docs/method.md M3-M8 (tools/reference_numpy.py), measured in the same run.

    /usr/bin/python3 bench/analyze_vs_numpy.py --heed build/release/heed --work /tmp/heed-bench

Simulates one hour of driving (and ten hours for the scale check) with `heed simulate --hours`,
then times:
  - heed: the whole `heed analyze` process, wall clock, best of --repeat runs; peak RSS from
    /usr/bin/time;
  - reference: reference_numpy.analyze() in this process (imports excluded, CSV parsing
    included), best of --repeat runs; its peak RSS in a separate process via /usr/bin/time.
Prints the figures and the ratios; exits non-zero if heed is not at least --min-ratio times
faster or the 10-hour run takes 10x the 1-hour run or more.
"""
import argparse
import os
import platform
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import reference_numpy  # noqa: E402


def simulate(heed, out, hours, seed):
    if not os.path.exists(os.path.join(out, "sites.geojson")):
        subprocess.run([heed, "simulate", "-q", "--hours", str(hours), "--seed", str(seed),
                        "--out", out], check=True)
    return os.path.join(out, "drive_L"), os.path.join(out, "sites.geojson")


def timed(cmd):
    """Wall seconds and peak RSS (MiB) of one process run."""
    t0 = time.perf_counter()
    res = subprocess.run(["/usr/bin/time", "-f", "%M", *cmd], capture_output=True, text=True,
                         check=True)
    wall = time.perf_counter() - t0
    rss_kb = int(re.findall(r"(\d+)\s*$", res.stderr.strip())[-1])
    return wall, rss_kb / 1024.0


def rows(drive):
    n = {}
    for f in ("head.csv", "objects.csv", "ego.csv"):
        with open(os.path.join(drive, f), "rb") as fh:
            n[f] = sum(1 for _ in fh) - 1
    return n


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--heed", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--min-ratio", type=float, default=20.0)
    ap.add_argument("--skip-10h", action="store_true")
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    d1, s1 = simulate(args.heed, os.path.join(args.work, "sim1h"), 1, 11)
    n1 = rows(d1)
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}")
    print(f"1 h drive: {n1['head.csv']} head rows, {n1['objects.csv']} detections, "
          f"{n1['ego.csv']} ego rows")
    out = os.path.join(args.work, "out1h")
    heed_cmd = [args.heed, "analyze", "-q", d1, "--sites", s1, "--out", out]
    heed_runs = [timed(heed_cmd) for _ in range(args.repeat)]
    heed_1h = min(w for w, _ in heed_runs)
    heed_rss = max(r for _, r in heed_runs)
    ref_runs = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        reference_numpy.analyze([d1], s1)
        ref_runs.append(time.perf_counter() - t0)
    ref_1h = min(ref_runs)
    ref_out = os.path.join(args.work, "ref1h.csv")
    _, ref_rss = timed(["/usr/bin/python3", os.path.join(os.path.dirname(reference_numpy.__file__),
                                                         "reference_numpy.py"),
                        d1, "--sites", s1, "--out", ref_out])
    ratio = ref_1h / heed_1h
    print(f"heed analyze, 1 h:      {heed_1h * 1000:8.1f} ms wall (best of {args.repeat}), "
          f"peak RSS {heed_rss:.0f} MiB")
    print(f"numpy/pandas reference: {ref_1h * 1000:8.1f} ms (best of {args.repeat}, in process), "
          f"peak RSS {ref_rss:.0f} MiB (own process, imports included)")
    print(f"speed-up: {ratio:.1f}x (target >= {args.min_ratio:g}x)")
    ok = ratio >= args.min_ratio
    if not args.skip_10h:
        d10, s10 = simulate(args.heed, os.path.join(args.work, "sim10h"), 10, 12)
        n10 = rows(d10)
        out10 = os.path.join(args.work, "out10h")
        runs10 = [timed([args.heed, "analyze", "-q", d10, "--sites", s10, "--out", out10])
                  for _ in range(max(1, args.repeat // 2))]
        heed_10h = min(w for w, _ in runs10)
        rss10 = max(r for _, r in runs10)
        scale = heed_10h / heed_1h
        print(f"10 h drive: {n10['head.csv']} head rows, {n10['objects.csv']} detections")
        print(f"heed analyze, 10 h:     {heed_10h * 1000:8.1f} ms wall, peak RSS {rss10:.0f} MiB; "
              f"10 h / 1 h = {scale:.2f} (target < 10)")
        ok = ok and scale < 10.0
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
