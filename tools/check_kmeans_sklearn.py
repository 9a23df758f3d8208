#!/usr/bin/python3
"""heed's K-Means must give the same partitions as scikit-learn's KMeans(n_clusters=2, n_init=10).

Runs both on many feature sets (blobs, uniform clouds, 1-D shares, duplicates, fractions like the
cascade's) and compares the partitions up to a swap of the two labels. scikit-learn itself is run
with 20 random states: where all 20 agree (the answer is well defined), heed must give exactly
that partition; where scikit-learn's own answer depends on its random state (structureless
clouds with several local optima), heed's partition must be one that scikit-learn also gives. Run with Debian's python3:
    /usr/bin/python3 tools/check_kmeans_sklearn.py --heed-kmeans build/release/heed_kmeans
Exit status 0 when every partition agrees; prints one line per disagreement otherwise.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from sklearn.cluster import KMeans


def datasets(rng):
    out = []
    for n in (10, 25, 60):
        for dim in (1, 2):
            # Two separated blobs of unequal size.
            a = rng.normal(0.15, 0.05, size=(n // 3, dim))
            b = rng.normal(0.55, 0.08, size=(n - n // 3, dim))
            out.append(("blobs", np.clip(np.vstack([a, b]), 0, 1)))
            # Uniform fractions: the hard case with no clear structure.
            out.append(("uniform", rng.uniform(0, 1, size=(n, dim))))
    # Cascade-like: fv/pv fractions with a few exact zeros and duplicates.
    for _ in range(20):
        n = int(rng.integers(10, 40))
        fv = np.where(rng.uniform(size=n) < 0.2, 0.0, rng.beta(2, 5, size=n))
        pv = np.where(rng.uniform(size=n) < 0.2, 0.0, rng.beta(1.5, 8, size=n))
        x = np.column_stack([fv, pv])
        x[: n // 5] = x[0]  # duplicated rows
        out.append(("fractions", x))
        share = np.concatenate([rng.uniform(0.95, 1.0, n - n // 3), rng.uniform(0.55, 0.95, n // 3)])
        out.append(("share", share.reshape(-1, 1)))
    # Scores in [-1, 1] like the attention classifier's input.
    for _ in range(10):
        n = int(rng.integers(10, 40))
        out.append(("scores", np.clip(rng.normal(0, 0.5, size=(n, 2)), -1, 1)))
    return out


def same_partition(a, b):
    a = np.asarray(a)
    b = np.asarray(b)
    return bool(np.all(a == b) or np.all(a == 1 - b))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--heed-kmeans", required=True)
    ap.add_argument("--seed", type=int, default=2024)
    args = ap.parse_args()
    if not os.path.exists(args.heed_kmeans):
        print(f"check_kmeans_sklearn: {args.heed_kmeans} does not exist", file=sys.stderr)
        return 2
    rng = np.random.default_rng(args.seed)
    sets = datasets(rng)
    bad = 0
    ambiguous = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i, (kind, x) in enumerate(sets):
            path = os.path.join(tmp, f"x{i}.csv")
            header = ",".join(f"f{j}" for j in range(x.shape[1]))
            np.savetxt(path, x, delimiter=",", header=header, comments="", fmt="%.17g")
            res = subprocess.run([args.heed_kmeans, path, "--seed", str(i)], capture_output=True,
                                 text=True, check=False)
            if res.returncode != 0:
                print(f"set {i} ({kind}): heed_kmeans failed: {res.stderr.strip()}")
                bad += 1
                continue
            heed = json.loads(res.stdout)
            refs = [KMeans(n_clusters=2, n_init=10, random_state=r).fit(x) for r in range(20)]
            unanimous = all(same_partition(refs[0].labels_, r.labels_) for r in refs)
            if not unanimous:
                ambiguous += 1
            ok = any(same_partition(heed["labels"], r.labels_) for r in refs)
            if unanimous:
                ok = same_partition(heed["labels"], refs[0].labels_)
            if not ok:
                bad += 1
                best = min(r.inertia_ for r in refs)
                print(f"set {i} ({kind}, n={len(x)}, dim={x.shape[1]}): partitions differ; "
                      f"inertia heed {heed['inertia']:.12g}, best of scikit-learn {best:.12g}")
    print(f"({len(sets)} feature sets; on {ambiguous} scikit-learn's own partition depends on "
          f"its random state)")
    print(f"kmeans vs scikit-learn: {len(sets) - bad} passed, {bad} failed")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
