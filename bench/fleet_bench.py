#!/usr/bin/python3
"""`heed fleet run` throughput on 200 simulated recordings (docs/benchmarks.md, "Fleet"); not a
test. Runs, on the same manifest:
  1. a local cluster of 1 worker (--workers 1),
  2. a local cluster of 2 workers (--workers 2),
  3. an external dask-scheduler with 2 `heed fleet worker`s (--scheduler tcp://...),
  4. (3) again on the same --out: every part reused (the resume path),
and reports wall time, recordings/s, the 2-vs-1 ratio, per-task overhead (wall x workers minus
the tasks' own seconds, per task), each worker's peak RSS and the client's classify time, all
from fleet.json.

    bench/fleet_bench.py --heed build/release/heed --work /tmp/fleet_bench [--n 200]
                         [--format folder|bag] [--laps-per-drive K]
"""
import argparse
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time


def sh(*cmd, **kw):
    subprocess.run([str(c) for c in cmd], check=True, **kw)


def make_recordings(heed, work, n, fmt):
    """n drives: studies of 7 drives (seeds 1, 2, ...) renamed drive_<seed>_<X>."""
    data = os.path.join(work, f"data_{fmt}")
    manifest = os.path.join(work, f"manifest_{fmt}.csv")
    if os.path.exists(manifest):
        return manifest
    shutil.rmtree(data, ignore_errors=True)
    os.makedirs(data)
    rows = []
    seed = 0
    while len(rows) < n:
        seed += 1
        d = os.path.join(data, f"s{seed}")
        sh(heed, "simulate", "-q", "--seed", seed, "--format", fmt, "--out", d)
        for x in "ABCDEFG":
            if len(rows) >= n:
                break
            if fmt == "folder":
                drive = os.path.join(d, f"drive_{x}")
                y = os.path.join(drive, "drive.yaml")
            else:
                drive = os.path.join(d, f"drive_{x}.{fmt}")
                y = os.path.join(d, f"drive_{x}.yaml")
            text = open(y).read().replace(f"drive: drive_{x}", f"drive: drive_{seed}_{x}")
            open(y, "w").write(text)
            rows.append((os.path.relpath(drive, work), f"veh{len(rows) % 50:02d}",
                         f"2026-12-{1 + seed % 28:02d}", os.path.relpath(os.path.join(d, "topics.yaml"), work) if fmt != "folder" else ""))
    with open(manifest, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["recording", "vehicle", "date", "topics"])
        w.writerows(rows)
    return manifest


def fleet(heed, manifest, out, *flags):
    t0 = time.monotonic()
    r = subprocess.run([heed, "fleet", "run", manifest, "--out", out, "-q", *flags],
                       capture_output=True, text=True)
    wall = time.monotonic() - t0
    if r.returncode != 0:
        sys.exit(f"fleet run failed ({r.returncode}):\n{r.stderr}")
    return wall, json.load(open(os.path.join(out, "fleet.json")))


def summary(name, wall, f, n_workers):
    recs = f["recordings"]
    task_s = sum(x["seconds"] or 0 for x in recs if x["status"] == "done")
    n_done = sum(1 for x in recs if x["status"] == "done")
    rss = f.get("worker_peak_rss_mib", {})
    # Per task: the workers' time in the task phase (first submit to last result) not spent
    # inside heed's task (scheduling, pickling, transfer, the client writing the part).
    overhead = (f["tasks_seconds"] * n_workers - task_s) / max(1, n_done)
    return {"run": name, "wall_s": round(wall, 2), "recordings": len(recs), "done": n_done,
            "reused": f["summary"]["reused"], "per_s": round(len(recs) / wall, 2),
            "task_s_mean": round(task_s / max(1, n_done), 4),
            "overhead_s_per_task": round(overhead, 4), "classify_s": f["classify_seconds"],
            "fleet_seconds": f["seconds"], "cluster_start_s": f["cluster_seconds"],
            "tasks_s": f["tasks_seconds"],
            "tasks_per_s": round(n_done / f["tasks_seconds"], 2) if n_done else None, "peak_rss_mib": sorted(rss.values()),
            "cases": f["summary"]["cases"]}


