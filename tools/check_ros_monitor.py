#!/usr/bin/python3
"""The live ROS 1 node of `heed monitor --ros` against a real master (docs/method.md M11).

Loopback only: a rosmaster on a free port of 127.0.0.1, ROS_IP=127.0.0.1, ROS_HOSTNAME=localhost.
Every process is started in its own session and killed in a finally block; every wait has a
timeout. A missing rosmaster/rosbag/rospy is a FAILURE, never a skip.

  --case replay   simulates a drive as a ROS 1 bag (`heed simulate --format bag`) with
                  distraction episodes, runs the node, plays the bag with `rosbag play` and
                  asserts that the node's distraction events are those of `heed monitor BAG`
                  (the replay of the same bag): same count, times within TOLERANCE_S (times are
                  the messages' header stamps, so they should be equal); that the events
                  published on /heed/events are the rows of its events.csv; that /diagnostics
                  came at about 1 Hz with a WARN or ERROR level during the warning; exit 0 on
                  SIGINT, --stats written.
  --case restart  plays part of the bag, kills the master, waits (no message at all: the
                  node's wall-clock timer must report `unavailable`), restarts the master on the
                  same port, checks that the node registers again (its subscriptions are in the
                  new master's state), plays a later part and expects `restored`; the node never
                  exits by itself and exits 0 on SIGINT with reconnects >= 1 in its stats.
"""
import argparse
import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import xmlrpc.client

TOLERANCE_S = 0.05  # distraction times: header stamps on both sides (one head frame is 33 ms)
RATE = 5.0          # rosbag play speed
HEAD_TOPIC = "/driver/head_pose"


def fail(msg):
    print(f"FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Procs:
    """Processes started by the test, each in its own session; all killed by kill_all()."""

    def __init__(self, work):
        self.work = work
        self.procs = []

    def start(self, name, argv, env):
        log = open(os.path.join(self.work, name + ".log"), "w")
        p = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                             start_new_session=True)
        p.log_path = log.name
        self.procs.append(p)
        return p

    def kill(self, p, sig=signal.SIGTERM, timeout=10):
        if p.poll() is None:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
            try:
                p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)

    def kill_all(self):
        for p in reversed(self.procs):
            self.kill(p, signal.SIGKILL, 5)


def wait_for(what, pred, timeout):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return
        time.sleep(0.1)
    fail(f"timed out after {timeout} s waiting for {what}")


def master_state(uri):
    try:
        code, _, state = xmlrpc.client.ServerProxy(uri).getSystemState("/heed_test")
        return state if code == 1 else None
    except (OSError, xmlrpc.client.Error):
        return None


def node_subscribed(uri):
    state = master_state(uri)
    if state is None:
        return False
    return any(topic == HEAD_TOPIC and "/heed_monitor" in nodes for topic, nodes in state[1])


