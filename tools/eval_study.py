#!/usr/bin/python3
"""Agreement of `heed analyze` (the paper's method) with the simulator's truth, over seeds.

    /usr/bin/python3 tools/eval_study.py --heed build/release/heed --work /tmp/heed-eval --seeds 1-10

For each seed: `heed simulate`, `heed analyze` with the junction site, then compares the
driver-by-lap attention (drivers.csv) and each case's scenario with truth.csv. The analysis
never reads truth.csv. Prints one line per seed and the totals as a Markdown table.
"""
import argparse
import csv
import os
import subprocess
import sys


def seeds_of(spec):
    out = []
    for part in spec.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--heed", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--method", default="paper", choices=["paper", "heed"])
    ap.add_argument("--hard", action="store_true", help="studies with the hard behaviours")
    ap.add_argument("--laps-csv", help="write one row per lap (truth, behaviour, label, evidence)")
    args = ap.parse_args()
    lap_rows = []
    os.makedirs(args.work, exist_ok=True)
    print("| seed | laps | attention agrees | low laps found / truth | false low | scenario agrees |")
    print("|---:|---:|---:|---:|---:|---:|")
    tot = dict(laps=0, agree=0, low_hit=0, low_truth=0, false_low=0, scen=0, cases=0)
    for seed in seeds_of(args.seeds):
        tag = f"{'hard' if args.hard else 'base'}{seed}"
        study = os.path.join(args.work, f"study_{tag}")
        out = os.path.join(args.work, f"out_{tag}_{args.method}")
        if not os.path.exists(os.path.join(study, "truth.csv")):
            subprocess.run([args.heed, "simulate", "-q", "--seed", str(seed), "--out", study]
                           + (["--hard"] if args.hard else []), check=True)
        drives = sorted(os.path.join(study, d) for d in os.listdir(study) if d.startswith("drive_"))
        subprocess.run([args.heed, "analyze", "-q", *drives, "--sites",
                        os.path.join(study, "sites.geojson"), "--out", out,
                        "--method", args.method], check=True)
        evidence = {}
        ev_path = os.path.join(out, "cases_evidence.csv")
        if os.path.exists(ev_path):
            for r in csv.DictReader(open(ev_path)):
                drive, lap, _ = r["case_id"].split("/")
                evidence[(drive[len("drive_"):], int(lap[3:]))] = r["evidence"]
        truth = {(r["driver"], int(r["lap"])): r for r in csv.DictReader(open(os.path.join(study, "truth.csv")))}
        got = {}
        for r in csv.DictReader(open(os.path.join(out, "drivers.csv"))):
            for k, v in r.items():
                if k.startswith("lap_") and v:
                    got[(r["driver"], int(k[4:]))] = v
        scen = {}
        for r in csv.DictReader(open(os.path.join(out, "cases.csv"))):
            scen[(r["driver"], int(r["lap"]))] = r["scenario"]
        laps = agree = low_hit = low_truth = false_low = scen_ok = 0
        for key, t in truth.items():
            laps += 1
            g = got.get(key, "")
            agree += g == t["attention"]
            low_truth += t["attention"] == "low"
            low_hit += t["attention"] == "low" and g == "low"
            false_low += t["attention"] == "regular" and g == "low"
            scen_ok += scen.get(key, "") == t["scenario"]
            lap_rows.append([seed, key[0], key[1], t["attention"], t.get("behaviour", ""),
                             t["scenario"], g, evidence.get(key, "")])
        print(f"| {seed} | {laps} | {agree}/{laps} | {low_hit}/{low_truth} | {false_low} | {scen_ok}/{laps} |")
        tot["laps"] += laps
        tot["agree"] += agree
        tot["low_hit"] += low_hit
        tot["low_truth"] += low_truth
        tot["false_low"] += false_low
        tot["scen"] += scen_ok
    t = tot
    print(f"| all | {t['laps']} | {t['agree']}/{t['laps']} ({100 * t['agree'] / t['laps']:.1f} %) | "
          f"{t['low_hit']}/{t['low_truth']} | {t['false_low']} | "
          f"{t['scen']}/{t['laps']} ({100 * t['scen'] / t['laps']:.1f} %) |")
    by = {}
    for row in lap_rows:
        b = row[4] or row[3]
        n, ok = by.get(b, (0, 0))
        by[b] = (n + 1, ok + (row[6] == row[3]))
    if len(by) > 1:
        print()
        print("| truth behaviour | laps | agrees |")
        print("|---|---:|---:|")
        for b, (n, ok) in sorted(by.items()):
            print(f"| {b} | {n} | {ok}/{n} ({100 * ok / n:.0f} %) |")
    if args.laps_csv:
        with open(args.laps_csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["seed", "driver", "lap", "truth", "behaviour", "scenario", "label", "evidence"])
            w.writerows(lap_rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
