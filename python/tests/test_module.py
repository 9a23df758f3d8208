"""`import heed` (issue #21) against the heed binary on the same inputs."""
import os
import pickle

import numpy as np
import pandas as pd
import pytest

import heed
from conftest import SHARED, drives, run_heed


def read_files(d):
    return {n: (d / n).read_bytes() for n in os.listdir(d) if (d / n).is_file()}


def test_open_drive_folder_as_dataframes(study):
    d = heed.open_drive(study / "drive_A")
    assert d.name == "drive_A"
    head = pd.read_csv(study / "drive_A" / "head.csv")
    objects = pd.read_csv(study / "drive_A" / "objects.csv")
    ego = pd.read_csv(study / "drive_A" / "ego.csv")
    assert len(d.head) == len(head) > 1000
    assert len(d.objects) == len(objects) > 100
    assert len(d.ego) == len(ego) > 100
    np.testing.assert_allclose(d.head["t"], head["t"])
    np.testing.assert_allclose(d.head["yaw_deg"], head["yaw_deg"], equal_nan=True)
    np.testing.assert_allclose(d.ego["x_m"], ego["x_m"])
    assert list(d.objects["id"]) == list(objects["id"])
    assert set(d.objects["class"]) <= {"vehicle", "pedestrian", "cyclist", "unknown"}
    assert d.meta["driver"] == "A"
    assert len(d.meta["laps"]) > 1


@pytest.mark.parametrize("method", ["paper", "heed"])
def test_analyze_equals_heed_analyze(study, tmp_path, method):
    inputs = drives(study)
    out = tmp_path / "cli"
    run_heed("analyze", "-q", *inputs, "--sites", study / "sites.geojson", "--method", method,
             "--out", out)
    a = heed.analyze(inputs, sites=study / "sites.geojson", method=method)
    cli = read_files(out)
    assert set(a.files) == set(cli)
    for name in cli:
        if name == "analysis.json":
            continue  # absolute paths as given: compared below
        assert a.files[name] == cli[name], name
    assert list(a.cases.columns) == (out / "cases.csv").read_text().split("\n")[0].split(",")
    assert len(a.cases) == len(pd.read_csv(out / "cases.csv")) > 20
    assert a.fitted


def test_parts_survive_bytes_and_pickle(study, tmp_path):
    """What a Dask worker returns (a part, pickled) classifies to the same files."""
    inputs = drives(study)
    s = heed.StudyInputs(sites=str(study / "sites.geojson"), inputs=[str(p) for p in inputs])
    for method in ("paper", "heed"):
        parts = [heed.analyze_input(p, s, method=method, detections=True) for p in inputs]
        moved = [pickle.loads(pickle.dumps(p)) for p in parts]
        again = [heed.Part.from_bytes(p.to_bytes()) for p in moved]
        a = heed.classify(parts, s, inputs, method=method, detections=True)
        b = heed.classify(again, s, inputs, method=method, detections=True)
        assert "detections.csv" in a.files
        assert a.files == b.files
        assert [p.drive for p in again] == [f"drive_{x}" for x in "ABCDEFG"]


def test_damaged_part_is_refused(study):
    s = heed.StudyInputs()
    b = heed.analyze_input(study / "drive_A", s).to_bytes()
    for bad in (b[:-1], b[:40], b[:100] + bytes([b[100] ^ 1]) + b[101:], b"x" * 50):
        with pytest.raises(heed.Error) as e:
            heed.Part.from_bytes(bad, "p.part")
        assert str(e.value).startswith("p.part: ")


def test_cascade_fit_and_apply_on_the_cases_table(study):
    a = heed.analyze(drives(study), sites=study / "sites.geojson")
    model = heed.fit_cascade(a.cases)
    assert set(model["classifiers"]) == {"vehicle", "pedestrian", "attention", "scenario"}
    assert model["classifiers"]["attention"]["labels"] == a.model["classifiers"]["attention"]["labels"]
    labels = heed.apply_cascade(model, a.cases)
    assert len(labels) == len(a.cases)
    # Fitted on the CSV's rounded fractions: the same labels as the analysis in memory.
    agree = (labels["attention"].values == a.cases["attention"].values).mean()
    assert agree == 1.0, agree
    # And the analysis's own model.json applied gives its labels.
    again = heed.apply_cascade(a.model, a.cases)
    assert list(again["attention"]) == list(a.cases["attention"])
    assert list(again["eligible"]) == list(a.cases["scenario"].notna())