def read_events(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def start_master(procs, port, env):
    m = procs.start(f"rosmaster_{len(procs.procs)}", ["/usr/bin/rosmaster", "--core", "-p",
                                                      str(port)], env)
    wait_for("the rosmaster", lambda: master_state(env["ROS_MASTER_URI"]) is not None, 15)
    return m


def wait_exit(p, timeout, what):
    try:
        return p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        fail(f"{what}: no exit within {timeout} s")


def play(procs, env, bag, extra, timeout=40):
    p = procs.start(f"play_{len(procs.procs)}", ["/usr/bin/rosbag", "play", "-q",
                                                 "--wait-for-subscribers", "-r", str(RATE)]
                    + extra + [bag], env)
    rc = wait_exit(p, timeout, "rosbag play")
    if rc != 0:
        fail(f"rosbag play exited {rc}: {open(p.log_path).read()[-2000:]}")


def stop_node(procs, node, timeout=15):
    os.killpg(node.pid, signal.SIGINT)
    rc = wait_exit(node, timeout, "the node after SIGINT")
    if rc != 0:
        fail(f"the node exited {rc} on SIGINT: {open(node.log_path).read()[-3000:]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--heed", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--case", choices=["replay", "restart"], required=True)
    a = ap.parse_args()
    for tool in ("/usr/bin/rosmaster", "/usr/bin/rosbag"):
        if not os.access(tool, os.X_OK):
            fail(f"{tool} is missing (scripts/setup.sh: python3-rosmaster, python3-rosbag)")
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               ROS_HOSTNAME="localhost", ROS_HOME=os.path.join(a.work, "ros_home"),
               ROS_LOG_DIR=os.path.join(a.work, "ros_log"))
    env.pop("ROS_NAMESPACE", None)
    os.environ.update(env)  # rospy (replay case) reads them
    sim = os.path.join(a.work, "sim")
    subprocess.run([a.heed, "simulate", "-q", "--hours", "0.02", "--hard", "--seed", "1",
                    "--format", "bag", "--out", sim], check=True, timeout=60)
    bag = os.path.join(sim, "drive_L.bag")
    # The live node has no drive_L.yaml beside a file: the eye point comes from the topic map.
    eye = None
    for line in open(os.path.join(sim, "drive_L.yaml")):
        if line.startswith("eye_point_m:"):
            eye = line.split(":", 1)[1].strip()
    live_topics = os.path.join(a.work, "topics_live.yaml")
    with open(live_topics, "w") as f:
        f.write(open(os.path.join(sim, "topics.yaml")).read())
        f.write(f"defaults: {{eye_point_m: {eye}}}\n")
    sites = os.path.join(sim, "sites.geojson")
    live_csv = os.path.join(a.work, "live.csv")
    stats = os.path.join(a.work, "live_stats.json")
    procs = Procs(a.work)
    try:
        start_master(procs, port, env)
        node = procs.start("node", [a.heed, "monitor", "--ros", "--topics", live_topics,
                                    "--sites", sites, "--events", live_csv, "--stats", stats],
                           env)
        wait_for("the node's subscriptions", lambda: node_subscribed(env["ROS_MASTER_URI"]), 15)
        if a.case == "replay":
            run_replay(a, procs, env, node, bag, sites, live_csv, stats)
        else:
            run_restart(a, procs, env, port, node, bag, live_csv, stats)
    finally:
        procs.kill_all()
    print("OK")


def run_replay(a, procs, env, node, bag, sites, live_csv, stats):
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import String
    published, diagnostics = [], []
    rospy.init_node("heed_test_listener", anonymous=True, disable_signals=True)
    rospy.Subscriber("/heed/events", String, lambda m: published.append(json.loads(m.data)))
    rospy.Subscriber("/diagnostics", DiagnosticArray,
                     lambda m: diagnostics.append((time.monotonic(), m.status[0])))
    wait_for("the first /diagnostics", lambda: len(diagnostics) > 0, 10)
    duration = 70.0  # bag seconds played (the first two distraction episodes)
    t_play = time.monotonic()
    play(procs, env, bag, ["-u", str(duration)])
    t_played = time.monotonic()
    time.sleep(0.5)
    stop_node(procs, node)
    rospy.signal_shutdown("done")
    replay_csv = os.path.join(a.work, "replay.csv")
    subprocess.run([a.heed, "monitor", bag, "--topics", os.path.join(a.work, "sim", "topics.yaml"),
                    "--sites", sites, "--events", replay_csv, "-q"], check=True, timeout=60)
    live = read_events(live_csv)
    replay = read_events(replay_csv)
    first = 1600000000.0  # the simulated drive's first stamp
    want = [float(r["t"]) for r in replay
            if r["kind"] == "distraction" and float(r["t"]) < first + duration - 1.0]
    got = [float(r["t"]) for r in live if r["kind"] == "distraction"]
    print(f"replay distraction times: {want}\nlive distraction times:   {got}")
    # Reported, not asserted: whether every row of the played part is equal.
    played = [r for r in replay if float(r["t"]) < first + duration - 1.0]
    print(f"all {len(played)} replay rows of the played part equal to the live rows: "
          f"{[tuple(r.values()) for r in played] == [tuple(r.values()) for r in live]}")
    if len(want) < 2:
        fail(f"the replay has {len(want)} distraction events in the played part; expected >= 2")
    if len(got) != len(want) or any(abs(x - y) > TOLERANCE_S for x, y in zip(got, want)):
        fail(f"live distraction events {got} != replay {want} (tolerance {TOLERANCE_S} s)")
    # /heed/events carries the rows of events.csv (JSON), in order.
    rows = [(round(float(r["t"]), 6), r["level"], r["kind"], r["detail"]) for r in live]
    pub = [(round(e["t"], 6), e["level"], e["kind"], e["detail"]) for e in published]
    if pub != rows:
        fail(f"/heed/events {pub} != events.csv {rows}")
    # /diagnostics at about 1 Hz while playing, WARN (1) or ERROR (2) at some point.
    during = [d for t, d in diagnostics if t_play <= t <= t_played]
    span = t_played - t_play
    if len(during) < 0.7 * span:
        fail(f"{len(during)} /diagnostics messages in {span:.1f} s (1 Hz expected)")
    levels = {int.from_bytes(d.level, "little") if isinstance(d.level, bytes) else int(d.level)
              for d in during}
    if not levels & {1, 2}:
        fail(f"/diagnostics levels during the drive: {levels}; expected a WARN or ERROR")
    if not all(any(kv.key == "available" for kv in d.values) for d in during):
        fail("/diagnostics without the 'available' value")
    s = json.load(open(stats))
    if s["messages"] < 3000 or not (s["latency_ms"]["p99"] > 0):
        fail(f"stats: {s}")
    print(f"{len(got)} distraction events equal; {len(pub)} events on /heed/events; "
          f"{len(during)} diagnostics in {span:.1f} s (levels {sorted(levels)}); "
          f"{s['messages']} messages, {s['late']} late, latency p99 {s['latency_ms']['p99']:.3f} ms")


def run_restart(a, procs, env, port, node, bag, live_csv, stats):
    play(procs, env, bag, ["-u", "15"])
    master = procs.procs[0]
    procs.kill(master, signal.SIGINT)
    time.sleep(4.0)  # no messages at all: the unavailable timer must fire on the wall clock
    if node.poll() is not None:
        fail(f"the node exited ({node.returncode}) after the master was killed")
    start_master(procs, port, env)
    wait_for("the node to register with the restarted master",
             lambda: node_subscribed(env["ROS_MASTER_URI"]), 15)
    play(procs, env, bag, ["-s", "30", "-u", "15"])
    time.sleep(0.5)
    if node.poll() is not None:
        fail(f"the node exited ({node.returncode}) during the drive")
    stop_node(procs, node)
    ev = read_events(live_csv)
    kinds = [(r["kind"], float(r["t"])) for r in ev]
    print("events:", kinds)
    unavailable = [t for k, t in kinds if k == "unavailable"]
    restored = [t for k, t in kinds if k == "restored"]
    first = 1600000000.0
    if not unavailable or not (first + 15 - 1 < unavailable[0] < first + 15 + 2.5):
        fail(f"no `unavailable` about 2 s after the last head sample of part 1: {unavailable}")
    if not any(t >= first + 30 for t in restored):
        fail(f"no `restored` once the data came back through the restarted master: {restored}")
    s = json.load(open(stats))
    if s["reconnects"] < 1:
        fail(f"stats: reconnects {s['reconnects']} (expected >= 1)")
    print(f"unavailable at {unavailable[0] - first:.3f} s, restored at "
          f"{[round(t - first, 3) for t in restored]}; reconnects {s['reconnects']}")


if __name__ == "__main__":
    main()
