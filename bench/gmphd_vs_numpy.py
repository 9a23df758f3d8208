#!/usr/bin/python3
"""Per-scan time of heed's GM-PHD filter against a plain numpy implementation of the same filter
on the Vo & Ma (2006) scenario of ../shared/data/README.md, measured in the same run.

The numpy filter is the textbook GM-PHD recursion written the straightforward vectorised way
(predict survivors + spawn + birth, update with every measurement, prune / merge / cap, extract);
its mean OSPA is printed too, as a check that both filters do the same job.

Usage: /usr/bin/python3 bench/gmphd_vs_numpy.py --heed build/release/heed [--runs 10]
"""
import argparse
import json
import subprocess
import tempfile
import time

import numpy as np

T = 1.0
F = np.array([[1, 0, T, 0], [0, 1, 0, T], [0, 0, 1, 0], [0, 0, 0, 1]], float)
Q = 25.0 * np.block([[T**4 / 4 * np.eye(2), T**3 / 2 * np.eye(2)],
                     [T**3 / 2 * np.eye(2), T**2 * np.eye(2)]])
H = np.hstack([np.eye(2), np.zeros((2, 2))])
R = 100.0 * np.eye(2)
PS, PD = 0.99, 0.98
CLUTTER_MEAN, REGION = 50, 1000.0
KAPPA = CLUTTER_MEAN / (2 * REGION) ** 2
BIRTH_M = np.array([[250, 250, 0, 0], [-250, -250, 0, 0]], float)
BIRTH_P = np.diag([100.0, 100, 25, 25])
SPAWN_W, SPAWN_Q = 0.05, np.diag([100.0, 100, 400, 400])


def truth(k):
    """Targets alive at scan k (1-based), as in the scenario."""
    xs = []
    a = np.array([250 + 2.5 * (k - 1), 250 - 11.5 * (k - 1)])
    xs.append(a)
    xs.append(np.array([-250 + 11.5 * (k - 1), -250 - 2.5 * (k - 1)]))
    if k >= 66:
        s0 = np.array([250 + 2.5 * 65, 250 - 11.5 * 65])
        xs.append(s0 + np.array([-20.0, 4.0]) * (k - 66))
    return xs


def measurements(rng, k):
    z = [x + rng.normal(0, 10, 2) for x in truth(k) if rng.random() < PD]
    n = rng.poisson(CLUTTER_MEAN)
    z += list(rng.uniform(-REGION, REGION, (n, 2)))
    return np.array(z).reshape(-1, 2)


def step(w, m, P, z):
    # Predict: survivors, spawn from each, birth.
    ms = m @ F.T
    Ps = F @ P @ F.T + Q
    w = np.concatenate([PS * w, SPAWN_W * w, [0.1, 0.1]])
    m = np.concatenate([ms, m, BIRTH_M])
    P = np.concatenate([Ps, P + SPAWN_Q, np.stack([BIRTH_P, BIRTH_P])])
    # Update.
    eta = m @ H.T                                   # (J, 2)
    S = H @ P @ H.T + R                             # (J, 2, 2)
    Si = np.linalg.inv(S)
    K = P @ H.T @ Si                                # (J, 4, 2)
    Pu = P - K @ H @ P
    det = np.linalg.det(S)
    out_w = [(1 - PD) * w]
    out_m = [m]
    out_P = [P]
    for zz in z:
        d = zz - eta                                # (J, 2)
        q = np.exp(-0.5 * np.einsum("ji,jik,jk->j", d, Si, d)) / (2 * np.pi * np.sqrt(det))
        wz = PD * w * q
        wz = wz / (KAPPA + wz.sum())
        out_w.append(wz)
        out_m.append(m + np.einsum("jik,jk->ji", K, d))
        out_P.append(Pu)
    w = np.concatenate(out_w)
    m = np.concatenate(out_m)
    P = np.concatenate(out_P)
    # Prune, merge (U = 4), cap at 100.
    keep = w > 1e-5
    w, m, P = w[keep], m[keep], P[keep]
    order = np.argsort(-w)
    w, m, P = w[order], m[order], P[order]
    Pi = np.linalg.inv(P)
    used = np.zeros(len(w), bool)
    nw, nm, nP = [], [], []
    for j in range(len(w)):
        if used[j]:
            continue
        d = m - m[j]
        close = (~used) & (np.einsum("ji,ik,jk->j", d, Pi[j], d) <= 4.0)
        ws = w[close].sum()
        mm = (w[close, None] * m[close]).sum(0) / ws
        dd = m[close] - mm
        PP = (w[close, None, None] * (P[close] + dd[:, :, None] * dd[:, None, :])).sum(0) / ws
        used |= close
        nw.append(ws)
        nm.append(mm)
        nP.append(PP)
    w, m, P = np.array(nw), np.array(nm), np.array(nP)
    if len(w) > 100:
        w, m, P = w[:100], m[:100], P[:100]
    est = [m[j, :2] for j in range(len(w)) if w[j] >= 0.5 for _ in range(int(round(w[j])))]
    return w, m, P, est


def ospa(x, y, c=100.0):
    if len(x) == 0 and len(y) == 0:
        return 0.0
    if len(x) == 0 or len(y) == 0:
        return c
    from itertools import permutations
    x, y = (x, y) if len(x) <= len(y) else (y, x)
    d = np.minimum(np.linalg.norm(np.array(x)[:, None] - np.array(y)[None], axis=2), c)
    best = min(sum(d[i, p[i]] for i in range(len(x))) for p in permutations(range(len(y)), len(x)))
    return (best + c * (len(y) - len(x))) / len(y)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--heed", required=True)
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    filter_s, scans, ospas, comps = 0.0, 0, [], []
    for _ in range(a.runs):
        w = np.zeros(0)
        m = np.zeros((0, 4))
        P = np.zeros((0, 4, 4))
        for k in range(1, 101):
            z = measurements(rng, k)
            t0 = time.perf_counter()
            w, m, P, est = step(w, m, P, z)
            filter_s += time.perf_counter() - t0
            scans += 1
            comps.append(len(w))
            ospas.append(ospa(est, truth(k)))
    numpy_scan = filter_s / scans
    with tempfile.NamedTemporaryFile(suffix=".json") as f:
        subprocess.run([a.heed, "eval", "vo-ma", "--runs", str(a.runs), "--seed", str(a.seed),
                        "--json", f.name], check=True, stdout=subprocess.DEVNULL)
        h = json.load(open(f.name))
    print(f"numpy GM-PHD: {1e6 * numpy_scan:9.1f} us per scan, mean OSPA {np.mean(ospas):.1f} m, "
          f"mean components {np.mean(comps):.1f}")
    print(f"heed  GM-PHD: {1e6 * h['seconds_per_scan']:9.1f} us per scan, mean OSPA "
          f"{h['mean_ospa_m']:.1f} m")
    print(f"ratio: heed is {numpy_scan / h['seconds_per_scan']:.0f}x faster per scan "
          f"({a.runs} runs x 100 scans each)")


if __name__ == "__main__":
    main()