def strip_added(path):
    rows = list(csv.reader(open(path)))
    return "".join(",".join(r[:-3]) + "\n" for r in rows)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--heed", required=True)
    p.add_argument("--work", required=True)
    p.add_argument("--n", type=int, default=200)
    p.add_argument("--format", default="folder", choices=["folder", "bag", "mcap"])
    p.add_argument("--repeat", type=int, default=3, help="pairs of 1- and 2-worker runs")
    a = p.parse_args()
    heed = os.path.abspath(a.heed)
    os.makedirs(a.work, exist_ok=True)
    t0 = time.monotonic()
    manifest = make_recordings(heed, a.work, a.n, a.format)
    print(f"recordings ready ({time.monotonic() - t0:.1f} s)", file=sys.stderr)
    results = []
    # 1 and 2 local workers alternated (the machine's speed drifts): ratios within a pair.
    ratios = []
    for rep in range(a.repeat):
        pair = []
        for w in (1, 2):
            out = os.path.join(a.work, f"out_local{w}")
            shutil.rmtree(out, ignore_errors=True)
            wall, f = fleet(heed, manifest, out, "--workers", str(w))
            results.append(summary(f"local --workers {w} (pair {rep + 1})", wall, f, w))
            pair.append(results[-1])
            print(json.dumps(results[-1]), file=sys.stderr)
        ratios.append(round(pair[1]["tasks_per_s"] / pair[0]["tasks_per_s"], 2))
    # External scheduler + 2 heed fleet workers on loopback.
    sfile = os.path.join(a.work, "scheduler.json")
    if os.path.exists(sfile):
        os.remove(sfile)
    procs = [subprocess.Popen(["/usr/bin/dask-scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", sfile],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        while not (os.path.exists(sfile) and os.path.getsize(sfile) > 0):
            time.sleep(0.1)
        addr = json.load(open(sfile))["address"]
        for i in range(2):
            procs.append(subprocess.Popen([heed, "fleet", "worker", addr, "--host", "127.0.0.1",
                                           "--name", f"bench{i}"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                          start_new_session=True))
        sys.path.insert(0, os.path.join(os.path.dirname(heed), "python"))
        from distributed import Client
        c = Client(addr, timeout=30)
        while len(c.scheduler_info()["workers"]) < 2:
            time.sleep(0.1)
        c.close()
        out = os.path.join(a.work, "out_external")
        shutil.rmtree(out, ignore_errors=True)
        wall, f = fleet(heed, manifest, out, "--scheduler", addr)
        results.append(summary("external scheduler, 2 heed fleet workers", wall, f, 2))
        print(json.dumps(results[-1]), file=sys.stderr)
        wall, f = fleet(heed, manifest, out, "--scheduler", addr)
        results.append(summary("the same again: every part reused", wall, f, 2))
        print(json.dumps(results[-1]), file=sys.stderr)
    finally:
        for pr in procs:
            os.killpg(pr.pid, signal.SIGTERM)
        for pr in procs:
            try:
                pr.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(pr.pid, signal.SIGKILL)
    # The same inputs with `heed analyze` in one process, for reference.
    rows = list(csv.DictReader(open(manifest)))
    inputs = [os.path.join(a.work, r["recording"]) for r in rows]
    flags = ["--topics", os.path.join(a.work, rows[0]["topics"])] if rows[0].get("topics") else []
    t1 = time.monotonic()
    sh(heed, "analyze", "-q", *inputs, *flags, "--out", os.path.join(a.work, "out_analyze"))
    analyze_s = time.monotonic() - t1
    same = strip_added(os.path.join(a.work, "out_external", "cases.csv")) == open(
        os.path.join(a.work, "out_analyze", "cases.csv")).read()
    print(json.dumps({"results": results, "analyze_one_process_s": round(analyze_s, 2),
                      "cases_equal_analyze": same,
                      "task_throughput_ratio_2_vs_1": ratios,
                      "cpus": os.cpu_count(), "loadavg_after": os.getloadavg()}, indent=1))


if __name__ == "__main__":
    main()
