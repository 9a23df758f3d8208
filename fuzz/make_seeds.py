#!/usr/bin/python3
"""Generates the fuzz targets' seed corpora into OUT/NAME/ from the real data in ../shared/data
(KITTI tracking labels, calibrations and poses, AFLW2000 head-pose labels), the repository's
data/ and the hand-written seeds in fuzz/corpus/NAME/. Nothing of ../shared/data is copied into
the repository: the seeds are made at run time, small (a few KB each, libFuzzer's default input
size).

usage: fuzz/make_seeds.py OUT
"""
import glob
import json
import math
import os
import shutil
import struct
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "..", "shared", "data")
KITTI = os.path.join(DATA, "kitti_tracking")
MAX_BYTES = 4000


def fail(msg):
    sys.exit(f"make_seeds.py: {msg}")


def cut(text, limit=MAX_BYTES):
    """The whole lines of `text` that fit in `limit` bytes."""
    if len(text) <= limit:
        return text
    return text[: text.rfind("\n", 0, limit) + 1]


def kitti_rows(seq, limit=None):
    rows = []
    with open(os.path.join(KITTI, "label_02", seq + ".txt")) as f:
        for line in f:
            v = line.split()
            if len(v) >= 17:
                rows.append(v)
            if limit and len(rows) >= limit:
                break
    return rows


def kitti_poses(seq, limit):
    out = []
    with open(os.path.join(KITTI, "poses", seq + ".txt")) as f:
        for line in f:
            out.append([float(x) for x in line.split()])
            if len(out) >= limit:
                break
    return out


CLASS = {"Car": "car", "Van": "vehicle", "Truck": "truck", "Tram": "tram",
         "Pedestrian": "pedestrian", "Person_sitting": "person", "Cyclist": "cyclist",
         "Misc": "misc"}


def objects_csv(rows):
    lines = ["t,class,x_m,y_m,id"]
    for v in rows:
        if v[2] == "DontCare":
            continue
        t = 0.1 * int(v[0])
        lines.append(f"{t:.1f},{CLASS.get(v[2], v[2])},{float(v[15]):.3f},{-float(v[13]):.3f},{v[1]}")
    return "\n".join(lines) + "\n"


def ego_csv(poses):
    lines = ["t,x_m,y_m,heading_rad,speed_mps"]
    prev = None
    for i, p in enumerate(poses):
        x, y = p[11], -p[3]
        heading = math.atan2(-p[8], p[10]) if len(p) == 12 else 0.0
        speed = 0.0 if prev is None else math.hypot(x - prev[0], y - prev[1]) / 0.1
        prev = (x, y)
        lines.append(f"{0.1 * i:.1f},{x:.3f},{y:.3f},{heading:.4f},{speed:.3f}")
    return "\n".join(lines) + "\n"


def head_csv(n, with_pitch):
    """Head yaw/pitch/roll from the AFLW2000 labels (real angles), one sample per 0.1 s."""
    path = os.path.join(DATA, "aflw2000_dev", "labels.csv")
    with open(path) as f:
        rows = [l.strip().split(",") for l in f.readlines()[1:] if l.strip()]
    lines = ["t,yaw_deg,pitch_deg,roll_deg,confidence" if with_pitch else "t,yaw_deg,confidence"]
    for i, r in enumerate(rows[:n]):
        pitch, yaw, roll = (float(x) for x in r[1:4])
        conf = "" if i % 7 == 3 else f"{0.5 + (i % 5) / 10:.1f}"
        yaw_s = "" if i % 11 == 5 else f"{-yaw:.2f}"
        if with_pitch:
            lines.append(f"{0.1 * i:.1f},{yaw_s},{pitch:.2f},{roll:.2f},{conf}")
        else:
            lines.append(f"{0.1 * i:.1f},{yaw_s},{conf}")
    return "\n".join(lines) + "\n"


