#!/usr/bin/python3
"""A straightforward vectorised numpy/pandas implementation of docs/method.md M3-M8.

It is the independent reference heed is checked against (tools/check_reference.py) and the
baseline heed's speed is measured against (bench/analyze_vs_numpy.py). Written for clarity,
not speed: pandas.read_csv, numpy arrays, scikit-learn's KMeans.
    /usr/bin/python3 tools/reference_numpy.py DRIVE_DIR... [--sites FILE] --out cases.csv
"""
import argparse
import json
import os
import sys

import numpy as np
import pandas as pd
import yaml
from sklearn.cluster import KMeans

VEHICLE = {"vehicle", "car", "van", "truck", "bus", "tram"}
PEDESTRIAN = {"pedestrian", "person", "person_sitting", "cyclist", "bicycle", "bike"}
RADIUS = {"vehicle": 1.0, "pedestrian": 0.3, "cyclist": 0.6}
CYCLIST = {"cyclist", "bicycle", "bike"}


def windows(t, half):
    """Neighbour index matrix (n x w) and mask of |t_j - t_i| <= half, by exact differences."""
    n = len(t)
    lo = np.searchsorted(t, t - half - 1e-6, "left")
    hi = np.searchsorted(t, t + half + 1e-6, "right")
    k = int(max((np.arange(n) - lo).max(initial=0), (hi - 1 - np.arange(n)).max(initial=0))) + 1
    offs = np.arange(-k, k + 1)
    idx = np.arange(n)[:, None] + offs[None, :]
    valid = (idx >= 0) & (idx < n)
    idx = np.clip(idx, 0, n - 1)
    mask = valid & (np.abs(t[idx] - t[:, None]) <= half)
    return idx, mask


def condition(head):
    t = head["t"].to_numpy(float)
    y = head["yaw_deg"].to_numpy(float)
    conf = head["confidence"].fillna(1.0).to_numpy(float) if "confidence" in head else np.ones(len(t))
    keep = np.isfinite(y) & (conf >= 0.5)
    t, y = t[keep], y[keep]
    if len(t) == 0:
        return t, y
    idx, mask = windows(t, 0.5)
    vals = np.where(mask, y[idx], np.nan)
    med = np.nanmedian(vals, axis=1)
    mad = np.nanmedian(np.abs(vals - med[:, None]), axis=1)
    count = mask.sum(axis=1)
    outlier = (count >= 3) & (np.abs(y - med) > np.maximum(3 * 1.4826 * mad, 2.0))
    t, y = t[~outlier], y[~outlier]
    idx, mask = windows(t, 0.1)
    smooth = np.where(mask, y[idx], 0.0).sum(axis=1) / mask.sum(axis=1)
    return t, smooth


def yaw_at(tc, yc, q):
    n = len(tc)
    out = np.full(len(q), np.nan)
    if n == 0:
        return out
    j = np.searchsorted(tc, q, "left")
    jc = np.clip(j, 0, n - 1)
    exact = (j < n) & (tc[jc] == q)
    inside = (j > 0) & (j < n)
    jb = np.clip(j - 1, 0, n - 1)
    gap_ok = inside & ((tc[jc] - tc[jb]) <= 0.5)
    u = np.where(gap_ok, (q - tc[jb]) / np.where(gap_ok, tc[jc] - tc[jb], 1.0), 0.0)
    out = np.where(gap_ok, yc[jb] + u * (yc[jc] - yc[jb]), out)
    out = np.where(exact, yc[jc], out)
    return out


