"""Shared fixtures of the module and fleet tests: the heed binary (HEED_BINARY, set by ctest) and
simulated studies written once per session."""
import os
import subprocess

import pytest

HEED = os.environ.get("HEED_BINARY", "")
SOURCE = os.environ.get("HEED_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
SHARED = os.path.join(SOURCE, "..", "shared", "data")


def run_heed(*args, check=True, timeout=120):
    assert HEED and os.path.exists(HEED), f"HEED_BINARY={HEED!r} is not the heed binary"
    r = subprocess.run([HEED, *map(str, args)], capture_output=True, text=True, timeout=timeout)
    if check:
        assert r.returncode == 0, f"heed {' '.join(map(str, args))}: {r.returncode}\n{r.stderr}"
    return r


@pytest.fixture(scope="session")
def study(tmp_path_factory):
    """The simulated study (7 drive folders A-G, sites.geojson), seed 3."""
    d = tmp_path_factory.mktemp("study") / "s"
    run_heed("simulate", "-q", "--seed", "3", "--out", d)
    return d


@pytest.fixture(scope="session")
def bag_study(tmp_path_factory):
    """The same study as ROS 1 bags with its topics.yaml."""
    d = tmp_path_factory.mktemp("bags") / "s"
    run_heed("simulate", "-q", "--seed", "3", "--format", "bag", "--out", d)
    return d


def drives(d):
    return [d / f"drive_{x}" for x in "ABCDEFG"]