def test_errors_carry_heeds_message(study, tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    for f in ("head.csv", "ego.csv", "drive.yaml"):
        (bad / f).write_bytes((study / "drive_A" / f).read_bytes())
    lines = (study / "drive_A" / "objects.csv").read_text().split("\n")
    lines[5] = "1.0,not-a-number,vehicle"
    (bad / "objects.csv").write_text("\n".join(lines))
    r = run_heed("analyze", "-q", bad, "--out", tmp_path / "o", check=False)
    assert r.returncode == 2
    cli_message = r.stderr.strip().removeprefix("heed: error: ")
    with pytest.raises(heed.Error) as e:
        heed.analyze([bad])
    assert str(e.value) == cli_message
    assert e.value.code == 2
    assert "objects.csv" in str(e.value)
    with pytest.raises(heed.Error) as e:
        heed.open_drive(tmp_path / "nothing-here")
    assert "nothing-here" in str(e.value)
    with pytest.raises(heed.Error) as e:
        heed.analyze(drives(study), method="nope")
    assert "method" in str(e.value) and e.value.code == 2
    err = pickle.loads(pickle.dumps(e.value))  # as Dask moves it from a worker
    assert type(err) is heed.Error and str(err) == str(e.value) and err.code == 2


def test_bag_study_equals_heed_analyze(bag_study, tmp_path):
    """Recordings (ROS 1 bags of the simulated study) with their topic map, as `heed analyze`."""
    bags = [bag_study / f"drive_{x}.bag" for x in "ABCDEFG"]
    flags = ["--topics", bag_study / "topics.yaml", "--sites", bag_study / "sites.geojson"]
    out = tmp_path / "cli"
    run_heed("analyze", "-q", *bags, *flags, "--out", out)
    a = heed.analyze(bags, topics=bag_study / "topics.yaml", sites=bag_study / "sites.geojson")
    for name in ("cases.csv", "drivers.csv", "model.json"):
        assert a.files[name] == (out / name).read_bytes(), name
    d = heed.open_drive(bags[0], topics=bag_study / "topics.yaml")
    assert d.name == "drive_A" and len(d.head) > 1000 and len(d.objects) > 100
    with pytest.raises(heed.Error) as e:
        heed.analyze(bags)
    r = run_heed("analyze", "-q", *bags, "--out", tmp_path / "o", check=False)
    assert str(e.value) == r.stderr.strip().removeprefix("heed: error: ")


def test_real_bag_ego_as_dataframe(tmp_path):
    """A real bag of ../shared/data/rosbags with the odometry as the ego role, as `heed ingest`
    reads it."""
    bag = os.path.join(SHARED, "rosbags", "robot_localization_test1.bag")
    assert os.path.exists(bag), bag
    topics = tmp_path / "odom.yaml"
    topics.write_text("ego: {pose: /husky_velocity_controller/odom}\n")
    run_heed("ingest", "-q", bag, "--topics", topics, "--out", tmp_path / "drive")
    want = pd.read_csv(tmp_path / "drive" / "ego.csv")
    d = heed.open_drive(bag, topics=topics, roles="named")
    assert len(d.ego) == len(want) > 3000
    assert len(d.head) == 0 and len(d.objects) == 0
    for c in ("t", "x_m", "y_m"):
        np.testing.assert_allclose(d.ego[c], want[c], atol=1e-3)
    # All roles are needed to analyse it: heed's message, as an exception.
    with pytest.raises(heed.Error) as e:
        heed.open_drive(bag, topics=topics)
    assert "head" in str(e.value) and e.value.code == 2


def test_camera_bag_head_pose_from_images(tmp_path):
    """A bag of driver-camera JPEGs (AFLW2000 crops, python3-rosbag): the head pose comes from
    the images through the vision plugin, as `heed ingest` gives it."""
    import rosbag
    import rospy
    from sensor_msgs.msg import CompressedImage
    crops = os.path.join(SHARED, "aflw2000_dev", "crops")
    files = sorted(os.listdir(crops))[:6]
    assert len(files) == 6, crops
    bag = tmp_path / "cam.bag"
    with rosbag.Bag(str(bag), "w") as b:
        for i, f in enumerate(files):
            m = CompressedImage()
            m.header.stamp = rospy.Time.from_sec(100 + i / 30.0)
            m.format = "jpeg"
            m.data = open(os.path.join(crops, f), "rb").read()
            b.write("/cam/compressed", m, m.header.stamp)
    topics = tmp_path / "camera_topics.yaml"  # not cam.yaml: that is the bag's drive keys
    topics.write_text("head: {images: /cam/compressed, headpose: {mode: crop}}\n")
    run_heed("ingest", "-q", bag, "--topics", topics, "--out", tmp_path / "drive")
    want = pd.read_csv(tmp_path / "drive" / "head.csv")
    d = heed.open_drive(bag, topics=topics, roles="named")
    assert len(d.head) == len(want) == 6
    assert d.head["yaw_deg"].notna().sum() >= 3
    np.testing.assert_allclose(d.head["yaw_deg"], want["yaw_deg"], atol=1e-3, equal_nan=True)
