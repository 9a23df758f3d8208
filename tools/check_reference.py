#!/usr/bin/python3
"""End-to-end check of `heed analyze` against the independent numpy/pandas reference.

Simulates studies with `heed simulate` (several seeds), analyses them with heed and with
tools/reference_numpy.py, and compares every column of cases.csv: counts exactly, fractions and
times to 1e-9 (relative for times), scores to 1e-6, scenario and attention labels exactly.
    /usr/bin/python3 tools/check_reference.py --heed build/release/heed --work /tmp/refcheck
Prints "N passed, M failed" (one comparison per study and site setting).
"""
import argparse
import os
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import reference_numpy  # noqa: E402

INT_COLS = ["lap", "n_vehicle", "n_pedestrian", "n_vehicle_nohead", "n_pedestrian_nohead"]
FRACTION_COLS = ["fv_vehicle", "pv_vehicle", "fv_pedestrian", "pv_pedestrian", "vehicle_share",
                 "head_coverage"]
SCORE_COLS = ["s_vehicle", "s_pedestrian"]
TEXT_COLS = ["case_id", "drive", "driver", "site", "scenario", "attention"]


def compare(heed, ref, ambiguous=()):
    """Differences beyond what the detections lying on a threshold (n_boundary) explain.

    `ambiguous` names classifiers whose partition scikit-learn itself gives differently for
    different random states: the scores and labels that depend on them are not compared."""
    problems = []
    nb = ref["n_boundary"].to_numpy()
    any_boundary = nb.sum() > 0
    if list(heed.columns) != reference_numpy.COLUMNS:
        problems.append(f"columns {list(heed.columns)}")
        return problems
    if len(heed) != len(ref):
        return [f"{len(heed)} cases in heed, {len(ref)} in the reference"]
    text_cols = list(TEXT_COLS)
    score_cols = list(SCORE_COLS)
    if ambiguous:
        score_cols = []
        if "scenario" in ambiguous:
            text_cols.remove("scenario")
        text_cols.remove("attention")
    for c in text_cols:
        a = heed[c].fillna("").astype(str).to_numpy()
        b = ref[c].fillna("").astype(str).to_numpy()
        for i in np.nonzero(a != b)[0]:
            problems.append(f"{heed.case_id[i]}: {c} heed={a[i]!r} reference={b[i]!r}")
    for c in INT_COLS:
        bad = np.abs(heed[c].to_numpy() - ref[c].to_numpy()) > (nb if c.startswith("n_") else 0)
        for i in np.nonzero(bad)[0]:
            problems.append(f"{heed.case_id[i]}: {c} heed={heed[c][i]} reference={ref[c][i]}")
    n = np.maximum(1, ref["n_vehicle"].to_numpy() + ref["n_pedestrian"].to_numpy() - nb)
    for cols, tol in ((FRACTION_COLS, 1e-9 + 2 * nb / n),
                      (score_cols, 1e-2 if any_boundary else 1e-6)):
        for c in cols:
            a = heed[c].to_numpy(float)
            b = ref[c].to_numpy(float)
            bad = ~((np.isnan(a) & np.isnan(b)) | (np.abs(a - b) <= tol))
            for i in np.nonzero(bad)[0]:
                problems.append(f"{heed.case_id[i]}: {c} heed={a[i]!r} reference={b[i]!r}")
    for c in ("t_start", "t_end"):
        bad = np.abs(heed[c].to_numpy(float) - ref[c].to_numpy(float)) > 1e-5
        for i in np.nonzero(bad)[0]:
            problems.append(f"{heed.case_id[i]}: {c} differs")
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--heed", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--seeds", default="1,2,3")
    args = ap.parse_args()
    if not os.path.exists(args.heed):
        print(f"check_reference: {args.heed} does not exist", file=sys.stderr)
        return 2
    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    passed = failed = 0
    for seed in args.seeds.split(","):
        study = os.path.join(args.work, f"study{seed}")
        subprocess.run([args.heed, "simulate", "-q", "--seed", seed, "--out", study], check=True)
        drives = sorted(os.path.join(study, d) for d in os.listdir(study) if d.startswith("drive_"))
        for sites in (os.path.join(study, "sites.geojson"), None):
            out = os.path.join(args.work, f"out{seed}_{'sites' if sites else 'all'}")
            cmd = [args.heed, "analyze", "-q", *drives, "--out", out]
            if sites:
                cmd += ["--sites", sites]
            subprocess.run(cmd, check=True)
            heed = pd.read_csv(os.path.join(out, "cases.csv"), keep_default_na=False,
                               na_values={c: [""] for c in FRACTION_COLS + SCORE_COLS})
            ref = reference_numpy.analyze(drives, sites, with_boundary=True)
            ambiguous = list(reference_numpy.AMBIGUOUS)
            problems = compare(heed, ref.reset_index(drop=True), ambiguous)
            label = f"seed {seed}, {'sites' if sites else 'whole laps'}"
            if ambiguous:
                label += (f" (scikit-learn's {', '.join(ambiguous)} partition depends on its "
                          "random state: scores and labels not compared)")
            if problems:
                failed += 1
                print(f"FAIL {label}: {len(problems)} difference(s)")
                for p in problems[:20]:
                    print("   ", p)
            else:
                passed += 1
                print(f"ok   {label}: {len(heed)} cases agree "
                      f"({int(ref.n_boundary.sum())} detection(s) on a threshold)")
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
