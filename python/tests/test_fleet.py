"""`heed fleet run` on a real Dask cluster (issue #21): a dask-scheduler and two `heed fleet
worker`s on 127.0.0.1 (ports they pick, written to a scheduler file), stopped by the fixture in
bounded time. Each test compares with `heed analyze` of the same inputs."""
import csv
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from conftest import HEED, drives, run_heed

ADDED = ["recording", "vehicle", "date"]
SLOW = os.path.join(os.path.dirname(os.path.abspath(__file__)), "slow_tasks.py")
DELAY_S = "0.6"  # each task sleeps this long first (slow_tasks.py)


def wait_for(what, cond, timeout_s):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        v = cond()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def stop(procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    t0 = time.monotonic()
    for p in procs:
        try:
            p.wait(timeout=max(0.1, 10 - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=5)


class Cluster:
    def __init__(self, work):
        self.work = work
        self.procs = []
        self.logs = []
        sfile = work / "scheduler.json"
        self.spawn("scheduler", ["/usr/bin/dask-scheduler", "--host", "127.0.0.1", "--port", "0",
                                 "--no-dashboard", "--scheduler-file", str(sfile)])
        self.address = wait_for("the scheduler file",
                                lambda: sfile.exists() and sfile.stat().st_size > 0 and
                                json.loads(sfile.read_text())["address"], 30)
        for i in range(2):
            self.spawn(f"worker{i}", [HEED, "fleet", "worker", self.address, "--nthreads", "1",
                                      "--host", "127.0.0.1", "--name", f"w{i}", "--preload",
                                      SLOW])
        from distributed import Client
        self.client = Client(self.address, timeout=30)
        wait_for("two workers", lambda: len(self.workers()) == 2, 60)

    def spawn(self, name, cmd):
        log = open(self.work / f"{name}.log", "w")
        self.logs.append(log)
        env = dict(os.environ, HEED_TEST_TASK_DELAY_S=DELAY_S)
        self.procs.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                           start_new_session=True))

    def workers(self):
        return self.client.scheduler_info()["workers"]

    def close(self):
        try:
            self.client.close(timeout=5)
        finally:
            stop(self.procs)
            for log in self.logs:
                log.close()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("dask"))
    yield c
    c.close()


def write_manifest(path, rows, columns=("recording", "vehicle", "date")):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow(r)
    return path