def in_polygon(rings, x, y):
    inside = np.zeros(len(x), bool)
    boundary = np.zeros(len(x), bool)
    for ring in rings:
        r = np.asarray(ring, float)
        if len(r) > 1 and np.all(r[0] == r[-1]):
            r = r[:-1]
        for k in range(len(r)):
            ax, ay = r[k - 1]
            bx, by = r[k]
            dx, dy = bx - ax, by - ay
            len2 = dx * dx + dy * dy
            u = np.clip(((x - ax) * dx + (y - ay) * dy) / len2 if len2 > 0 else 0 * x, 0, 1)
            boundary |= np.hypot(ax + u * dx - x, ay + u * dy - y) <= 1e-9
            cross = (by > y) != (ay > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                xc = bx + (y - by) * (ax - bx) / (ay - by)
            inside ^= cross & (x < xc)
    return inside | boundary


def analyze_drive(folder, sites):
    meta = {}
    if os.path.exists(os.path.join(folder, "drive.yaml")):
        meta = yaml.safe_load(open(os.path.join(folder, "drive.yaml"))) or {}
    drive = str(meta.get("drive", os.path.basename(os.path.normpath(folder))))
    driver = str(meta.get("driver", "unknown"))
    ex, ey = meta.get("eye_point_m", [0.0, 0.0])
    laps = meta.get("laps") or [{"lap": 1, "start": -np.inf, "end": np.inf}]
    laps = sorted(laps, key=lambda l: float(l["start"]))
    head = pd.read_csv(os.path.join(folder, "head.csv"), float_precision="round_trip")
    obj = pd.read_csv(os.path.join(folder, "objects.csv"), keep_default_na=False,
                      float_precision="round_trip",
                      na_values={"width_m": [""], "length_m": [""]})
    ego = pd.read_csv(os.path.join(folder, "ego.csv"), float_precision="round_trip")
    tc, yc = condition(head)
    et, exm, eym = (ego[c].to_numpy(float) for c in ("t", "x_m", "y_m"))
    starts = np.array([float(l["start"]) for l in laps])
    ends = np.array([float(l["end"]) for l in laps])
    lapno = np.array([int(l["lap"]) for l in laps])

    def lap_index(t):
        i = np.searchsorted(starts, t, "right") - 1
        ok = (i >= 0) & (t < ends[np.clip(i, 0, None)])
        return np.where(ok, i, -1)

    site_list = sites if sites else [("all", None)]
    # Cases from ego samples.
    ego_lap = lap_index(et)
    cases = {}
    for si, (name, rings) in enumerate(site_list):
        ins = np.ones(len(et), bool) if rings is None else in_polygon(rings, exm, eym)
        for li in np.unique(ego_lap[(ego_lap >= 0) & ins]):
            sel = (ego_lap == li) & ins
            cases[(li, si)] = (et[sel].min(), et[sel].max())
    # Detections.
    t = obj["t"].to_numpy(float)
    cls = obj["class"].astype(str).str.strip().str.lower()
    is_v = cls.isin(VEHICLE).to_numpy()
    is_p = cls.isin(PEDESTRIAN).to_numpy()
    x = obj["x_m"].to_numpy(float)
    y = obj["y_m"].to_numpy(float)
    w = obj["width_m"].to_numpy(float) if "width_m" in obj else np.full(len(t), np.nan)
    ln = obj["length_m"].to_numpy(float) if "length_m" in obj else np.full(len(t), np.nan)
    b = np.arctan2(y - ey, x - ex)
    roi = (is_v | is_p) & (x > 0) & (x <= 15) & (np.abs(y) <= 10) & (np.rad2deg(np.abs(b)) <= 45)
    d = np.hypot(x - ex, y - ey)
    default_r = np.where(is_v, 1.0, np.where(cls.isin(CYCLIST).to_numpy(), 0.6, 0.3))
    r = np.where(np.isfinite(w) & np.isfinite(ln), (w + ln) / 4.0, default_r)
    h = np.where(d > r, np.arctan(r / np.where(d > 0, d, 1)), np.pi / 2)
    yaw = np.deg2rad(yaw_at(tc, yc, t))
    has_head = np.isfinite(yaw)
    delta = np.rad2deg(np.maximum(0, np.abs((b - yaw + np.pi) % (2 * np.pi) - np.pi) - h))
    # Decisions within 1e-9 of a threshold may go either way between implementations (the last
    # bit of atan2 and of the degree conversion); they are counted so checks can allow for them.
    bdeg = np.rad2deg(np.abs(b))
    boundary = (is_v | is_p) & ((np.abs(bdeg - 45) < 1e-9) | (np.abs(x - 15) < 1e-9) |
                                (np.abs(np.abs(y) - 10) < 1e-9) |
                                (has_head & ((np.abs(delta - 5) < 1e-9) | (np.abs(delta - 10) < 1e-9))))
    fv = has_head & (delta <= 5)
    pv = has_head & (delta > 5) & (delta <= 10)
    det_lap = lap_index(t)
    ex_t = np.interp(t, et, exm)
    ey_t = np.interp(t, et, eym)
    in_ego = (t >= et[0]) & (t <= et[-1])
    rows = []
    for si, (name, rings) in enumerate(site_list):
        if rings is None:
            ins = np.ones(len(t), bool)
        else:
            ins = in_ego & in_polygon(rings, ex_t, ey_t)
        for (li, sj), (t0, t1) in cases.items():
            if sj != si:
                continue
            sel = (det_lap == li) & ins & roi
            near = (det_lap == li) & ins & boundary
            row = {"case_id": f"{drive}/lap{lapno[li]}/{name}", "drive": drive, "driver": driver,
                   "lap": int(lapno[li]), "site": name, "site_index": si, "t_start": t0, "t_end": t1,
                   "n_boundary": int(near.sum())}
            for c, m in (("vehicle", is_v), ("pedestrian", is_p)):
                s = sel & m
                n = int((s & has_head).sum())
                row[f"n_{c}"] = n
                row[f"n_{c}_nohead"] = int((s & ~has_head).sum())
                row[f"fv_{c}"] = (fv & s).sum() / n if n else 0.0
                row[f"pv_{c}"] = (pv & s).sum() / n if n else 0.0
            rows.append(row)
    return rows


AMBIGUOUS = []  # names of classifiers whose partition depends on the random state


def fit_binary(x, rank, name=""):
    """KMeans(2, n_init=10); also notes when scikit-learn's own partition depends on its seed."""
    runs = [KMeans(n_clusters=2, n_init=10, random_state=r).fit(x) for r in range(10)]
    first = runs[0].labels_
    if not all(np.all(r.labels_ == first) or np.all(r.labels_ == 1 - first) for r in runs):
        AMBIGUOUS.append(name)
    km = runs[0]
    c = km.cluster_centers_
    pos = 1 if rank(c[1]) > rank(c[0]) else 0
    return c, pos


def score(c, pos, x):
    dp = np.linalg.norm(x - c[pos], axis=1)
    dn = np.linalg.norm(x - c[1 - pos], axis=1)
    s = dp + dn
    return np.where(s == 0, 0.0, (dn - dp) / np.where(s == 0, 1, s))


def classify(df):
    nv, np_ = df["n_vehicle"], df["n_pedestrian"]
    tot = nv + np_
    allroi = tot + df["n_vehicle_nohead"] + df["n_pedestrian_nohead"]
    df["vehicle_share"] = np.where(tot > 0, nv / tot.where(tot > 0, 1), np.nan)
    df["head_coverage"] = np.where(allroi > 0, tot / allroi.where(allroi > 0, 1), np.nan)
    elig = (tot >= 10) & (df["head_coverage"] >= 0.5)
    e = df[elig]
    xv = e.loc[e.n_vehicle > 0, ["fv_vehicle", "pv_vehicle"]].to_numpy()
    xp = e.loc[e.n_pedestrian > 0, ["fv_pedestrian", "pv_pedestrian"]].to_numpy()
    cv, pv_ = fit_binary(xv, lambda c: c[0] + 0.5 * c[1], "vehicle")
    cp, pp = fit_binary(xp, lambda c: c[0] + 0.5 * c[1], "pedestrian")
    sv = np.where(df.n_vehicle > 0, score(cv, pv_, df[["fv_vehicle", "pv_vehicle"]].to_numpy()), 0)
    sp = np.where(df.n_pedestrian > 0,
                  score(cp, pp, df[["fv_pedestrian", "pv_pedestrian"]].to_numpy()), 0)
    xa = np.column_stack([sv, sp])[elig.to_numpy()]
    ca, pa = fit_binary(xa, lambda c: c[0] + c[1], "attention")
    xs = e[["vehicle_share"]].to_numpy()
    cs, ps = fit_binary(xs, lambda c: c[0], "scenario")
    xa_all = np.column_stack([sv, sp])
    near_a = (np.linalg.norm(xa_all - ca[1], axis=1) < np.linalg.norm(xa_all - ca[0], axis=1)).astype(int)
    vs = df["vehicle_share"].fillna(0).to_numpy()[:, None]
    near_s = (np.linalg.norm(vs - cs[1], axis=1) < np.linalg.norm(vs - cs[0], axis=1)).astype(int)
    df["s_vehicle"] = np.where(elig, sv, np.nan)
    df["s_pedestrian"] = np.where(elig, sp, np.nan)
    df["scenario"] = np.where(elig, np.where(near_s == ps, "I", "II"), "")
    df["attention"] = np.where(elig, np.where(near_a == pa, "regular", "low"), "insufficient")
    return df


COLUMNS = ["case_id", "drive", "driver", "lap", "site", "t_start", "t_end", "n_vehicle",
           "n_pedestrian", "n_vehicle_nohead", "n_pedestrian_nohead", "fv_vehicle", "pv_vehicle",
           "fv_pedestrian", "pv_pedestrian", "vehicle_share", "head_coverage", "s_vehicle",
           "s_pedestrian", "scenario", "attention"]


def analyze(drive_dirs, sites_path=None, with_boundary=False):
    AMBIGUOUS.clear()
    sites = []
    if sites_path:
        fc = json.load(open(sites_path))
        for f in fc["features"]:
            sites.append((f["properties"]["name"], f["geometry"]["coordinates"]))
    rows = []
    for d in drive_dirs:
        rows.extend(sorted(analyze_drive(d, sites), key=lambda r: (r["lap"], r["site_index"])))
    df = classify(pd.DataFrame(rows))
    return df[COLUMNS + (["n_boundary"] if with_boundary else [])]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("drives", nargs="+")
    ap.add_argument("--sites")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    analyze(args.drives, args.sites).to_csv(args.out, index=False, float_format="%.17g")
    return 0


if __name__ == "__main__":
    sys.exit(main())
