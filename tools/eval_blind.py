#!/usr/bin/python3
"""Agreement with the truth of `heed analyze` (the paper's cascade and `--method heed`) on worlds
written blind: study generators written by helper sessions that never read heed's attention code
or docs, from a behaviour list alone (tools/blind_worlds/SPEC.md). They are held out: nothing in
heed is tuned on them; this script only measures.

    /usr/bin/python3 tools/eval_blind.py --heed build/release/heed --work /tmp/heed-blind \
        --gen tools/blind_worlds/gen_a/gen.py --families all --seeds 1001-1004 [--json OUT]

For each family and seed: the generator writes a study (drive folders, sites.geojson,
truth.csv), `heed analyze` runs on it with the sites, once per method, and the driver-by-lap
attention (drivers.csv) is compared with truth.csv, which the analysis never reads. A lap that
heed calls `insufficient`, or leaves without a case, counts as a disagreement. Prints family x
method, the worst family, and agreement per truth behaviour, as Markdown tables.
"""
import argparse
import csv
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from eval_study import seeds_of  # noqa: E402  (the same seed ranges as the other evaluations)
from eval_worlds import labels_of  # noqa: E402  (drivers.csv read the same way)

METHODS = ("paper", "heed")


def families_of(gen, spec):
    if spec != "all":
        return spec.split(",")
    r = subprocess.run(["/usr/bin/python3", gen, "--list-families"], capture_output=True,
                       text=True, check=True)
    fams = []
    for line in r.stdout.splitlines():
        word = line.strip().split()[0] if line.strip() else ""
        if word and word.replace("_", "").isalnum():
            fams.append(word)
    if not fams:
        sys.exit(f"eval_blind: {gen} --list-families printed no family")
    return fams


def run_study(heed, gen, work, tag, family, seed):
    study = os.path.join(work, f"{tag}_{family}_{seed}")
    if not os.path.exists(os.path.join(study, "truth.csv")):
        subprocess.run(["/usr/bin/python3", gen, "--out", study, "--seed", str(seed), "--family",
                        family], check=True, stdout=subprocess.DEVNULL)
    drives = sorted(os.path.join(study, d) for d in os.listdir(study) if d.startswith("drive_"))
    res = {}
    for method in METHODS:
        out = os.path.join(work, f"{tag}_{family}_{seed}_{method}")
        r = subprocess.run([heed, "analyze", "-q", *drives, "--sites",
                            os.path.join(study, "sites.geojson"), "--out", out, "--method",
                            method], capture_output=True, text=True)
        if r.returncode != 0:
            print(f"warning: {family} seed {seed} {method}: {r.stderr.strip()}", file=sys.stderr)
            res[method] = {}
        else:
            res[method] = labels_of(out)
    laps = []
    for t in csv.DictReader(open(os.path.join(study, "truth.csv"))):
        key = (t["driver"], int(t["lap"]))
        laps.append(dict(family=family, seed=seed, driver=key[0], lap=key[1],
                         truth=t["attention"], behaviour=t.get("behaviour", ""),
                         **{m: res[m].get(key, "") for m in METHODS}))
    return laps


def pct(a, n):
    return f"{a}/{n} ({100 * a / n:.1f} %)" if n else "-"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--heed", required=True)
    ap.add_argument("--gen", required=True, help="the generator script (gen.py)")
    ap.add_argument("--work", required=True)
    ap.add_argument("--families", default="all", help="comma-separated, or all")
    ap.add_argument("--seeds", default="1001-1002")
    ap.add_argument("--json", help="write the figures and every lap's result here")
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    tag = os.path.basename(os.path.dirname(os.path.abspath(args.gen)))
    fams = families_of(args.gen, args.families)
    laps = {f: [] for f in fams}
    for f in fams:
        for s in seeds_of(args.seeds):
            laps[f].extend(run_study(args.heed, args.gen, args.work, tag, f, s))
            print(f"eval_blind: {tag} {f} seed {s} done", file=sys.stderr)
    report = dict(generator=tag, seeds=args.seeds, families={})
    print(f"generator `{tag}`, seeds {args.seeds}\n")
    print("| family | laps | low laps | `--method heed` | paper's cascade |")
    print("|---|---:|---:|---:|---:|")
    worst = {}
    for f in fams:
        ls = laps[f]
        n = len(ls)
        row = dict(laps=n, low=sum(l["truth"] == "low" for l in ls),
                   **{m: sum(l[m] == l["truth"] for l in ls) for m in METHODS})
        report["families"][f] = row
        for m in METHODS:
            if n and (m not in worst or row[m] / n < worst[m][1]):
                worst[m] = (f, row[m] / n)
        print(f"| {f} | {n} | {row['low']} | {pct(row['heed'], n)} | {pct(row['paper'], n)} |")
    allv = [l for f in fams for l in laps[f]]
    n = len(allv)
    print(f"| all | {n} | {sum(l['truth'] == 'low' for l in allv)} | "
          f"{pct(sum(l['heed'] == l['truth'] for l in allv), n)} | "
          f"{pct(sum(l['paper'] == l['truth'] for l in allv), n)} |")
    print("| worst | | | " + " | ".join(
        f"{worst[m][0]} {100 * worst[m][1]:.1f} %" if m in worst else "-"
        for m in ("heed", "paper")) + " |")
    report["worst"] = worst
    print()
    print("| truth / behaviour (first kind of a mix) | laps | `--method heed` | paper's cascade |")
    print("|---|---:|---:|---:|")
    by = {}
    for lap in allv:  # a mix ("fast+late") counts under its first kind
        by.setdefault((lap["truth"], lap["behaviour"].split("+")[0]), []).append(lap)
    for (truth, b), ls in sorted(by.items()):
        print(f"| {truth} / {b} | {len(ls)} | "
              f"{pct(sum(l['heed'] == l['truth'] for l in ls), len(ls))} | "
              f"{pct(sum(l['paper'] == l['truth'] for l in ls), len(ls))} |")
    if args.json:
        report["laps"] = allv
        with open(args.json, "w") as fh:
            json.dump(report, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