def fleet(*args, timeout=120):
    return subprocess.run([HEED, "fleet", "run", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def strip_added(cases_csv):
    rows = list(csv.reader(io.StringIO(cases_csv)))
    assert rows[0][-3:] == ADDED
    return "".join(",".join(r[:-3]) + "\n" for r in rows)


def analyze(tmp_path, inputs, *flags):
    out = tmp_path / "analyze"
    run_heed("analyze", "-q", *inputs, *flags, "--out", out)
    return out


def assert_same_as_analyze(out, ref):
    assert strip_added((out / "cases.csv").read_text()) == (ref / "cases.csv").read_text()
    for f in ("drivers.csv", "model.json"):
        assert (out / f).read_text() == (ref / f).read_text(), f


def test_fleet_equals_analyze(cluster, study, tmp_path):
    inputs = drives(study)
    m = write_manifest(tmp_path / "m.csv",
                       [(os.path.relpath(p, tmp_path), f"car{i % 3}", "2026-12-18")
                        for i, p in enumerate(inputs)])
    r = fleet(m, "--out", tmp_path / "out", "--scheduler", cluster.address, "--sites",
              study / "sites.geojson")
    assert r.returncode == 0, r.stderr
    ref = analyze(tmp_path, inputs, "--sites", study / "sites.geojson")
    assert_same_as_analyze(tmp_path / "out", ref)
    rows = list(csv.DictReader(open(tmp_path / "out" / "cases.csv")))
    assert {x["vehicle"] for x in rows} == {"car0", "car1", "car2"}
    assert rows[0]["recording"] == os.path.relpath(inputs[0], tmp_path)
    f = json.loads((tmp_path / "out" / "fleet.json").read_text())
    assert f["summary"]["done"] == 7 and f["summary"]["failed"] == 0
    workers = {x["worker"] for x in f["recordings"]}
    assert workers <= set(cluster.workers()) and len(workers) >= 1
    assert all(x["status"] == "done" and x["error"] is None for x in f["recordings"])
    # The progress lines on stderr, one per recording.
    assert r.stderr.count("case(s) on tcp://127.0.0.1:") == 7
    # --model (classification only): every part reused, the model applied as `analyze --model`.
    model = tmp_path / "model.json"
    shutil.copy(ref / "model.json", model)
    r = fleet(m, "--out", tmp_path / "out", "--scheduler", cluster.address, "--sites",
              study / "sites.geojson", "--model", model)
    assert r.returncode == 0, r.stderr
    f = json.loads((tmp_path / "out" / "fleet.json").read_text())
    assert f["summary"]["reused"] == 7 and f["scheduler"] == "none"
    ref2 = tmp_path / "analyze_model"
    run_heed("analyze", "-q", *inputs, "--sites", study / "sites.geojson", "--model", model,
             "--out", ref2)
    assert_same_as_analyze(tmp_path / "out", ref2)


@pytest.fixture()
def study_drives(study):
    return drives(study)


def test_worker_killed_mid_run(cluster, study_drives, tmp_path):
    m = write_manifest(tmp_path / "m.csv", [(str(p), "", "") for p in study_drives])
    out = tmp_path / "out"
    p = subprocess.Popen([HEED, "fleet", "run", str(m), "--out", str(out), "--scheduler",
                          cluster.address], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        def busy():
            for addr, keys in cluster.client.processing().items():
                if keys:
                    return addr, keys
            return None
        victim, keys = wait_for("a task on a worker", busy, 60)
        pid = cluster.client.run(os.getpid, workers=[victim])[victim]
        os.kill(pid, signal.SIGKILL)  # the worker process itself (its nanny starts another)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    ref = analyze(tmp_path, study_drives)
    assert_same_as_analyze(out, ref)
    f = json.loads((out / "fleet.json").read_text())
    assert f["summary"]["done"] == len(study_drives) and f["summary"]["failed"] == 0
    # The task interrupted by the kill was run again, elsewhere.
    interrupted = [x for x in f["recordings"]
                   if any(k.startswith(f"heed-{x['drive']}-") for k in keys)]
    assert interrupted and all(x["worker"] != victim for x in interrupted), (victim, interrupted)
    wait_for("the killed worker replaced", lambda: len(cluster.workers()) == 2, 60)


def test_damaged_recording_among_good_ones(cluster, study, tmp_path):
    bad = tmp_path / "drive_bad"
    shutil.copytree(study / "drive_C", bad)
    (bad / "drive.yaml").write_text(
        (bad / "drive.yaml").read_text().replace("drive: drive_C", "drive: drive_bad"))
    lines = (bad / "objects.csv").read_text().split("\n")
    lines[7] = lines[7].split(",")[0] + ",x,vehicle,1,2"
    (bad / "objects.csv").write_text("\n".join(lines))
    r = run_heed("analyze", "-q", bad, "--out", tmp_path / "bad_out", check=False)
    assert r.returncode == 2
    message = r.stderr.strip().removeprefix("heed: error: ")
    good = drives(study)[:3]
    m = write_manifest(tmp_path / "m.csv", [(str(good[0]),), (str(bad),), (str(good[1]),),
                                            (str(good[2]),)], columns=("recording",))
    res = fleet(m, "--out", tmp_path / "out", "--scheduler", cluster.address)
    assert res.returncode == 7, res.stderr
    assert message in res.stderr
    f = json.loads((tmp_path / "out" / "fleet.json").read_text())
    failed = [x for x in f["recordings"] if x["status"] == "failed"]
    assert len(failed) == 1 and failed[0]["recording"] == str(bad)
    assert failed[0]["error"] == message
    assert f["summary"] == {"recordings": 4, "done": 3, "reused": 0, "failed": 1,
                            "cases": f["summary"]["cases"]}
    ref = analyze(tmp_path, good)
    assert_same_as_analyze(tmp_path / "out", ref)


def test_killed_and_resumed_run_reuses_every_finished_part(study_drives, tmp_path):
    """The fleet run itself SIGKILLed (a local cluster of two workers), then run again."""
    m = write_manifest(tmp_path / "m.csv", [(str(p), "", "") for p in study_drives])
    out = tmp_path / "out"
    args = [HEED, "fleet", "run", str(m), "--out", str(out), "--workers", "2", "-q"]
    # The local cluster's workers sleep in each task too (Dask's config from the environment).
    env = dict(os.environ, HEED_TEST_TASK_DELAY_S=DELAY_S,
               DASK_DISTRIBUTED__WORKER__PRELOAD=json.dumps([SLOW]))
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                         start_new_session=True)
    parts = out / "parts"
    try:
        wait_for("two parts", lambda: parts.exists() and
                 len(list(parts.glob("*.part"))) >= 2, 90)
    finally:
        os.killpg(p.pid, signal.SIGKILL)  # the driver and its local cluster
        p.wait(timeout=10)
    finished = {x.stem for x in parts.glob("*.part")}
    assert 2 <= len(finished) < len(study_drives)
    assert not (out / "cases.csv").exists()  # nothing final half-written
    r = subprocess.run(args, capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr
    f = json.loads((out / "fleet.json").read_text())
    reused = {x["part"][len("parts/"):-len(".part")] for x in f["recordings"]
              if x["status"] == "reused"}
    assert reused == finished
    assert f["summary"]["reused"] == len(finished)
    assert f["summary"]["done"] == len(study_drives) - len(finished)
    assert_same_as_analyze(out, analyze(tmp_path, study_drives))
    # A third run reuses everything and writes the same files.
    before = (out / "cases.csv").read_bytes()
    r = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    f = json.loads((out / "fleet.json").read_text())
    assert f["summary"]["reused"] == len(study_drives) and f["summary"]["done"] == 0
    assert (out / "cases.csv").read_bytes() == before


def test_duplicate_drive_name_is_refused(study, tmp_path):
    twin = tmp_path / "copy_of_A"
    shutil.copytree(study / "drive_A", twin)  # drive.yaml says drive: drive_A
    m = write_manifest(tmp_path / "m.csv", [(str(study / "drive_A"),), (str(study / "drive_B"),),
                                            (str(twin),)], columns=("recording",))
    r = fleet(m, "--out", tmp_path / "out", "--workers", "1")
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip()
    assert line.count("\n") == 0 and line.startswith("heed: error: ")
    assert str(study / "drive_A") in line and str(twin) in line and "'drive_A'" in line
    assert not (tmp_path / "out").exists()


def test_bad_manifest_lines(tmp_path, study):
    for text, want in [("path\nx\n", "unknown column 'path'"),
                       ("recording,vehicle\n,car1\n", ":2: empty 'recording'"),
                       ("vehicle\ncar1\n", "no 'recording' column"),
                       ("recording\n", "no recording listed")]:
        (tmp_path / "m.csv").write_text(text)
        r = fleet(tmp_path / "m.csv", "--out", tmp_path / "out", "--workers", "1")
        assert r.returncode == 2 and want in r.stderr, (text, r.stderr)
    assert not (tmp_path / "out").exists()


def test_unreachable_scheduler(study, tmp_path):
    m = write_manifest(tmp_path / "m.csv", [(str(study / "drive_A"),)], columns=("recording",))
    r = fleet(m, "--out", tmp_path / "out", "--scheduler", "tcp://127.0.0.1:1",
              "--connect-timeout-s", "1")
    assert r.returncode == 4, r.stderr
    assert "cannot reach the Dask scheduler tcp://127.0.0.1:1" in r.stderr
    assert not (tmp_path / "out").exists()


def test_fleet_on_recordings_with_a_topics_column(cluster, bag_study, tmp_path):
    """ROS 1 bags, the topic map named per row (relative to the manifest), --method heed."""
    bags = [bag_study / f"drive_{x}.bag" for x in "ABCDEFG"]
    topics = os.path.relpath(bag_study / "topics.yaml", tmp_path)
    m = write_manifest(tmp_path / "m.csv", [(os.path.relpath(b, tmp_path), topics) for b in bags],
                       columns=("recording", "topics"))
    r = fleet(m, "--out", tmp_path / "out", "--scheduler", cluster.address, "--method", "heed")
    assert r.returncode == 0, r.stderr
    ref = analyze(tmp_path, bags, "--topics", bag_study / "topics.yaml", "--method", "heed")
    assert_same_as_analyze(tmp_path / "out", ref)
    for f in ("cases_evidence.csv", "objects_attention.csv"):
        assert (tmp_path / "out" / f).read_text() == (ref / f).read_text(), f
    f = json.loads((tmp_path / "out" / "fleet.json").read_text())
    assert [x["drive"] for x in f["recordings"]] == [f"drive_{x}" for x in "ABCDEFG"]


def test_command_line_mistakes_are_one_line(tmp_path):
    for args in ([], ["run"], ["run", "m.csv"], ["nope"], ["run", "m.csv", "--out", "o",
                                                          "--workers", "x"],
                 ["run", "m.csv", "--out", "o", "--workers", "1", "--scheduler", "tcp://h:1"]):
        r = subprocess.run([HEED, "fleet", *args], capture_output=True, text=True, timeout=60,
                           cwd=tmp_path)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.count("\n") == 1 and r.stderr.startswith("heed: error: "), (args, r.stderr)


def test_sites_per_row(cluster, study, tmp_path):
    """A row's `sites` replaces --sites: here drive_A without sites (each lap one case at site
    'all'), drive_B with the study's sites; each file's sites checked on its own rows."""
    sites = study / "sites.geojson"
    m = write_manifest(tmp_path / "m.csv", [(str(study / "drive_A"), ""),
                                            (str(study / "drive_B"), str(sites))],
                       columns=("recording", "sites"))
    r = fleet(m, "--out", tmp_path / "out", "--scheduler", cluster.address)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "out" / "cases.csv")))
    by_drive = {}
    for x in rows:
        by_drive.setdefault(x["drive"], set()).add(x["site"])
    assert by_drive["drive_A"] == {"all"}
    assert "all" not in by_drive["drive_B"] and by_drive["drive_B"]
    # Each drive's case metrics as `heed analyze` gives them with its own sites.
    a = analyze(tmp_path / "a", [study / "drive_A"])
    b = analyze(tmp_path / "b", [study / "drive_B"], "--sites", sites)
    metrics = lambda text: [r.split(",")[:17] for r in text.strip().split("\n")[1:]]
    got = metrics(strip_added((tmp_path / "out" / "cases.csv").read_text()))
    assert got == metrics((a / "cases.csv").read_text()) + metrics((b / "cases.csv").read_text())
