#!/usr/bin/python3
"""Reference decoding of ROS 1 bag messages for heed's decoder tests (needs Debian's
python3-rosbag / genpy: run with /usr/bin/python3).

For the first --max messages of every topic of BAG, writes to OUT_DIR:
  msg_K.bin   the serialized bytes exactly as stored (read_messages(raw=True))
  msg_K.json  {"topic", "type", "definition" (the connection's message_definition),
               "value" (the genpy-decoded message as JSON: times as {"sec","nsec"},
               uint8[]/char[] as lists of numbers, non-finite floats as null)}
  msg_K.points (with --points, for sensor_msgs/PointCloud2) x, y, z, intensity of every
               point as little-endian float64, read by sensor_msgs.point_cloud2.read_points.
and OUT_DIR/count.txt with the number of messages written.
"""
import argparse
import json
import math
import os
import struct
import sys

import genpy
import rosbag


def to_json(v):
    if isinstance(v, genpy.Message):
        return {name: to_json(getattr(v, name)) for name in v.__slots__}
    if isinstance(v, (genpy.Time, genpy.Duration)):
        return {"sec": v.secs, "nsec": v.nsecs}
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if isinstance(v, (list, tuple)):
        return [to_json(x) for x in v]
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    return v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bag")
    ap.add_argument("out_dir")
    ap.add_argument("--max", type=int, default=20, help="messages per topic")
    ap.add_argument("--points", action="store_true")
    args = ap.parse_args()
    os.makedirs(args.out_dir, exist_ok=True)
    bag = rosbag.Bag(args.bag)
    per_topic = {}
    k = 0
    for topic, raw, _t, header in bag.read_messages(raw=True, return_connection_header=True):
        if per_topic.get(topic, 0) >= args.max:
            continue
        per_topic[topic] = per_topic.get(topic, 0) + 1
        datatype, data, _md5, _pos, pytype = raw
        msg = pytype()
        msg.deserialize(data)
        base = os.path.join(args.out_dir, "msg_%d" % k)
        with open(base + ".bin", "wb") as f:
            f.write(data)
        definition = header["message_definition"]
        if isinstance(definition, bytes):
            definition = definition.decode("utf-8")
        with open(base + ".json", "w") as f:
            json.dump({"topic": topic, "type": datatype, "definition": definition,
                       "value": to_json(msg)}, f)
        if args.points and datatype == "sensor_msgs/PointCloud2":
            from sensor_msgs import point_cloud2
            pts = point_cloud2.read_points(msg, field_names=("x", "y", "z", "intensity"),
                                           skip_nans=False)
            with open(base + ".points", "wb") as f:
                for p in pts:
                    f.write(struct.pack("<4d", *p))
        k += 1
    with open(os.path.join(args.out_dir, "count.txt"), "w") as f:
        f.write("%d\n" % k)
    return 0


if __name__ == "__main__":
    sys.exit(main())
