#!/usr/bin/python3
"""Agreement of `heed analyze --method heed` and of the paper's cascade with the truth, per world
family; and, leave-one-family-out, an absolute mark on heed's content score instead of its
relative split.

    /usr/bin/python3 tools/eval_worlds.py --heed build/release/heed --work /tmp/heed-worlds \
        --families junction,crossroads,roundabout,crossing,harsh,sparse,arterial,fast --seeds 1-4

For each family and seed: `heed simulate --world FAMILY --seed N`, then `heed analyze` with the
site, once with the paper's method and once with `--method heed`; the driver-by-lap attention is
compared with truth.csv (which the analysis never reads). Prints:
1. family x method with the shipped constants (and the worst family);
2. leave-one-family-out: an absolute mark on attention_score chosen on the OTHER families only
   (most laps agreeing), applied to it (what a fixed threshold would transfer);
3. agreement per truth behaviour; 4. the head calibration's error against the drawn gain/lag.
Deterministic: the studies depend only on family and seed.
"""
import argparse
import csv
import itertools
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from eval_study import seeds_of  # noqa: E402  (the same seed ranges as the study evaluation)

# The content decision (evidence.cc ContentScore, analysis.cc): the study's cases split by two
# means of attention_score. Leave-one-family-out compares it with an absolute mark on the same
# score chosen on the other families (THRESHOLDS).
THRESHOLDS = [round(-4.0 + 0.05 * k, 2) for k in range(0, 91)]  # the score's range


def labels_of(out):
    got = {}
    for r in csv.DictReader(open(os.path.join(out, "drivers.csv"))):
        for k, v in r.items():
            if k.startswith("lap_") and v:
                got[(r["driver"], int(k[4:]))] = v
    return got


def world_of(study):
    w = {}
    for line in open(os.path.join(study, "world.txt")):
        k, _, v = line.partition(":")
        w[k.strip()] = v.strip()
    return w


def run_study(heed, work, family, seed, sim_args=()):
    study = os.path.join(work, f"{family}_{seed}")
    if not os.path.exists(os.path.join(study, "world.txt")):
        subprocess.run([heed, "simulate", "-q", "--world", family, "--seed", str(seed), "--out",
                        study, *sim_args], check=True)
    drives = sorted(os.path.join(study, d) for d in os.listdir(study) if d.startswith("drive_"))
    res = {}
    for method in ("paper", "heed"):
        out = os.path.join(work, f"{family}_{seed}_{method}")
        r = subprocess.run([heed, "analyze", "-q", *drives, "--sites",
                            os.path.join(study, "sites.geojson"), "--out", out, "--method",
                            method], capture_output=True, text=True)
        res[method] = labels_of(out) if r.returncode == 0 else {}
        if r.returncode != 0:
            print(f"warning: {family} seed {seed} {method}: {r.stderr.strip()}", file=sys.stderr)
    ev = {}
    for r in csv.DictReader(open(os.path.join(work, f"{family}_{seed}_heed", "cases_evidence.csv"))):
        drive, lap, _ = r["case_id"].split("/")
        ev[(drive[len("drive_"):], int(lap[3:]))] = r
    world = world_of(study)
    laps = []
    for t in csv.DictReader(open(os.path.join(study, "truth.csv"))):
        key = (t["driver"], int(t["lap"]))
        laps.append(dict(family=family, seed=seed, driver=key[0], lap=key[1],
                         truth=t["attention"], behaviour=t["behaviour"],
                         paper=res["paper"].get(key, ""), heed=res["heed"].get(key, ""),
                         ev=ev.get(key), head_gain=float(world.get("head_gain", "nan")),
                         head_lag_s=float(world.get("head_lag_s", "0"))))
    return laps


def label_with(lap, thr):
    if lap["ev"] is None or lap["heed"] in ("", "insufficient"):
        return lap["heed"]
    return "regular" if float(lap["ev"]["attention_score"]) >= thr else "low"


def agree(laps, thr=None):
    if thr is None:
        return sum(l["heed"] == l["truth"] for l in laps)
    return sum(label_with(l, thr) == l["truth"] for l in laps)


def tune(laps):
    best, best_n = None, -1
    for thr in THRESHOLDS:
        n = agree(laps, thr)
        if n > best_n:
            best, best_n = thr, n
    return best


