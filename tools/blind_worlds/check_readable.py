#!/usr/bin/python3
"""The blind world generators stay usable: each family of each generator writes a small study
that `heed analyze` reads with both methods, and every lap of truth.csv gets a label in
drivers.csv. Measures nothing about agreement (tools/eval_blind.py does that); it guards the
held-out evaluation against a generator or a format change that would silently drop laps.

    /usr/bin/python3 tools/blind_worlds/check_readable.py --heed build/release/heed --work DIR
"""
import argparse
import csv
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
GENERATORS = ("gen_a", "gen_b")


def families(gen):
    r = subprocess.run(["/usr/bin/python3", gen, "--list-families"], capture_output=True,
                       text=True, check=True)
    return [line.split()[0] for line in r.stdout.splitlines() if line.strip()]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--heed", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    failures, checked = [], 0
    for g in GENERATORS:
        gen = os.path.join(HERE, g, "gen.py")
        fams = families(gen)
        if len(fams) < 3:
            failures.append(f"{g}: {len(fams)} families listed, expected at least 3")
        for f in fams:
            study = os.path.join(args.work, f"{g}_{f}")
            subprocess.run(["/usr/bin/python3", gen, "--out", study, "--seed", "7", "--family", f,
                            "--drivers", "2", "--laps-per-driver", "2"], check=True,
                           stdout=subprocess.DEVNULL)
            truth = {(r["driver"], int(r["lap"])): r["attention"]
                     for r in csv.DictReader(open(os.path.join(study, "truth.csv")))}
            drives = sorted(os.path.join(study, d) for d in os.listdir(study)
                            if d.startswith("drive_"))
            for method in ("paper", "heed"):
                out = os.path.join(study + "_out", method)
                r = subprocess.run([args.heed, "analyze", "-q", *drives, "--sites",
                                    os.path.join(study, "sites.geojson"), "--out", out,
                                    "--method", method], capture_output=True, text=True)
                checked += 1
                if r.returncode != 0:
                    failures.append(f"{g} {f} {method}: exit {r.returncode}: {r.stderr.strip()}")
                    continue
                got = {}
                for row in csv.DictReader(open(os.path.join(out, "drivers.csv"))):
                    for k, v in row.items():
                        if k.startswith("lap_") and v:
                            got[(row["driver"], int(k[4:]))] = v
                missing = sorted(set(truth) - set(got))
                if missing:
                    failures.append(f"{g} {f} {method}: laps without a label: {missing}")
    for line in failures:
        print(f"FAIL {line}")
    print(f"{checked - len(failures)} passed, {len(failures)} failed")
    return 1 if failures or not checked else 0


if __name__ == "__main__":
    sys.exit(main())
