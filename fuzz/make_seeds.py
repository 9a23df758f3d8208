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
ROSBAGS = os.path.join(DATA, "rosbags")
MAX_BYTES = 4000
# Whole .bag/.mcap files as seeds up to this size; of a larger one its first HEAD bytes (a bag
# cut short: read by scanning). Inputs of MBs run at a few per second.
MAX_RECORDING_BYTES = 400 << 10
RECORDING_HEAD_BYTES = 64 << 10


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


def recording_seeds(add):
    """The small .bag/.mcap files of ../shared/data/rosbags whole (the heads of large ones), their definitions (type line +
    text, for msg_schema) and the raw bytes of real messages (for ros1_decode: a first byte
    choosing the fuzz target's schema, 0 = nav_msgs/Odometry)."""
    if not os.path.isdir(ROSBAGS):
        fail(f"missing the real data folder {ROSBAGS} (see ../shared/data/README.md)")
    bags = sorted(glob.glob(os.path.join(ROSBAGS, "*.bag")))
    mcaps = sorted(glob.glob(os.path.join(ROSBAGS, "ros2", "**", "*.mcap"), recursive=True))
    for path in bags + mcaps:
        whole = os.path.getsize(path) <= MAX_RECORDING_BYTES
        with open(path, "rb") as f:
            add("ros1_bag" if path.endswith(".bag") else "mcap",
                os.path.basename(path) + ("" if whole else "_head"),
                f.read() if whole else f.read(RECORDING_HEAD_BYTES))
    import rosbag  # Debian's python3-rosbag (scripts/setup.sh)
    odometry = 0
    for path in bags:
        with rosbag.Bag(path) as bag:
            for c in bag._connections.values():
                add("msg_schema", f"{os.path.basename(path)}_{c.id}",
                    c.datatype + "\n" + c.msg_def)
            for topic, msg, _ in bag.read_messages(raw=True):
                if msg[0] == "nav_msgs/Odometry" and odometry < 8:
                    add("ros1_decode", f"odometry_{odometry}", b"\0" + bytes(msg[1]))
                    odometry += 1
    for path in mcaps:
        for name, text in mcap_schemas(path):
            add("msg_schema", f"{os.path.basename(path)}_{name.replace('/', '_')}",
                name + "\n" + text)


class Wire:
    """A minimal ROS 1 (little endian, no alignment, strings without NUL) or ROS 2 CDR
    (encapsulation header 00 01 00 00, alignment from after it, strings with NUL) writer."""

    def __init__(self, cdr):
        self.cdr, self.out = cdr, bytearray(b"\0\1\0\0" if cdr else b"")

    def put(self, fmt, *v):
        size = struct.calcsize("<" + fmt[-1])
        if self.cdr:
            while (len(self.out) - 4) % size:
                self.out.append(0)
        self.out += struct.pack("<" + fmt, *v)
        return self

    def string(self, text):
        b = text.encode() + (b"\0" if self.cdr else b"")
        self.put("I", len(b))
        self.out += b
        return self

    def header(self, seq, sec, nsec, frame):
        if not self.cdr:
            self.put("I", seq)
        return self.put("I", sec).put("I", nsec).string(frame)


def message_seeds(add):
    """Messages of the decode targets' schemas (fuzz/ros1_decode_fuzz.cc, cdr_decode_fuzz.cc:
    first byte 0 = Odometry, 1 = PointCloud2, 2 = the custom Tracks type) in both formats."""
    for cdr, target in ((False, "ros1_decode"), (True, "cdr_decode")):
        for k in range(3):
            w = Wire(cdr).header(k, 1700000000 + k, 5000 * k, "odom")
            w.string("base_link")
            for i in range(7 + 36 + 6 + 36):
                w.put("d", 0.25 * i - k)
            add(target, f"synthetic_odometry_{k}", b"\0" + bytes(w.out))
            w = Wire(cdr).header(k, 17, 99, "lidar").put("I", 1).put("I", 2 + k).put("I", 3)
            for name, off in (("x", 0), ("y", 4), ("z", 8)):
                w.string(name).put("I", off).put("B", 7).put("I", 1)
            w.put("B", 0).put("I", 12).put("I", 12 * (2 + k)).put("I", 12 * (2 + k))
            for i in range(3 * (2 + k)):
                w.out += struct.pack("<f", 0.5 * i)
            add(target, f"synthetic_pointcloud2_{k}", b"\1" + bytes(w.put("B", 1).out))
            w = Wire(cdr).header(k, 3, 4, "map").put("I", k + 1)
            for j in range(k + 1):
                w.put("Q" if cdr else "I", 10 + j).string(["car", "pedestrian"][j % 2])
                w.put("f", 1.5 * j).put("d", -2.0 * j).put("3b", 1, -1, j)
                w.put("I", 1).string("note").put("B", 1)
                if cdr:
                    w.put("I", 2).put("i", 7).put("i", -7)
            if cdr:
                w.put("I", 2).put("h", 3).put("h", -3).put("I", 0).put("i", 5).put("I", 6)
            else:
                for t in (1, 2, 3, 4):
                    w.put("I", t)
                w.put("i", -1).put("i", 2).put("I", 2).put("h", 3).put("h", -3)
            add(target, f"synthetic_tracks_{k}", b"\2" + bytes(w.out))


def mcap_schemas(path):
    """(name, text) of the Schema records of an MCAP file outside chunks (the summary
    repeats them); a minimal scan, enough for seeds."""
    data = open(path, "rb").read()
    pos, out = 8, []
    while pos + 9 <= len(data):
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        body = data[pos + 9: pos + 9 + length]
        if op == 0x03 and len(body) >= 6:
            (n,) = struct.unpack_from("<I", body, 2)
            name = body[6:6 + n].decode(errors="replace")
            (m,) = struct.unpack_from("<I", body, 6 + n)
            (k,) = struct.unpack_from("<I", body, 10 + n + m)
            out.append((name, body[14 + n + m:14 + n + m + k].decode(errors="replace")))
        pos += 9 + length
    return out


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
    recording_seeds(add)
    message_seeds(add)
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