def boxes_csv(rows):
    lines = ["t,frame,class,x1,y1,x2,y2,score"]
    for k, v in enumerate(rows):
        if v[2] == "DontCare":
            continue
        lines.append(f"{0.1 * int(v[0]):.1f},{v[0]},{v[2]},{v[6]},{v[7]},{v[8]},{v[9]},"
                     f"{0.3 + (k % 7) / 10:.2f}")
    return "\n".join(lines) + "\n"


def velodyne(rows):
    """Points on the labelled boxes' bottom centres (lidar frame ~ x = Z, y = -X, z = -Y)."""
    out = bytearray()
    for v in rows:
        X, Y, Z = float(v[13]), float(v[14]), float(v[15])
        for dz in (0.0, 0.5, 1.0):
            out += struct.pack("<4f", Z, -X, -Y + dz, 0.5)
    return bytes(out)


def sites(poses, name):
    feats = []
    for k, p in enumerate(poses[:: max(1, len(poses) // 4)]):
        x, y = p[11], -p[3]
        ring = [[x - 5, y - 5], [x + 5, y - 5], [x + 5, y + 5], [x - 5, y + 5], [x - 5, y - 5]]
        feats.append({"type": "Feature", "properties": {"name": f"{name}_{k}"},
                      "geometry": {"type": "Polygon", "coordinates": [ring]}})
    return json.dumps({"type": "FeatureCollection", "features": feats})


def main():
    if len(sys.argv) != 2:
        fail(__doc__.strip().splitlines()[-1])
    out = sys.argv[1]
    if not os.path.isdir(KITTI):
        fail(f"missing the real data folder {KITTI} (see ../shared/data/README.md)")
    seqs = sorted(os.path.basename(p)[:-4] for p in glob.glob(os.path.join(KITTI, "label_02", "*.txt")))
    if not seqs:
        fail(f"no KITTI label files in {KITTI}/label_02")
    seeds = {}

    def add(target, name, content):
        if isinstance(content, str):
            content = content.encode()
        seeds.setdefault(target, {})[name] = content

    for seq in seqs[:6]:
        rows = kitti_rows(seq, 80)
        poses = kitti_poses(seq, 60)
        add("kitti_labels", seq, cut("".join(" ".join(v) + "\n" for v in rows)))
        with open(os.path.join(KITTI, "calib", seq + ".txt")) as f:
            add("kitti_calib", seq, f.read())
        with open(os.path.join(KITTI, "poses", seq + ".txt")) as f:
            add("kitti_calib", seq + "_poses", cut(f.read(), 2000))
        add("kitti_velodyne", seq, velodyne(rows[:60]))
        add("objects_csv", seq, cut(objects_csv(rows)))
        add("boxes_csv", seq, cut(boxes_csv(rows)))
        add("ego_csv", seq, cut(ego_csv(poses)))
        add("sites_geojson", seq, sites(poses, "kitti_" + seq))
        head = cut(head_csv(40, seq != seqs[0]), 1500)
        add("head_csv", seq, head)
        add("drive_folder", seq, "\n#--\n".join(
            [head, cut(objects_csv(rows), 1500), cut(ego_csv(poses[:20]), 1000),
             f"drive: kitti_{seq}\ndriver: d{seq}\n"]))
    add("face_model", "default", open(os.path.join(ROOT, "data", "headpose", "face_model.json")).read())
    for target_dir in glob.glob(os.path.join(ROOT, "fuzz", "corpus", "*")):
        for f in glob.glob(os.path.join(target_dir, "*")):
            with open(f, "rb") as fh:
                add(os.path.basename(target_dir), "hand_" + os.path.basename(f), fh.read())
    shutil.rmtree(out, ignore_errors=True)
    for target, files in seeds.items():
        os.makedirs(os.path.join(out, target))
        for name, content in files.items():
            with open(os.path.join(out, target, name), "wb") as f:
                f.write(content)
    print(f"make_seeds.py: {sum(len(f) for f in seeds.values())} seeds for {len(seeds)} targets "
          f"in {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
