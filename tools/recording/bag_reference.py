#!/usr/bin/python3
"""Reference figures of a ROS 1 bag from python3-rosbag, for heed's bag reader tests.

  bag_reference.py info BAG       -> JSON {"topics": {name: {type, md5sum, count, first_ns,
                                     last_ns}}} from rosbag's index (topics with messages)
  bag_reference.py messages BAG   -> one line per message in rosbag's read order:
                                     TOPIC T_NS HEX (the raw message bytes in hex)
  bag_reference.py decode BAG     -> JSON {"messages": N, "decoded": N}: every message
                                     deserialized with genpy classes made from the bag's
                                     message definitions
"""
import json
import sys

import rosbag


def info(path):
    out = {}
    with rosbag.Bag(path) as bag:
        for conn_id, conn in bag._connections.items():
            entries = bag._connection_indexes.get(conn_id, [])
            if not entries:
                continue
            t = out.setdefault(conn.topic, {"type": conn.datatype, "md5sum": conn.md5sum,
                                            "count": 0, "first_ns": None, "last_ns": None})
            first = min(e.time.to_nsec() for e in entries)
            last = max(e.time.to_nsec() for e in entries)
            t["count"] += len(entries)
            t["first_ns"] = first if t["first_ns"] is None else min(t["first_ns"], first)
            t["last_ns"] = last if t["last_ns"] is None else max(t["last_ns"], last)
    print(json.dumps({"topics": out}, sort_keys=True))


def messages(path):
    with rosbag.Bag(path) as bag:
        for topic, msg, t in bag.read_messages(raw=True):
            sys.stdout.write("%s %d %s\n" % (topic, t.to_nsec(), msg[1].hex()))


def decode(path):
    n = 0
    decoded = 0
    with rosbag.Bag(path) as bag:
        for _, msg, _ in bag.read_messages():
            n += 1
            decoded += msg is not None
    print(json.dumps({"messages": n, "decoded": decoded}))


if __name__ == "__main__":
    {"info": info, "messages": messages, "decode": decode}[sys.argv[1]](sys.argv[2])