def pct(a, n):
    return f"{a}/{n} ({100 * a / n:.1f} %)" if n else "-"  # one decimal: 359/400 is not 90 %


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--heed", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--families",
                    default="junction,crossroads,roundabout,crossing,harsh,sparse,arterial,fast")
    ap.add_argument("--seeds", default="1-4")
    ap.add_argument("--json", help="write the figures and every lap's result here")
    ap.add_argument("--no-lofo", action="store_true")
    ap.add_argument("--simulate-args", default="",
                    help="extra `heed simulate` options, e.g. '--head-noise-deg 4 --head-hz 15' "
                         "(a stressed variant of the families; use its own --work)")
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    fams = args.families.split(",")
    laps = {f: [] for f in fams}
    for f in fams:
        for s in seeds_of(args.seeds):
            laps[f].extend(run_study(args.heed, args.work, f, s, args.simulate_args.split()))
    report = dict(seeds=args.seeds, families={})
    print("| family | laps | `--method heed` | paper's cascade | heed, absolute mark tuned on the "
          "other families |")
    print("|---|---:|---:|---:|---:|")
    worst = dict(heed=None, paper=None, lofo=None)
    for f in fams:
        ls = laps[f]
        n = len(ls)
        h = agree(ls)
        p = sum(l["paper"] == l["truth"] for l in ls)
        row = dict(laps=n, heed=h, paper=p)
        lofo_s = "-"
        if not args.no_lofo and len(fams) > 1:
            train = [l for g in fams if g != f for l in laps[g]]
            c = tune(train)
            lo = agree(ls, c)
            row["lofo"] = lo
            row["lofo_threshold"] = c
            lofo_s = pct(lo, n)
        report["families"][f] = row
        for k in worst:
            if k in row and (worst[k] is None or row[k] / row["laps"] < worst[k][1]):
                worst[k] = (f, row[k] / row["laps"])
        print(f"| {f} | {n} | {pct(h, n)} | {pct(p, n)} | {lofo_s} |")
    allv = [l for f in fams for l in laps[f]]
    n = len(allv)
    print(f"| all | {n} | {pct(agree(allv), n)} | "
          f"{pct(sum(l['paper'] == l['truth'] for l in allv), n)} | "
          + (pct(sum(report['families'][f]['lofo'] for f in fams), n)
             if all('lofo' in report['families'][f] for f in fams) else "-") + " |")
    print("| worst | | " + " | ".join(
        f"{worst[k][0]} {100 * worst[k][1]:.1f} %" if worst[k] else "-"
        for k in ("heed", "paper", "lofo")) + " |")
    report["worst"] = {k: v for k, v in worst.items() if v}
    print()
    print("| truth behaviour | laps | `--method heed` | paper's cascade |")
    print("|---|---:|---:|---:|")
    by = {}
    for l in allv:
        by.setdefault(l["behaviour"], []).append(l)
    for b, ls in sorted(by.items()):
        print(f"| {b} | {len(ls)} | {pct(sum(l['heed'] == l['truth'] for l in ls), len(ls))} | "
              f"{pct(sum(l['paper'] == l['truth'] for l in ls), len(ls))} |")
    if not args.no_lofo:
        print()
        for f in fams:
            print(f"absolute mark tuned without {f}: {report['families'][f].get('lofo_threshold')}")
    print()
    print("| family | head gain error (mean abs) | head lag error (mean abs, s) |")
    print("|---|---:|---:|")
    for f in fams:
        ls = [l for l in laps[f] if l["ev"] is not None]
        if not ls:
            continue
        ge = sum(abs(float(l["ev"]["head_gain"]) - l["head_gain"]) for l in ls) / len(ls)
        le = sum(abs(float(l["ev"]["head_lag_s"]) - l["head_lag_s"]) for l in ls) / len(ls)
        print(f"| {f} | {ge:.3f} | {le:.3f} |")
    if args.json:
        report["laps"] = [{k: v for k, v in l.items() if k != "ev"} |
                          {"limiting": (l["ev"] or {}).get("limiting", "")} for l in allv]
        with open(args.json, "w") as fh:
            json.dump(report, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
